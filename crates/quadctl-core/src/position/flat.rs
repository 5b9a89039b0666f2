//! Differential flatness of the quadrotor (Mellinger & Kumar 2011), in this paper's conventions:
//! from a desired force `F` (inertial, N) with its first two time derivatives and a yaw `ψ` with
//! its first two, the attitude target `(q_d, ω_d, ω̇_d)` the attitude laws track, exact in the
//! sense that `q̇_d = ½ B(q_d) ω_d` of (7) holds along any `F(t)`, `ψ(t)` (the derivation is in
//! `docs/position-loop.md`; the test integrates (7) with `ω_d` and recovers `q_d`).
//!
//! Frames: `b_i` are the desired body axes in inertial coordinates (the columns of `R(q_d)ᵀ`,
//! body → inertial, since `R(q)` of (3) maps inertial → body), and `ω_d` is the desired body rate
//! in the desired body frame, as in (7).
//!
//! * `b3 = F/‖F‖` (thrust along body z);
//! * `x_c = (cos ψ, sin ψ, 0)`, `b2 = b3 × x_c / ‖b3 × x_c‖`, `b1 = b2 × b3` (heading: the body
//!   x axis lies in the vertical plane through `x_c`);
//! * with `Ṙ_bi = R_bi S(ω)`: `ḃ3 = ω_y b1 − ω_x b2`, so `ω_x = −b2·ḃ3`, `ω_y = b1·ḃ3`; and the
//!   constraint `b2·x_c ≡ 0` differentiated gives `ω_z = (ω_x b3·x_c + ψ̇ b2·y_c)/(b1·x_c)`,
//!   `y_c = (−sin ψ, cos ψ, 0)`; once more for `ω̇`.
//!
//! Written once over the lane scalar ([`Lane`]); the guards are masks.

use nalgebra::Vector3;

use crate::error::{ControlError, ParamError};
use crate::quat::{Quat, cross};
use crate::scalar::{Lane, Mask, Real, c, finite, lane, to_f64};

crate::fields::lane_struct! {
    signal;
    /// A point of a flat-output trajectory: position and its derivatives up to snap, yaw and its
    /// first two derivatives (inertial frame, z up).
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct FlatSample<T> {
        /// Position `p_d` (m).
        pub p_m: Vector3<T>,
        /// Velocity `ṗ_d` (m/s).
        pub v_m_s: Vector3<T>,
        /// Acceleration `p̈_d` (m/s²).
        pub a_m_s2: Vector3<T>,
        /// Jerk (m/s³).
        pub j_m_s3: Vector3<T>,
        /// Snap (m/s⁴).
        pub s_m_s4: Vector3<T>,
        /// Yaw `ψ_d` (rad).
        pub yaw_rad: T,
        /// `ψ̇_d` (rad/s).
        pub yaw_rate_rad_s: T,
        /// `ψ̈_d` (rad/s²).
        pub yaw_acc_rad_s2: T,
    }
}

impl<T: Lane> FlatSample<T> {
    /// At rest at `p_m` with yaw `yaw_rad`.
    pub fn hover(p_m: Vector3<T>, yaw_rad: T) -> Self {
        Self {
            p_m,
            v_m_s: Vector3::zeros(),
            a_m_s2: Vector3::zeros(),
            j_m_s3: Vector3::zeros(),
            s_m_s4: Vector3::zeros(),
            yaw_rad,
            yaw_rate_rad_s: T::zero(),
            yaw_acc_rad_s2: T::zero(),
        }
    }

    /// The sum of the components: finite when every component is.
    #[inline]
    pub fn finiteness_sum(&self) -> T {
        self.p_m.sum()
            + self.v_m_s.sum()
            + self.a_m_s2.sum()
            + self.j_m_s3.sum()
            + self.s_m_s4.sum()
            + self.yaw_rad
            + self.yaw_rate_rad_s
            + self.yaw_acc_rad_s2
    }
}

/// A desired force (inertial, N) and its first two time derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceJet<T> {
    /// `F` (N).
    pub f_n: Vector3<T>,
    /// `Ḟ` (N/s).
    pub f_dot: Vector3<T>,
    /// `F̈` (N/s²).
    pub f_ddot: Vector3<T>,
}

