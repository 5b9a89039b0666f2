//! `quadctl campaign merge`: shard outputs joined into one campaign output.

use super::*;

/// `quadctl campaign merge`: shard outputs joined into one campaign output.
pub(crate) fn merge(dirs: &[PathBuf], out: &Path, allow_missing: bool) -> Result<ExitCode> {
    use quadctl_sim::campaign::CampaignConfig;
    let start = Instant::now();
    if let Some(d) = dirs.iter().find(|d| same_dir(d, out)) {
        bail!(
            "--out `{}` is one of the shards to merge (`{}`): merging into it would overwrite it; choose another --out",
            out.display(),
            d.display()
        );
    }
    // The same shard twice (`sh1 sh1`, or two spellings of it) is a slip, not a duplicate run.
    for (i, d) in dirs.iter().enumerate() {
        if let Some(e) = dirs[..i].iter().find(|e| same_dir(e, d)) {
            bail!(
                "shard `{}` is given twice (as `{}` and `{}`): list each shard once",
                d.display(),
                e.display(),
                d.display()
            );
        }
    }
    let mut cfg: Option<CampaignConfig> = None;
    let mut base: Option<Option<String>> = None;
    let mut parts = Vec::new();
    let mut checks = Vec::new();
    let mut wall = 0.0;
    let mut engines: Vec<String> = Vec::new();
    let mut unflown = Vec::new();
    for d in dirs {
        let (c, b) = stored_campaign(d)?;
        if let Some(prev) = &cfg
            && *prev != c
        {
            bail!(
                "`{}` belongs to another campaign than `{}`",
                d.display(),
                dirs[0].display()
            );
        }
        if base.as_ref().is_some_and(|p| *p != b) {
            bail!(
                "`{}` has another base scenario (base.toml) than `{}`",
                d.display(),
                dirs[0].display()
            );
        }
        cfg = Some(c);
        base = Some(b);
        // A shard's summary is written last: without it the shard did not finish writing.
        let sp = d.join("summary.json");
        let text = super::read_own(&sp).with_context(|| {
            format!(
                "`{}` has no summary.json: not a finished shard (still running, or killed before it wrote its outputs; `quadctl campaign --resume {}` finishes it)",
                d.display(),
                d.display()
            )
        })?;
        let s: serde_json::Value = serde_json::from_str(&text)
            .with_context(|| format!("`{}` is not a campaign summary", sp.display()))?;
        let (table, got) = campaign_outputs::Table::read_csv_checked(&d.join("runs.csv"))?;
        // A shard stopped before its first run says so; its runs.csv is the bare header.
        unflown.push(table.is_empty() && s.get("runs_done").and_then(|v| v.as_u64()) == Some(0));
        parts.push(table);
        let want = s.get("runs_csv_fnv1a64").and_then(|v| v.as_str());
        checks.push(want.filter(|w| *w != got).map(String::from));
        wall += s
            .get("wall_seconds")
            .and_then(|v| v.as_f64())
            .unwrap_or(0.0);
        engines.push(
            s.get("engine")
                .and_then(|v| v.as_str())
                .unwrap_or("")
                .to_string(),
        );
    }
    // f32 and f64 rows are not one campaign (a resume refuses to mix them too); the engines of
    // one precision give the same bits. A summary without a known engine is f64's (an older
    // quadctl ran only f64 campaigns).
    let f32_of = |e: &str| Engine::from_name(e).is_some_and(|e| e.is_f32());
    if let Some(i) = (1..dirs.len()).find(|&i| f32_of(&engines[i]) != f32_of(&engines[0])) {
        bail!(
            "`{}` was run with the {} engine and `{}` with the {} engine: merging them would mix rows of two precisions (run the shards in one --precision)",
            dirs[0].display(),
            engines[0],
            dirs[i].display(),
            engines[i]
        );
    }
    let cfg = cfg.expect("at least one dir");
    // Shards of one campaign have the same columns: a difference is a damaged (cut, edited) or
    // foreign runs.csv; name the file and the first column that differs.
    // A shard stopped before its first run has no columns: it holds nothing to compare, and
    // its runs are missing (named below, or left out with --allow-missing).
    let reference = unflown.iter().position(|u| !u).unwrap_or(0);
    for ((d, p), _) in dirs.iter().zip(&parts).zip(&unflown).filter(|(_, u)| !**u) {
        let (a, b) = (&parts[reference].names, &p.names);
        if a != b {
            let first = a
                .iter()
                .zip(b)
                .position(|(x, y)| x != y)
                .unwrap_or(a.len().min(b.len()));
            let col = |v: &[String]| {
                v.get(first)
                    .map_or("(none)".to_string(), |c| format!("`{c}`"))
            };
            bail!(
                "`{}` has {} metric columns where `{}` has {}; the first that differs is column {} ({} against {}): a damaged (cut or edited) runs.csv, or a shard of another campaign or quadctl version — run that shard again",
                d.join("runs.csv").display(),
                b.len(),
                dirs[reference].join("runs.csv").display(),
                a.len(),
                first + 4,
                col(b),
                col(a)
            );
        }
    }
    // Then the bytes against the check each shard's summary holds (a summary of an older
    // quadctl has none): `checks` holds the ones that do not match.
    for ((d, p), bad) in dirs.iter().zip(&parts).zip(&checks) {
        if bad.is_some() {
            return Err(damaged_runs_csv(d, p));
        }
    }
    let parts: Vec<_> = match unflown.iter().any(|u| !u) {
        true => parts
            .into_iter()
            .zip(&unflown)
            .filter(|(_, u)| !**u)
            .map(|(p, _)| p)
            .collect(),
        false => parts,
    };
    let table = campaign_outputs::Table::merge(parts).map_err(anyhow::Error::msg)?;
    let missing = campaign_outputs::missing_ranges(&table, 0..cfg.runs);
    if !missing.is_empty() && !allow_missing {
        bail!(
            "the shards do not cover campaign `{}` ({} runs): runs {} are missing ({} of {}); merge the missing shards too, or pass --allow-missing to merge what is there",
            cfg.name,
            cfg.runs,
            ranges_text(&missing),
            cfg.runs - table.len() as u64,
            cfg.runs
        );
    }
    let inputs: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
    // A campaign's run log is what `--resume` continues: a merge (which writes none) over it
    // would lose the runs logged there.
    if out.join(super::runlog::LOG).is_file() && !crate::ui::ui().force {
        bail!(
            "--out `{}` holds a campaign's run log ({}), which merging there would delete (a merge writes none): choose another --out, or pass --force",
            out.display(),
            out.join(super::runlog::LOG).display()
        );
    }
    let od = crate::outdir::OutDir::begin(out, "campaign merge", &inputs)?;
    write_campaign_files(od.path(), &cfg, base.flatten().as_deref())?;
    let mut summary = campaign_outputs::summarise_planned(&table, &cfg, 0..cfg.runs, false, wall);
    // The shards' engine (of one precision, checked above; several when they differ).
    let mut names: Vec<String> = Vec::new();
    for e in engines {
        if !names.contains(&e) {
            names.push(e);
        }
    }
    summary.engine = names.join(", ");
    campaign_outputs::write(od.path(), &table, &summary)?;
    od.commit()?;
    list_written(out);
    if crate::ui::ui().json {
        crate::ui::print_json_file(&out.join("summary.json"))?;
    }
    crate::say!(
        "merged {} shards: {} of {} runs{}, success {}; {} started ({} rejected before t = 0), of those tracked {}; statistics over {}; {:.3} s; outputs in {}",
        dirs.len(),
        table.len(),
        cfg.runs,
        if missing.is_empty() {
            String::new()
        } else {
            format!(" (incomplete: runs {} missing)", ranges_text(&missing))
        },
        campaign_outputs::rate_text(summary.success_rate, summary.success_ci95),
        summary.runs_started,
        summary.runs_rejected,
        campaign_outputs::rate_text(summary.success_rate_started, summary.success_ci95_started),
        summary.statistics_label(),
        start.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The error of a shard whose `runs.csv` does not match the check its `summary.json` holds: it
/// names the file and, where the shard's run log still has the runs, the first row that differs
/// from it.
fn damaged_runs_csv(d: &Path, table: &campaign_outputs::Table) -> anyhow::Error {
    let path = d.join("runs.csv");
    let row = campaign_outputs::Table::read_run_log(&d.join(super::runlog::LOG))
        .ok()
        .map(|l| l.table.sorted_unique())
        .and_then(|log| {
            (0..table.len().max(log.len()))
                .find(|&i| {
                    i >= table.len() || i >= log.len() || table.row_bytes(i) != log.row_bytes(i)
                })
                .map(|i| (i, log.len()))
        })
        .map_or(String::new(), |(i, n)| match table.run.get(i) {
            Some(r) if i < n => {
                format!("; row {} (run {r}) differs from the shard's run log", i + 1)
            }
            _ => format!(
                "; it has {} rows where the shard's run log has {n}",
                table.len()
            ),
        });
    anyhow::anyhow!(
        "`{}` does not match the check in `{}` (changed or damaged after the shard wrote it){row}; write it again from the run log with `quadctl campaign --resume {}`, then merge",
        path.display(),
        d.join("summary.json").display(),
        d.display()
    )
}
