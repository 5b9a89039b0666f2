//! The campaign's report text: the summary as Markdown.

use super::*;

/// The report lines on the runs that started and those rejected before t = 0.
pub(super) fn started_lines(s: &Summary) -> String {
    let rejected: Vec<String> = s
        .outcomes_rejected
        .iter()
        .map(|(k, v)| format!("`{k}` {v}"))
        .collect();
    // Rates over no run are NaN (null in summary.json): said, not printed as "NaN %".
    if s.runs_started + s.runs_rejected == 0 {
        return "- started: no run\n".into();
    }
    let flew = if s.runs_started == 0 {
        "- no run flew: there is no success rate among them\n".to_string()
    } else {
        format!(
            "- among the {} runs that flew: success rate **{:.1} %** (Wilson 95 % interval {:.1} … {:.1} %)\n",
            s.runs_started,
            100.0 * s.success_rate_started,
            100.0 * s.success_ci95_started[0],
            100.0 * s.success_ci95_started[1],
        )
    };
    format!(
        "- started: {} of {} — **{:.1} %** could start (95 % {:.1} … {:.1} %); rejected before t = 0 (initial state outside the law's domain): {}{}\n{flew}",
        s.runs_started,
        s.runs_started + s.runs_rejected,
        100.0 * s.start_rate,
        100.0 * s.start_ci95[0],
        100.0 * s.start_ci95[1],
        s.runs_rejected,
        if rejected.is_empty() {
            String::new()
        } else {
            format!(" ({})", rejected.join(", "))
        },
    )
}

/// A rate in bold with its Wilson interval, or "n/a (no runs)" for a rate over no run (NaN).
fn rate_md(rate: f64, ci: [f64; 2]) -> String {
    if rate.is_nan() {
        return "n/a (no runs)".into();
    }
    format!(
        "**{:.1} %** (Wilson 95 % interval {:.1} … {:.1} %)",
        100.0 * rate,
        100.0 * ci[0],
        100.0 * ci[1]
    )
}

/// The head of campaign.md: the counts and rates, the outcomes and the quantiles of the metrics.
pub(super) fn summary_md(s: &Summary) -> String {
    let mut md = format!("# Campaign `{}`\n\n", s.campaign);
    let _ = writeln!(
        md,
        "- runs: {} of {} planned{}{}\n- tracked: {} — success rate {} over {}\n{}- throughput: {:.3e} drone-steps in {:.2} s = **{:.3e} drone-steps/s**{}\n",
        s.runs_done,
        s.runs_planned,
        if s.interrupted {
            " (**interrupted**: the finished runs are kept)"
        } else if !s.missing_runs.is_empty() {
            " (**incomplete**: runs missing)"
        } else {
            ""
        },
        if s.runs_invalid_draw > 0 {
            format!(
                "; {} invalid draws (outcome `invalid_draw`, counted apart, in no rate)",
                s.runs_invalid_draw
            )
        } else {
            String::new()
        },
        s.tracked,
        rate_md(s.success_rate, s.success_ci95),
        s.statistics_label(),
        started_lines(s),
        s.drone_steps,
        s.wall_seconds,
        s.drone_steps_per_second,
        if s.engine.is_empty() {
            String::new()
        } else {
            format!(" ({} engine)", s.engine)
        }
    );
    md.push_str("| outcome | runs | of which rejected before t = 0 |\n|---|---|---|\n");
    for (k, v) in &s.outcomes {
        let r = s.outcomes_rejected.get(k).copied().unwrap_or(0);
        let _ = writeln!(md, "| `{k}` | {v} | {r} |");
    }
    md.push_str("\n| metric | p5 | p25 | p50 | p75 | p95 | runs | left out |\n|---|---|---|---|---|---|---|---|\n");
    for (k, q) in &s.quantiles {
        let [used, out] = s.quantile_runs.get(k).copied().unwrap_or_default();
        let name = match s.quantile_reduction.get(k) {
            Some(r) => format!("`{}` ({r})", k.replace('|', "\\|")),
            None => format!("`{}`", k.replace('|', "\\|")),
        };
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} | {} | {used} | {out} |",
            crate::readable(q[0]),
            crate::readable(q[1]),
            crate::readable(q[2]),
            crate::readable(q[3]),
            crate::readable(q[4])
        );
    }
    md
}
