//! The NN feed-forward term (36)–(38) with errata R4–R8.

use nalgebra::{SMatrix, SVector, Vector3};

use super::params::{NN_HIDDEN, NN_INPUTS};
use crate::quat::Quat;
use crate::scalar::{Lane, sat, v3};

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
#[inline(always)]
pub fn weight_rate<T: Lane>(
    w_hat: &SMatrix<T, NN_HIDDEN, 3>,
    sigma: &SVector<T, NN_HIDDEN>,
    gain: &SVector<T, NN_HIDDEN>,
    eps1: T,
    e_v_plus_xi1: &Vector3<T>,
) -> SMatrix<T, NN_HIDDEN, 3> {
    let mut out = *w_hat;
    weight_rate_into(
        &mut out,
        w_hat,
        &sigma.component_mul(gain),
        eps1,
        e_v_plus_xi1,
    );
    out
}

/// [`weight_rate`] written into `out` element by element, `(T σ)_i sat(·)_j − Ŵ_ij ε1`, from
/// `t_sigma = T σ` (the same at every stage of a tick; no temporaries: a lane batch's `Ŵ` is 30
/// lane values).
#[inline(always)]
pub fn weight_rate_into<T: Lane>(
    out: &mut SMatrix<T, NN_HIDDEN, 3>,
    w_hat: &SMatrix<T, NN_HIDDEN, 3>,
    t_sigma: &SVector<T, NN_HIDDEN>,
    eps1: T,
    e_v_plus_xi1: &Vector3<T>,
) {
    let right = v3(|j| sat(e_v_plus_xi1[j]));
    for j in 0..3 {
        for i in 0..NN_HIDDEN {
            out[(i, j)] = t_sigma[i] * right[j] - w_hat[(i, j)] * eps1;
        }
    }
}

/// `n̂ = Ŵᵀσ` of (37), each column's dot product in nalgebra's order for length 10 (eight
/// accumulators pairwise, then the tail), written out so that it inlines at any lane width.
/// nalgebra starts each accumulator at +0; `0 + p` differs from `p` only in the sign of a zero,
/// which the following `res += …` erases, so the `0 +` is left out.
#[inline(always)]
pub fn output<T: Lane>(
    w_hat: &SMatrix<T, NN_HIDDEN, 3>,
    sigma: &SVector<T, NN_HIDDEN>,
) -> Vector3<T> {
    #[inline(always)]
    fn col<T: Lane>(w: &SMatrix<T, NN_HIDDEN, 3>, s: &SVector<T, NN_HIDDEN>, j: usize) -> T {
        let mut res = T::zero();
        res += w[(0, j)] * s[0] + w[(4, j)] * s[4];
        res += w[(1, j)] * s[1] + w[(5, j)] * s[5];
        res += w[(2, j)] * s[2] + w[(6, j)] * s[6];
        res += w[(3, j)] * s[3] + w[(7, j)] * s[7];
        res += w[(8, j)] * s[8];
        res + w[(9, j)] * s[9]
    }
    Vector3::new(
        col(w_hat, sigma, 0),
        col(w_hat, sigma, 1),
        col(w_hat, sigma, 2),
    )
}
