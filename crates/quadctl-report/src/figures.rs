//! Figures in the spirit of the paper's Figs. 2–8, as PNG and SVG.
//!
//! Long chattering signals are reduced to a min/max envelope per horizontal pixel bucket before
//! drawing, so the band of a switching control stays visible and files stay small.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;
use quadctl_sim::TimeSeries;

use crate::ReportError;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

pub(crate) fn register_font() {
    REGISTER.call_once(|| {
        // The embedded font is a valid TrueType file: failure here is a build defect.
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("embedded DejaVuSans.ttf is not a valid font"));
    });
}

/// One curve.
pub struct Line {
    /// Legend text.
    pub label: String,
    /// Values, one per sample of the figure's time axis.
    pub y: Vec<f64>,
    /// Stroke colour.
    pub color: RGBColor,
    /// Stroke width (px).
    pub width: u32,
}

/// One panel (stacked vertically in a figure).
pub struct Panel {
    /// Y-axis label (with the unit).
    pub ylabel: String,
    /// The curves drawn in the panel.
    pub lines: Vec<Line>,
}

/// A figure: a title, a common time axis and panels.
pub struct Figure {
    /// File name without extension (`<stem>.png`, `<stem>.svg`).
    pub file_stem: String,
    /// Title drawn above the panels.
    pub title: String,
    /// The common time axis (s).
    pub t: Vec<f64>,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];
const LIGHT: [RGBColor; 4] = [
    RGBColor(158, 199, 227),
    RGBColor(240, 160, 160),
    RGBColor(160, 215, 160),
    RGBColor(205, 185, 225),
];

/// Min/max envelope of `(t, y)` in at most `buckets` buckets, in time order.
pub fn envelope(t: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    if n <= 2 * buckets {
        return t.iter().copied().zip(y.iter().copied()).take(n).collect();
    }
    let mut out = Vec::with_capacity(2 * buckets);
    for b in 0..buckets {
        let (lo, hi) = (
            b * n / buckets,
            ((b + 1) * n / buckets).max(b * n / buckets + 1),
        );
        let (mut imin, mut imax) = (lo, lo);
        for i in lo..hi {
            if y[i] < y[imin] {
                imin = i;
            }
            if y[i] > y[imax] {
                imax = i;
            }
        }
        let (a, c) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push((t[a], y[a]));
        if c != a {
            out.push((t[c], y[c]));
        }
    }
    out
}

/// A linear axis with its own "nice" ticks (1, 2 or 5 × 10^k apart) and a label format derived
/// from the tick step, so that labels are consistent ("0", "2", "4" or "0.05", "0.10") and a tick
/// that rounds to zero prints "0", never "-0" or "-0.0".
#[derive(Clone, Debug)]
pub(crate) struct Axis {
    pub lo: f64,
    pub hi: f64,
    step: f64,
    maxabs: f64,
    major: Vec<f64>,
    minor: Vec<f64>,
}

