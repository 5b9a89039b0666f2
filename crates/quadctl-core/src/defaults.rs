//! Defaults of the params, and serde support (feature `serde`): the params types are the scenario config's types, read and
//! written in the shape of its `[controller]` tables. Deserializing gives the fields as written;
//! the law's constructor (`PdFullState::new`, …) is where they are validated, once.

#[cfg(feature = "serde")]
use crate::scalar::{Real, c};

/// The nominal gravity (m/s²) of the laws' feed-forward terms (`m̂ g`). A config that does not
/// name `gravity_m_s2` gets it; one that equals it does not write it.
pub const NOMINAL_G_M_S2: f64 = 9.81;

/// Default guard on `cos θ cos φ` of (67) (tilt ≈ 84°).
pub const DEFAULT_TILT_MIN: f64 = 0.1;

/// Default margin (deg) by which the position loop's measured tilt may exceed its largest desired
/// tilt before the loop stops (75° with the default 60°).
pub const DEFAULT_BODY_TILT_MARGIN_DEG: f64 = 15.0;

/// Default guard on `|e0|` (attitude error ≈ 178.9°).
pub const DEFAULT_E0_MIN: f64 = 1e-2;

#[cfg(feature = "serde")]
pub(crate) fn nominal_g<T: Real>() -> T {
    c(NOMINAL_G_M_S2)
}

#[cfg(feature = "serde")]
pub(crate) fn is_nominal_g<T: Real>(g: &T) -> bool {
    *g == c::<T>(NOMINAL_G_M_S2)
}

/// 1, a serde default (a similarity scale absent from a table).
#[cfg(feature = "serde")]
pub fn one<T: Real>() -> T {
    T::one()
}

/// Whether a scale is 1 (then not written).
#[cfg(feature = "serde")]
pub fn is_one<T: Real>(v: &T) -> bool {
    *v == T::one()
}

/// `[1, 1, 1]`, a serde default (a per-axis similarity scale absent from a table).
#[cfg(feature = "serde")]
pub fn ones3<T: Real>() -> nalgebra::Vector3<T> {
    nalgebra::Vector3::repeat(T::one())
}

/// Whether a per-axis scale is `[1, 1, 1]` (then not written).
#[cfg(feature = "serde")]
pub fn is_ones3<T: Real>(v: &nalgebra::Vector3<T>) -> bool {
    v.iter().all(|x| *x == T::one())
}

/// [`DEFAULT_BODY_TILT_MARGIN_DEG`] as a serde default.
#[cfg(feature = "serde")]
pub fn default_body_tilt_margin_deg<T: Real>() -> T {
    c(DEFAULT_BODY_TILT_MARGIN_DEG)
}

/// Whether the body tilt margin is the default (then not written).
#[cfg(feature = "serde")]
pub fn is_default_body_tilt_margin_deg<T: Real>(v: &T) -> bool {
    *v == c::<T>(DEFAULT_BODY_TILT_MARGIN_DEG)
}

/// [`DEFAULT_TILT_MIN`] as a serde default (`#[serde(default = "…")]`).
#[cfg(feature = "serde")]
pub fn default_tilt_min<T: Real>() -> T {
    c(DEFAULT_TILT_MIN)
}

/// [`DEFAULT_E0_MIN`] as a serde default (`#[serde(default = "…")]`).
#[cfg(feature = "serde")]
pub fn default_e0_min<T: Real>() -> T {
    c(DEFAULT_E0_MIN)
}

/// A params type that is also a config type: `Clone, Copy, Debug, PartialEq`, and with the
/// `serde` feature `Serialize`/`Deserialize` (`deny_unknown_fields`, bounds on `T: Real`). A
/// field's `#[serde(…)]` is applied only with the feature. Its `cast` and `gather` are derived
/// from its fields (`fields::lane_struct!`).
macro_rules! params_type {
    (
        $(#[doc = $doc:literal])*
        pub struct $name:ident<T> {
            $(
                $(#[doc = $fdoc:literal])*
                $(#[serde($($s:tt)*)])?
                pub $f:ident: $ty:ty
            ),* $(,)?
        }
    ) => {
        $crate::fields::lane_struct! {
            params;
            $(#[doc = $doc])*
            #[derive(Clone, Copy, Debug, PartialEq)]
            #[cfg_attr(
                feature = "serde",
                derive(serde::Serialize, serde::Deserialize),
                serde(
                    deny_unknown_fields,
                    bound(
                        serialize = "T: crate::Real + serde::Serialize",
                        deserialize = "T: crate::Real + serde::Deserialize<'de>"
                    )
                )
            )]
            pub struct $name<T> {
                $(
                    $(#[doc = $fdoc])*
                    $(#[cfg_attr(feature = "serde", serde($($s)*))])?
                    pub $f: $ty
                ),*
            }
        }
    };
}
pub(crate) use params_type;
