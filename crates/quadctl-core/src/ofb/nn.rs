//! The NN feed-forward term (36)–(38) with errata R4–R8.

use nalgebra::{SMatrix, SVector, Vector3};

use super::params::{NN_HIDDEN, NN_INPUTS};
use crate::quat::Quat;
use crate::scalar::{Lane, sat};

/// `χ = [1, q_dᵀ, ω_dᵀ, ω̇_dᵀ]ᵀ` (R4: 11 entries in this order).
#[inline]
pub fn input<T: Lane>(
    q_d: &Quat<T>,
    omega_d: &Vector3<T>,
    omega_d_dot: &Vector3<T>,
) -> SVector<T, NN_INPUTS> {
    let a = [
        T::one(),
        q_d.w,
        q_d.v.x,
        q_d.v.y,
        q_d.v.z,
        omega_d.x,
        omega_d.y,
        omega_d.z,
        omega_d_dot.x,
        omega_d_dot.y,
        omega_d_dot.z,
    ];
    SVector::from_fn(|i, _| a[i])
}

/// `σ(V̄ᵀχ)` with the standard logistic `σ(a) = 1/(1 + e^{−a})` (R5).
#[inline]
pub fn hidden<T: Lane>(
    vbar: &SMatrix<T, NN_INPUTS, NN_HIDDEN>,
    chi: &SVector<T, NN_INPUTS>,
) -> SVector<T, NN_HIDDEN> {
    vbar.tr_mul(chi)
        .map(|a| T::one() / (T::one() + (-a).simd_exp()))
}

/// `Ŵ̇ = −ε1 Ŵ + T σ sat(e_v + ξ1)ᵀ` of (38), with `T` diagonal.
#[inline]
pub fn weight_rate<T: Lane>(
    w_hat: &SMatrix<T, NN_HIDDEN, 3>,
    sigma: &SVector<T, NN_HIDDEN>,
    gain: &SVector<T, NN_HIDDEN>,
    eps1: T,
    e_v_plus_xi1: &Vector3<T>,
) -> SMatrix<T, NN_HIDDEN, 3> {
    let left = sigma.component_mul(gain);
    let right = e_v_plus_xi1.map(sat);
    left * right.transpose() - w_hat * eps1
}
