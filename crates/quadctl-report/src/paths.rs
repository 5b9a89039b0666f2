//! Figures of a position trajectory: the path seen from above (x–y) and from the side (x–z)
//! with its reference, a 3-D view, and the position error against time. `compare` overlays
//! several runs' paths on one reference.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use quadctl_sim::record::TimeSeries;

use crate::ReportError;
use crate::figures::{Axis, Figure, Line, Paint, Panel, write_png_svg};

/// One path: `x`, `y`, `z` (m), one value per recorded sample.
#[derive(Clone, Debug)]
pub struct PathRun {
    /// Legend text.
    pub label: String,
    /// x (m).
    pub x: Vec<f64>,
    /// y (m).
    pub y: Vec<f64>,
    /// z (m).
    pub z: Vec<f64>,
}

/// The paths of one or more runs around one reference.
#[derive(Clone, Debug)]
pub struct PathFigure {
    /// File name stem (`<stem>_views`, `<stem>_3d`).
    pub file_stem: String,
    /// Title.
    pub title: String,
    /// The reference path.
    pub reference: PathRun,
    /// The flown paths.
    pub runs: Vec<PathRun>,
}

const RUN_COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];
const REF_COLOR: RGBColor = RGBColor(120, 120, 120);

/// Whether the series flies a position trajectory (its `x_d` is recorded and finite).
pub fn has_trajectory(ts: &TimeSeries) -> bool {
    ts.col("x_d")
        .and_then(|c| c.first())
        .is_some_and(|v| v.is_finite())
}

impl PathRun {
    /// The flown path of a series.
    pub fn flown(ts: &TimeSeries, label: &str) -> Self {
        Self {
            label: label.to_string(),
            x: ts.get("x").to_vec(),
            y: ts.get("y").to_vec(),
            z: ts.get("z").to_vec(),
        }
    }

    /// The reference path of a series (`x_d`, `y_d`, `z_d`).
    pub fn reference(ts: &TimeSeries) -> Self {
        Self {
            label: "reference".to_string(),
            x: ts.get("x_d").to_vec(),
            y: ts.get("y_d").to_vec(),
            z: ts.get("z_d").to_vec(),
        }
    }

    fn pts(&self, a: &[f64], b: &[f64]) -> Vec<(f64, f64)> {
        // At most ~2000 points a curve: the figure's resolution.
        let step = (a.len() / 2000).max(1);
        let mut p: Vec<(f64, f64)> = (0..a.len())
            .step_by(step)
            .filter(|&i| a[i].is_finite() && b[i].is_finite())
            .map(|i| (a[i], b[i]))
            .collect();
        if let (Some(&x), Some(&y)) = (a.last(), b.last())
            && x.is_finite()
            && y.is_finite()
        {
            p.push((x, y));
        }
        p
    }
}

/// The path figure of one run, if it flies a position trajectory.
pub fn path_figure(ts: &TimeSeries, scenario: &str) -> Option<PathFigure> {
    has_trajectory(ts).then(|| PathFigure {
        file_stem: "path".to_string(),
        title: format!("Path and reference — {scenario}"),
        reference: PathRun::reference(ts),
        runs: vec![PathRun::flown(ts, "flown")],
    })
}

/// The position error against time (`‖p_d − p‖` and its components), if the run flies a
/// position trajectory.
pub fn error_figure(ts: &TimeSeries, scenario: &str) -> Option<Figure> {
    if !has_trajectory(ts) {
        return None;
    }
    let comp = |d: &str, c: &str| -> Vec<f64> {
        ts.get(d)
            .iter()
            .zip(ts.get(c))
            .map(|(a, b)| a - b)
            .collect()
    };
    let (ex, ey, ez) = (comp("x_d", "x"), comp("y_d", "y"), comp("z_d", "z"));
    let norm: Vec<f64> = (0..ex.len())
        .map(|i| (ex[i] * ex[i] + ey[i] * ey[i] + ez[i] * ez[i]).sqrt())
        .collect();
    let line = |label: &str, y: Vec<f64>, i: usize| Line {
        label: label.to_string(),
        y,
        color: RUN_COLORS[i],
        width: 2,
    };
    Some(Figure {
        file_stem: "position_error".to_string(),
        title: format!("Position error p_d − p — {scenario}"),
        t: ts.get("t").to_vec(),
        panels: vec![
            Panel {
                ylabel: "‖p_d − p‖ (m)".into(),
                lines: vec![line("‖p_d − p‖", norm, 0)],
            },
            Panel {
                ylabel: "error (m)".into(),
                lines: vec![line("e_x", ex, 0), line("e_y", ey, 1), line("e_z", ez, 2)],
            },
        ],
    })
}

/// Bounds of every finite value of `vs`, padded by 5 % (at least 0.1 m).
fn bounds<'a>(vs: impl Iterator<Item = &'a Vec<f64>>) -> (f64, f64) {
    let (lo, hi) = vs
        .flat_map(|v| v.iter())
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = (0.05 * (hi - lo)).max(0.1);
    (lo - pad, hi + pad)
}

/// The views from above and from the side.
struct Views<'a>(&'a PathFigure);
/// The 3-D view.
struct ThreeD<'a>(&'a PathFigure);

