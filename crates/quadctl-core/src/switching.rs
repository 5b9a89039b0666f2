//! The switching element of the robust terms `K1 sgn(e_v + e_f)` of (39) and
//! `k1z sgn(e_z + e_fz)` of (79), and its continuous approximations.

use crate::error::ParamError;
use crate::scalar::{Lane, Real, sat, to_f64};

/// What replaces `sgn(s)` in a robust term. Config: `{ kind = "sign" }`,
/// `{ kind = "saturation", phi = … }`, `{ kind = "tanh", phi = … }`.
///
/// ```
/// use quadctl_core::Switching;
///
/// // `Sign` returns the sign held since the start of the step, whatever the stage's `s`.
/// let sign = Switching::<f64>::Sign;
/// assert_eq!(sign.apply(-0.3, 1.0), 1.0);
///
/// // The boundary layer is linear inside |s| < φ and saturates outside.
/// let sat = Switching::Saturation { phi: 0.5 };
/// assert_eq!(sat.apply(0.25, 1.0), 0.5);
/// assert_eq!(sat.apply(-3.0, -1.0), -1.0);
/// assert!(sign.same_kind(&Switching::<f32>::Sign) && !sign.same_kind(&sat));
///
/// // φ must be positive and finite; the error names the config key.
/// assert!(sat.validate("controller.attitude_switch").is_ok());
/// let err = Switching::Tanh { phi: 0.0 }.validate("controller.altitude_switch").unwrap_err();
/// assert_eq!(err.field, "controller.altitude_switch");
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize),
    serde(tag = "kind", rename_all = "kebab-case")
)]
pub enum Switching<T> {
    /// `sgn(s)` as in the paper; evaluated once per integration step (or tick) and held.
    Sign,
    /// Boundary layer `sat(s/φ)`: linear inside |s| < φ. Continuous, evaluated at every stage.
    Saturation {
        /// Boundary-layer width `φ` (in units of `s`), positive.
        phi: T,
    },
    /// `tanh(s/φ)`. Continuous, evaluated at every stage.
    Tanh {
        /// Width `φ` (in units of `s`), positive: `tanh(s/φ)` reaches ±0.76 at |s| = φ.
        phi: T,
    },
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
            Switching::Tanh { phi } => crate::elementary::tanh(s / phi),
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

/// Read by hand, not derived: serde's derive of an internally tagged enum buffers the table in
/// an allocated `Content`, and the core does not allocate. Any key besides `kind` and (for the
/// boundary layers) `phi` is an error naming it, `sign` included.
#[cfg(feature = "serde")]
impl<'de, T: serde::Deserialize<'de>> serde::Deserialize<'de> for Switching<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{Error, MapAccess, Visitor};

        #[derive(serde::Deserialize)]
        #[serde(field_identifier, rename_all = "lowercase")]
        enum Field {
            Kind,
            Phi,
        }
        #[derive(serde::Deserialize)]
        #[serde(rename_all = "kebab-case")]
        enum Kind {
            Sign,
            Saturation,
            Tanh,
        }
        struct V<T>(core::marker::PhantomData<T>);
        impl<'de, T: serde::Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = Switching<T>;
            fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str("a table `{ kind = \"sign\" | \"saturation\" | \"tanh\", phi = … }`")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Switching<T>, A::Error> {
                let (mut kind, mut phi) = (None, None);
                while let Some(field) = m.next_key::<Field>()? {
                    match field {
                        Field::Kind if kind.is_some() => {
                            return Err(A::Error::duplicate_field("kind"));
                        }
                        Field::Kind => kind = Some(m.next_value::<Kind>()?),
                        Field::Phi if phi.is_some() => {
                            return Err(A::Error::duplicate_field("phi"));
                        }
                        Field::Phi => phi = Some(m.next_value::<T>()?),
                    }
                }
                match (kind.ok_or_else(|| A::Error::missing_field("kind"))?, phi) {
                    (Kind::Sign, None) => Ok(Switching::Sign),
                    (Kind::Sign, Some(_)) => Err(A::Error::unknown_field("phi", &[])),
                    (Kind::Saturation, Some(phi)) => Ok(Switching::Saturation { phi }),
                    (Kind::Tanh, Some(phi)) => Ok(Switching::Tanh { phi }),
                    (_, None) => Err(A::Error::missing_field("phi")),
                }
            }
        }
        d.deserialize_map(V(core::marker::PhantomData))
    }
}
