//! `quadctl campaign`: a seeded Monte-Carlo campaign, `campaign merge` of shards and `campaign
//! replay` of one run.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use quadctl_report::campaign as report_campaign;
use quadctl_report::output::{self};
use quadctl_sim::presets;

use crate::common::*;

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub(crate) struct CampaignArgs {
    #[command(subcommand)]
    action: Option<CampaignAction>,
    /// Campaign file, or preset (`robustness-paper`, `roa-attitude`).
    campaign: Option<String>,
    /// Output directory (created).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Run only shard k of N (a contiguous slice of run indices), e.g. `--shard 3/10`.
    #[arg(long, value_name = "k/N")]
    shard: Option<String>,
    /// Override the number of runs.
    #[arg(long)]
    runs: Option<u64>,
    /// Execution engine. `batch` advances up to 4 runs in lock step (SIMD lanes) where they fit
    /// (the sampled-data paper loop, with any sensor and actuator models) and the rest one by one;
    /// `scalar` runs each alone. The results are the same bits.
    #[arg(long, value_enum, default_value_t = EngineArg::Batch)]
    engine: EngineArg,
    /// Arithmetic of the loop. `f32` runs the plant, the law and its state in `f32` (the
    /// precision a flight computer runs the law in; the reference, disturbances, sensor noise and
    /// the mixer are evaluated in f64 and rounded): `batch` then advances 8 runs per SIMD batch,
    /// `scalar` runs each alone (the same bits). `campaign replay` of such a run is in f64. It takes only the lock-step paper loop (sampled); `summary.json`
    /// records `batch-f32`/`scalar-f32`.
    #[arg(long, value_enum, default_value_t = PrecisionArg::F64)]
    precision: PrecisionArg,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub(crate) enum PrecisionArg {
    F64,
    F32,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub(crate) enum EngineArg {
    Batch,
    Scalar,
}

/// The engine of `--engine` and `--precision`.
fn engine(e: EngineArg, p: PrecisionArg) -> quadctl_sim::analysis::Engine {
    use quadctl_sim::analysis::Engine;
    match (e, p) {
        (EngineArg::Batch, PrecisionArg::F64) => Engine::Batch,
        (EngineArg::Scalar, PrecisionArg::F64) => Engine::Scalar,
        (EngineArg::Batch, PrecisionArg::F32) => Engine::BatchF32,
        (EngineArg::Scalar, PrecisionArg::F32) => Engine::ScalarF32,
    }
}

#[derive(Subcommand)]
pub(crate) enum CampaignAction {
    /// Join shard outputs into one campaign output.
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
    /// Run one run of a campaign again, in full (the outputs of `quadctl run`).
    Replay {
        /// A campaign (or shard, or merged) output directory.
        dir: PathBuf,
        /// The run index (column `run` of runs.csv).
        #[arg(long = "run", value_name = "I")]
        run: u64,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        /// Skip the figures.
        #[arg(long)]
        no_figures: bool,
    },
}

pub(crate) static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The campaign configuration and base scenario stored in a campaign output directory.
pub(crate) fn stored_campaign(
    d: &Path,
) -> Result<(quadctl_sim::campaign::CampaignConfig, Option<String>)> {
    let p = d.join("campaign.toml");
    let text = std::fs::read_to_string(&p).with_context(|| {
        format!(
            "`{}` is not a campaign output (no campaign.toml)",
            d.display()
        )
    })?;
    let c = quadctl_sim::campaign::CampaignConfig::from_toml(&text)
        .with_context(|| format!("in {}", p.display()))?;
    Ok((c, std::fs::read_to_string(d.join("base.toml")).ok()))
}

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
            std::fs::create_dir_all(out)
                .with_context(|| format!("cannot create output directory `{}`", out.display()))?;
            output::write_resolved(&out.join("resolved.toml"), &sc, VERSION)?;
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
    let engine = std::fs::read_to_string(dir.join("summary.json"))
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
    let r = execute_built(&sc, &sim, out, with_figures, "")?;
    println!(
        "run {index} of campaign `{}`: outcome `{}`",
        cfg.name,
        campaign::classify(&cfg.outcome, &r.metrics).name()
    );
    finish_run(&sc.name, &r.metrics, start, out)
}

/// A campaign file or preset, `--runs` applied, and its resolved base scenario text.
pub(crate) fn load_campaign(
    spec: &str,
    runs: Option<u64>,
) -> Result<(quadctl_sim::campaign::CampaignConfig, String)> {
    use quadctl_sim::campaign::CampaignConfig;
    let text = match presets::campaign_text(spec) {
        Some(t) => t.to_string(),
        None => std::fs::read_to_string(spec)
            .with_context(|| format!("cannot read campaign file `{spec}`"))?,
    };
    let mut cfg =
        CampaignConfig::from_toml(&text).with_context(|| format!("in campaign `{spec}`"))?;
    if let Some(r) = runs {
        cfg.runs = r;
        cfg.validate()?;
    }
    let dir = Path::new(&spec)
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let base_text = cfg.base_text(|p| {
        let path = if Path::new(p).is_absolute() {
            PathBuf::from(p)
        } else {
            dir.join(p)
        };
        std::fs::read_to_string(&path).map_err(|e| {
            quadctl_sim::ConfigError::Parse(format!(
                "cannot read base scenario `{}`: {e}",
                path.display()
            ))
        })
    })?;
    Ok((cfg, base_text))
}

/// Creates a campaign output directory with its `campaign.toml` and, when known, the resolved
/// base scenario `base.toml` (what `campaign replay` needs besides campaign.toml).
fn write_campaign_files(
    out: &Path,
    cfg: &quadctl_sim::campaign::CampaignConfig,
    base: Option<&str>,
) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create `{}`", out.display()))?;
    std::fs::write(out.join("campaign.toml"), toml_text(cfg))
        .with_context(|| format!("cannot write into `{}`", out.display()))?;
    if let Some(b) = base {
        std::fs::write(out.join("base.toml"), b)
            .with_context(|| format!("cannot write into `{}`", out.display()))?;
    }
    Ok(())
}

