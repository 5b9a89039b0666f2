//! The paper's figures from a run's time series (Figs. 2–8: attitude error, altitude, attitude,
//! angular velocity, controls, rotor thrusts, NN output; and the horizontal drift), and their
//! settled views.

use super::*;

pub(super) fn line(ts: &TimeSeries, col: &str, label: &str, i: usize, light: bool) -> Line {
    Line {
        label: label.to_string(),
        y: ts.get(col).to_vec(),
        color: if light { LIGHT[i % 4] } else { COLORS[i % 4] },
        width: if light { 1 } else { 2 },
    }
}

pub(super) fn scaled(ts: &TimeSeries, col: &str, label: &str, i: usize, k: f64) -> Line {
    Line {
        label: label.to_string(),
        y: ts.get(col).iter().map(|v| v * k).collect(),
        color: COLORS[i % 4],
        width: 2,
    }
}

/// A panel of `lines` under `ylabel`.
pub(super) fn panel(ylabel: &str, lines: Vec<Line>) -> Panel {
    Panel {
        ylabel: ylabel.into(),
        lines,
    }
}

/// The column `col` as a line of its own name, in colour `i`.
pub(super) fn own(ts: &TimeSeries, col: &str, i: usize) -> Line {
    line(ts, col, col, i, false)
}

/// The raw column `col` (light) and its `_lp` column, in colour `i`.
pub(super) fn raw_lp(ts: &TimeSeries, col: &str, label: &str, unit: &str, i: usize) -> Panel {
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
