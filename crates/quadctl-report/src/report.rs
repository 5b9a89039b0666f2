//! The claims table and the reproduction report (markdown and self-contained HTML).

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use quadctl_sim::analysis::Metrics;
use quadctl_sim::sweep::SweepPoint;

use crate::claims::{CLAIMS, Verdict};
use crate::{ReportError, io_err};

/// One preset's results as the report shows them.
pub struct PresetResult {
    /// The preset's name.
    pub name: String,
    /// The preset's description.
    pub description: String,
    /// The run's metrics.
    pub metrics: Metrics,
    /// The claims measured on the run.
    pub verdicts: Vec<Verdict>,
    /// `(title, path relative to the report, SVG text)`.
    pub figures: Vec<(String, String, String)>,
}

fn mark(v: &Verdict) -> &'static str {
    if v.holds { "holds" } else { "fails" }
}

/// The claims table as plain text for the terminal.
pub fn terminal_table(results: &[PresetResult]) -> String {
    let mut s = String::new();
    let w = 46;
    let _ = write!(s, "{:<30}", "claim (Section 5)");
    for r in results {
        let _ = write!(s, " | {:<w$}", r.name);
    }
    s.push('\n');
    s.push_str(&"-".repeat(30 + results.len() * (w + 3)));
    s.push('\n');
    for (i, c) in CLAIMS.iter().enumerate() {
        let _ = write!(s, "{:<30}", truncate(c.paper, 30));
        for r in results {
            let v = &r.verdicts[i];
            let cell = format!("{} {}", if v.holds { "OK  " } else { "FAIL" }, v.value);
            let _ = write!(s, " | {:<w$}", truncate(&cell, w));
        }
        s.push('\n');
    }
    for r in results {
        let _ = writeln!(
            s,
            "{}: {}, {} steps, integration {:.3} s",
            r.name,
            if r.metrics.completed {
                "completed"
            } else {
                "STOPPED"
            },
            r.metrics.steps,
            r.metrics.integrate_seconds
        );
        if let Some(f) = &r.metrics.failure {
            let _ = writeln!(s, "  stopped {f}");
        }
    }
    s
}

fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        s.chars().take(n - 1).collect::<String>() + "…"
    }
}

