//! Typed, validated parameters of the paper's controller. Each field cites its equation.

use nalgebra::{SMatrix, SVector, Vector3};

use crate::error::{ControlError, ParamError, Term, check_tilt, open_unit, positive, positive3};
use crate::scalar::{Real, c, to_f64};
use crate::switching::Switching;

/// Number of NN inputs: `χ = [1, q_dᵀ, ω_dᵀ, ω̇_dᵀ]ᵀ ∈ R¹¹` (erratum R4).
pub const NN_INPUTS: usize = 11;
/// Number of hidden units (R4: `V̄ ∈ R¹¹ˣ¹⁰`, `Ŵ ∈ R¹⁰ˣ³`).
pub const NN_HIDDEN: usize = 10;

/// How the attitude filter (29) is started. Config: `p-zero`, `rf-zero`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum AttitudeFilterInit {
    /// `p(0) = 0` as printed, so `r_f(0) = −(k2+1) e_v(0)`: an initial torque kick of ≈ −160 N·m
    /// per axis with the printed gains.
    PZero,
    /// `p(0) = (k2+1) e_v(0)`, so `r_f(0) = 0`: the choice the paper makes for `p_z` in (70).
    RfZero,
}

crate::fields::shared_field!(AttitudeFilterInit);

crate::fields::lane_struct! {
    params;
    /// Guards of the control step (errata, "Guards"): below these the step returns an error instead
    /// of an unbounded command.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Guards<T> {
        /// Smallest `|e0|` accepted. `1 − e_vᵀe_v = e0²` divides the barrier terms of (29), (39) as
        /// `e0⁴`; 1e-2 (attitude error 178.9°) keeps them below 1e8.
        pub e0_min: T,
        /// Smallest tilt factor `cos θ cos φ` accepted in (67). 0.1 (tilt ≈ 84°) bounds `u ≤ 10 u_eq`.
        pub tilt_min: T,
    }
}

impl<T: Real> Guards<T> {
    /// The barrier guard on `e0` of (8) (a non-finite `e0` is a non-finite measurement).
    #[inline]
    pub fn check_e0(&self, e0: T) -> Result<(), ControlError> {
        if !e0.is_finite() {
            return Err(ControlError::NonFinite {
                term: Term::Measurement,
            });
        }
        if e0.abs() < self.e0_min {
            return Err(ControlError::AttitudeBarrier {
                e0: to_f64(e0),
                guard: to_f64(self.e0_min),
                at: crate::error::AttitudeSingularity::Barrier,
            });
        }
        Ok(())
    }

    /// The guard on the tilt factor `cos θ cos φ` of (67).
    #[inline]
    pub fn check_tilt(&self, tilt: T) -> Result<(), ControlError> {
        check_tilt(tilt, self.tilt_min)
    }
}

impl<T: Real> Default for Guards<T> {
    fn default() -> Self {
        Self {
            e0_min: c(crate::defaults::DEFAULT_E0_MIN),
            tilt_min: c(crate::defaults::DEFAULT_TILT_MIN),
        }
    }
}

crate::fields::lane_struct! {
    params;
    /// Parameters of the Xian et al. output-feedback controller.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Xian2015Params<T> {
        /// `K1 = diag(K11, K12, K13)` of (39): sign-robust gain (units of `τ_eq`, N·m). Paper (93): 5.
        pub k1: Vector3<T>,
        /// `k2` of (29) and (39): filter and damping gain. Paper (93): 20.
        pub k2: T,
        /// `k1z` of (79): sign-robust altitude gain (N). Paper (93): 3.
        pub k1z_n: T,
        /// `k2z` of (70) and (79). Paper (93): 15.
        pub k2z: T,
        /// Diagonal of `T` of (38), the NN update gain. Paper (93): `[100, 100, 100, 50, 50, 50, 50, 50, 20, 50]`.
        pub nn_update_gain: SVector<T, NN_HIDDEN>,
        /// `ε1` of (38): leakage of the NN update. Paper (93): 10.
        pub eps1: T,
        /// `ε2` of (38) with R7: bandwidth of the dirty derivative `ξ̇2 = ε2(e_v − ξ2)` (1/s). Paper: 10.
        pub eps2: T,
        /// `V̄` of (37): the fixed first NN layer, row i = input i (R6).
        pub vbar: SMatrix<T, NN_INPUTS, NN_HIDDEN>,
        /// Nominal gravity feed-forward `m̂ g` added to `u_eq` of (79) (N). 0 = the paper.
        pub gravity_ff_n: T,
        /// Initialisation of the attitude filter (29).
        pub attitude_filter_init: AttitudeFilterInit,
        /// `false` removes the NN term (`n̂ ≡ 0`, `Ŵ` frozen): the ablation of what the NN buys.
        pub nn_enabled: bool,
        /// What replaces `sgn(e_v + e_f)` in (39). Paper: `Sign`.
        pub attitude_switch: Switching<T>,
        /// What replaces `sgn(e_z + e_fz)` in (79). Paper: `Sign`.
        pub altitude_switch: Switching<T>,
        /// The guards of the control step (`|e0|`, tilt).
        pub guards: Guards<T>,
        /// `S` of the similarity rule (`docs/vehicles.md`): the torque is `S · 2B_eᵀτ_eq` of (23),
        /// `S = diag(J)/diag(J_paper)`, so that `J⁻¹τ` — the closed-loop error dynamics — is the
        /// paper's on another vehicle. 1 = the paper.
        pub torque_scale: Vector3<T>,
        /// `r = m/m_paper` of the same rule: `u = (r·u_fb + m̂g)/(cosθ cosφ)` with `u_fb` the feedback
        /// part of (79). 1 = the paper.
        pub force_scale: T,
    }
}

