//! Small `Copy` error types (no allocation, no strings built at run time).

/// The term of a control law in which a non-finite value appeared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Term {
    /// The measured quaternion or altitude.
    Measurement,
    /// The reference (`q_d`, `ω_d`, `ω̇_d`, `z_d`).
    Reference,
    /// The controller's own state (filters, NN weights).
    State,
    /// The torque command τ of (23).
    Torque,
    /// The thrust command u of (67).
    Thrust,
    /// The thrust `u = F·b3` of a law that flies a desired force (the position loop).
    ForceThrust,
}

impl core::fmt::Display for Term {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Term::Measurement => "measurement",
            Term::Reference => "reference",
            Term::State => "controller state",
            Term::Torque => "torque τ (23)",
            Term::Thrust => "thrust u (67)",
            Term::ForceThrust => "thrust u = F·b3",
        })
    }
}

/// The term of a law that is singular at `e0 = 0` (an attitude error of 180°), cited by the
/// guards on `e0` of that law.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AttitudeSingularity {
    /// The barrier terms `e_v/(1 − e_vᵀe_v)²` of (29) and (39), `1 − e_vᵀe_v = e0²` (the paper's
    /// output-feedback law).
    Barrier,
    /// The Jacobian `B_ev = e0 I + S(e_v)` of (14), `det B_ev = e0` (24): RISE's error
    /// `e1 = e_v` moves by `ė1 = ½B_ev ω̃` and the torque (23) acts through `B_evᵀ`, so at e0 = 0
    /// the loop loses its axis along e_v.
    Jacobian,
}

impl core::fmt::Display for AttitudeSingularity {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            AttitudeSingularity::Barrier => "attitude barrier e_v/(1 − e_vᵀe_v)² of (29)/(39)",
            AttitudeSingularity::Jacobian => {
                "RISE attitude Jacobian B_ev = e0·I + S(e_v) of (14) (det B_ev = e0, (24))"
            }
        })
    }
}

/// Why a control step could not produce a command. Values are carried as `f64` whatever the
/// controller's scalar, so the error stays one small `Copy` type.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// `|e0|` fell below the guard: the law's term `at` is singular at an attitude error of
    /// 180° (the paper's barrier of (29)/(39), or RISE's `B_ev` of (14)).
    #[error(
        "{at} singular: e0 = {e0:.3e} (|e0| below guard {guard:.1e}, attitude error near 180°)"
    )]
    AttitudeBarrier {
        /// The offending `e0` of (8).
        e0: f64,
        /// The threshold `|e0|` fell below (the law's `guard_e0_min`).
        guard: f64,
        /// The law's term that is singular at `e0 = 0`.
        at: AttitudeSingularity,
    },
    /// `cos θ cos φ` of (67) fell below the guard, so `u = u_eq / (cos θ cos φ)` is unbounded or of
    /// the wrong sign.
    #[error(
        "tilt factor cosθcosφ = {tilt:.3e} of (67) below guard {} (u = u_eq/(cosθcosφ) unbounded)",
        Guard(*.guard)
    )]
    TiltSingular {
        /// The tilt factor `cos θ cos φ` found.
        tilt: f64,
        /// The threshold it fell below (the law's `guard_tilt_min`).
        guard: f64,
    },
    /// The position loop's desired force is too small to give a thrust direction (or points
    /// down): `b3 = F/‖F‖` of the flat map is undefined.
    #[error(
        "desired force ‖F‖ = {force_n:.3e} N below guard {guard_n:.3e} N (thrust direction undefined)"
    )]
    ThrustDirection {
        /// `‖F‖` found (N).
        force_n: f64,
        /// The threshold (the position loop's `guard_force_min_n`).
        guard_n: f64,
    },
    /// The position loop's desired thrust direction tilts beyond its limit (or below the
    /// horizon): `b3·e3` below the guard.
    #[error(
        "desired tilt cos = {cos_tilt:.3e} below guard {guard:.3} (desired force tilted beyond the limit)"
    )]
    TiltLimit {
        /// `b3·e3` of the desired thrust direction.
        cos_tilt: f64,
        /// The threshold (cosine of the position loop's `guard_tilt_max_deg`).
        guard: f64,
    },
    /// The position loop's measured tilt exceeds its guard: its thrust `u = F·b3` acts along the
    /// measured body axis, which has left the desired one (the attitude loop lost its target).
    #[error(
        "measured tilt {tilt_deg:.2}° beyond the position loop's guard {guard_deg:.2}° (desired tilt {desired_deg:.2}°; its thrust u = F·b3 acts along the measured body axis)"
    )]
    BodyTilt {
        /// The measured tilt of the body z axis from the vertical (deg).
        tilt_deg: f64,
        /// The guard (`guard_tilt_max_deg + guard_body_tilt_margin_deg`, at most 90°).
        guard_deg: f64,
        /// The tilt of the desired thrust direction (deg).
        desired_deg: f64,
    },
    /// A NaN or infinity appeared in a term.
    #[error("non-finite value in {term}")]
    NonFinite {
        /// The first term found non-finite, in the law's order of checks.
        term: Term,
    },
}