/// A linear f64 coordinate whose ticks (bold) and grid lines (light) are given (the labels come
/// from [`Axis::label`] through the mesh's label formatter).
#[derive(Clone)]
pub(crate) struct TickCoord {
    inner: RangedCoordf64,
    major: Vec<f64>,
    minor: Vec<f64>,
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
fn nice_step(span: f64, target: usize) -> f64 {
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
fn legend_size<DB: DrawingBackend>(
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
const MAX_HEADROOM: f64 = 0.35;

/// A legend drawn at pixel `at` (top left) of `area`, outside the plotting area.
fn legend_outside<DB: DrawingBackend>(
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

const LEGEND_MARGIN: u32 = 6;
const LEGEND_SAMPLE: u32 = 26;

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

const TICK_FONT: u32 = 13;

/// The y range of a panel's curves, padded.
fn y_range(curves: &[Vec<(f64, f64)>]) -> (f64, f64) {
    let (mut lo, mut hi) = curves
        .iter()
        .flatten()
        .filter(|p| p.1.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-9 + 1e-3 * hi.abs().max(lo.abs()));
    (lo - pad, hi + pad)
}

/// One panel of a [`Figure`] on `area`: its lines over the time axis `xa` spanning `t0 … t1`
/// (`t` the samples), the legend in the emptiest corner (or above the data, or outside), the
/// time label on the `last` panel.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    t: &[f64],
    (xa, (t0, t1)): (&Axis, (f64, f64)),
    last: bool,
) -> Result<(), String> {
    let curves: Vec<Vec<(f64, f64)>> = panel
        .lines
        .iter()
        .map(|l| envelope(t, &l.y, 1200))
        .collect();
    let (mut lo, mut hi) = y_range(&curves);
    let (x_area, y_area, margin_r) = (
        if last { 36 } else { 20 },
        72,
        right_margin(area, &xa.last_label(), TICK_FONT),
    );
    // The legend's corner: the one with the fewest data points; if every corner has data,
    // head-room above the data for it.
    let labels: Vec<&str> = panel.lines.iter().map(|l| l.label.as_str()).collect();
    let (aw, ah) = area.dim_in_pixel();
    let plot_w = (f64::from(aw) - f64::from(y_area + margin_r + 8)).max(1.0);
    let plot_h = (f64::from(ah) - f64::from(x_area + 8 + 8)).max(1.0);
    let (lw, lh) = legend_size(area, &labels, TICK_FONT);
    let frac = (lw / plot_w, lh / plot_h);
    let (mut corner, hits) = pick_corner(&curves, (t0, t1), (lo, hi), frac);
    // Every corner has data: head-room above the data when the legend is short, else the
    // legend goes outside, right of the plotting area.
    let outside = hits > 0 && frac.1 > MAX_HEADROOM;
    if hits > 0 && !outside {
        hi = lo + (hi - lo) / (1.0 - frac.1 - 0.03);
        corner = pick_corner(&curves, (t0, t1), (lo, hi), frac).0;
    }
    let margin_r = if outside {
        margin_r.max(lw as u32 + 4)
    } else {
        margin_r
    };
    if hi <= lo {
        (lo, hi) = (lo - 1.0, lo + 1.0);
    }
    let ya = Axis::new(lo, hi, ((plot_h / 32.0) as usize).clamp(3, 10));
    let mut chart = ChartBuilder::on(area)
        .margin_top(8)
        .margin_bottom(8)
        .margin_left(8)
        .margin_right(margin_r)
        .x_label_area_size(x_area)
        .y_label_area_size(y_area)
        .build_cartesian_2d(xa.coord(), ya.coord())
        .map_err(|e| e.to_string())?;
    let xfmt = |v: &f64| xa.label(*v);
    let yfmt = |v: &f64| ya.label(*v);
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(panel.ylabel.as_str())
        .label_style(("sans-serif", TICK_FONT))
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .light_line_style(RGBColor(238, 238, 238));
    if last {
        mesh.x_desc("t (s)");
    }
    mesh.draw().map_err(|e| e.to_string())?;
    for (line, pts) in panel.lines.iter().zip(curves) {
        let style = ShapeStyle::from(&line.color).stroke_width(line.width);
        let color = line.color;
        chart
            .draw_series(LineSeries::new(pts, style))
            .map_err(|e| e.to_string())?
            .label(line.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 18, y)],
                    ShapeStyle::from(&color).stroke_width(2),
                )
            });
    }
    if outside {
        let entries: Vec<(&str, RGBColor)> = panel
            .lines
            .iter()
            .map(|l| (l.label.as_str(), l.color))
            .collect();
        legend_outside(area, (aw as i32 - lw as i32 + 4, 8), &entries, TICK_FONT)?;
        return Ok(());
    }
    chart
        .configure_series_labels()
        .position(corner.position())
        .margin(LEGEND_MARGIN)
        .legend_area_size(LEGEND_SAMPLE)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font(("sans-serif", TICK_FONT))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = root
        .titled(&fig.title, ("sans-serif", 22))
        .map_err(|e| e.to_string())?;
    let areas = root.split_evenly((fig.panels.len(), 1));
    let (t0, t1) = (
        fig.t.first().copied().unwrap_or(0.0),
        fig.t.last().copied().unwrap_or(1.0),
    );
    let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
    let (w_px, _) = root.dim_in_pixel();
    let xa = Axis::new(t0, t1, ((w_px as usize).saturating_sub(120) / 80).max(3));
    for (k, (area, panel)) in areas.iter().zip(&fig.panels).enumerate() {
        let last = k + 1 == fig.panels.len();
        draw_panel(area, panel, &fig.t, (&xa, (t0, t1)), last)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// Something that draws itself on any plotters backend (PNG and SVG from one drawing).
pub(crate) trait Paint {
    fn paint<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>;
}

impl Paint for Figure {
    fn paint<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        draw(root, self)
    }
}

