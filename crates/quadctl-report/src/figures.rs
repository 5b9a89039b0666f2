//! Figures in the spirit of the paper's Figs. 2–8, as PNG and SVG.
//!
//! Long chattering signals are reduced to a min/max envelope per horizontal pixel bucket before
//! drawing, so the band of a switching control stays visible and files stay small.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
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
    pub label: String,
    pub y: Vec<f64>,
    pub color: RGBColor,
    pub width: u32,
}

/// One panel (stacked vertically in a figure).
pub struct Panel {
    pub ylabel: String,
    pub lines: Vec<Line>,
}

/// A figure: a title, a common time axis and panels.
pub struct Figure {
    pub file_stem: &'static str,
    pub title: String,
    pub t: Vec<f64>,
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

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = root
        .titled(&fig.title, ("sans-serif", 22))
        .map_err(|e| e.to_string())?;
    let areas = root.split_evenly((fig.panels.len(), 1));
    let (t0, t1) = (
        fig.t.first().copied().unwrap_or(0.0),
        fig.t.last().copied().unwrap_or(1.0).max(1e-9),
    );
    for (k, (area, panel)) in areas.iter().zip(&fig.panels).enumerate() {
        let curves: Vec<Vec<(f64, f64)>> = panel
            .lines
            .iter()
            .map(|l| envelope(&fig.t, &l.y, 1200))
            .collect();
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
        let last = k + 1 == fig.panels.len();
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(if last { 36 } else { 18 })
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
            .map_err(|e| e.to_string())?;
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(panel.ylabel.as_str())
            .label_style(("sans-serif", 13))
            .light_line_style(RGBColor(235, 235, 235));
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
                        vec![(x, y), (x + 16, y)],
                        ShapeStyle::from(&color).stroke_width(2),
                    )
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| e.to_string())?;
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
    write_png_svg(dir, fig.file_stem, (1000, h), fig)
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

/// The seven figures of a run (Figs. 2–8 of the paper), built from its time series.
pub fn paper_figures(ts: &TimeSeries, scenario: &str) -> Vec<Figure> {
    let t = ts.get("t").to_vec();
    let deg = 180.0 / std::f64::consts::PI;
    let fig = |file_stem, title: &str, panels| Figure {
        file_stem,
        title: format!("{title} — {scenario}"),
        t: t.clone(),
        panels,
    };
    let raw_lp = |col: &str, label: &str, unit: &str, i: usize| Panel {
        ylabel: format!("{label} ({unit})"),
        lines: vec![
            line(ts, col, &format!("{label} raw"), i, true),
            line(
                ts,
                &format!("{col}_lp"),
                &format!("{label} low-pass 5 Hz"),
                i,
                false,
            ),
        ],
    };
    let mut figs = vec![
        fig(
            "fig2_attitude_error",
            "Fig. 2: attitude tracking error e_q",
            vec![
                Panel {
                    ylabel: "e0".into(),
                    lines: vec![line(ts, "e0", "e0", 0, false)],
                },
                Panel {
                    ylabel: "e_v".into(),
                    lines: (1..=3)
                        .map(|i| line(ts, &format!("ev{i}"), &format!("ev{i}"), i, false))
                        .collect(),
                },
            ],
        ),
        fig(
            "fig3_altitude",
            "Fig. 3: altitude z_d, z and error e_z",
            vec![
                Panel {
                    ylabel: "z (m)".into(),
                    lines: vec![
                        line(ts, "z_d", "z_d", 1, false),
                        line(ts, "z", "z", 0, false),
                    ],
                },
                Panel {
                    ylabel: "e_z (m)".into(),
                    lines: vec![line(ts, "e_z", "e_z = z_d − z", 0, false)],
                },
            ],
        ),
        fig(
            "fig4_attitude",
            "Fig. 4: attitude q",
            vec![
                Panel {
                    ylabel: "q0".into(),
                    lines: vec![
                        line(ts, "q0", "q0", 0, false),
                        line(ts, "qd0", "qd0", 1, false),
                    ],
                },
                Panel {
                    ylabel: "q_v".into(),
                    lines: (1..=3)
                        .map(|i| line(ts, &format!("q{i}"), &format!("q{i}"), i, false))
                        .collect(),
                },
            ],
        ),
        fig(
            "fig5_angular_velocity",
            "Fig. 5: angular velocity ω",
            vec![Panel {
                ylabel: "ω (deg/s)".into(),
                lines: (1..=3)
                    .map(|i| scaled(ts, &format!("w{i}"), &format!("ω{i}"), i - 1, deg))
                    .collect(),
            }],
        ),
        fig(
            "fig6_controls",
            "Fig. 6: control inputs τ and u (raw and low-passed)",
            vec![
                raw_lp("tau1", "τ1", "N·m", 0),
                raw_lp("tau2", "τ2", "N·m", 1),
                raw_lp("tau3", "τ3", "N·m", 2),
                raw_lp("u", "u", "N", 3),
            ],
        ),
        fig(
            "fig7_rotor_thrusts",
            "Fig. 7: rotor thrusts f_i (raw and low-passed)",
            (1..=4)
                .map(|i| raw_lp(&format!("f{i}"), &format!("f{i}"), "N", i - 1))
                .collect(),
        ),
        fig(
            "fig8_nn_output",
            "Fig. 8: NN output n̂",
            vec![Panel {
                ylabel: "n̂".into(),
                lines: (1..=3)
                    .map(|i| line(ts, &format!("nhat{i}"), &format!("n̂{i}"), i - 1, false))
                    .collect(),
            }],
        ),
    ];
    // The 6-DOF plant: the lateral drift the paper's attitude + altitude scope leaves uncontrolled.
    let moved = |c: &str| ts.get(c).iter().any(|v| *v != ts.get(c)[0]);
    if moved("x") || moved("y") {
        figs.push(fig(
            "fig9_horizontal_drift",
            "Horizontal drift x, y (6-DOF plant; not controlled by the paper's law)",
            vec![Panel {
                ylabel: "position (m)".into(),
                lines: vec![line(ts, "x", "x", 0, false), line(ts, "y", "y", 1, false)],
            }],
        ));
    }
    figs
}
