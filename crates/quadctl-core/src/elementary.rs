//! `eˣ` and `tanh x` written once over the lane scalar: the same sequence of IEEE operations
//! (add, sub, mul, div, compare, select, and an exponent built from integer bits) for `f64`,
//! `f32`, `AutoF64x4` and `AutoF32x8`, on every target. A scalar run, a SIMD lane, the C API and
//! an MCU therefore compute the same bits, and the SIMD lanes vectorise (a call to libm per lane
//! does not). The NN's sigmoid (36) and the `tanh` boundary layer use them.
//!
//! `exp`: Cody–Waite reduction `x = k ln2 + r`, `|r| ≤ ln2/2`, with `k` rounded to nearest by
//! the add-and-subtract of `1.5·2^p` (no rounding instruction, no call, and `k`'s bits are then
//! in the sum's low bits); `eʳ` by its Taylor polynomial (degree 7 in `f32`, 13 in `f64`,
//! truncation below a tenth of an ulp); `2^k` from integer bits as two factors, so that
//! results down to the subnormals and up to `+∞` come out right. Within 1 ulp of the platform's
//! `f64` `exp` and of it rounded to `f32` in the normal range (tested on dense sweeps); NaN in,
//! NaN out.
//!
//! `tanh`: `t/(t + 2)` with `t = expm1(2|x|)` by its Taylor polynomial for `|x| < 1/2` (no
//! cancellation near 0), `(e^{2|x|} − 1)/(e^{2|x|} + 1)` above (`e^{2|x|} ≥ e`: both exact); the sign of `x` restored (odd, `±0`
//! kept). Within 3 ulp of `f64`'s (platform) `tanh` and of it rounded to `f32`; 93 % of a dense
//! sweep of `[−20, 20]` identical (measured).

use crate::scalar::{Lane, Real, c, lane};

/// `1/n!` rounded to `S`.
#[inline(always)]
fn inv_fact<S: Lane>(n: usize) -> S {
    S::splat(<S::Element as Real>::INV_FACTORIAL[n])
}

/// `Σ_{n=first}^{last} rⁿ/n! / r^first` in Horner's form.
#[inline(always)]
fn taylor<S: Lane>(r: S, first: usize, last: usize) -> S {
    let mut p = inv_fact(last);
    let mut n = last;
    while n > first {
        n -= 1;
        p = p * r + inv_fact(n);
    }
    p
}

/// `eʳ`, `|r| ≤ ln2/2`, by its Taylor polynomial: the two leading terms in Horner's form
/// (their roundings are the result's), the tail `Σ_{n≥2} rⁿ⁻²/n!` by Estrin's scheme (pairs
/// `a + b·r`, then pairs of those with `r²`, `r⁴`; its rounding errors are scaled by
/// `r² ≤ 0.12`), so that a run alone (one lane) waits on a chain of 5 or 6 operations, not 7
/// or 13.
#[inline(always)]
fn exp_reduced<S: Lane>(r: S) -> S {
    let k = inv_fact::<S>;
    let pair = |n: usize| k(n) + k(n + 1) * r;
    let r2 = r * r;
    let r4 = r2 * r2;
    let tail = match <S::Element as Real>::EXP_DEGREE {
        7 => (pair(2) + pair(4) * r2) + pair(6) * r4,
        13 => {
            let q0 = pair(2) + pair(4) * r2;
            let q1 = pair(6) + pair(8) * r2;
            let q2 = pair(10) + pair(12) * r2;
            (q0 + q1 * r4) + q2 * (r4 * r4)
        }
        d => taylor(r, 2, d),
    };
    k(0) + r * (k(1) + r * tail)
}

