//! The scalar types the crate is generic over: [`Real`] (`f32`, `f64`) for parameters, errors and
//! the scalar entry points, and [`Lane`] for the kernels — the same types plus simba's SIMD
//! types (`AutoF64x4`, `AutoF32x8`, one run per lane), as rapier's solver is generic over its
//! `SimdReal`. Every kernel (law, quaternion op, plant) is written once over [`Lane`]: guards
//! and `sgn` are masks and selects, and a scalar instantiation is the width-1 case.
//!
//! Bit identity: [`Lane`] arithmetic is IEEE lane-wise (add, sub, mul, div, sqrt) and the laws'
//! transcendentals ([`exp`](crate::elementary::exp), [`tanh`](crate::elementary::tanh)) are written once over [`Lane`] in the same IEEE operations
//! ([`crate::elementary`]), so lane `l` of a kernel computes exactly what the `f64`/`f32`
//! instantiation computes for run `l`, an `f32` law computes the same bits on a host and on an
//! MCU, and the lanes vectorise.

use nalgebra::{RealField, SimdBool, SimdRealField, SimdValue};

use crate::elementary_tables::{INV_FACTORIAL_F32, INV_FACTORIAL_F64};

/// A real scalar: `f32` or `f64`.
pub trait Real: RealField + Copy {
    /// The value as `f64`, exactly (error payloads and diagnostics). For `f32` on a target
    /// without a one-instruction conversion it is computed on the bits with integer operations
    /// only ([`widen_f32`]), so an `f32` build on an MCU without a double FPU links no
    /// software-double helper (`__aeabi_f2d`) for its error path.
    fn to_f64_exact(self) -> f64;
    /// `x` rounded to `Self` (`x as f32`; `x` itself for `f64`).
    fn from_f64(x: f64) -> Self;
    /// From `t = k + ROUNDING_SHIFT` (`k` an integer, its bits in `t`'s low significand bits):
    /// `2^k` as two factors `(2^⌊k/2⌋, 2^(k−⌊k/2⌋))`, with integer operations on the bits only
    /// (no conversion instruction).
    fn pow2_halves(t: Self) -> (Self, Self);

    // The constants of `crate::elementary` (`eˣ`, `tanh x`) for this precision.
    /// `1.5·2^p` (`p` the significand's bits): added and taken away, it rounds to an integer.
    const ROUNDING_SHIFT: f64;
    /// `[lo, hi]` outside which `eˣ` is 0 or `+∞` (with the halves of `k` in range).
    const EXP_RANGE: (f64, f64);
    /// `ln2 = hi + lo`, `hi` with enough trailing zero bits that `k·hi` is exact.
    const LN2_SPLIT: (f64, f64);
    /// The degree of the Taylor polynomial of `eʳ`, `|r| ≤ ln2/2`.
    const EXP_DEGREE: usize;
    /// The degree of the Taylor polynomial of `expm1 y`, `0 ≤ y < 1`.
    const EXPM1_DEGREE: usize;
    /// `1/n!`, `n = 0…20`, rounded to `Self` (typed, so no conversion is left to run time).
    const INV_FACTORIAL: [Self; 21];
}

