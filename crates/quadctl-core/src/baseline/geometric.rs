//! The geometric tracking controller on SO(3) of Lee, Leok & McClamroch, "Geometric tracking
//! control of a quadrotor UAV on SE(3)", CDC 2010, attitude part, with its thrust law restricted
//! to altitude.
//!
//! ## Frame mapping (tested in `tests/geometric_mapping.rs`)
//! Lee et al. write `R ∈ SO(3)` for the rotation **body → inertial**; this paper's `R(q)` of (3)
//! maps **inertial → body**. So `R_Lee = R(q)ᵀ` and `R_d,Lee = R(q_d)ᵀ`, and
//! * `R_dᵀR` (Lee) `= R(q_d) R(q)ᵀ = R̃ᵀ`, with `R̃ = R(q)R(q_d)ᵀ` of (10);
//! * `e_R = ½(R_dᵀR − RᵀR_d)^∨ = ½(R̃ᵀ − R̃)^∨ = 2 e0 e_v` (from (10): `R̃ᵀ − R̃ = 4 e0 S(e_v)`);
//! * `e_Ω = Ω − RᵀR_d Ω_d = ω − R̃ ω_d = ω̃` of (12).
//!
//! Lee's moment, `M = −k_R e_R − k_Ω e_Ω + Ω × JΩ − J(Ω̂ RᵀR_d Ω_d − RᵀR_d Ω̇_d)`, becomes
//! `τ = −k_R e_R − k_Ω ω̃ + ω × Ĵω − Ĵ(ω × R̃ω_d − R̃ω̇_d)`. Here `e_R` is computed from the Lee
//! matrices themselves, so the mapping is what is exercised.
//!
//! The law is written once over the lane scalar ([`Lane`]): [`GeometricParams`] is its stateless
//! [`LaneLaw`](crate::controller::LaneLaw), run by the scalar [`GeometricSo3`] at width 1 and by
//! [`crate::batch::tick_lanes`] at `F64x4`/`F32x8`.

use nalgebra::{Matrix3, Vector3};

use super::{AltitudePd, BaselineDiag, FullStateInput, StatelessLaw, stateless_law};
use crate::controller::Command;
use crate::quat::attitude_error;
use crate::scalar::{Lane, c};

/// `(A)^∨` of a skew-symmetric matrix.
#[inline]
pub fn vee<T: Lane>(a: &Matrix3<T>) -> Vector3<T> {
    Vector3::new(a[(2, 1)], a[(0, 2)], a[(1, 0)])
}

/// Lee et al.'s attitude and angular-velocity errors from this paper's quaternions and body rates:
/// `(e_R, e_Ω)`.
#[inline]
pub fn lee_errors<T: Lane>(
    q: &crate::Quat<T>,
    q_d: &crate::Quat<T>,
    omega: &Vector3<T>,
    omega_d: &Vector3<T>,
) -> (Vector3<T>, Vector3<T>) {
    let r = q.rotation_matrix().transpose(); // body → inertial (Lee's R)
    let r_d = q_d.rotation_matrix().transpose();
    let e_r = vee(&(r_d.transpose() * r - r.transpose() * r_d)) * c::<T>(0.5);
    let e_w = omega - r.transpose() * r_d * omega_d;
    (e_r, e_w)
}

/// Lee et al.'s moment in this paper's frames (module docs), with gains
/// `[k_R, k_Ω, Ĵ]`: `τ = −k_R e_R − k_Ω ω̃ + ω × Ĵω − Ĵ(ω × R̃ω_d − R̃ω̇_d)`, and the error
/// quaternion (8).
#[inline(always)]
pub fn so3_torque<T: Lane>(
    q: &crate::Quat<T>,
    w: &Vector3<T>,
    q_d: &crate::Quat<T>,
    omega_d: &Vector3<T>,
    omega_d_dot: &Vector3<T>,
    [k_r, k_omega, j]: [&Vector3<T>; 3],
) -> (Vector3<T>, crate::Quat<T>) {
    let (e_r, e_w) = lee_errors(q, q_d, w, omega_d);
    let e_q = attitude_error(q, q_d);
    let r_t = e_q.rotation_matrix(); // R̃ = RᵀR_d (Lee)
    let ff = j.component_mul(&(w.cross(&(r_t * omega_d)) - r_t * omega_d_dot));
    let torque =
        -k_r.component_mul(&e_r) - k_omega.component_mul(&e_w) + w.cross(&j.component_mul(w)) - ff;
    (torque, e_q)
}

crate::defaults::params_type! {
    /// Gains of [`GeometricSo3`].
    pub struct GeometricParams<T> {
        /// `k_R` (N·m per unit of e_R, ≈ the small rotation angle in rad).
        pub k_r_nm: Vector3<T>,
        /// `k_Ω` (N·m·s/rad).
        pub k_omega_nm_s: Vector3<T>,
        /// `Ĵ` (kg·m²).
        pub inertia_estimate_kg_m2: Vector3<T>,
        /// The altitude loop.
        pub altitude: AltitudePd<T>,
        /// Smallest `cos θ cos φ` accepted by the thrust of (67). Default 0.1.
        #[serde(default = "crate::defaults::default_tilt_min")]
        pub guard_tilt_min: T,
    }
}

/// Lee et al.'s SO(3) tracking law (full state, stateless).
///
/// Smooth on all of SO(3): at an attitude error of 180° `e_R = 2e0 e_v` is simply 0 (an unstable
/// equilibrium of the law, not a singularity), and it is the same for `q` and `−q`, so it
/// declares no e0 guard and flies through e0 = 0. It shares the tilt guard of (67).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometricSo3<T> {
    params: GeometricParams<T>,
}

super::axis_gains_params!(
    GeometricParams,
    GeometricSo3 {
        k_r_nm,
        k_omega_nm_s,
        inertia_estimate_kg_m2
    }
);

stateless_law!(GeometricParams, GeometricSo3);

impl<S: Lane> StatelessLaw<S> for GeometricParams<S> {
    #[inline(always)]
    fn tilt_min(&self) -> S {
        self.guard_tilt_min
    }

    #[inline(always)]
    fn law(&self, input: &FullStateInput<S>) -> (Command<S>, BaselineDiag<S>) {
        let p = self;
        let (m, r) = (&input.meas, &input.reference);
        let w = &m.omega_rad_s;
        let (torque, e_q) = so3_torque(
            &m.q,
            w,
            &r.q_d,
            &r.omega_d_rad_s,
            &r.omega_d_dot_rad_s2,
            [&p.k_r_nm, &p.k_omega_nm_s, &p.inertia_estimate_kg_m2],
        );
        let (u, u_eq, tilt) = p.altitude.thrust_unguarded(input);
        (
            Command {
                thrust_n: u,
                torque_nm: torque,
            },
            BaselineDiag {
                e_q,
                e_z_m: r.z_d_m - m.z_m,
                u_eq_n: u_eq,
                tilt,
            },
        )
    }
}