impl PathFigure {
    fn all(&self) -> impl Iterator<Item = &PathRun> {
        std::iter::once(&self.reference).chain(&self.runs)
    }

    /// Writes `<stem>_views.{png,svg}` (top x–y and side x–z views) and `<stem>_3d.{png,svg}`;
    /// returns the two SVG texts.
    pub fn write(&self, dir: &Path) -> Result<[String; 2], ReportError> {
        let views = write_png_svg(
            dir,
            &format!("{}_views", self.file_stem),
            (1200, 560),
            &Views(self),
        )?;
        let three = write_png_svg(
            dir,
            &format!("{}_3d", self.file_stem),
            (900, 700),
            &ThreeD(self),
        )?;
        Ok([views, three])
    }
}

/// Which two coordinates of a path a view draws.
type Pick = dyn for<'a> Fn(&'a PathRun) -> (&'a Vec<f64>, &'a Vec<f64>);

fn view<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: &PathFigure,
    (an, bn): (&str, &str),
    pick: &Pick,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (a0, a1) = bounds(f.all().map(|r| pick(r).0));
    let (b0, b1) = bounds(f.all().map(|r| pick(r).1));
    let (xa, ya) = (Axis::new(a0, a1, 6), Axis::new(b0, b1, 6));
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(xa.coord(), ya.coord())
        .map_err(e)?;
    let xfmt = |v: &f64| xa.label(*v);
    let yfmt = |v: &f64| ya.label(*v);
    chart
        .configure_mesh()
        .x_desc(format!("{an} (m)"))
        .y_desc(format!("{bn} (m)"))
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .label_style(("sans-serif", 14))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()
        .map_err(e)?;
    let (ra, rb) = pick(&f.reference);
    chart
        .draw_series(LineSeries::new(
            f.reference.pts(ra, rb),
            ShapeStyle::from(&REF_COLOR).stroke_width(4),
        ))
        .map_err(e)?
        .label("reference")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], REF_COLOR.stroke_width(4)));
    for (i, r) in f.runs.iter().enumerate() {
        let c = RUN_COLORS[i % RUN_COLORS.len()];
        let (a, b) = pick(r);
        chart
            .draw_series(LineSeries::new(
                r.pts(a, b),
                ShapeStyle::from(&c).stroke_width(1),
            ))
            .map_err(e)?
            .label(r.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    Ok(())
}

impl Paint for Views<'_> {
    fn paint<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(&self.0.title, ("sans-serif", 20)).map_err(e)?;
        let (top, side) = root.split_horizontally(root.dim_in_pixel().0 / 2);
        let top = top
            .titled("from above (x–y)", ("sans-serif", 15))
            .map_err(e)?;
        let side = side
            .titled("from the side (x–z)", ("sans-serif", 15))
            .map_err(e)?;
        view(&top, self.0, ("x", "y"), &|r| (&r.x, &r.y))?;
        view(&side, self.0, ("x", "z"), &|r| (&r.x, &r.z))?;
        root.present().map_err(e)
    }
}

impl Paint for ThreeD<'_> {
    fn paint<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let f = self.0;
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(&format!("{} (3-D)", f.title), ("sans-serif", 20))
            .map_err(e)?;
        let (x0, x1) = bounds(f.all().map(|r| &r.x));
        let (y0, y1) = bounds(f.all().map(|r| &r.y));
        let (z0, z1) = bounds(f.all().map(|r| &r.z));
        let mut chart = ChartBuilder::on(&root)
            .margin(20)
            .build_cartesian_3d(x0..x1, z0..z1, y0..y1)
            .map_err(e)?;
        chart.with_projection(|mut p| {
            p.pitch = 0.45;
            p.yaw = 0.7;
            p.scale = 0.85;
            p.into_matrix()
        });
        chart
            .configure_axes()
            .label_style(("sans-serif", 13))
            .light_grid_style(RGBColor(230, 230, 230))
            .max_light_lines(3)
            .draw()
            .map_err(e)?;
        // Plotters' 3-D axes are (x, y-up, z): the path's (x, z, y).
        let pts = |r: &PathRun| -> Vec<(f64, f64, f64)> {
            let step = (r.x.len() / 2000).max(1);
            (0..r.x.len())
                .step_by(step)
                .filter(|&i| r.x[i].is_finite() && r.y[i].is_finite() && r.z[i].is_finite())
                .map(|i| (r.x[i], r.z[i], r.y[i]))
                .collect()
        };
        chart
            .draw_series(LineSeries::new(
                pts(&f.reference),
                ShapeStyle::from(&REF_COLOR).stroke_width(3),
            ))
            .map_err(e)?
            .label("reference")
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], REF_COLOR.stroke_width(3))
            });
        for (i, r) in f.runs.iter().enumerate() {
            let c = RUN_COLORS[i % RUN_COLORS.len()];
            chart
                .draw_series(LineSeries::new(
                    pts(r),
                    ShapeStyle::from(&c).stroke_width(1),
                ))
                .map_err(e)?
                .label(r.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(e)?;
        root.present().map_err(e)
    }
}
