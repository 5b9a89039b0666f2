//! The figures' axes: "nice" ticks and their labels, the tick coordinate, corners and legends.

use super::*;

/// A linear axis with its own "nice" ticks (1, 2 or 5 × 10^k apart) and a label format derived
/// from the tick step, so that labels are consistent ("0", "2", "4" or "0.05", "0.10") and a tick
/// that rounds to zero prints "0", never "-0" or "-0.0".
#[derive(Clone, Debug)]
pub(crate) struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub(crate) step: f64,
    pub(crate) maxabs: f64,
    pub(crate) major: Vec<f64>,
    pub(crate) minor: Vec<f64>,
}

/// A linear f64 coordinate whose ticks (bold) and grid lines (light) are given (the labels come
/// from [`Axis::label`] through the mesh's label formatter).
#[derive(Clone)]
pub(crate) struct TickCoord {
    pub(crate) inner: RangedCoordf64,
    pub(crate) major: Vec<f64>,
    pub(crate) minor: Vec<f64>,
}

impl Ranged for TickCoord {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.major.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

/// The smallest step of 1, 2 or 5 × 10^k giving at most `target` intervals over `span`.
pub(super) fn nice_step(span: f64, target: usize) -> f64 {
    let raw = (span / target.max(1) as f64).max(1e-300);
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * mag)
}

impl Axis {
    /// An axis over `lo..hi` with at most about `target` ticks.
    pub(crate) fn new(lo: f64, hi: f64, target: usize) -> Axis {
        let (lo, hi) = if lo.is_finite() && hi.is_finite() && hi > lo {
            (lo, hi)
        } else {
            (0.0, 1.0)
        };
        let ticks = |s: f64| -> Vec<f64> {
            let eps = 1e-9 * s;
            let (k0, k1) = (((lo - eps) / s).ceil(), ((hi + eps) / s).floor());
            let n = (k1 - k0).max(-1.0) as i64;
            (0..=n).map(|i| (k0 + i as f64) * s).collect()
        };
        // At least two labelled ticks: a finer nice step while fewer fit.
        let mut step = nice_step(hi - lo, target);
        let mut major = ticks(step);
        for _ in 0..4 {
            if major.len() >= 2 {
                break;
            }
            // The next smaller of 1, 2, 5 × 10^k: 5 → 2, 2 → 1, 1 → 0.5.
            let m = step / 10f64.powf(step.log10().floor());
            step *= if m > 4.0 { 0.4 } else { 0.5 };
            major = ticks(step);
        }
        let minor_step = if (step / 10f64.powf(step.log10().floor()) - 2.0).abs() < 1e-6 {
            step / 4.0
        } else {
            step / 5.0
        };
        let minor = ticks(minor_step);
        let maxabs = major.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        Axis {
            lo,
            hi,
            step,
            maxabs,
            major,
            minor,
        }
    }

    /// An axis over `lo..hi` whose ticks are the integers `0..n` (a categorical axis by index).
    pub(crate) fn indexed(lo: f64, hi: f64, n: usize) -> Axis {
        let major: Vec<f64> = (0..n).map(|i| i as f64).collect();
        Axis {
            lo,
            hi,
            step: 1.0,
            maxabs: n as f64,
            major,
            minor: Vec::new(),
        }
    }

    /// The coordinate spec for plotters: this axis' range with its ticks and light grid lines.
    pub(crate) fn coord(&self) -> TickCoord {
        TickCoord {
            inner: (self.lo..self.hi).into(),
            major: self.major.clone(),
            minor: self.minor.clone(),
        }
    }

    /// The label of tick `v`.
    pub(crate) fn label(&self, v: f64) -> String {
        format_tick(v, self.step, self.maxabs)
    }

    /// The label of the right-most (or top) tick, for sizing margins.
    pub(crate) fn last_label(&self) -> String {
        self.major.last().map_or(String::new(), |v| self.label(*v))
    }
}

/// A tick label for `v` on an axis with tick spacing `step` whose largest |tick| is `maxabs`:
/// fixed decimals from the step (scientific for very large or very small magnitudes), "0" for any
/// value that rounds to zero.
pub(crate) fn format_tick(v: f64, step: f64, maxabs: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    let step = if step.is_finite() && step > 0.0 {
        step
    } else {
        1.0
    };
    if v.abs() < 1e-6 * step {
        return "0".into();
    }
    let k = step.log10().floor() as i32;
    let s = if !(1e-3..1e5).contains(&maxabs) {
        let e = maxabs.max(v.abs()).log10().floor() as i32;
        let d = (e - k).clamp(0, 6) as usize;
        format!("{:.*e}", d, v)
    } else {
        let d = (-k).max(0) as usize;
        format!("{:.*}", d, v)
    };
    // A value that rounds to zero at this precision ("-0.00", "0.0e0"): plain "0".
    let zero = s
        .split(['e', 'E'])
        .next()
        .unwrap_or("")
        .chars()
        .all(|c| matches!(c, '-' | '+' | '0' | '.'));
    if zero { "0".into() } else { s }
}