impl Real for f64 {
    #[inline(always)]
    fn to_f64_exact(self) -> f64 {
        self
    }
    #[inline(always)]
    fn from_f64(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn pow2_halves(t: f64) -> (f64, f64) {
        let k = t.to_bits().wrapping_sub(Self::ROUNDING_SHIFT.to_bits()) as i64;
        let pow2 = |e: i64| f64::from_bits(((e + 1023) as u64) << 52);
        (pow2(k >> 1), pow2(k - (k >> 1)))
    }
    const ROUNDING_SHIFT: f64 = 6_755_399_441_055_744.0;
    const EXP_RANGE: (f64, f64) = (-745.2, 709.8);
    // fdlibm's split: hi has 32 significant bits, |k| ≤ 1075 has 11.
    const LN2_SPLIT: (f64, f64) = (
        f64::from_bits(0x3fe6_2e42_fee0_0000),
        f64::from_bits(0x3dea_39ef_3579_3c76),
    );
    const EXP_DEGREE: usize = 13;
    const EXPM1_DEGREE: usize = 18;
    const INV_FACTORIAL: [f64; 21] = INV_FACTORIAL_F64;
}

impl Real for f32 {
    #[inline(always)]
    fn to_f64_exact(self) -> f64 {
        // Where the conversion is one instruction, the instruction ([`widen_f32`] gives its
        // bits, tested); elsewhere (Cortex-M4F has no double FPU) the integer form.
        #[cfg(any(target_arch = "x86_64", target_arch = "x86", target_arch = "aarch64"))]
        {
            self as f64
        }
        #[cfg(not(any(target_arch = "x86_64", target_arch = "x86", target_arch = "aarch64")))]
        {
            widen_f32(self)
        }
    }
    #[inline(always)]
    fn from_f64(x: f64) -> f32 {
        x as f32
    }
    #[inline(always)]
    fn pow2_halves(t: f32) -> (f32, f32) {
        // The bits of 1.5·2^23 (`ROUNDING_SHIFT`).
        let k = t.to_bits().wrapping_sub(0x4b40_0000) as i32;
        let pow2 = |e: i32| f32::from_bits(((e + 127) as u32) << 23);
        (pow2(k >> 1), pow2(k - (k >> 1)))
    }
    const ROUNDING_SHIFT: f64 = 12_582_912.0;
    const EXP_RANGE: (f64, f64) = (-104.0, 88.8);
    // hi = 0x3f317200 has 16 significant bits, |k| ≤ 150 has 8.
    const LN2_SPLIT: (f64, f64) = (0.693_145_751_953_125, 1.428_606_765_330_187e-6);
    const EXP_DEGREE: usize = 7;
    const EXPM1_DEGREE: usize = 11;
    const INV_FACTORIAL: [f32; 21] = INV_FACTORIAL_F32;
}

/// `x as f64` from the bits of `x` with integer operations only (exact: every f32 is an f64).
pub fn widen_f32(x: f32) -> f64 {
    let b = x.to_bits();
    let sign = u64::from(b >> 31) << 63;
    let exp = (b >> 23) & 0xff;
    let man = u64::from(b & 0x007f_ffff);
    let bits = match (exp, man) {
        (0, 0) => sign,
        // Subnormal: m·2⁻¹⁴⁹ with the top bit of m at position k is normal in f64.
        (0, m) => {
            let k = 63 - u64::from(m.leading_zeros());
            sign | ((k + 1023 - 149) << 52) | ((m << (52 - k)) & ((1 << 52) - 1))
        }
        // ±∞.
        (0xff, 0) => sign | (0x7ff << 52),
        // NaN: payload kept and quietened, as the FPU's conversion does (x86 and Arm alike).
        (0xff, m) => sign | (0x7ff << 52) | ((m | 0x0040_0000) << 29),
        (e, m) => sign | ((u64::from(e) + 1023 - 127) << 52) | (m << 29),
    };
    f64::from_bits(bits)
}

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

/// Converts an `f64` constant into `S` (exact for `f64`, rounded for `f32`, splat for SIMD;
/// nalgebra's `convert`). Inlined down to the `as` (nalgebra's chain of generic calls is not,
/// at opt-level "s"), so a constant folds and an `f32` build converts nothing at run time.
#[inline(always)]
pub fn c<S: Lane>(x: f64) -> S {
    S::splat(<S::Element as Real>::from_f64(x))
}

/// Converts a `T` into `f64` for error payloads and diagnostics.
#[inline(always)]
pub fn to_f64<T: Real>(x: T) -> f64 {
    x.to_f64_exact()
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
    fn widening_f32_on_its_bits_equals_the_hardware_conversion() {
        // Every exponent (zero, subnormals, normals, ∞/NaN) with mantissas at both ends, the
        // middle and a stride through the rest; then both signs.
        let mut checked = 0u64;
        for e in 0u32..256 {
            for m in
                (0u32..1 << 23)
                    .step_by(997)
                    .chain([1, 2, 3, (1 << 22) - 1, 1 << 22, (1 << 23) - 1])
            {
                for s in [0u32, 1 << 31] {
                    let x = f32::from_bits(s | (e << 23) | m);
                    assert_eq!(
                        widen_f32(x).to_bits(),
                        (x as f64).to_bits(),
                        "{:#010x}",
                        x.to_bits()
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 2_000_000);
        assert_eq!(to_f64(0.1f32), 0.1f32 as f64);
        assert_eq!(to_f64(0.1f64), 0.1);
    }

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
