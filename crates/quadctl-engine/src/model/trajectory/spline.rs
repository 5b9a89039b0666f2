//! The minimum-snap spline (Mellinger & Kumar 2011): piecewise 7th-degree polynomials through
//! knots whose pieces meet with continuous derivatives 1–6, solved once as a banded system.

use super::*;

/// Piecewise 7th-degree polynomials in 4 channels (x, y, z, yaw) through knots, C⁶ at interior
/// knots, at rest at both ends: the minimum-snap spline (module docs). Each segment's polynomial
/// is in the normalised time `x = (t − t_k)/T_k ∈ [0, 1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct SnapSpline {
    pub(super) start_s: f64,
    /// Segment start times (s), absolute.
    pub(super) t0: Vec<f64>,
    /// Segment durations (s).
    pub(super) dur: Vec<f64>,
    /// Coefficients `[segment][channel][power]`.
    pub(super) coef: Vec<[[f64; 8]; 4]>,
}

/// `d^n/dx^n x^k` at `x`.
pub(super) fn dpow(k: usize, n: usize, x: f64) -> f64 {
    if n > k {
        return 0.0;
    }
    let falling: f64 = ((k - n + 1)..=k).map(|j| j as f64).product();
    falling * x.powi((k - n) as i32)
}

impl SnapSpline {
    /// The spline through `knots` (one per segment boundary) with segment durations `dur`,
    /// starting at `start_s`; `None` when the shapes disagree (`knots.len() != dur.len() + 1`,
    /// no segment), a duration is not positive and finite, or the system is singular. The `8M`
    /// conditions are ordered knot by knot, so the system is banded (bandwidth 10) and solved in
    /// `O(M)` time and memory (≈ 2 KB a segment while building) by Gaussian elimination with
    /// partial pivoting. A continuity row is written in the normalised time of the segment
    /// before its knot and divided by `max(1, (T_(k−1)/T_k)^d)`, so its largest entry is O(1).
    pub fn through(
        knots: &[[f64; 4]],
        dur: &[f64],
        start_s: f64,
        ends: SplineEnds,
    ) -> Option<Self> {
        let m = dur.len();
        if m == 0 || knots.len() != m + 1 || dur.iter().any(|d| !(*d > 0.0 && d.is_finite())) {
            return None;
        }
        let n = 8 * m;
        // Two passes over the conditions: the bandwidth, then the entries.
        let (mut kl, mut ku) = (0, 0);
        conditions(knots, dur, ends, |i, terms, _| {
            for &(seg, ..) in terms {
                kl = kl.max(i.saturating_sub(8 * seg));
                ku = ku.max((8 * seg + 7).saturating_sub(i));
            }
        });
        let mut a = Band::new(n, kl, ku);
        let mut b = vec![0.0; 4 * n];
        conditions(knots, dur, ends, |i, terms, rhs| {
            for &(seg, d, x, scale) in terms {
                for k in 0..8 {
                    *a.at(i, 8 * seg + k) += scale * dpow(k, d, x);
                }
            }
            b[4 * i..4 * i + 4].copy_from_slice(&rhs);
        });
        a.solve(&mut b, 4)?;
        let mut t0 = Vec::with_capacity(m);
        let mut t = start_s;
        for d in dur {
            t0.push(t);
            t += d;
        }
        let coef = (0..m)
            .map(|s| core::array::from_fn(|ch| core::array::from_fn(|k| b[(8 * s + k) * 4 + ch])))
            .collect();
        Some(Self {
            start_s,
            t0,
            dur: dur.to_vec(),
            coef,
        })
    }

    /// The jets of the 4 channels at `t`: the polynomials on `[start, end]` (end points
    /// included), the end knots' values held outside (constant, derivatives zero — a jump in
    /// the derivatives there unless the ends are at rest).
    pub fn at(&self, t: f64) -> [Jet; 4] {
        let m = self.dur.len();
        let (seg, x) = if t <= self.start_s {
            (0, 0.0)
        } else {
            let s = self
                .t0
                .partition_point(|&t0| t0 <= t)
                .saturating_sub(1)
                .min(m - 1);
            let x = (t - self.t0[s]) / self.dur[s];
            (s, x.min(1.0))
        };
        let outside = t < self.start_s || t > self.t0[m - 1] + self.dur[m - 1] || t.is_nan();
        core::array::from_fn(|ch| {
            let j = poly_jet(&self.coef[seg][ch], x, 1.0 / self.dur[seg]);
            if outside { Jet::constant(j.0[0]) } else { j }
        })
    }
}