/// Writes `<dir>/<stem>.png` and `<dir>/<stem>.svg` of `fig` at `size` (pixels); returns the
/// SVG text (for embedding in HTML without reading the file back).
pub(crate) fn write_png_svg(
    dir: &Path,
    stem: &str,
    size: (u32, u32),
    fig: &impl Paint,
) -> Result<String, ReportError> {
    register_font();
    let png = dir.join(format!("{stem}.png"));
    fig.paint(BitMapBackend::new(&png, size).into_drawing_area())
        .map_err(|message| ReportError::Plot {
            path: png.clone(),
            message,
        })?;
    let svg_path = dir.join(format!("{stem}.svg"));
    let mut svg = String::new();
    fig.paint(SVGBackend::with_string(&mut svg, size).into_drawing_area())
        .map_err(|message| ReportError::Plot {
            path: svg_path.clone(),
            message,
        })?;
    std::fs::write(&svg_path, &svg).map_err(crate::io_err(&svg_path))?;
    Ok(svg)
}

/// Writes `<dir>/<stem>.png` and `<dir>/<stem>.svg`; returns the SVG text.
pub fn write(fig: &Figure, dir: &Path) -> Result<String, ReportError> {
    let h = 220 * fig.panels.len() as u32 + 60;
    write_png_svg(dir, &fig.file_stem, (1000, h), fig)
}

fn line(ts: &TimeSeries, col: &str, label: &str, i: usize, light: bool) -> Line {
    Line {
        label: label.to_string(),
        y: ts.get(col).to_vec(),
        color: if light { LIGHT[i % 4] } else { COLORS[i % 4] },
        width: if light { 1 } else { 2 },
    }
}

fn scaled(ts: &TimeSeries, col: &str, label: &str, i: usize, k: f64) -> Line {
    Line {
        label: label.to_string(),
        y: ts.get(col).iter().map(|v| v * k).collect(),
        color: COLORS[i % 4],
        width: 2,
    }
}

/// A panel of `lines` under `ylabel`.
fn panel(ylabel: &str, lines: Vec<Line>) -> Panel {
    Panel {
        ylabel: ylabel.into(),
        lines,
    }
}

/// The column `col` as a line of its own name, in colour `i`.
fn own(ts: &TimeSeries, col: &str, i: usize) -> Line {
    line(ts, col, col, i, false)
}

/// The raw column `col` (light) and its `_lp` column, in colour `i`.
fn raw_lp(ts: &TimeSeries, col: &str, label: &str, unit: &str, i: usize) -> Panel {
    panel(
        &format!("{label} ({unit})"),
        vec![
            line(ts, col, &format!("{label} raw"), i, true),
            line(
                ts,
                &format!("{col}_lp"),
                &format!("{label} low-pass 5 Hz"),
                i,
                false,
            ),
        ],
    )
}

