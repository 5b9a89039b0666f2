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

mod axis;
mod paper;

pub(crate) use axis::*;
pub use paper::*;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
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
    let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    fig.paint(BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area())
        .map_err(|message| ReportError::Plot {
            path: png.clone(),
            message,
        })?;
    write_png(&png, size, &rgb)?;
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

/// Writes the 8-bit RGB pixels `rgb` of `size` to `path` as a PNG (fast compression, adaptive
/// filter: what plotters' own encoder wrote).
fn write_png(path: &Path, size: (u32, u32), rgb: &[u8]) -> Result<(), ReportError> {
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(&mut bytes, size.0, size.1);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    enc.set_filter(png::FilterType::Sub);
    enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let encoded = enc.write_header().and_then(|mut w| {
        w.write_image_data(rgb)?;
        w.finish()
    });
    encoded.map_err(|e| ReportError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    std::fs::write(path, bytes).map_err(crate::io_err(path))
}

/// Writes `<dir>/<stem>.png` and `<dir>/<stem>.svg`; returns the SVG text.
pub fn write(fig: &Figure, dir: &Path) -> Result<String, ReportError> {
    let h = 220 * fig.panels.len() as u32 + 60;
    write_png_svg(dir, &fig.file_stem, (1000, h), fig)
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