/// `eˣ` in every lane (see the module doc for the method and its accuracy).
#[inline(always)]
pub fn exp<S: Lane>(x: S) -> S {
    let (lo, hi) = <S::Element as Real>::EXP_RANGE;
    // Beyond the range the result is 0 or +∞ anyway; the clamp keeps the halves of `k` inside
    // the exponent range. NaN is put back at the end.
    let xc = x.simd_max(c(lo)).simd_min(c(hi));
    // k = round(x/ln2), ties to even: `1.5·2^p` added rounds away the fraction in IEEE
    // arithmetic and leaves k's bits in the low significand bits of `t`.
    let shift: S = c(<S::Element as Real>::ROUNDING_SHIFT);
    let t = xc * c(core::f64::consts::LOG2_E) + shift;
    let k = t - shift;
    // `k·ln2_hi` is exact (ln2_hi has trailing zero bits), so `r` carries no error but ln2_lo's.
    let (ln2_hi, ln2_lo) = <S::Element as Real>::LN2_SPLIT;
    let r = (xc - k * c(ln2_hi)) - k * c(ln2_lo);
    let (mut p1, mut p2) = (S::zero(), S::zero());
    for l in 0..S::LANES {
        let (a, b) = <S::Element as Real>::pow2_halves(lane(t, l));
        p1.replace(l, a);
        p2.replace(l, b);
    }
    let e = (exp_reduced(r) * p1) * p2;
    x.select(x.simd_ne(x), e)
}

