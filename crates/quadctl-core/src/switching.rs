//! The switching element of the robust terms `K1 sgn(e_v + e_f)` of (39) and
//! `k1z sgn(e_z + e_fz)` of (79), and its continuous approximations.

use crate::error::ParamError;
use crate::scalar::{Real, sat, to_f64};

/// What replaces `sgn(s)` in a robust term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Switching<T> {
    /// `sgn(s)` as in the paper; evaluated once per integration step (or tick) and held.
    Sign,
    /// Boundary layer `sat(s/φ)`: linear inside |s| < φ. Continuous, evaluated at every stage.
    Saturation { phi: T },
    /// `tanh(s/φ)`. Continuous, evaluated at every stage.
    Tanh { phi: T },
}

impl<T: Real> Switching<T> {
    /// The value of the element at surface value `s`; `held_sign` is `sgn(s)` from the start of
    /// the step, used by [`Switching::Sign`].
    #[inline]
    pub fn apply(&self, s: T, held_sign: T) -> T {
        match *self {
            Switching::Sign => held_sign,
            Switching::Saturation { phi } => sat(s / phi),
            Switching::Tanh { phi } => (s / phi).tanh(),
        }
    }

    pub fn validate(&self, field: &'static str) -> Result<(), ParamError> {
        match *self {
            Switching::Sign => Ok(()),
            Switching::Saturation { phi } | Switching::Tanh { phi } => {
                if phi > T::zero() && phi.is_finite() {
                    Ok(())
                } else {
                    Err(ParamError {
                        field,
                        value: to_f64(phi),
                        reason: "boundary-layer width φ must be positive and finite",
                    })
                }
            }
        }
    }
}
