//! The position loop: output-feedback tracking of a flat-output trajectory
//! (position to snap, yaw to its second derivative) in 6-DOF, around any attitude law.
//!
//! * [`flat`]: the flat map, desired force and yaw → `(q_d, ω_d, ω̇_d)`.
//! * [`OfbPositionParams`]: the paper's altitude design (70), (79) extended to the three
//!   translational axes. It measures **position only** (and `q`, for the thrust's projection),
//!   like the paper's altitude loop: the filter `(e_f, p_f)` of (70) per axis replaces the
//!   velocity. The desired force is the model feed-forward `m̂(g e3 + p̈_d)` plus the robust
//!   feedback of (79) per axis.
//! * The attitude target needs `Ḟ` and `F̈`. The feedback of (79) holds `sgn(·)` and has no
//!   measured derivative (it would need the velocity), so it passes through a second-order
//!   **command filter** whose states are its value and derivative; the feed-forward's derivatives
//!   are the reference's jerk and snap. The thrust magnitude takes the unfiltered force, as (79)
//!   does.
//! * [`PositionLoop`]: the position loop with an attitude law as a parameter ([`AttitudeLaw`]:
//!   the paper's, PD, SO(3), RISE): the loop computes `u` and the target, the attitude law the
//!   torque.
//!
//! The derivation and the choices are in `docs/position-loop.md`.

mod attitude;
pub mod flat;
mod loop_law;
mod scalar;

use nalgebra::Vector3;

pub(crate) use attitude::full_state_attitude_law;
pub use attitude::{AttitudeKernel, AttitudeLaw};
pub use flat::{
    AttitudeTarget, FlatGuards, FlatMap, FlatSample, ForceJet, attitude_from_force, thrust_axis,
};
pub use loop_law::{
    LoopTarget, PositionInput, PositionKernel, PositionLaneDiag, PositionLoopDiag,
    PositionLoopHold, PositionLoopState, PositionPrepared, StepStart,
};
pub use scalar::PositionLoop;

use crate::error::{ParamError, positive};
use crate::scalar::{Lane, Real, c, sgn, v3};
use crate::switching::Switching;

crate::defaults::params_type! {
    /// Gains of the output-feedback position loop ([`OfbPositionParams::force`]).
    pub struct OfbPositionParams<T> {
        /// `k1` per inertial axis (N): the robust gain of (79) on `sgn(e + e_f)`.
        pub k1_n: Vector3<T>,
        /// `k2` per axis: the filter gain of (70) (`r_f = p_f − (k2+1) e`).
        pub k2: Vector3<T>,
        /// `m̂` (kg) of the feed-forward `m̂(g e3 + p̈_d)`.
        pub mass_estimate_kg: T,
        /// `g` (m/s²) of the feed-forward.
        #[serde(default = "crate::defaults::nominal_g")]
        pub gravity_m_s2: T,
        /// Natural frequency `ω_c` of the command filter on the feedback force (rad/s).
        pub command_filter_rad_s: T,
        /// Damping `ζ_c` of the command filter.
        pub command_filter_damping: T,
        /// What replaces `sgn` in the robust term of x and y. Their force acts through the
        /// attitude loop and the command filter, whose lag turns a held sign into a limit cycle
        /// of amplitude ∝ `k1`: default a boundary layer.
        pub lateral_switch: Switching<T>,
        /// What replaces `sgn` in the robust term of z, whose force acts directly (the paper's
        /// altitude loop (79): sign, held per step).
        pub vertical_switch: Switching<T>,
        /// Smallest `‖F‖` accepted (N).
        pub guard_force_min_n: T,
        /// Largest desired tilt (deg) of the thrust direction from the vertical.
        pub guard_tilt_max_deg: T,
        /// How far (deg) the *measured* tilt of the body z axis may exceed `guard_tilt_max_deg`
        /// before the loop stops (capped at 90°: thrust pointing down). The loop's thrust
        /// `u = F·b3` has no `1/(cos θ cos φ)`, so this guard, not the attitude law's of (67),
        /// bounds the flight: past it the attitude loop has lost its target. Default 15°.
        #[serde(
            default = "crate::defaults::default_body_tilt_margin_deg",
            skip_serializing_if = "crate::defaults::is_default_body_tilt_margin_deg"
        )]
        pub guard_body_tilt_margin_deg: T,
        /// `r` of the similarity rule (`docs/vehicles.md`): the feedback force is `r·F_fb`, so
        /// that the error dynamics per unit mass are those of the gains on the paper's 2 kg.
        /// Default 1.
        #[serde(default = "crate::defaults::one", skip_serializing_if = "crate::defaults::is_one")]
        pub force_scale: T,
    }
}

