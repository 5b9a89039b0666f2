//! The scalar type the crate is generic over.

use nalgebra::RealField;

/// A real scalar: `f32` or `f64` (any `nalgebra::RealField` that is `Copy`).
pub trait Real: RealField + Copy {}
impl<T: RealField + Copy> Real for T {}

/// Converts an `f64` constant into `T` (exact for `f64`, rounded for `f32`).
#[inline(always)]
pub fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// Converts a `T` into `f64` for error payloads and diagnostics.
#[inline(always)]
pub fn to_f64<T: Real>(x: T) -> f64 {
    x.to_subset().unwrap_or(f64::NAN)
}

/// The standard sign function, `sgn(0) = 0` (paper's (40) and errata conventions).
#[inline(always)]
pub fn sgn<T: Real>(x: T) -> T {
    if x > T::zero() {
        T::one()
    } else if x < T::zero() {
        -T::one()
    } else {
        T::zero()
    }
}

/// Unit saturation `sat(x) = max(−1, min(1, x))` (used in (38)).
#[inline(always)]
pub fn sat<T: Real>(x: T) -> T {
    x.clamp(-T::one(), T::one())
}
