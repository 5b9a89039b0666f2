//! Quaternion-error PD with gyroscopic compensation, plus altitude PD (full state).
//!
//! The law is written once over the lane scalar ([`Lane`]): [`PdParams`] is its
//! [`LaneLaw`](crate::controller::LaneLaw) (stateless), run by the scalar [`PdFullState`] at
//! width 1 and by [`crate::batch::tick_lanes`] at `F64x4`/`F32x8`.

use nalgebra::Vector3;

use super::{AltitudePd, BaselineDiag, FullStateInput, StatelessLaw, stateless_law};
use crate::controller::Command;
use crate::quat::{angular_velocity_error, attitude_error};
use crate::scalar::Lane;

crate::defaults::params_type! {
    /// Gains of [`PdFullState`].
    pub struct PdParams<T> {
        /// `K_p` on `e_v` (N·m per unit of e_v, ≈ half the small rotation angle in rad).
        pub kp_nm: Vector3<T>,
        /// `K_d` on `ω̃` of (12) (N·m·s/rad).
        pub kd_nm_s: Vector3<T>,
        /// `Ĵ` used for the gyroscopic compensation `ω × Ĵω` (kg·m²).
        pub inertia_estimate_kg_m2: Vector3<T>,
        /// The altitude loop.
        pub altitude: AltitudePd<T>,
        /// Smallest `cos θ cos φ` accepted by the thrust of (67). Default 0.1.
        #[serde(default = "crate::defaults::default_tilt_min")]
        pub guard_tilt_min: T,
    }
}

/// `τ = −K_p e_v − K_d ω̃ + ω × Ĵω`, altitude by [`AltitudePd`]. Stateless.
///
/// Defined and continuous at e0 = 0: it reads `e_v` and `ω̃` of (12) (quadratic in `e_q`), with
/// no inverse of `B_ev` and no barrier, so it declares no e0 guard (it drives e0 → +1 from either
/// side and passes e0 = 0 continuously when it starts with e0 < 0). It shares the tilt guard of
/// (67) through [`AltitudePd`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdFullState<T> {
    params: PdParams<T>,
}

super::axis_gains_params!(
    PdParams,
    PdFullState {
        kp_nm,
        kd_nm_s,
        inertia_estimate_kg_m2
    }
);

stateless_law!(PdParams, PdFullState);

impl<S: Lane> StatelessLaw<S> for PdParams<S> {
    #[inline(always)]
    fn tilt_min(&self) -> S {
        self.guard_tilt_min
    }

    #[inline(always)]
    fn law(&self, input: &FullStateInput<S>) -> (Command<S>, BaselineDiag<S>) {
        let p = self;
        let (m, r) = (&input.meas, &input.reference);
        let e_q = attitude_error(&m.q, &r.q_d);
        let w = &m.omega_rad_s;
        let w_t = angular_velocity_error(w, &e_q, &r.omega_d_rad_s);
        let torque = -p.kp_nm.component_mul(&e_q.v) - p.kd_nm_s.component_mul(&w_t)
            + w.cross(&p.inertia_estimate_kg_m2.component_mul(w));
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
