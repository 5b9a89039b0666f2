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
}

impl core::fmt::Display for Term {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Term::Measurement => "measurement",
            Term::Reference => "reference",
            Term::State => "controller state",
            Term::Torque => "torque τ (23)",
            Term::Thrust => "thrust u (67)",
        })
    }
}

/// Why a control step could not produce a command. Values are carried as `f64` whatever the
/// controller's scalar, so the error stays one small `Copy` type.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// `1 − e_vᵀe_v = e0²` fell below the guard: the barrier terms `e_v/(1 − e_vᵀe_v)²` of (29)
    /// and (39) are singular at an attitude error of 180°.
    #[error(
        "attitude barrier of (29)/(39) singular: e0 = {e0:.3e} (|e0| below guard {guard:.1e}, attitude error near 180°)"
    )]
    AttitudeBarrier { e0: f64, guard: f64 },
    /// `cos θ cos φ` of (67) fell below the guard, so `u = u_eq / (cos θ cos φ)` is unbounded or of
    /// the wrong sign.
    #[error(
        "tilt factor cosθcosφ = {tilt:.3e} of (67) below guard {guard:.2} (u = u_eq/(cosθcosφ) unbounded)"
    )]
    TiltSingular { tilt: f64, guard: f64 },
    /// A NaN or infinity appeared in a term.
    #[error("non-finite value in {term}")]
    NonFinite { term: Term },
}

/// An invalid controller parameter: the field's name, its value and what is wrong.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct ParamError {
    pub field: &'static str,
    pub value: f64,
    pub reason: &'static str,
}

/// The guard on the tilt factor `cos θ cos φ` of (67), shared by every law that divides by it.
#[inline]
pub(crate) fn check_tilt<T: crate::Real>(tilt: T, tilt_min: T) -> Result<(), ControlError> {
    if !tilt.is_finite() || tilt < tilt_min {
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