impl<T: Real> Xian2015Params<T> {
    /// The printed gains (93) with the given `V̄`, `p(0) = 0`, no feed-forward.
    pub fn paper(vbar: SMatrix<T, NN_INPUTS, NN_HIDDEN>) -> Self {
        // Each gain converted from its literal, which folds to a constant (an `f64` array
        // indexed at run time would convert in software on an MCU without a double FPU).
        let (t100, t50, t20) = (c(100.0), c(50.0), c(20.0));
        let t = [t100, t100, t100, t50, t50, t50, t50, t50, t20, t50];
        Self {
            k1: Vector3::repeat(c(5.0)),
            k2: c(20.0),
            k1z_n: c(3.0),
            k2z: c(15.0),
            nn_update_gain: SVector::from(t),
            eps1: c(10.0),
            eps2: c(10.0),
            vbar,
            gravity_ff_n: T::zero(),
            attitude_filter_init: AttitudeFilterInit::PZero,
            nn_enabled: true,
            attitude_switch: Switching::Sign,
            altitude_switch: Switching::Sign,
            guards: Guards::default(),
            torque_scale: Vector3::repeat(T::one()),
            force_scale: T::one(),
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive3(["k1[0]", "k1[1]", "k1[2]"], &self.k1)?;
        positive("k2", self.k2)?;
        positive("k1z_n", self.k1z_n)?;
        positive("k2z", self.k2z)?;
        // By element, so that the error names the one (`nn_update_gain[5]`).
        const GAIN: [&str; NN_HIDDEN] = [
            "nn_update_gain[0]",
            "nn_update_gain[1]",
            "nn_update_gain[2]",
            "nn_update_gain[3]",
            "nn_update_gain[4]",
            "nn_update_gain[5]",
            "nn_update_gain[6]",
            "nn_update_gain[7]",
            "nn_update_gain[8]",
            "nn_update_gain[9]",
        ];
        for (f, v) in GAIN.iter().zip(self.nn_update_gain.iter()) {
            positive(f, *v)?;
        }
        positive("eps1", self.eps1)?;
        positive("eps2", self.eps2)?;
        if let Some(v) = self.vbar.iter().find(|v| !v.is_finite()) {
            return Err(ParamError {
                field: "vbar",
                value: to_f64(*v),
                reason: "must be finite",
            });
        }
        if !(self.gravity_ff_n >= T::zero() && self.gravity_ff_n.is_finite()) {
            return Err(ParamError {
                field: "gravity_ff_n",
                value: to_f64(self.gravity_ff_n),
                reason: "must be finite and non-negative",
            });
        }
        positive3(
            ["torque_scale[0]", "torque_scale[1]", "torque_scale[2]"],
            &self.torque_scale,
        )?;
        positive("force_scale", self.force_scale)?;
        self.attitude_switch.validate("attitude_switch.phi")?;
        self.altitude_switch.validate("altitude_switch.phi")?;
        open_unit("guards.e0_min", self.guards.e0_min)?;
        open_unit("guards.tilt_min", self.guards.tilt_min)
    }
}