/// `tanh x` in every lane (see the module doc for the method and its accuracy).
#[inline(always)]
pub fn tanh<S: Lane>(x: S) -> S {
    let a = x.simd_abs();
    let two: S = c(2.0);
    // tanh = 1 to the last bit above 19.1 (`f64`) and 9.1 (`f32`); the clamp keeps `e^{2|x|}`
    // finite in either.
    let y = a.simd_min(c(40.0)) * two;
    // Small |x|: expm1(2|x|) = y·(1 + y/2 + …), accurate to the last bits near 0.
    let t = y * taylor(y, 1, <S::Element as Real>::EXPM1_DEGREE);
    let small = t / (t + two);
    let e = exp(y);
    let large = (e - S::one()) / (e + S::one());
    let m = small.select(a.simd_lt(c(0.5)), large);
    // Odd: the sign of `x` (and of ±0) restored; NaN stays NaN.
    x.select(
        x.simd_ne(x),
        (-m).select(x.simd_lt(S::zero()), m.select(x.simd_gt(S::zero()), x)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::{F32x8, F64x4, gather};

    /// Distance in ulp between two finite values of the same sign.
    fn ulp64(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }
    fn ulp32(a: f32, b: f32) -> u32 {
        (a.to_bits() as i32 - b.to_bits() as i32).unsigned_abs()
    }

    /// A dense, deterministic sweep of `[lo, hi]` plus the ends.
    fn sweep(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..=n).map(move |i| lo + (hi - lo) * i as f64 / n as f64)
    }

    #[test]
    fn the_factorials_are_exact_quotients() {
        let t = crate::elementary_tables::INV_FACTORIAL_F64;
        assert_eq!((t[0], t[1], t[2], t[5]), (1.0, 1.0, 0.5, 1.0 / 120.0));
        assert_eq!(t[20], 1.0 / 2_432_902_008_176_640_000.0);
        let t32 = crate::elementary_tables::INV_FACTORIAL_F32;
        assert_eq!(t32[13], (1.0 / 6_227_020_800.0_f64) as f32);
    }

    #[test]
    fn exp_f64_is_within_one_ulp_of_the_platform_s() {
        let mut worst = 0;
        for x in sweep(-708.0, 709.0, 400_000).chain(sweep(-1.0, 1.0, 100_000)) {
            let d = ulp64(exp(x), x.exp());
            assert!(d <= 1, "exp({x:e}): {:e} vs {:e}", exp(x), x.exp());
            worst = worst.max(d);
        }
        assert_eq!(
            worst, 1,
            "a sweep this dense sees some last-place difference"
        );
    }

    #[test]
    fn exp_f32_is_within_one_ulp_of_the_correctly_rounded_value() {
        // The reference: f64's exp rounded to f32 (correct except within 2⁻²⁹ ulp of a tie).
        for x in sweep(-87.0, 88.5, 400_000).chain(sweep(-1.0, 1.0, 100_000)) {
            let x = x as f32;
            let want = (x as f64).exp() as f32;
            assert!(
                ulp32(exp(x), want) <= 1,
                "exp({x:e}): {:e} vs {want:e}",
                exp(x)
            );
        }
    }

    #[test]
    fn exp_edges_subnormals_overflow_and_nan() {
        assert_eq!(exp(0.0f64), 1.0);
        assert_eq!(exp(0.0f32), 1.0);
        assert_eq!(exp(-0.0f32), 1.0);
        assert!(ulp64(exp(1.0f64), core::f64::consts::E) <= 1);
        assert!(ulp32(exp(1.0f32), core::f32::consts::E) <= 1);
        for x in [710.0, 1e10, f64::INFINITY] {
            assert_eq!(exp(x), f64::INFINITY);
        }
        for x in [89.0f32, 1e10, f32::INFINITY] {
            assert_eq!(exp(x), f32::INFINITY);
        }
        for x in [-746.0, -1e10, f64::NEG_INFINITY] {
            assert_eq!(exp(x), 0.0);
        }
        for x in [-104.0f32, -1e10, f32::NEG_INFINITY] {
            assert_eq!(exp(x), 0.0);
        }
        assert!(exp(f64::NAN).is_nan() && exp(f32::NAN).is_nan());
        // Subnormal results, rounded once or twice: within an ulp of the subnormal spacing.
        for x in sweep(-744.0, -709.0, 10_000) {
            let (got, want) = (exp(x), x.exp());
            assert!(
                (got - want).abs() <= 2.0 * 4.9e-324_f64.max(want * 2.3e-16),
                "{x}"
            );
        }
        for x in sweep(-103.0, -87.5, 10_000) {
            let x = x as f32;
            let want = (x as f64).exp();
            assert!(
                (exp(x) as f64 - want).abs() <= 2.0 * 1.5e-45f64.max(want * 1.2e-7),
                "{x}"
            );
        }
        // The largest finite results.
        assert!(exp(709.78f64).is_finite() && exp(709.79f64).is_infinite());
        assert!(exp(88.72f32).is_finite() && exp(88.73f32).is_infinite());
    }

    #[test]
    fn tanh_is_within_three_ulp_odd_and_saturates() {
        for x in sweep(-20.0, 20.0, 400_000).chain(sweep(-0.6, 0.6, 100_000)) {
            let (got, want) = (tanh(x), x.tanh());
            assert!(ulp64(got, want) <= 3, "tanh({x:e}): {got:e} vs {want:e}");
            assert_eq!(tanh(-x).to_bits(), (-got).to_bits());
            let x = x as f32;
            let want = (x as f64).tanh() as f32;
            assert!(
                ulp32(tanh(x), want) <= 3,
                "tanh({x:e}) f32: {:e} vs {want:e}",
                tanh(x)
            );
        }
        for x in [1e-30, 1e-300, 5e-324] {
            assert_eq!(tanh(x), x);
        }
        assert_eq!(tanh(0.0f64).to_bits(), 0.0f64.to_bits());
        assert_eq!(tanh(-0.0f64).to_bits(), (-0.0f64).to_bits());
        assert_eq!(tanh(-0.0f32).to_bits(), (-0.0f32).to_bits());
        assert_eq!(tanh(f64::INFINITY), 1.0);
        assert_eq!(tanh(f32::NEG_INFINITY), -1.0);
        assert_eq!(tanh(400.0f64), 1.0);
        assert!(tanh(f64::NAN).is_nan() && tanh(f32::NAN).is_nan());
    }

    #[test]
    #[allow(clippy::needless_range_loop)] // lanes `l` of two lane types and of the inputs
    fn every_lane_computes_the_scalar_bits() {
        let mut xs = [0.0; 4016];
        let extra = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            -800.0,
            800.0,
            0.49999,
            0.5,
        ];
        for (x, v) in xs.iter_mut().zip(sweep(-30.0, 30.0, 4007).chain(extra)) {
            *x = v;
        }
        for ch in xs.chunks_exact(8) {
            let v: F64x4 = gather(|l| ch[l]);
            let w: F32x8 = gather(|l| ch[l] as f32);
            for l in 0..8 {
                if l < 4 {
                    assert_eq!(lane(exp(v), l).to_bits(), exp(ch[l]).to_bits());
                    assert_eq!(lane(tanh(v), l).to_bits(), tanh(ch[l]).to_bits());
                }
                let x = ch[l] as f32;
                assert_eq!(lane(exp(w), l).to_bits(), exp(x).to_bits());
                assert_eq!(lane(tanh(w), l).to_bits(), tanh(x).to_bits());
            }
        }
    }
}