/// Escapes the cell separator of a markdown table.
fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// Splits a markdown table row on unescaped `|` and unescapes the cells.
fn split_row(l: &str) -> Vec<String> {
    let inner = l.trim().trim_start_matches('|');
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    let mut cells = vec![String::new()];
    let mut chars = inner.chars().peekable();
    while let Some(ch) = chars.next() {
        match ch {
            '\\' if chars.peek() == Some(&'|') => {
                chars.next();
                cells.last_mut().expect("non-empty").push('|');
            }
            '|' => cells.push(String::new()),
            _ => cells.last_mut().expect("non-empty").push(ch),
        }
    }
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

fn claims_markdown(results: &[PresetResult]) -> String {
    let mut s = String::from("| claim (paper) | measured as |");
    for r in results {
        let _ = write!(s, " `{}` |", r.name);
    }
    s.push_str("\n|---|---|");
    s.push_str(&"---|".repeat(results.len()));
    s.push('\n');
    for (i, c) in CLAIMS.iter().enumerate() {
        let _ = write!(s, "| {} | {} |", cell(c.paper), cell(c.measure));
        for r in results {
            let v = &r.verdicts[i];
            let _ = write!(s, " **{}**: {} |", mark(v), cell(&v.value));
        }
        s.push('\n');
    }
    s
}

fn whys_markdown(results: &[PresetResult]) -> String {
    let mut s = String::new();
    for r in results {
        let notes: Vec<_> = r
            .verdicts
            .iter()
            .zip(CLAIMS)
            .filter_map(|(v, c)| v.why.as_ref().map(|w| (c, v, w)))
            .collect();
        if notes.is_empty() {
            continue;
        }
        let _ = writeln!(s, "\n**`{}`**\n", r.name);
        for (c, v, w) in notes {
            let _ = writeln!(s, "- *{}* ({}): {w}", c.paper, mark(v));
        }
    }
    s
}

const INTRO: &str = "Reproduction of the simulation study (Section 5, Figs. 2–8) of Xian, Diao, Zhao & Zhang, \
*Nonlinear robust output feedback tracking control of a quadrotor UAV using quaternion representation*, \
in three variants (see `docs/paper-notes.md` for the errata R1–R17 and each preset's deviations). \
\"Low-passed\" (or \"equivalent\") means a zero-phase 2nd-order Butterworth at 5 Hz of the full-rate signal (its \
record-interval means, so the switching does not alias): the equivalent control, the only thing a figure of a \
discontinuous law can show. Its extrema leave out the filter's end effects (the first and last 2/f_c = 0.4 s) and \
use the raw signal before the law first switches, where it is smooth. The claims' reasons compare it with the \
reference's inverse dynamics τ*, u*. Raw values are the commands actually integrated.";

/// A section on what survives on a real vehicle (issue #3): the realistic preset and sweeps.
pub struct Realism {
    /// The realistic preset's results.
    pub result: PresetResult,
    /// `(title, markdown table, SVG path relative to the report, SVG text)`.
    pub sweeps: Vec<(String, String, String, String)>,
    /// A paragraph reading the results: what breaks first and why.
    pub reading: String,
}

/// One preset's block: description, run, settling, steady errors, chattering, actuators, figures.
fn preset_block(s: &mut String, r: &PresetResult) {
    let m = &r.metrics;
    let _ = write!(
        s,
        "\n## `{}`\n\n{}\n\n- run: {}; {} RK4 steps; integration {:.3} s\n- settling: e0 ≥ 0.999 {}; ‖e_v‖∞ < 1e-3 {}; |e_z| < 1 cm {}\n- window {:?} s: RMS ‖e_v‖ {:.2e}, RMS e_z {:.2e} m\n- chattering (window): TV of τ {:.0} N·m/s per axis (mean), TV of u {:.0} N/s; switching {:.0} Hz (attitude, mean), {:.0} Hz (altitude); power of τ above the low-pass cut-off {:.2e} (N·m)² (mean)\n- time with a negative rotor thrust: {:.2} s; saturated: {:.2} s; below ground: {:.2} s\n\n",
        r.name,
        r.description,
        m.failure
            .as_deref()
            .map_or("completed".to_string(), |f| format!("stopped {f}")),
        m.steps,
        m.integrate_seconds,
        t(m.t_settle_e0_0p999_s),
        t(m.t_settle_ev_inf_1em3_s),
        t(m.t_settle_ez_1cm_s),
        m.window_s,
        m.ev_norm_rms_window,
        m.ez_rms_window_m,
        m.tv_tau_per_s_window.iter().sum::<f64>() / 3.0,
        m.tv_u_per_s_window,
        m.switch_rate_hz_window[..3].iter().sum::<f64>() / 3.0,
        m.switch_rate_hz_window[3],
        m.tau_hf_power_window_nm2.iter().sum::<f64>() / 3.0,
        m.time_negative_thrust_s,
        m.time_saturated_s,
        m.time_below_ground_s,
    );
    for (k, why) in &m.not_computed {
        let _ = writeln!(s, "- *not computed*: `{k}` — {why}");
    }
    if !m.not_computed.is_empty() {
        s.push('\n');
    }
    for (title, rel, _) in &r.figures {
        let _ = writeln!(s, "![{title}]({rel})\n");
    }
}

/// The markdown report.
pub fn markdown(results: &[PresetResult], realism: Option<&Realism>, version: &str) -> String {
    let mut s = format!(
        "# quadctl reproduce — Xian et al., Section 5\n\nquadctl {version}.\n\n{INTRO}\n\n## Claims\n\n"
    );
    s.push_str(&claims_markdown(results));
    s.push_str("\n### Why a claim fails (or holds only in part)\n");
    s.push_str(&whys_markdown(results));
    for r in results {
        preset_block(&mut s, r);
    }
    if let Some(re) = realism {
        let _ = write!(
            s,
            "\n# Realism study: what survives on a real vehicle\n\n{}\n",
            re.reading
        );
        preset_block(&mut s, &re.result);
        for (title, table, rel, _) in &re.sweeps {
            let _ = write!(s, "\n### {title}\n\n{table}\n![{title}]({rel})\n");
        }
    }
    s
}

fn t(v: Option<f64>) -> String {
    v.map_or("never".into(), |x| format!("at {x:.2} s"))
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Minimal markdown-to-HTML for the report's own output: headings, tables, bullets, emphasis,
/// code spans and images (embedded as inline SVG).
pub fn html(results: &[PresetResult], realism: Option<&Realism>, version: &str) -> String {
    let md = markdown(results, realism, version);
    let mut svgs: Vec<(&str, &str)> = results
        .iter()
        .chain(realism.map(|r| &r.result))
        .flat_map(|r| {
            r.figures
                .iter()
                .map(|(_, rel, svg)| (rel.as_str(), svg.as_str()))
        })
        .collect();
    if let Some(re) = realism {
        svgs.extend(
            re.sweeps
                .iter()
                .map(|(_, _, rel, svg)| (rel.as_str(), svg.as_str())),
        );
    }
    md_to_html(&md, &svgs, "quadctl reproduce")
}

/// The report's markdown as a self-contained HTML page: headings, tables, bullets, emphasis, code
/// spans, and images replaced by the inline SVG whose relative path they name.
pub fn md_to_html(md: &str, svgs: &[(&str, &str)], title: &str) -> String {
    const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45}\
table{border-collapse:collapse;font-size:0.9em}td,th{border:1px solid #ccc;padding:4px 6px;vertical-align:top}\
th{background:#f4f4f4}code{background:#f4f4f4;padding:0 3px}.fig svg{max-width:100%;height:auto}\
strong.fails{color:#b00}strong.holds{color:#070}";
    let mut out = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>\n",
        esc(title)
    );
    let mut in_table = false;
    let mut in_list = false;
    for line in md.lines() {
        let l = line.trim_end();
        if l.starts_with('|') {
            if l.starts_with("|---") {
                continue;
            }
            let cells = split_row(l);
            if !in_table {
                out.push_str("<table><tr>");
                for c in &cells {
                    let _ = write!(out, "<th>{}</th>", inline(c));
                }
                out.push_str("</tr>\n");
                in_table = true;
            } else {
                out.push_str("<tr>");
                for c in &cells {
                    let _ = write!(out, "<td>{}</td>", inline(c));
                }
                out.push_str("</tr>\n");
            }
            continue;
        } else if in_table {
            out.push_str("</table>\n");
            in_table = false;
        }
        if let Some(item) = l.strip_prefix("- ") {
            if !in_list {
                out.push_str("<ul>\n");
                in_list = true;
            }
            let _ = writeln!(out, "<li>{}</li>", inline(item));
            continue;
        } else if in_list {
            out.push_str("</ul>\n");
            in_list = false;
        }
        if let Some(h) = l.strip_prefix("### ") {
            let _ = writeln!(out, "<h3>{}</h3>", inline(h));
        } else if let Some(h) = l.strip_prefix("## ") {
            let _ = writeln!(out, "<h2>{}</h2>", inline(h));
        } else if let Some(h) = l.strip_prefix("# ") {
            let _ = writeln!(out, "<h1>{}</h1>", inline(h));
        } else if let Some(rest) = l.strip_prefix("![") {
            let (title, rel) = rest
                .split_once("](")
                .map(|(a, b)| (a, b.trim_end_matches(')')))
                .unwrap_or((rest, ""));
            let svg = svgs
                .iter()
                .find(|(r, _)| *r == rel)
                .map(|(_, s)| *s)
                .unwrap_or("");
            let body = svg.find("<svg").map_or("", |i| &svg[i..]);
            let _ = writeln!(
                out,
                "<figure class=\"fig\">{body}<figcaption>{}</figcaption></figure>",
                esc(title)
            );
        } else if !l.is_empty() {
            let _ = writeln!(out, "<p>{}</p>", inline(l));
        }
    }
    if in_table {
        out.push_str("</table>\n");
    }
    if in_list {
        out.push_str("</ul>\n");
    }
    out.push_str("</body></html>\n");
    out
}

/// `**x**` → strong (classed by verdict), `*x*` → em, `` `x` `` → code.
fn inline(s: &str) -> String {
    let s = esc(s);
    let mut out = String::new();
    let mut rest = s.as_str();
    while let Some(i) = rest.find(['*', '`']) {
        out.push_str(&rest[..i]);
        let r = &rest[i..];
        let (open, tag) = if r.starts_with("**") {
            ("**", "strong")
        } else if r.starts_with('*') {
            ("*", "em")
        } else {
            ("`", "code")
        };
        let body = &r[open.len()..];
        match body.find(open) {
            Some(j) => {
                let inner = &body[..j];
                let class = if tag == "strong" {
                    format!(" class=\"{inner}\"")
                } else {
                    String::new()
                };
                let _ = write!(out, "<{tag}{class}>{inner}</{tag}>");
                rest = &body[j + open.len()..];
            }
            None => {
                out.push_str(open);
                rest = body;
            }
        }
    }
    out.push_str(rest);
    out
}

/// Writes `report.md` and `report.html` into `dir`.
pub fn write(
    dir: &Path,
    results: &[PresetResult],
    realism: Option<&Realism>,
    version: &str,
) -> Result<(), ReportError> {
    let md = dir.join("report.md");
    fs::write(&md, markdown(results, realism, version)).map_err(io_err(&md))?;
    let h = dir.join("report.html");
    fs::write(&h, html(results, realism, version)).map_err(io_err(&h))
}

/// The reading of the realism study, from a controller-rate sweep and two switching-element
/// sweeps (first point `sign`, the others boundary layers), with and without sensor noise.
pub fn realism_reading(
    realistic: &Metrics,
    rate: &[SweepPoint],
    switching: &[SweepPoint],
    noise_free: &[SweepPoint],
) -> String {
    let ev = |p: &SweepPoint| p.metrics.ev_norm_rms_window;
    let (rlo, rhi) = rate
        .iter()
        .map(ev)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let ticks_hz = realistic_rate_hz(switching);
    let mut s = String::from("**Reading.** ");
    if let (Some(sg), Some(best)) = (
        switching.first(),
        switching.iter().skip(1).min_by(|a, b| {
            a.metrics
                .time_saturated_s
                .total_cmp(&b.metrics.time_saturated_s)
        }),
    ) {
        let m = &sg.metrics;
        let _ = write!(
            s,
            "What breaks first is the paper's switching element meeting sensor noise. With `sgn` the noisy surface e_v + e_f changes sign up to {:.0} Hz on an axis (the table's value; {:.0} Hz averaged over the three) \
(the {ticks_hz:.0} Hz controller can switch at most {ticks_hz:.0} times a second), so τ jumps by ±2K1 at the tick rate and the rotors sit at their limits for {:.1} s of 20 s; \
the boundary layer `{}` cuts that to {:.1} s. With noise, the noise sets the accuracy floor either way (RMS ‖e_v‖ {:.1e} with `sgn`, {:.1e} with the boundary layer). ",
            m.switch_rate_hz_window[..3]
                .iter()
                .copied()
                .fold(f64::NAN, f64::max),
            m.switch_rate_hz_window[..3].iter().sum::<f64>() / 3.0,
            m.time_saturated_s,
            best.value,
            best.metrics.time_saturated_s,
            ev(sg),
            ev(best),
        );
    }
    if let (Some(sg), Some(wide), Some(best)) = (
        noise_free.first(),
        noise_free.last(),
        noise_free
            .iter()
            .skip(1)
            .min_by(|a, b| ev(a).total_cmp(&ev(b))),
    ) {
        let _ = write!(
            s,
            "Without noise, φ trades chattering for accuracy: RMS ‖e_v‖ is {:.1e} with `sgn` (which still chatters through the 500 Hz ZOH and the lagging rotors, saturated {:.1} s), \
{:.1e} with `{}` and {:.1e} with `{}` — a wide boundary layer turns the robust term into a finite gain K1/φ, and the paper's asymptotic tracking into ultimate boundedness. ",
            ev(sg),
            sg.metrics.time_saturated_s,
            ev(best),
            best.value,
            ev(wide),
            wide.value
        );
    }
    let _ = write!(
        s,
        "Next is altitude noise: the filter (70) and law (79) pass e_z to u_eq through gains of order (k2z + 1)² = 256 N/m, so 2 cm of noise becomes thrust noise with power {:.0} N² above the low-pass cut-off, \
which with the attitude noise accounts for much of the {:.1} s of rotor saturation in the realistic preset. The controller rate matters least: from 100 Hz to 10 kHz RMS ‖e_v‖ stays between {rlo:.1e} and {rhi:.1e}, \
because once the law is smooth the ZOH error is small next to the noise. A 20 ms motor lag and one tick (2 ms) of latency cost little at these gains \
(`quadctl sweep xian2015-realistic --param actuators.motor_time_constant_s=0,0.02,0.05,0.1` shows where lag starts to: the saturated time doubles by 50 ms).",
        realistic.u_hf_power_window_n2, realistic.time_saturated_s
    );
    s
}

/// The realistic preset's number of possible sign changes per second (its tick rate).
fn realistic_rate_hz(points: &[SweepPoint]) -> f64 {
    points.first().map_or(f64::NAN, |p| {
        p.scenario.controller.timing.rate_hz().unwrap_or(0.0)
    })
}