/// A label on a log axis (or any axis without a known step): up to 4 significant digits,
/// trailing zeros trimmed, never "-0".
pub(crate) fn format_plain(v: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if v == 0.0 || v.abs() < 1e-300 {
        return "0".into();
    }
    let a = v.abs();
    let s = if !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else {
        let d = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.d$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

/// A corner of a plotting area, in the order of preference for a legend.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

impl Corner {
    pub(crate) const ALL: [Corner; 4] = [
        Corner::UpperRight,
        Corner::UpperLeft,
        Corner::LowerRight,
        Corner::LowerLeft,
    ];

    pub(crate) fn position(self) -> SeriesLabelPosition {
        match self {
            Corner::UpperRight => SeriesLabelPosition::UpperRight,
            Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
            Corner::LowerRight => SeriesLabelPosition::LowerRight,
            Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
        }
    }
}

/// How many points of `series` (data coordinates; segments between consecutive points are
/// sampled too, so a sparse line crossing a corner counts) fall into each corner box of
/// `frac` = (width, height) as fractions of the plotting area `x` × `y`, in the order of
/// [`Corner::ALL`].
pub(crate) fn corner_hits(
    series: &[Vec<(f64, f64)>],
    x: (f64, f64),
    y: (f64, f64),
    frac: (f64, f64),
) -> [usize; 4] {
    let (sx, sy) = ((x.1 - x.0).max(1e-300), (y.1 - y.0).max(1e-300));
    let (fx, fy) = (frac.0.clamp(0.0, 1.0), frac.1.clamp(0.0, 1.0));
    let mut hits = [0usize; 4];
    let mut count = |u: f64, v: f64| {
        let right = u >= 1.0 - fx;
        let left = u <= fx;
        let top = v >= 1.0 - fy;
        let bottom = v <= fy;
        for (k, c) in Corner::ALL.iter().enumerate() {
            let inside = match c {
                Corner::UpperRight => right && top,
                Corner::UpperLeft => left && top,
                Corner::LowerRight => right && bottom,
                Corner::LowerLeft => left && bottom,
            };
            if inside {
                hits[k] += 1;
            }
        }
    };
    for s in series {
        let norm: Vec<(f64, f64)> = s
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|p| ((p.0 - x.0) / sx, (p.1 - y.0) / sy))
            .collect();
        for (i, &(u, v)) in norm.iter().enumerate() {
            count(u, v);
            if let Some(&(u1, v1)) = norm.get(i + 1) {
                // Sample long segments every 1 % of the area.
                let n = ((u1 - u).abs().max((v1 - v).abs()) / 0.01).ceil() as usize;
                for j in 1..n.min(200) {
                    let a = j as f64 / n as f64;
                    count(u + a * (u1 - u), v + a * (v1 - v));
                }
            }
        }
    }
    hits
}

/// The corner with the fewest data points (first in [`Corner::ALL`] order on a tie) and its count.
pub(crate) fn pick_corner(
    series: &[Vec<(f64, f64)>],
    x: (f64, f64),
    y: (f64, f64),
    frac: (f64, f64),
) -> (Corner, usize) {
    let hits = corner_hits(series, x, y, frac);
    let k = (0..4).min_by_key(|k| (hits[*k], *k)).unwrap_or(0);
    (Corner::ALL[k], hits[k])
}

/// Legend box size in pixels for `labels` at `font_px` (the geometry plotters uses, with the
/// margin and sample-line area set in [`draw_legend`]).
pub(super) fn legend_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    labels: &[&str],
    font_px: u32,
) -> (f64, f64) {
    let style = TextStyle::from(("sans-serif", font_px).into_font());
    let w = labels
        .iter()
        .map(|l| {
            area.estimate_text_size(l, &style)
                .map_or(l.chars().count() as u32 * font_px * 6 / 10, |d| d.0)
        })
        .max()
        .unwrap_or(0);
    let n = labels.len().max(1) as f64;
    (
        f64::from(w) + f64::from(LEGEND_SAMPLE + 2 * LEGEND_MARGIN) + 10.0,
        n * f64::from(font_px) * 1.25 + f64::from(2 * LEGEND_MARGIN) + 10.0,
    )
}

/// Largest share of a panel's height given to head-room for a legend; a taller legend goes
/// outside the plotting area.
pub(super) const MAX_HEADROOM: f64 = 0.35;

/// A legend drawn at pixel `at` (top left) of `area`, outside the plotting area.
pub(super) fn legend_outside<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    entries: &[(&str, RGBColor)],
    font_px: u32,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let font = ("sans-serif", font_px).into_font();
    let row = (f64::from(font_px) * 1.25).round() as i32;
    let (x, y) = at;
    for (k, (label, color)) in entries.iter().enumerate() {
        let yc = y + LEGEND_MARGIN as i32 + k as i32 * row + row / 2;
        area.draw(&PathElement::new(
            vec![(x + 4, yc), (x + 22, yc)],
            ShapeStyle::from(color).stroke_width(2),
        ))
        .map_err(e)?;
        area.draw(&Text::new(
            label.to_string(),
            (x + LEGEND_SAMPLE as i32, yc - font_px as i32 / 2 - 1),
            font.clone(),
        ))
        .map_err(e)?;
    }
    Ok(())
}

pub(super) const LEGEND_MARGIN: u32 = 6;
pub(super) const LEGEND_SAMPLE: u32 = 26;

/// Right margin that keeps the last x tick label (centred on the right edge) inside the image.
pub(crate) fn right_margin<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    label: &str,
    font_px: u32,
) -> u32 {
    let style = TextStyle::from(("sans-serif", font_px).into_font());
    let w = area
        .estimate_text_size(label, &style)
        .map_or(label.chars().count() as u32 * font_px * 6 / 10, |d| d.0);
    (w / 2 + 6).max(12)
}

pub(super) const TICK_FONT: u32 = 13;