/// The spline's conditions in row order, each as `f(row, terms, rhs)` with terms
/// `(segment, derivative in x, x, scale)`: position and the end conditions at the start; at each
/// interior knot the position at the end of the segment before, continuity of derivatives 1–6,
/// the position at the start of the segment after; position and the end conditions at the end.
pub(super) fn conditions(
    knots: &[[f64; 4]],
    dur: &[f64],
    ends: SplineEnds,
    mut f: impl FnMut(usize, &[(usize, usize, f64, f64)], [f64; 4]),
) {
    let m = dur.len();
    let end_derivs = match ends {
        SplineEnds::Rest => 1..=3,
        SplineEnds::Natural => 4..=6,
    };
    let mut row = 0;
    let mut cond = |terms: &[(usize, usize, f64, f64)], rhs: [f64; 4]| {
        f(row, terms, rhs);
        row += 1;
    };
    cond(&[(0, 0, 0.0, 1.0)], knots[0]);
    for d in end_derivs.clone() {
        cond(&[(0, d, 0.0, 1.0)], [0.0; 4]);
    }
    for k in 1..m {
        cond(&[(k - 1, 0, 1.0, 1.0)], knots[k]);
        for d in 1..=6 {
            // d/dt^d = T^-d d/dx^d; times T_(k−1)^d: p_(k−1)^(d)(1) − (T_(k−1)/T_k)^d p_k^(d)(0),
            // then divided by max(1, ratio) to keep the row O(1).
            let ratio = (dur[k - 1] / dur[k]).powi(d as i32);
            let s = 1.0 / ratio.max(1.0);
            cond(&[(k - 1, d, 1.0, s), (k, d, 0.0, -ratio * s)], [0.0; 4]);
        }
        cond(&[(k, 0, 0.0, 1.0)], knots[k]);
    }
    cond(&[(m - 1, 0, 1.0, 1.0)], knots[m]);
    for d in end_derivs {
        cond(&[(m - 1, d, 1.0, 1.0)], [0.0; 4]);
    }
}

/// A banded matrix in LAPACK's `gbtrf` layout: entry `(i, j)` at `ab[i][j + kl − i]`, room for
/// the fill-in of partial pivoting (up to `kl + ku` above the diagonal).
pub(super) struct Band {
    pub(super) n: usize,
    pub(super) kl: usize,
    pub(super) ku: usize,
    pub(super) ab: Vec<f64>,
}

impl Band {
    pub(super) fn new(n: usize, kl: usize, ku: usize) -> Self {
        Self {
            n,
            kl,
            ku,
            ab: vec![0.0; n * (2 * kl + ku + 1)],
        }
    }
    pub(super) fn w(&self) -> usize {
        2 * self.kl + self.ku + 1
    }
    pub(super) fn at(&mut self, i: usize, j: usize) -> &mut f64 {
        debug_assert!(j + self.kl >= i && j <= i + self.kl + self.ku);
        let w = self.w();
        &mut self.ab[i * w + j + self.kl - i]
    }
    pub(super) fn get(&self, i: usize, j: usize) -> f64 {
        if j + self.kl < i || j > i + self.kl + self.ku {
            return 0.0;
        }
        self.ab[i * self.w() + j + self.kl - i]
    }

    /// Solves `A X = B` in place (`b` row-major, `m` columns) by Gaussian elimination with
    /// partial pivoting; `None` when a pivot is zero or a result not finite.
    pub(super) fn solve(mut self, b: &mut [f64], m: usize) -> Option<()> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        for k in 0..n {
            let last = (k + kl).min(n - 1);
            let p = (k..=last)
                .max_by(|&a, &c| self.get(a, k).abs().total_cmp(&self.get(c, k).abs()))?;
            if self.get(p, k) == 0.0 {
                return None;
            }
            let jmax = (k + kl + ku).min(n - 1);
            if p != k {
                for j in k..=jmax {
                    let (a, c) = (self.get(k, j), self.get(p, j));
                    *self.at(k, j) = c;
                    *self.at(p, j) = a;
                }
                for c in 0..m {
                    b.swap(k * m + c, p * m + c);
                }
            }
            let piv = self.get(k, k);
            for i in k + 1..=last {
                let f = self.get(i, k) / piv;
                if f == 0.0 {
                    continue;
                }
                for j in k..=jmax {
                    let v = self.get(k, j);
                    *self.at(i, j) -= f * v;
                }
                for c in 0..m {
                    b[i * m + c] -= f * b[k * m + c];
                }
            }
        }
        for i in (0..n).rev() {
            let jmax = (i + kl + ku).min(n - 1);
            for c in 0..m {
                let mut s = b[i * m + c];
                for j in i + 1..=jmax {
                    s -= self.get(i, j) * b[j * m + c];
                }
                b[i * m + c] = s / self.get(i, i);
            }
        }
        b.iter().all(|v| v.is_finite()).then_some(())
    }
}