/// `quadctl campaign merge`: shard outputs joined into one campaign output.
pub(crate) fn merge(dirs: &[PathBuf], out: &Path) -> Result<ExitCode> {
    use quadctl_sim::campaign::CampaignConfig;
    let start = Instant::now();
    let mut cfg: Option<CampaignConfig> = None;
    let mut base: Option<Option<String>> = None;
    let mut parts = Vec::new();
    let mut wall = 0.0;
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
        parts.push(report_campaign::Table::read_csv(&d.join("runs.csv"))?);
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(d.join("summary.json")).unwrap_or_default(),
        )
        .unwrap_or_default();
        wall += s
            .get("wall_seconds")
            .and_then(|v| v.as_f64())
            .unwrap_or(0.0);
    }
    let cfg = cfg.expect("at least one dir");
    let table = report_campaign::Table::merge(parts).map_err(anyhow::Error::msg)?;
    write_campaign_files(out, &cfg, base.flatten().as_deref())?;
    let summary = report_campaign::summarise(
        &table,
        &cfg,
        cfg.runs,
        (table.len() as u64) < cfg.runs,
        wall,
    );
    report_campaign::write(out, &table, &summary)?;
    println!(
        "merged {} shards: {} of {} runs, success {:.1} % [{:.1}, {:.1}]; {} started ({} rejected before t = 0), of those tracked {:.1} % [{:.1}, {:.1}]; {:.3} s; outputs in {}",
        dirs.len(),
        table.len(),
        cfg.runs,
        100.0 * summary.success_rate,
        100.0 * summary.success_ci95[0],
        100.0 * summary.success_ci95[1],
        summary.runs_started,
        summary.runs_rejected,
        100.0 * summary.success_rate_started,
        100.0 * summary.success_ci95_started[0],
        100.0 * summary.success_ci95_started[1],
        start.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

pub(crate) fn campaign_cmd(a: CampaignArgs) -> Result<ExitCode> {
    match a.action {
        Some(CampaignAction::Replay {
            dir,
            run,
            out,
            no_figures,
        }) => replay(&dir, run, &out, !no_figures),
        Some(CampaignAction::Merge { dirs, out }) => merge(&dirs, &out),
        None => run_campaign(a),
    }
}

/// A progress bar of `planned` runs on a terminal, none otherwise.
fn progress_bar(planned: u64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(planned);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {msg}, ETA {eta}")
                .expect("template"),
        );
        b
    })
}

/// `quadctl campaign CAMPAIGN`: the runs of the campaign (or of one shard) and their outputs.
fn run_campaign(a: CampaignArgs) -> Result<ExitCode> {
    use quadctl_sim::campaign;
    let spec = a.campaign.ok_or_else(|| anyhow::anyhow!("name a campaign file or preset (robustness-paper, roa-attitude), or use `campaign merge`"))?;
    let out = a
        .out
        .ok_or_else(|| anyhow::anyhow!("--out DIR is required"))?;
    let (cfg, base_text) = load_campaign(&spec, a.runs)?;
    let range = match &a.shard {
        Some(s) => campaign::shard(s, cfg.runs)?,
        None => 0..cfg.runs,
    };
    let planned = range.end - range.start;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let _ = ctrlc::set_handler(|| STOP.store(true, std::sync::atomic::Ordering::Relaxed));
    let bar = progress_bar(planned);
    let progress = |done: u64, failed: u64| {
        if let Some(b) = &bar {
            b.set_position(done);
            b.set_message(format!("{failed} not tracked"));
        }
    };
    let start = Instant::now();
    let rows = pool.install(|| {
        campaign::run_with(
            &cfg,
            &base_text,
            range.clone(),
            &campaign::Hooks {
                stop: &STOP,
                progress: &progress,
            },
            engine(a.engine, a.precision),
        )
    })?;
    let wall = start.elapsed().as_secs_f64();
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let interrupted = (rows.len() as u64) < planned;
    write_campaign_files(&out, &cfg, Some(&base_text))?;
    let table = report_campaign::Table::from_rows(&rows);
    let mut summary = report_campaign::summarise(&table, &cfg, planned, interrupted, wall);
    summary.engine = engine(a.engine, a.precision).name().into();
    report_campaign::write(&out, &table, &summary)?;
    println!(
        "{}: {} runs{} ({}) on {} threads in {:.2} s — {}; {:.3e} drone-steps/s ({} engine); outputs in {}",
        cfg.name,
        rows.len(),
        if interrupted { " (interrupted)" } else { "" },
        a.shard.as_deref().map_or("all".to_string(), |s| format!(
            "shard {s}, runs {}..{}",
            range.start, range.end
        )),
        pool.current_num_threads(),
        wall,
        summary.rates_line(),
        summary.drone_steps_per_second,
        summary.engine,
        out.display()
    );
    Ok(if interrupted {
        ExitCode::from(130)
    } else {
        ExitCode::SUCCESS
    })
}
