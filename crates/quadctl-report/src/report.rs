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
    // Fits TERMINAL_WIDTH columns: a cell too long for its column wraps onto more lines (at
    // spaces; a longer word is split), nothing is cut.
    let n = results.len().max(1);
    let first = 24;
    let w = ((TERMINAL_WIDTH - first) / n).saturating_sub(3).max(12);
    let mut s = String::new();
    let row = |s: &mut String, lead: &str, cells: Vec<String>| {
        let lead = wrap(lead, first);
        let cells: Vec<Vec<String>> = cells.iter().map(|c| wrap(c, w)).collect();
        let h = cells
            .iter()
            .map(Vec::len)
            .chain([lead.len()])
            .max()
            .unwrap_or(1);
        for k in 0..h {
            let mut line = pad(lead.get(k).map_or("", String::as_str), first);
            for c in &cells {
                line.push_str(" | ");
                line.push_str(&pad(c.get(k).map_or("", String::as_str), w));
            }
            s.push_str(line.trim_end());
            s.push('\n');
        }
    };
    row(
        &mut s,
        "claim (Section 5)",
        results.iter().map(|r| r.name.clone()).collect(),
    );
    s.push_str(&"-".repeat(first + results.len() * (w + 3)));
    s.push('\n');
    for (i, c) in CLAIMS.iter().enumerate() {
        row(
            &mut s,
            c.paper,
            results
                .iter()
                .map(|r| {
                    let v = &r.verdicts[i];
                    format!("{} {}", if v.holds { "OK  " } else { "FAIL" }, v.value)
                })
                .collect(),
        );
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

/// The width [`terminal_table`] fits (columns).
pub const TERMINAL_WIDTH: usize = 100;

/// The columns `s` takes on a terminal: its characters less the combining marks (`n̂` is one
/// column). The table's text is Latin, Greek and mathematical symbols: no wide characters.
fn width(s: &str) -> usize {
    s.chars()
        .filter(|c| !matches!(*c as u32, 0x300..=0x36F | 0x1AB0..=0x1AFF | 0x20D0..=0x20FF))
        .count()
}

/// `s` left-aligned in `w` columns.
fn pad(s: &str, w: usize) -> String {
    format!("{s}{}", " ".repeat(w.saturating_sub(width(s))))
}

/// `s` in lines of at most `w` columns ([`width`]), broken at spaces (a longer word is split,
/// never between a character and its combining marks).
fn wrap(s: &str, w: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    for word in s.split(' ').filter(|x| !x.is_empty()) {
        let mut word = word.to_string();
        loop {
            let used = width(&cur);
            let room = if used == 0 {
                w
            } else {
                w.saturating_sub(used + 1)
            };
            if width(&word) <= room {
                if used > 0 {
                    cur.push(' ');
                }
                cur.push_str(&word);
                break;
            }
            if used > 0 {
                lines.push(std::mem::take(&mut cur));
                continue;
            }
            // The longest prefix of `w` columns, with the combining marks of its last character.
            let (mut cut, mut cols) = (0, 0);
            for (i, c) in word.char_indices() {
                if width(c.encode_utf8(&mut [0; 4])) == 1 {
                    if cols == w {
                        break;
                    }
                    cols += 1;
                }
                cut = i + c.len_utf8();
            }
            cur.push_str(&word[..cut]);
            word = word[cut..].to_string();
            lines.push(std::mem::take(&mut cur));
            if word.is_empty() {
                break;
            }
        }
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

/// Escapes the cell separator of a markdown table.
fn cell(s: &str) -> String {
    s.replace('|', "\\|")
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

/// A section on what survives on a real vehicle: the realistic preset and sweeps.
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
        "\n## `{}`\n\n{}\n\n- run: {}; {} RK4 steps; integration {:.3} s\n- settling: |e0| ≥ 0.999 {}; ‖e_v‖∞ < 1e-3 {}; |e_z| < 1 cm {}\n- window {:?} s: RMS ‖e_v‖ {:.2e}, RMS e_z {:.2e} m\n- chattering (window): TV of τ {:.0} N·m/s per axis (mean), TV of u {:.0} N/s; switching {:.0} Hz (attitude, mean), {:.0} Hz (altitude); power of τ above the low-pass cut-off {:.2e} (N·m)² (mean)\n- time with a negative rotor thrust: {:.2} s; saturated: {:.2} s; below ground: {:.2} s\n\n",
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
    markdown_with(results, realism, version, &[])
}

/// [`markdown`] of runs flown with the overrides `set` (`KEY=VALUE`, as `reproduce --set`
/// applies them to every preset and the realism study), which its head lists.
pub fn markdown_with(
    results: &[PresetResult],
    realism: Option<&Realism>,
    version: &str,
    set: &[String],
) -> String {
    let overrides = if set.is_empty() {
        String::new()
    } else {
        format!(
            "**Flown with overrides** (`--set`, applied to every preset and the realism study): {}. The presets' descriptions below are of the presets as shipped; every number and verdict is of the runs as flown.\n\n",
            set.iter()
                .map(|a| format!("`{}`", a.replace('`', "'")))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let mut s = format!(
        "# quadctl reproduce — Xian et al., Section 5\n\nquadctl {version}.\n\n{overrides}{INTRO}\n\n## Claims\n\n"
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
    html_with(results, realism, version, &[])
}

/// [`html`] of runs flown with the overrides `set` ([`markdown_with`]).
pub fn html_with(
    results: &[PresetResult],
    realism: Option<&Realism>,
    version: &str,
    set: &[String],
) -> String {
    let md = markdown_with(results, realism, version, set);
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

/// The report's markdown as a self-contained HTML page (CommonMark with tables, by
/// pulldown-cmark): each image replaced by the inline SVG whose relative path it names (its
/// title is in the figure: not repeated below it), wide tables scrolling inside the page, and the
/// verdicts **holds** / **fails** coloured.
pub fn md_to_html(md: &str, svgs: &[(&str, &str)], title: &str) -> String {
    use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd};
    const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45}\
.wide{overflow-x:auto;max-width:100%}table{border-collapse:collapse;font-size:0.9em}\
td,th{border:1px solid #ccc;padding:4px 6px;vertical-align:top}\
th{background:#f4f4f4;position:sticky;top:0}code{background:#f4f4f4;padding:0 3px}.fig svg{max-width:100%;height:auto}\
strong.fails{color:#b00}strong.holds{color:#070}";
    let mut events = Vec::new();
    let mut image: Option<(String, String)> = None;
    let mut strong: Option<Vec<Event>> = None;
    for ev in Parser::new_ext(md, Options::ENABLE_TABLES) {
        if let Some((_, alt)) = &mut image {
            match ev {
                Event::End(TagEnd::Image) => {
                    let (rel, alt) = image.take().expect("in an image");
                    let svg = svgs
                        .iter()
                        .find(|(r, _)| *r == rel)
                        .map(|(_, s)| *s)
                        .and_then(|s| s.find("<svg").map(|i| &s[i..]));
                    let html = match svg {
                        Some(body) => format!(
                            "<figure class=\"fig\" aria-label=\"{}\">{body}</figure>",
                            esc(&alt).replace('"', "&quot;")
                        ),
                        None => format!(
                            "<figure class=\"fig\"><figcaption>{} (figure not written: <code>{}</code>)</figcaption></figure>",
                            esc(&alt),
                            esc(&rel)
                        ),
                    };
                    events.push(Event::Html(html.into()));
                }
                Event::Text(t) | Event::Code(t) => alt.push_str(&t),
                _ => {}
            }
            continue;
        }
        if let Some(inner) = &mut strong {
            if let Event::End(TagEnd::Strong) = ev {
                let inner = strong.take().expect("in a strong");
                let text: String = inner
                    .iter()
                    .filter_map(|e| match e {
                        Event::Text(t) => Some(t.as_ref()),
                        _ => None,
                    })
                    .collect();
                let class = match text.as_str() {
                    "fails" | "holds" => format!(" class=\"{text}\""),
                    _ => String::new(),
                };
                events.push(Event::Html(format!("<strong{class}>").into()));
                events.extend(inner);
                events.push(Event::Html("</strong>".into()));
            } else {
                inner.push(ev);
            }
            continue;
        }
        match ev {
            Event::Start(Tag::Image { dest_url, .. }) => {
                image = Some((dest_url.to_string(), String::new()));
            }
            Event::Start(Tag::Strong) => strong = Some(Vec::new()),
            Event::Start(Tag::Table(a)) => {
                events.push(Event::Html("<div class=\"wide\">".into()));
                events.push(Event::Start(Tag::Table(a)));
            }
            Event::End(TagEnd::Table) => {
                events.push(Event::End(TagEnd::Table));
                events.push(Event::Html("</div>".into()));
            }
            ev => events.push(ev),
        }
    }
    let mut body = String::new();
    pulldown_cmark::html::push_html(&mut body, events.into_iter());
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width\"><title>{}</title><style>{STYLE}</style></head><body>\n{body}</body></html>\n",
        esc(title)
    )
}

/// Writes `report.md` and `report.html` into `dir`.
pub fn write(
    dir: &Path,
    results: &[PresetResult],
    realism: Option<&Realism>,
    version: &str,
) -> Result<(), ReportError> {
    write_with(dir, results, realism, version, &[])
}

/// [`write()`] of runs flown with the overrides `set` ([`markdown_with`]).
pub fn write_with(
    dir: &Path,
    results: &[PresetResult],
    realism: Option<&Realism>,
    version: &str,
    set: &[String],
) -> Result<(), ReportError> {
    let md = dir.join("report.md");
    fs::write(&md, markdown_with(results, realism, version, set)).map_err(io_err(&md))?;
    let h = dir.join("report.html");
    fs::write(&h, html_with(results, realism, version, set)).map_err(io_err(&h))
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

#[cfg(test)]
mod tests {
    use super::md_to_html;

    #[test]
    fn wrapped_cells_keep_every_word() {
        for (text, w) in [
            ("FAIL 1.23e-2 at 0.50 s (needs < 1 s)", 12),
            ("a-very-long-token-without-spaces-at-all", 10),
            (
                "max |n\u{302}_i| < 0.5 n\u{302}n\u{302}n\u{302}n\u{302}n\u{302}n\u{302}",
                4,
            ),
            ("", 5),
        ] {
            let lines = super::wrap(text, w);
            assert!(lines.iter().all(|l| super::width(l) <= w), "{lines:?}");
            assert_eq!(lines.concat().replace(' ', ""), text.replace(' ', ""));
        }
    }

    #[test]
    fn markdown_renders_as_commonmark() {
        let md = "# T\n\n| a | **`name`** |\n|---|---|\n| x | **fails** |\n\n**holds** and *e* `c` a < b\n\n![Fig. 2](figures/f.svg)\n\n![Missing](figures/none.svg)\n";
        let svg = "<?xml version=\"1.0\"?><svg width=\"10\"><text>Fig. 2 title</text></svg>";
        let h = md_to_html(md, &[("figures/f.svg", svg)], "t");
        // `**`name`**`: code inside strong, no literal backticks, no class from the text.
        assert!(h.contains("<strong><code>name</code></strong>"), "{h}");
        assert!(!h.contains('`'), "{h}");
        assert!(h.contains("<strong class=\"fails\">fails</strong>"), "{h}");
        assert!(h.contains("<strong class=\"holds\">holds</strong>"), "{h}");
        assert!(h.contains("<em>e</em>") && h.contains("<code>c</code>") && h.contains("a &lt; b"));
        // Tables scroll inside the page.
        assert!(h.contains("<div class=\"wide\"><table>"), "{h}");
        assert!(
            h.contains("</table>\n</div>") || h.contains("</table></div>"),
            "{h}"
        );
        // The figure inline, its title once (in the SVG), no XML prolog.
        assert!(
            h.contains("<figure class=\"fig\" aria-label=\"Fig. 2\"><svg"),
            "{h}"
        );
        assert_eq!(h.matches("Fig. 2 title").count(), 1);
        assert!(!h.contains("<?xml"));
        assert!(
            h.contains("figure not written: <code>figures/none.svg</code>"),
            "{h}"
        );
    }
}