crate::fields::lane_struct! {
    signal;
    /// What an attitude law tracks: `q_d` of (7), `ω_d` and `ω̇_d` (desired body frame).
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct AttitudeTarget<T> {
        /// `q_d` (unit, scalar first).
        pub q_d: Quat<T>,
        /// `ω_d` (rad/s).
        pub omega_d_rad_s: Vector3<T>,
        /// `ω̇_d` (rad/s²).
        pub omega_d_dot_rad_s2: Vector3<T>,
    }
}

crate::fields::lane_struct! {
    params;
    /// The guards of the flat map: the thrust direction is undefined when `‖F‖ → 0`, and the heading
    /// construction degenerates as `b3` turns horizontal (`b1·x_c ≥ b3·e3`), so a force pointing
    /// down or tilted beyond the limit stops the law.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct FlatGuards<T> {
        /// Smallest `‖F‖` accepted (N).
        pub force_min_n: T,
        /// Smallest `cos` of the angle between `F` and the inertial vertical (`b3·e3`).
        pub cos_tilt_min: T,
    }
}

impl<T: Real> FlatGuards<T> {
    /// The guards `‖F‖ ≥ force_min_n` and a desired tilt of at most `tilt_max_deg`, validated
    /// (the errors name `guard_force_min_n` and `guard_tilt_max_deg`, the params' keys).
    pub fn new(force_min_n: T, tilt_max_deg: T) -> Result<Self, ParamError> {
        crate::error::positive("guard_force_min_n", force_min_n)?;
        if !(tilt_max_deg > T::zero() && tilt_max_deg < c(90.0)) {
            return Err(ParamError {
                field: "guard_tilt_max_deg",
                value: to_f64(tilt_max_deg),
                reason: "must lie in (0, 90)",
            });
        }
        Ok(Self {
            force_min_n,
            cos_tilt_min: (tilt_max_deg * c::<T>(core::f64::consts::PI / 180.0)).cos(),
        })
    }
}

crate::fields::lane_struct! {
    signal;
    /// The flat map's result: the attitude target and what its guards read.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct FlatMap<T> {
        /// `(q_d, ω_d, ω̇_d)`.
        pub target: AttitudeTarget<T>,
        /// `‖F‖` (N).
        pub force_norm_n: T,
        /// `b3·e3`, the cosine of the desired tilt.
        pub cos_tilt: T,
        /// `b3`, the desired thrust direction (inertial).
        pub b3: Vector3<T>,
    }
}

impl<S: Lane> FlatMap<S> {
    /// The lanes whose guards pass (and whose target is finite).
    #[inline]
    pub fn ok(&self, g: &FlatGuards<S>) -> Mask<S> {
        let t = &self.target;
        let sum = t.q_d.w + t.q_d.v.sum() + t.omega_d_rad_s.sum() + t.omega_d_dot_rad_s2.sum();
        self.force_norm_n.simd_ge(g.force_min_n)
            & self.cos_tilt.simd_ge(g.cos_tilt_min)
            & finite(sum)
    }

    /// The first failed guard of lane `l`, in the order force, tilt, finiteness.
    pub fn lane_error(&self, g: &FlatGuards<S>, l: usize) -> Option<ControlError> {
        let (n, nmin) = (lane(self.force_norm_n, l), lane(g.force_min_n, l));
        // NaN fails the guard: `n >= nmin` is false.
        if n.partial_cmp(&nmin).is_none_or(|o| o.is_lt()) {
            return Some(ControlError::ThrustDirection {
                force_n: to_f64(n),
                guard_n: to_f64(nmin),
            });
        }
        let (ct, ctmin) = (lane(self.cos_tilt, l), lane(g.cos_tilt_min, l));
        if ct.partial_cmp(&ctmin).is_none_or(|o| o.is_lt()) {
            return Some(ControlError::TiltLimit {
                cos_tilt: to_f64(ct),
                guard: to_f64(ctmin),
            });
        }
        let t = self.target.map(|x| lane(x, l));
        let finite = t
            .q_d
            .to_array()
            .iter()
            .chain(t.omega_d_rad_s.iter())
            .chain(t.omega_d_dot_rad_s2.iter())
            .all(nalgebra::ComplexField::is_finite);
        (!finite).then_some(ControlError::NonFinite {
            term: crate::error::Term::Reference,
        })
    }
}

