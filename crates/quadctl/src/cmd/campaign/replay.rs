//! `quadctl campaign replay`: one run of a campaign again, in full.

use super::*;

/// `quadctl campaign replay`: run `index` drawn exactly as the campaign drew it, written like
/// `quadctl run`.
pub(crate) fn replay(dir: &Path, index: u64, out: &Path, with_figures: bool) -> Result<ExitCode> {
    use quadctl_sim::campaign;
    let (cfg, base) = stored_campaign(dir)?;
    if index >= cfg.runs {
        bail!(
            "--run {index} is out of range: campaign `{}` in `{}` has runs 0 … {}",
            cfg.name,
            dir.display(),
            cfg.runs - 1
        );
    }
    // Campaigns store the resolved base (base.toml); a preset base can be resolved again.
    let base = match base {
        Some(b) => b,
        None if presets::text(&cfg.base).is_some() => {
            cfg.base_text(|p| Err(quadctl_sim::ConfigError::UnknownPreset(p.into())))?
        }
        None => bail!(
            "`{}` has no base.toml and its base `{}` is not a preset: cannot draw its runs",
            dir.display(),
            cfg.base
        ),
    };
    let (_, sc) = campaign::scenario_of(&cfg, &base, index)
        .with_context(|| format!("campaign `{}` in `{}`", cfg.name, dir.display()))?;
    let sim = match sc.build() {
        Ok(sim) => sim,
        Err(e) => {
            let Some(guard) = campaign::initial_guard(&e) else {
                return Err(e).with_context(|| format!("run {index} of campaign `{}`", cfg.name));
            };
            let od = crate::outdir::OutDir::begin(out, "campaign replay", &[dir])?;
            output::write_resolved(&od.path().join("resolved.toml"), &sc, VERSION)?;
            od.commit()?;
            eprintln!(
                "error: run {index} of campaign `{}` was rejected before t = 0 (outcome `{guard}`): {e}; its configuration is in {}",
                cfg.name,
                out.join("resolved.toml").display()
            );
            return Ok(ExitCode::from(2));
        }
    };
    // A campaign run in f32 is replayed by the f64 runner (the one that writes `quadctl run`'s
    // outputs): say so rather than let the numbers differ silently.
    let engine = super::read_own(&dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["engine"].as_str().map(str::to_owned))
        .unwrap_or_default();
    if engine.ends_with("-f32") {
        eprintln!(
            "note: campaign `{}` ran in f32 ({engine} engine); this replay runs in f64, so its metrics can differ from runs.csv in the last digits",
            cfg.name
        );
    }
    let start = Instant::now();
    let od = crate::outdir::OutDir::begin(out, "campaign replay", &[dir])?;
    let r = crate::ui::with_step_bar(quadctl_sim::progress::nominal_steps(&sc), &sc.name, || {
        execute_built(&sc, &sim, od.path(), with_figures, "")
    })?;
    od.commit()?;
    crate::say!(
        "run {index} of campaign `{}`: outcome `{}`",
        cfg.name,
        campaign::classify(&cfg.outcome, &r.metrics).name()
    );
    finish_run(&sc.name, &r.metrics, start, out)
}