/// An invalid controller parameter: the field's name, its value and what is wrong.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct ParamError {
    /// The parameter's name (its config key, e.g. `"k2"` or `"altitude.kp_n_per_m"`).
    pub field: &'static str,
    /// The rejected value.
    pub value: f64,
    /// What the value must satisfy.
    pub reason: &'static str,
}

/// The guard on the tilt factor `cos θ cos φ` of (67), shared by every law that divides by it.
#[inline]
pub(crate) fn check_tilt<T: crate::Real>(tilt: T, tilt_min: T) -> Result<(), ControlError> {
    // A non-finite tilt is of a non-finite attitude, not of a tilt near 90°.
    if !tilt.is_finite() {
        return Err(ControlError::NonFinite {
            term: Term::Measurement,
        });
    }
    if tilt < tilt_min {
        return Err(ControlError::TiltSingular {
            tilt: crate::scalar::to_f64(tilt),
            guard: crate::scalar::to_f64(tilt_min),
        });
    }
    Ok(())
}

/// A guard threshold must lie in (0, 1).
pub(crate) fn open_unit<T: crate::Real>(field: &'static str, v: T) -> Result<(), ParamError> {
    if v > T::zero() && v < T::one() {
        Ok(())
    } else {
        Err(ParamError {
            field,
            value: crate::scalar::to_f64(v),
            reason: "must lie in (0, 1)",
        })
    }
}

/// A guard for a message: two decimals (`0.10`), or the exponent form below 1/64 (`1.00e-300`,
/// which two decimals print as 0.00 and `{}` as 300 digits). Decided on the bits (the biased
/// exponent): no f64 arithmetic, which the flight computer's FPU has not.
struct Guard(f64);

impl core::fmt::Display for Guard {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let bits = self.0.to_bits();
        // 2^-6 = 1/64 has the biased exponent 1017; ±0 has all bits but the sign clear.
        if bits << 1 == 0 || (bits >> 52) & 0x7ff >= 1017 {
            write!(f, "{:.2}", self.0)
        } else {
            write!(f, "{:.2e}", self.0)
        }
    }
}

/// A gain must be positive and finite.
pub(crate) fn positive<T: crate::Real>(field: &'static str, v: T) -> Result<(), ParamError> {
    if v > T::zero() && v.is_finite() {
        Ok(())
    } else {
        Err(ParamError {
            field,
            value: crate::scalar::to_f64(v),
            reason: "must be positive and finite",
        })
    }
}

pub(crate) fn positive3<T: crate::Real>(
    fields: [&'static str; 3],
    v: &nalgebra::Vector3<T>,
) -> Result<(), ParamError> {
    fields
        .iter()
        .zip(v.iter())
        .try_for_each(|(f, x)| positive(f, *x))
}