impl<T: Real> FlatMap<T> {
    /// The scalar guard check.
    pub fn check(&self, g: &FlatGuards<T>) -> Result<(), ControlError> {
        self.lane_error(g, 0).map_or(Ok(()), Err)
    }
}

/// The flat map: `(q_d, ω_d, ω̇_d)` from the force jet `f` and yaw `(ψ, ψ̇, ψ̈)`, `q_d` in the
/// hemisphere of `near` (the measured attitude, so `e0 = q·q_d ≥ 0` of (8)). See the module docs.
/// Unguarded: check [`FlatMap::ok`] / [`FlatMap::check`].
#[inline]
pub fn attitude_from_force<S: Lane>(f: &ForceJet<S>, yaw: [S; 3], near: &Quat<S>) -> FlatMap<S> {
    let two = c::<S>(2.0);
    let [psi, psi_dot, psi_ddot] = yaw;
    let (n, fd, fdd) = (f.f_n.norm(), f.f_dot, f.f_ddot);
    let inv_n = S::one() / n;
    let b3 = f.f_n * inv_n;
    let (sp, cp) = psi.simd_sin_cos();
    let xc = Vector3::new(cp, sp, S::zero());
    let yc = Vector3::new(-sp, cp, S::zero());
    let w = cross(&b3, &xc);
    let b2 = w * (S::one() / w.norm());
    let b1 = cross(&b2, &b3);

    // First derivatives.
    let n_dot = b3.dot(&fd);
    let b3_dot = (fd - b3 * n_dot) * inv_n;
    let wx = -b2.dot(&b3_dot);
    let wy = b1.dot(&b3_dot);
    let b1xc = b1.dot(&xc);
    let (b3xc, b2yc) = (b3.dot(&xc), b2.dot(&yc));
    let inv_b1xc = S::one() / b1xc;
    let wz = (wx * b3xc + psi_dot * b2yc) * inv_b1xc;
    let b1_dot = b2 * wz - b3 * wy;
    let b2_dot = b3 * wx - b1 * wz;

    // Second derivatives.
    let n_ddot = b3_dot.dot(&fd) + b3.dot(&fdd);
    let b3_ddot = (fdd - b3 * n_ddot - b3_dot * (two * n_dot)) * inv_n;
    let wx_dot = -(b2_dot.dot(&b3_dot) + b2.dot(&b3_ddot));
    let wy_dot = b1_dot.dot(&b3_dot) + b1.dot(&b3_ddot);
    let wz_dot = (wx_dot * b3xc
        + wx * (b3_dot.dot(&xc) + psi_dot * b3.dot(&yc))
        + psi_ddot * b2yc
        + psi_dot * (b2_dot.dot(&yc) - psi_dot * b2.dot(&xc))
        - wz * (b1_dot.dot(&xc) + psi_dot * b1.dot(&yc)))
        * inv_b1xc;

    FlatMap {
        target: AttitudeTarget {
            q_d: Quat::from_body_axes(&b1, &b2, &b3, near),
            omega_d_rad_s: Vector3::new(wx, wy, wz),
            omega_d_dot_rad_s2: Vector3::new(wx_dot, wy_dot, wz_dot),
        },
        force_norm_n: n,
        cos_tilt: b3.z,
        b3,
    }
}

/// The body z axis of the attitude `q` in inertial coordinates, `R(q)ᵀ e3` (the third row of
/// `R(q)` of (3)): the direction of the thrust.
#[inline(always)]
pub fn thrust_axis<S: Lane>(q: &Quat<S>) -> Vector3<S> {
    let two = c::<S>(2.0);
    let (q0, q1, q2, q3) = (q.w, q.v.x, q.v.y, q.v.z);
    Vector3::new(
        two * (q1 * q3 + q0 * q2),
        two * (q2 * q3 - q0 * q1),
        S::one() - two * (q1 * q1 + q2 * q2),
    )
}
