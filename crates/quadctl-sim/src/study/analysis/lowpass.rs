//! The zero-phase low-pass of the "equivalent control" (a control with the `sgn(·)` terms of
//! (39), (79) averaged over their chattering) and where its extrema can be trusted.

use crate::record::{IntervalMeans, TimeSeries};

/// Second-order Butterworth low-pass (bilinear transform, pre-warped) run forward then backward
/// (zero phase, squared magnitude: −6 dB at `cutoff_hz`). The ends are padded with a mirror
/// (even) reflection of 2/`cutoff_hz` seconds and the filter starts in steady state, so a constant
/// input is returned unchanged. Mirror rather than odd padding: an odd reflection pins the end
/// points to the raw value, which for a chattering signal is a full switching amplitude.
pub fn lowpass_zero_phase(x: &[f64], sample_hz: f64, cutoff_hz: f64) -> Vec<f64> {
    let n = x.len();
    if n < 3 {
        return x.to_vec();
    }
    let k = (core::f64::consts::PI * cutoff_hz / sample_hz).tan();
    let s2 = core::f64::consts::SQRT_2;
    let norm = 1.0 / (1.0 + s2 * k + k * k);
    let b0 = k * k * norm;
    let (b1, b2) = (2.0 * b0, b0);
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - s2 * k + k * k) * norm;
    let pad = ((2.0 * sample_hz / cutoff_hz).round() as usize).min(n - 1);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    ext.extend((1..=pad).rev().map(|i| x[i]));
    ext.extend_from_slice(x);
    ext.extend((1..=pad).map(|i| x[n - 1 - i]));
    let pass = |v: &mut Vec<f64>| {
        let (mut x1, mut x2, mut y1, mut y2) = (v[0], v[0], v[0], v[0]);
        for s in v.iter_mut() {
            let x0 = *s;
            let y0 = b0 * x0 + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = x0;
            y2 = y1;
            y1 = y0;
            *s = y0;
        }
    };
    pass(&mut ext);
    ext.reverse();
    pass(&mut ext);
    ext.reverse();
    ext[pad..pad + n].to_vec()
}

/// The columns that get a low-passed twin `<name>_lp`.
pub const LOWPASSED: &[&str] = &["tau1", "tau2", "tau3", "u", "f1", "f2", "f3", "f4"];

/// Appends `tau1_lp … f4_lp` to a recorded series: the zero-phase low-pass of the
/// record-interval means of the full-rate signals ([`IntervalMeans`]), not of the decimated
/// samples. A signal that switches at the step rate (10 kHz) aliases when it is sampled at the
/// record rate (1 kHz); its interval mean does not, so the equivalent control converges in `h`
/// like the states.
pub fn add_lowpassed(ts: &mut TimeSeries, means: &IntervalMeans, sample_hz: f64, cutoff_hz: f64) {
    for (name, col) in LOWPASSED.iter().zip(&means.cols) {
        let y = lowpass_zero_phase(col, sample_hz, cutoff_hz);
        ts.push_column(&format!("{name}_lp"), y);
    }
}

/// Where extrema of a low-passed signal can be trusted: outside the zero-phase filter's end
/// effects and, before the law first switches, from the raw signal itself.
///
/// The mirror padding of [`lowpass_zero_phase`] shapes the first and last `2/f_c` seconds (the
/// pad length), so low-passed values there are left out of every reported extremum. Before the
/// first switch of a held `sgn` term the raw control is smooth and *is* its equivalent
/// control, so its raw values stand in there (the initial transient, where the peak often is).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LpSupport {
    /// Low-passed samples with `t` in this closed interval count.
    pub lp_valid_s: [f64; 2],
    /// Raw samples with `t` below this count (`+∞` for a law that never switches).
    pub raw_before_s: f64,
}

impl LpSupport {
    /// For a record from `t0` to `t1`, a cutoff `cutoff_hz` and the first switch (if any).
    pub fn new(t0: f64, t1: f64, cutoff_hz: f64, first_switch_s: Option<f64>) -> Self {
        let pad = 2.0 / cutoff_hz;
        Self {
            lp_valid_s: [t0 + pad, t1 - pad],
            raw_before_s: first_switch_s.unwrap_or(f64::INFINITY),
        }
    }

    /// Whether a low-passed sample at `t` is outside the end effects.
    #[inline]
    pub fn lp_ok(&self, t: f64) -> bool {
        let [a, b] = self.lp_valid_s;
        t >= a && t <= b
    }

    /// The values of sample `i` that may enter an extremum: the low-passed one inside the
    /// valid interval, the raw one before the first switch (both, or neither).
    pub fn values(self, t: f64, raw: f64, lp: f64) -> impl Iterator<Item = f64> {
        let lp_ok = self.lp_ok(t);
        let raw_ok = t < self.raw_before_s;
        lp_ok.then_some(lp).into_iter().chain(raw_ok.then_some(raw))
    }
}
