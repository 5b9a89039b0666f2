//! The switching element of the robust terms `K1 sgn(e_v + e_f)` of (39) and
//! `k1z sgn(e_z + e_fz)` of (79), and its continuous approximations.

use crate::error::ParamError;
use crate::scalar::{Lane, Real, sat, to_f64};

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

impl<S: Lane> Switching<S> {
    /// The value of the element at surface value `s`; `held_sign` is `sgn(s)` from the start of
    /// the step, used by [`Switching::Sign`]. In a lane batch the kind is shared and `φ` is per
    /// lane.
    #[inline(always)]
    pub fn apply(&self, s: S, held_sign: S) -> S {
        match *self {
            Switching::Sign => held_sign,
            Switching::Saturation { phi } => sat(s / phi),
            Switching::Tanh { phi } => (s / phi).simd_tanh(),
        }
    }

    /// `φ` (1 for [`Switching::Sign`], which has none).
    #[inline]
    pub fn phi_or_one(&self) -> S {
        match *self {
            Switching::Sign => S::one(),
            Switching::Saturation { phi } | Switching::Tanh { phi } => phi,
        }
    }
}

impl<T: Copy> Switching<T> {
    /// The same kind with `φ` mapped (e.g. gathered into lanes).
    #[inline]
    pub fn map_phi<U>(&self, f: impl FnOnce(T) -> U) -> Switching<U> {
        match *self {
            Switching::Sign => Switching::Sign,
            Switching::Saturation { phi } => Switching::Saturation { phi: f(phi) },
            Switching::Tanh { phi } => Switching::Tanh { phi: f(phi) },
        }
    }

    /// Whether `other` is the same kind of element (a lane batch shares the kind).
    #[inline]
    pub fn same_kind<U: Copy>(&self, other: &Switching<U>) -> bool {
        let kind = |s: Switching<()>| core::mem::discriminant(&s);
        kind(self.map_phi(|_| ())) == kind(other.map_phi(|_| ()))
    }
}

impl<T: Real> Switching<T> {
    /// `φ` is positive and finite (the error names `field`).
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