/// The seven figures of a run (Figs. 2–8 of the paper), built from its time series.
pub fn paper_figures(ts: &TimeSeries, scenario: &str) -> Vec<Figure> {
    let t = ts.get("t").to_vec();
    let deg = 180.0 / std::f64::consts::PI;
    let fig = |file_stem: &str, title: &str, panels| Figure {
        file_stem: file_stem.to_string(),
        title: format!("{title} — {scenario}"),
        t: t.clone(),
        panels,
    };
    let three = |mk: &dyn Fn(usize) -> Line| -> Vec<Line> { (1..=3).map(mk).collect() };
    // `{p}1` … `{p}3`, in colours 1 … 3.
    let axes = |p: &str| three(&|i| own(ts, &format!("{p}{i}"), i));
    let mut figs = vec![
        fig(
            "fig2_attitude_error",
            "Fig. 2: attitude tracking error e_q",
            vec![
                panel("e0", vec![own(ts, "e0", 0)]),
                panel("e_v", axes("ev")),
            ],
        ),
        fig(
            "fig3_altitude",
            "Fig. 3: altitude z_d, z and error e_z",
            vec![
                panel("z (m)", vec![own(ts, "z_d", 1), own(ts, "z", 0)]),
                panel("e_z (m)", vec![line(ts, "e_z", "e_z = z_d − z", 0, false)]),
            ],
        ),
        fig(
            "fig4_attitude",
            "Fig. 4: attitude q",
            vec![
                panel("q0", vec![own(ts, "q0", 0), own(ts, "qd0", 1)]),
                panel("q_v", axes("q")),
            ],
        ),
        fig(
            "fig5_angular_velocity",
            "Fig. 5: angular velocity ω",
            vec![panel(
                "ω (deg/s)",
                three(&|i| scaled(ts, &format!("w{i}"), &format!("ω{i}"), i - 1, deg)),
            )],
        ),
        fig(
            "fig6_controls",
            "Fig. 6: control inputs τ and u (raw and low-passed)",
            vec![
                raw_lp(ts, "tau1", "τ1", "N·m", 0),
                raw_lp(ts, "tau2", "τ2", "N·m", 1),
                raw_lp(ts, "tau3", "τ3", "N·m", 2),
                raw_lp(ts, "u", "u", "N", 3),
            ],
        ),
        fig(
            "fig7_rotor_thrusts",
            "Fig. 7: rotor thrusts f_i (raw and low-passed)",
            (1..=4)
                .map(|i| raw_lp(ts, &format!("f{i}"), &format!("f{i}"), "N", i - 1))
                .collect(),
        ),
        fig(
            "fig8_nn_output",
            // "n_hat": DejaVu Sans has no precomposed n-circumflex and plotters misplaces the
            // combining U+0302, so the ASCII form of the CSV column `nhat` is used.
            "Fig. 8: NN output n_hat",
            vec![panel(
                "n_hat (N·m)",
                three(&|i| line(ts, &format!("nhat{i}"), &format!("n_hat{i}"), i - 1, false)),
            )],
        ),
    ];
    // The 6-DOF plant: the lateral drift the paper's attitude + altitude scope leaves uncontrolled.
    let moved = |c: &str| ts.get(c).iter().any(|v| *v != ts.get(c)[0]);
    if moved("x") || moved("y") {
        figs.push(fig(
            "fig9_horizontal_drift",
            "Horizontal drift x, y (6-DOF plant; not controlled by the paper's law)",
            vec![panel(
                "position (m)",
                vec![own(ts, "x", 0), own(ts, "y", 1)],
            )],
        ));
    }
    with_settled(figs)
}

/// Start of the settled view (s).
pub const SETTLED_FROM_S: f64 = 1.0;
/// A panel is dominated by its initial transient when its largest |value| before
/// [`SETTLED_FROM_S`] exceeds this many times its largest |value| after.
pub const KICK_RATIO: f64 = 5.0;

/// Whether `y(t)` is dominated by a kick at the start: max |y| over t < [`SETTLED_FROM_S`] is more
/// than [`KICK_RATIO`] × max |y| over t ≥ [`SETTLED_FROM_S`] (and the run lasts past 2 s, so a
/// settled view has something to show).
pub fn kick_dominated(t: &[f64], ys: &[&[f64]]) -> bool {
    if t.last().is_none_or(|e| *e < 2.0 * SETTLED_FROM_S) {
        return false;
    }
    let (mut early, mut late) = (0.0f64, 0.0f64);
    for y in ys {
        for (ti, yi) in t.iter().zip(y.iter()).filter(|p| p.1.is_finite()) {
            if *ti < SETTLED_FROM_S {
                early = early.max(yi.abs());
            } else {
                late = late.max(yi.abs());
            }
        }
    }
    early > KICK_RATIO * late
}