impl<T: Real> OfbPositionParams<T> {
    /// The paper's altitude gains (93) on z (`k1z = 9 N`, `k2z = 15`, held sign); on x and y
    /// `k1 = 2 N` in a boundary layer `sat(s/0.05 m)` and `k2 = 8`, slower than the paper's
    /// attitude loop (`docs/position-loop.md` shows why and the sweep that chose them);
    /// `m̂ = mass_kg`, a command filter at 20 rad/s critically damped, guards 0.1 m̂g and 60°;
    /// on another mass the feedback force scaled by `r = mass_kg / 2 kg` (the similarity rule).
    pub fn paper_like(mass_kg: T) -> Self {
        Self {
            k1_n: Vector3::new(c(2.0), c(2.0), c(9.0)),
            k2: Vector3::new(c(8.0), c(8.0), c(15.0)),
            mass_estimate_kg: mass_kg,
            gravity_m_s2: c(crate::defaults::NOMINAL_G_M_S2),
            command_filter_rad_s: c(20.0),
            command_filter_damping: T::one(),
            lateral_switch: Switching::Saturation { phi: c(0.05) },
            vertical_switch: Switching::Sign,
            guard_force_min_n: mass_kg * c(0.981),
            guard_tilt_max_deg: c(60.0),
            guard_body_tilt_margin_deg: c(crate::defaults::DEFAULT_BODY_TILT_MARGIN_DEG),
            force_scale: mass_kg / c(2.0),
        }
    }

    /// Checks every gain (the error names the field).
    pub fn validate(&self) -> Result<(), ParamError> {
        for i in 0..3 {
            if !(self.k1_n[i] >= T::zero() && self.k1_n[i].is_finite()) {
                return Err(ParamError {
                    field: ["k1_n[0]", "k1_n[1]", "k1_n[2]"][i],
                    value: crate::scalar::to_f64(self.k1_n[i]),
                    reason: "must be non-negative and finite",
                });
            }
            positive(["k2[0]", "k2[1]", "k2[2]"][i], self.k2[i])?;
        }
        positive("mass_estimate_kg", self.mass_estimate_kg)?;
        positive("force_scale", self.force_scale)?;
        positive("gravity_m_s2", self.gravity_m_s2)?;
        positive("command_filter_rad_s", self.command_filter_rad_s)?;
        positive("command_filter_damping", self.command_filter_damping)?;
        self.lateral_switch.validate("lateral_switch.phi")?;
        self.vertical_switch.validate("vertical_switch.phi")?;
        let m = self.guard_body_tilt_margin_deg;
        if !(m >= T::zero() && m.is_finite()) {
            return Err(ParamError {
                field: "guard_body_tilt_margin_deg",
                value: crate::scalar::to_f64(m),
                reason: "must be non-negative and finite",
            });
        }
        FlatGuards::new(self.guard_force_min_n, self.guard_tilt_max_deg).map(|_| ())
    }

    /// The smallest accepted `b3·e3` of the measured attitude (the tilt factor `cos θ cos φ`):
    /// the cosine of `guard_tilt_max_deg + guard_body_tilt_margin_deg`, at most 90°.
    pub fn cos_body_tilt_min(&self) -> T {
        let deg = (self.guard_tilt_max_deg + self.guard_body_tilt_margin_deg).min(c(90.0));
        (deg * c::<T>(core::f64::consts::PI / 180.0))
            .cos()
            .max(T::zero())
    }
}

crate::fields::lane_struct! {
    state;
    /// State of the position loop: the filter (70) per axis and the command filter.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct OfbPositionState<T> {
        /// `e_f` of (70) per axis (m).
        pub e_f: Vector3<T>,
        /// `p_f` of (70) per axis (m).
        pub p_f: Vector3<T>,
        /// The command filter's output `F_c` (N): the filtered feedback force.
        pub f_c: Vector3<T>,
        /// Its derivative `Ḟ_c` (N/s).
        pub f_c_dot: Vector3<T>,
    }
}

