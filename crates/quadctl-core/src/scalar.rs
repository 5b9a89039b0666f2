//! The scalar types the crate is generic over: [`Real`] (`f32`, `f64`) for parameters, errors and
//! the scalar entry points, and [`Lane`] for the kernels — the same types plus simba's SIMD
//! types (`AutoF64x4`, `AutoF32x8`, one run per lane), as rapier's solver is generic over its
//! `SimdReal`. Every kernel (law, quaternion op, plant) is written once over [`Lane`]: guards
//! and `sgn` are masks and selects, and a scalar instantiation is the width-1 case.
//!
//! Bit identity: [`Lane`] arithmetic is IEEE lane-wise (add, sub, mul, div, sqrt) and simba's
//! `AutoSimd` evaluates transcendentals (`exp`, `tanh`, `sin`) per lane with the scalar routine,
//! so lane `l` of a kernel computes exactly what the `f64`/`f32` instantiation computes for run `l`.

use nalgebra::{RealField, SimdBool, SimdRealField, SimdValue};

/// A real scalar: `f32` or `f64` (any `nalgebra::RealField` that is `Copy`).
pub trait Real: RealField + Copy {}
impl<T: RealField + Copy> Real for T {}

/// A lane scalar: a [`Real`] (width 1) or a SIMD vector of them (`nalgebra::simba`'s
/// `AutoF64x4`, `AutoF32x8`, …) whose lanes are independent runs.
pub trait Lane: SimdRealField<Element: Real> + Copy {}
impl<S: SimdRealField<Element: Real> + Copy> Lane for S {}

/// The lane mask of a [`Lane`] (`bool` for a scalar).
pub type Mask<S> = <S as SimdValue>::SimdBool;

/// `L` runs of `f64` in one lane value (four `f64` fill one AVX register).
pub type F64x4 = simba::simd::AutoF64x4;
/// `L` runs of `f32` in one lane value (eight `f32` fill one AVX register).
pub type F32x8 = simba::simd::AutoF32x8;

/// Converts an `f64` constant into `S` (exact for `f64`, rounded for `f32`, splat for SIMD).
#[inline(always)]
pub fn c<S: Lane>(x: f64) -> S {
    nalgebra::convert(x)
}

/// Converts a `T` into `f64` for error payloads and diagnostics.
#[inline(always)]
pub fn to_f64<T: Real>(x: T) -> f64 {
    x.to_subset().unwrap_or(f64::NAN)
}

/// The standard sign function, `sgn(0) = 0` (paper's (40) and errata conventions); `sgn(NaN) = 0`.
#[inline(always)]
pub fn sgn<S: Lane>(x: S) -> S {
    let (z, one) = (S::zero(), S::one());
    one.select(x.simd_gt(z), (-one).select(x.simd_lt(z), z))
}

/// Unit saturation `sat(x) = max(−1, min(1, x))` (used in (38)); `sat(NaN) = NaN`.
#[inline(always)]
pub fn sat<S: Lane>(x: S) -> S {
    let one = S::one();
    (-one).select(x.simd_lt(-one), one.select(x.simd_gt(one), x))
}

/// Per lane: `x` is finite (`x − x` is 0 exactly for finite `x`, NaN for ±∞ and NaN).
#[inline(always)]
#[allow(clippy::eq_op)] // `x − x` is the test, not a mistake
pub fn finite<S: Lane>(x: S) -> Mask<S> {
    (x - x).simd_eq(S::zero())
}

/// Lane `l` of `x` (`x` itself for a scalar).
#[inline(always)]
pub fn lane<S: Lane>(x: S, l: usize) -> S::Element {
    x.extract(l)
}

/// Gathers `S::LANES` scalars into one lane value (`f(l)` for lane `l`).
#[inline(always)]
pub fn gather<S: Lane>(f: impl Fn(usize) -> S::Element) -> S {
    let mut s = S::splat(f(0));
    for l in 1..S::LANES {
        s.replace(l, f(l));
    }
    s
}

/// `[f(0), f(1), f(2)]`, always inlined (nalgebra's `from_fn`/`map` may be outlined, and an
/// outlined call from the lock-step engine's AVX2 function runs without AVX2).
#[inline(always)]
pub fn v3<S: nalgebra::Scalar>(f: impl Fn(usize) -> S) -> nalgebra::Vector3<S> {
    nalgebra::Vector3::new(f(0), f(1), f(2))
}

/// Lane `l` of a mask.
#[inline(always)]
pub fn mask_lane<B: SimdBool>(m: B, l: usize) -> bool {
    (m.bitmask() >> l) & 1 == 1
}

/// Whether every lane of a mask is set (a scalar mask is one `bool`).
#[inline(always)]
pub fn all<B: SimdBool>(m: B) -> bool {
    m.all()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_functions_match_the_scalar_definitions_in_every_lane() {
        let xs = [
            -2.0,
            -1.0,
            -0.5,
            -0.0,
            0.0,
            0.5,
            1.0,
            3.0,
            f64::NAN,
            f64::INFINITY,
        ];
        for x in xs {
            let s = sgn(x);
            let want_s: f64 = if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else {
                0.0
            };
            assert_eq!(s.to_bits(), want_s.to_bits(), "sgn({x})");
            let want_sat = if x.is_nan() { x } else { x.clamp(-1.0, 1.0) };
            assert_eq!(sat(x).to_bits(), want_sat.to_bits(), "sat({x})");
            assert_eq!(finite(x), x.is_finite(), "finite({x})");
        }
        for chunk in xs.chunks(4).filter(|c| c.len() == 4) {
            let v: F64x4 = gather(|l| chunk[l]);
            for (l, x) in chunk.iter().enumerate() {
                assert_eq!(lane(sgn(v), l).to_bits(), sgn(*x).to_bits());
                assert_eq!(lane(sat(v), l).to_bits(), sat(*x).to_bits());
                assert_eq!(finite(v).extract(l), x.is_finite());
            }
        }
    }
}