/// The figure restricted to t ≥ [`SETTLED_FROM_S`] (each panel rescaled to its own data), as
/// `<stem>_settled`, if any of its panels is [`kick_dominated`].
pub fn settled(fig: &Figure) -> Option<Figure> {
    let kicked = fig.panels.iter().any(|p| {
        let ys: Vec<&[f64]> = p.lines.iter().map(|l| l.y.as_slice()).collect();
        kick_dominated(&fig.t, &ys)
    });
    if !kicked {
        return None;
    }
    let i0 = fig.t.partition_point(|t| *t < SETTLED_FROM_S);
    let title = match fig.title.split_once(" — ") {
        Some((a, b)) => format!("{a}, settled (t ≥ {SETTLED_FROM_S} s) — {b}"),
        None => format!("{}, settled (t ≥ {SETTLED_FROM_S} s)", fig.title),
    };
    Some(Figure {
        file_stem: format!("{}_settled", fig.file_stem),
        title,
        t: fig.t[i0..].to_vec(),
        panels: fig
            .panels
            .iter()
            .map(|p| Panel {
                ylabel: p.ylabel.clone(),
                lines: p
                    .lines
                    .iter()
                    .map(|l| Line {
                        label: l.label.clone(),
                        y: l.y.get(i0..).unwrap_or(&[]).to_vec(),
                        color: l.color,
                        width: l.width,
                    })
                    .collect(),
            })
            .collect(),
    })
}