impl<S: Lane> OfbPositionState<S> {
    /// The sum of the components (finite exactly when they all are, short of overflow).
    #[inline(always)]
    pub fn finiteness_sum(&self) -> S {
        self.e_f.sum() + self.p_f.sum() + self.f_c.sum() + self.f_c_dot.sum()
    }
}

/// One evaluation of the position loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionEval<T> {
    /// The state derivative.
    pub derivative: OfbPositionState<T>,
    /// The force whose magnitude along the measured body z axis is the thrust: feed-forward plus
    /// unfiltered feedback (N).
    pub force_n: Vector3<T>,
    /// The force jet of the attitude target: feed-forward plus the command filter's output.
    pub jet: ForceJet<T>,
    /// `e = p_d − p` (m), the sign of (69).
    pub e_m: Vector3<T>,
}

impl<S: Lane> OfbPositionParams<S> {
    /// `sgn(e + e_f)` of (79) per axis, held over a step.
    #[inline(always)]
    pub fn hold(&self, x: &OfbPositionState<S>, e: &Vector3<S>) -> Vector3<S> {
        v3(|i| sgn(e[i] + x.e_f[i]))
    }

    /// The evaluation at state `x`, position error `e = p_d − p` and the reference `r`:
    /// per axis the filter (70) and the law (79) (without `m̂g`, added as feed-forward),
    /// `F = m̂(g e3 + p̈_d) + F_fb`; the command filter
    /// `F̈_c = ω_c²(F_fb − F_c) − 2ζ_c ω_c Ḟ_c`, and the jet
    /// `(m̂(g e3 + p̈_d) + F_c, m̂ p⃛_d + Ḟ_c, m̂ p⁗_d + F̈_c)`.
    #[inline(always)]
    pub fn force(
        &self,
        x: &OfbPositionState<S>,
        e: &Vector3<S>,
        r: &FlatSample<S>,
        hold: &Vector3<S>,
    ) -> PositionEval<S> {
        let one = S::one();
        let k2p1 = self.k2.add_scalar(one);
        let r_f = x.p_f - k2p1.component_mul(e);
        let d_e_f = r_f - x.e_f;
        let d_p_f = -r_f - k2p1.component_mul(&(e + r_f)) + e - x.e_f;
        let sw = v3(|i| {
            let s = if i == 2 {
                &self.vertical_switch
            } else {
                &self.lateral_switch
            };
            s.apply(e[i] + x.e_f[i], hold[i])
        });
        // Scaled by r (1 on the paper's vehicle: the same bits).
        let f_fb = (self.k1_n.component_mul(&sw) - k2p1.component_mul(&r_f) + e) * self.force_scale;
        let m = self.mass_estimate_kg;
        let mut ff = r.a_m_s2 * m;
        ff.z += m * self.gravity_m_s2;
        let (wc, zc) = (self.command_filter_rad_s, self.command_filter_damping);
        let f_c_ddot = (f_fb - x.f_c) * (wc * wc) - x.f_c_dot * (c::<S>(2.0) * zc * wc);
        PositionEval {
            derivative: OfbPositionState {
                e_f: d_e_f,
                p_f: d_p_f,
                f_c: x.f_c_dot,
                f_c_dot: f_c_ddot,
            },
            force_n: ff + f_fb,
            jet: ForceJet {
                f_n: ff + x.f_c,
                f_dot: r.j_m_s3 * m + x.f_c_dot,
                f_ddot: r.s_m_s4 * m + f_c_ddot,
            },
            e_m: *e,
        }
    }

    /// The state at t = 0 from the first position error: `r_f(0) = 0` as the paper's altitude
    /// filter ((70): `p_f(0) = (k2+1) e(0)`), the command filter at rest at zero (the target
    /// starts at the reference's feed-forward).
    #[inline]
    pub fn initial_state(&self, e: &Vector3<S>) -> OfbPositionState<S> {
        OfbPositionState {
            e_f: Vector3::zeros(),
            p_f: self.k2.add_scalar(S::one()).component_mul(e),
            f_c: Vector3::zeros(),
            f_c_dot: Vector3::zeros(),
        }
    }
}
