//! Defaults of the params, and serde support (feature `serde`): the params types are the scenario config's types, read and
//! written in the shape of its `[controller]` tables. Deserializing gives the fields as written;
//! the law's constructor (`PdFullState::new`, …) is where they are validated, once.

use crate::scalar::{Real, c};

/// The nominal gravity (m/s²) of the laws' feed-forward terms (`m̂ g`). A config that does not
/// name `gravity_m_s2` gets it; one that equals it does not write it.
pub const NOMINAL_G_M_S2: f64 = 9.81;

/// Default guard on `cos θ cos φ` of (67) (tilt ≈ 84°).
pub const DEFAULT_TILT_MIN: f64 = 0.1;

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

#[cfg(feature = "serde")]
pub(crate) fn default_tilt_min<T: Real>() -> T {
    c(DEFAULT_TILT_MIN)
}

#[cfg(feature = "serde")]
pub(crate) fn default_e0_min<T: Real>() -> T {
    c(DEFAULT_E0_MIN)
}