/// `figs`, each followed by its [`settled`] view when it has one.
pub fn with_settled(figs: Vec<Figure>) -> Vec<Figure> {
    let mut out = Vec::with_capacity(figs.len() * 2);
    for f in figs {
        let s = settled(&f);
        out.push(f);
        out.extend(s);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every label of an axis over `lo..hi` and the parsed value of each.
    fn labels(lo: f64, hi: f64, target: usize) -> Vec<(f64, String)> {
        let a = Axis::new(lo, hi, target);
        a.major.iter().map(|v| (*v, a.label(*v))).collect()
    }

    #[test]
    fn tick_labels_never_negative_zero() {
        let ranges = [
            (-1.0, 1.0),
            (-0.3, 0.7),
            (-1e-17, 20.0),
            (-150.0, 70.0),
            (-0.0004, 0.0003),
            (-2.5e-6, 1e-6),
            (-3e5, 1e5),
            (-0.05, 0.19),
            (0.9495, 1.0005),
        ];
        for (lo, hi) in ranges {
            for target in [3, 5, 8, 11] {
                let ls = labels(lo, hi, target);
                assert!(ls.len() >= 2, "{lo}..{hi}: {ls:?}");
                for (v, l) in &ls {
                    let parsed: f64 = l.parse().unwrap_or_else(|_| panic!("{l:?} not a number"));
                    assert!(!l.starts_with("-0") || parsed != 0.0, "{l:?}");
                    if parsed == 0.0 {
                        assert_eq!(l, "0", "{lo}..{hi} tick {v}");
                    }
                    assert!(!l.contains("-0.0") || parsed != 0.0, "{l:?}");
                }
                // Distinct ticks get distinct labels.
                let mut uniq: Vec<&String> = ls.iter().map(|p| &p.1).collect();
                uniq.dedup();
                assert_eq!(uniq.len(), ls.len(), "{lo}..{hi}: {ls:?}");
            }
        }
        // Values that round to zero at the step's precision, from either side.
        for v in [-0.0, -1e-17, 1e-17, -0.004, 0.004] {
            assert_eq!(format_tick(v, 0.1, 1.0), "0", "{v}");
        }
        assert_eq!(format_tick(-0.04, 0.01, 0.1), "-0.04");
        for v in [-0.0, -1e-301, 0.0] {
            assert_eq!(format_plain(v), "0");
        }
        assert_eq!(format_plain(1000.0), "1000");
        assert_eq!(format_plain(0.25), "0.25");
    }

    #[test]
    fn ticks_are_nice_and_labels_consistent() {
        let ls = labels(0.0, 20.0, 11);
        let ts: Vec<&str> = ls.iter().map(|p| p.1.as_str()).collect();
        assert_eq!(
            ts,
            ["0", "2", "4", "6", "8", "10", "12", "14", "16", "18", "20"]
        );
        let ls = labels(-0.05, 0.19, 6);
        let ts: Vec<&str> = ls.iter().map(|p| p.1.as_str()).collect();
        assert_eq!(ts, ["-0.05", "0", "0.05", "0.10", "0.15"]);
    }

    #[test]
    fn legend_goes_to_an_empty_corner() {
        // A decaying curve from the upper left: the upper-left corner is full, the upper right
        // empty.
        let decay: Vec<(f64, f64)> = (0..=200)
            .map(|i| {
                let t = i as f64 * 0.1;
                (t, (-t).exp())
            })
            .collect();
        let (c, n) = pick_corner(&[decay], (0.0, 20.0), (-0.1, 1.1), (0.25, 0.3));
        assert_eq!((c, n), (Corner::UpperRight, 0));
        // A rising curve ending in the upper right and starting in the lower left, plus a line
        // along the top from the left: only the lower right is empty.
        let rise: Vec<(f64, f64)> = (0..=200).map(|i| (i as f64, i as f64)).collect();
        let top = vec![(0.0, 195.0), (100.0, 195.0)];
        let hits = corner_hits(
            &[rise.clone(), top.clone()],
            (0.0, 200.0),
            (0.0, 200.0),
            (0.2, 0.2),
        );
        assert!(hits[0] > 0 && hits[1] > 0 && hits[3] > 0, "{hits:?}");
        assert_eq!(hits[2], 0);
        let (c, _) = pick_corner(&[rise, top], (0.0, 200.0), (0.0, 200.0), (0.2, 0.2));
        assert_eq!(c, Corner::LowerRight);
        // A sparse segment crossing a corner counts even with no vertex inside it.
        let diag = vec![(-1.0, 0.5), (0.5, 2.0)];
        let hits = corner_hits(&[diag], (0.0, 1.0), (0.0, 1.0), (0.3, 0.3));
        assert!(hits[1] > 0, "{hits:?}");
    }

    #[test]
    fn settled_rule_triggers_on_a_kick_only() {
        let t: Vec<f64> = (0..=20_000).map(|i| i as f64 * 1e-3).collect();
        // A large kick at t ≈ 0 decaying in 0.05 s, on a small sinusoid.
        let kick: Vec<f64> = t
            .iter()
            .map(|t| 150.0 * (-t / 0.05).exp() + 2.0 * (t).sin())
            .collect();
        // A smooth decay of an error (ratio ≈ e^1 between the two windows).
        let smooth: Vec<f64> = t.iter().map(|t| 0.18 * (-t).exp() + 0.01).collect();
        let sine: Vec<f64> = t.iter().map(|t| 20.0 + 5.0 * t.sin()).collect();
        assert!(kick_dominated(&t, &[&kick]));
        assert!(!kick_dominated(&t, &[&smooth]));
        assert!(!kick_dominated(&t, &[&sine]));
        // One kicked line in a panel is enough; a short run is never split.
        assert!(kick_dominated(&t, &[&sine[..], &kick[..]]));
        assert!(!kick_dominated(&t[..1500], &[&kick[..1500]]));

        let fig = |y: Vec<f64>| Figure {
            file_stem: "fig6_controls".into(),
            title: "Fig. 6: controls — preset".into(),
            t: t.clone(),
            panels: vec![Panel {
                ylabel: "τ1 (N·m)".into(),
                lines: vec![Line {
                    label: "τ1".into(),
                    y,
                    color: COLORS[0],
                    width: 2,
                }],
            }],
        };
        let s = settled(&fig(kick.clone())).expect("a kicked figure has a settled view");
        assert_eq!(s.file_stem, "fig6_controls_settled");
        assert!(s.t[0] >= SETTLED_FROM_S && s.t.len() == s.panels[0].lines[0].y.len());
        assert!(s.title.contains("settled") && s.title.ends_with("— preset"));
        assert!(settled(&fig(smooth.clone())).is_none());
        let all = with_settled(vec![fig(kick), fig(smooth)]);
        let stems: Vec<&str> = all.iter().map(|f| f.file_stem.as_str()).collect();
        assert_eq!(
            stems,
            ["fig6_controls", "fig6_controls_settled", "fig6_controls"]
        );
    }
}
