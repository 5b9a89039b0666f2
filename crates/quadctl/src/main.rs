//! `quadctl`: a thin command line over quadctl-sim (physics) and quadctl-report (files).
//!
//! Exit codes: 0 success; 1 bad input or an output that cannot be written; 2 a run that a guard
//! stopped early (its data up to the failure is written; `reproduce`, `compare` and `sweep` write
//! all their outputs first, then list each stopped run and why on stderr).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use quadctl_report::campaign as report_campaign;
use quadctl_report::claims;
use quadctl_report::compare as report_compare;
use quadctl_report::figures;
use quadctl_report::output::{self, Summary};
use quadctl_report::report::{self, PresetResult};
use quadctl_report::sweep as report_sweep;
use quadctl_sim::analysis;
use quadctl_sim::compare;
use quadctl_sim::config::Scenario;
use quadctl_sim::presets;
use quadctl_sim::sweep;

const VERSION: &str = env!("CARGO_PKG_VERSION");

#[derive(Parser)]
#[command(
    name = "quadctl",
    version,
    about = "Robust output-feedback quadrotor control: run, reproduce and report (Xian et al.)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
struct CampaignArgs {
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
    /// (the sampled-data paper loop, ideal sensors and actuators) and the rest one by one;
    /// `scalar` runs each alone. The results are the same bits.
    #[arg(long, value_enum, default_value_t = EngineArg::Batch)]
    engine: EngineArg,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum EngineArg {
    Batch,
    Scalar,
}

impl From<EngineArg> for quadctl_sim::analysis::Engine {
    fn from(e: EngineArg) -> Self {
        match e {
            EngineArg::Batch => Self::Batch,
            EngineArg::Scalar => Self::Scalar,
        }
    }
}

#[derive(Subcommand)]
enum CampaignAction {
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

/// The help of `compare --controllers`, from the law registry.
fn controllers_help() -> String {
    format!(
        "Controllers, comma separated (default: all of {})",
        compare::controllers().join(", ")
    )
}

/// The campaign configuration and base scenario stored in a campaign output directory.
fn stored_campaign(d: &Path) -> Result<(quadctl_sim::campaign::CampaignConfig, Option<String>)> {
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
fn replay(dir: &Path, index: u64, out: &Path, with_figures: bool) -> Result<ExitCode> {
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
    if let Err(e) = sc.build() {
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
    let start = Instant::now();
    let r = execute(&sc, out, with_figures, "")?;
    println!(
        "run {index} of campaign `{}`: outcome `{}`",
        cfg.name,
        campaign::classify(&cfg.outcome, &r.metrics).name()
    );
    finish_run(&sc.name, &r.metrics, start, out)
}

/// Says which metrics could not be computed (null in `summary.json`) and why.
fn warn_not_computed(name: &str, m: &quadctl_sim::analysis::Metrics) {
    let mut by_reason: std::collections::BTreeMap<&str, Vec<&str>> = Default::default();
    for (k, why) in &m.not_computed {
        by_reason.entry(why.as_str()).or_default().push(k.as_str());
    }
    for (why, keys) in by_reason {
        eprintln!("warning: {name}: not computed ({why}): {}", keys.join(", "));
    }
}

/// The terminal line of `quadctl run` (and replay); exit 2 when a guard stopped the run.
fn finish_run(
    name: &str,
    m: &quadctl_sim::analysis::Metrics,
    start: Instant,
    out: &Path,
) -> Result<ExitCode> {
    println!(
        "{}: {} RK4 steps integrated in {:.3} s ({:.0} ns/step); total {:.3} s; outputs in {}",
        name,
        m.steps,
        m.integrate_seconds,
        1e9 * m.integrate_seconds / m.steps.max(1) as f64,
        start.elapsed().as_secs_f64(),
        out.display()
    );
    warn_not_computed(name, m);
    if let Some(f) = &m.failure {
        eprintln!(
            "error: run stopped {f}; data up to the failure written to {}",
            out.display()
        );
        return Ok(ExitCode::from(2));
    }
    Ok(ExitCode::SUCCESS)
}

static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// A campaign file or preset, `--runs` applied, and its resolved base scenario text.
fn load_campaign(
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

/// `quadctl campaign merge`: shard outputs joined into one campaign output.
fn merge(dirs: &[PathBuf], out: &Path) -> Result<ExitCode> {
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
    std::fs::create_dir_all(out).with_context(|| format!("cannot create `{}`", out.display()))?;
    std::fs::write(out.join("campaign.toml"), toml_text(&cfg))
        .with_context(|| format!("cannot write into `{}`", out.display()))?;
    if let Some(Some(b)) = &base {
        // What `campaign replay` needs besides campaign.toml.
        std::fs::write(out.join("base.toml"), b)
            .with_context(|| format!("cannot write into `{}`", out.display()))?;
    }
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

fn campaign_cmd(a: CampaignArgs) -> Result<ExitCode> {
    use quadctl_sim::campaign;
    use std::io::IsTerminal;
    if let Some(CampaignAction::Replay {
        dir,
        run,
        out,
        no_figures,
    }) = a.action
    {
        return replay(&dir, run, &out, !no_figures);
    }
    if let Some(CampaignAction::Merge { dirs, out }) = a.action {
        return merge(&dirs, &out);
    }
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
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(planned);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {msg}, ETA {eta}")
                .expect("template"),
        );
        b
    });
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
            a.engine.into(),
        )
    })?;
    let wall = start.elapsed().as_secs_f64();
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let interrupted = (rows.len() as u64) < planned;
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create `{}`", out.display()))?;
    std::fs::write(out.join("campaign.toml"), toml_text(&cfg))
        .with_context(|| format!("cannot write into `{}`", out.display()))?;
    std::fs::write(out.join("base.toml"), &base_text)
        .with_context(|| format!("cannot write into `{}`", out.display()))?;
    let table = report_campaign::Table::from_rows(&rows);
    let mut summary = report_campaign::summarise(&table, &cfg, planned, interrupted, wall);
    summary.engine = quadctl_sim::analysis::Engine::from(a.engine).name().into();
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

/// The exit of a command that ran several scenarios, once all its outputs are written: 0, or 2
/// when a guard stopped any run, with each stopped run and its reason on stderr.
fn guard_exit(stopped: &[(String, String)]) -> ExitCode {
    if stopped.is_empty() {
        return ExitCode::SUCCESS;
    }
    eprintln!(
        "error: {} run{} stopped early by a guard (data up to each failure written):",
        stopped.len(),
        if stopped.len() == 1 { "" } else { "s" }
    );
    for (who, why) in stopped {
        eprintln!("  {who}: stopped {why}");
    }
    ExitCode::from(2)
}

/// `(label, failure)` of a run that a guard stopped.
fn stopped_run(label: impl Into<String>, m: &analysis::Metrics) -> Option<(String, String)> {
    m.failure.as_ref().map(|f| (label.into(), f.clone()))
}

fn toml_text<T: serde::Serialize>(v: &T) -> String {
    toml::to_string(v).expect("config serialises")
}

/// Scenario suites of `quadctl compare`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Suite {
    Standard,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run one scenario (a preset name or a TOML file) and write its outputs.
    Run {
        /// Preset name (see `quadctl presets`) or path to a scenario TOML file.
        scenario: String,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        /// Override a key, e.g. `--set controller.k1z_n=28` (repeatable; values are TOML).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Skip the figures.
        #[arg(long)]
        no_figures: bool,
    },
    /// Run the three variants of the paper's Section 5 and write the claims report.
    Reproduce {
        /// Output directory (created): DIR/PRESET/, DIR/report.md, DIR/report.html.
        #[arg(long)]
        out: PathBuf,
        /// Override a key in every preset (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Skip the figures.
        #[arg(long)]
        no_figures: bool,
    },
    /// Run one scenario at several values of any config key and tabulate/plot chosen metrics.
    Sweep {
        /// Preset name or scenario TOML file.
        scenario: String,
        /// The swept key and its values, e.g. `controller.rate_hz=100,250,500,1000,10000`.
        #[arg(long, value_name = "KEY=V1,V2,…")]
        param: String,
        /// Output directory (created): sweep.md, sweep.csv, sweep.json, sweep.png/svg.
        #[arg(long)]
        out: PathBuf,
        /// Override a key at every point (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Metrics to tabulate (summary.json keys; `key[i]` for one element), comma separated.
        #[arg(long, value_delimiter = ',')]
        metrics: Vec<String>,
    },
    /// Fly several controllers on identical conditions (or a scenario suite) and compare them.
    Compare {
        /// Preset name or scenario TOML file (the base of the suite). Default `xian2015`.
        #[arg(default_value = "xian2015")]
        scenario: String,
        #[arg(long, value_delimiter = ',', help = controllers_help())]
        controllers: Vec<String>,
        /// Run a scenario suite instead of the scenario alone: `standard` (paper, 150° initial
        /// attitude error, 2× disturbance, ±30 % mass and inertia).
        #[arg(long, value_enum)]
        suite: Option<Suite>,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        /// Override a key in every run (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Skip the overlay figures.
        #[arg(long)]
        no_figures: bool,
        /// Also write every run's `timeseries.csv` (≈ 28 MB each at 1 kHz).
        #[arg(long)]
        timeseries: bool,
    },
    /// Evaluate the paper's sufficient gain conditions (82) and (46) along the reference. Exits 3
    /// when a condition is violated (0 when all hold, 1 on bad input).
    Check {
        /// Preset name or scenario TOML file (flying the paper's controller).
        scenario: String,
        /// Override a key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Seeded Monte-Carlo campaign (a campaign file or preset), `campaign merge` of shards, or
    /// `campaign replay` of one run.
    Campaign(CampaignArgs),
    /// List the embedded presets.
    Presets,
    /// Print a scenario or campaign preset as TOML.
    Show {
        /// Preset name.
        preset: String,
    },
}

/// The TOML text of a preset name or a scenario file.
fn scenario_text(spec: &str) -> Result<String> {
    if let Some(t) = presets::text(spec) {
        Ok(t.to_string())
    } else if spec.ends_with(".toml") || Path::new(spec).exists() {
        std::fs::read_to_string(spec).with_context(|| format!("cannot read scenario file `{spec}`"))
    } else {
        let names: Vec<&str> = presets::PRESETS.iter().map(|(n, _)| *n).collect();
        bail!(
            "`{spec}` is neither a preset ({}) nor a scenario file",
            names.join(", ")
        );
    }
}

/// Loads a scenario from a preset name or a file path.
fn load(spec: &str, set: &[String]) -> Result<Scenario> {
    let text = scenario_text(spec)?;
    let sc =
        Scenario::from_toml_with(&text, set).with_context(|| format!("in scenario `{spec}`"))?;
    sc.validate()?;
    Ok(sc)
}

/// Issue #3's realism study: the realistic preset, a controller-rate sweep and a
/// switching-element sweep of it, with a reading.
fn realism_study(
    out: &Path,
    set: &[String],
    with_figures: bool,
) -> Result<(report::Realism, Vec<(String, String)>)> {
    use rayon::prelude::*;
    let name = presets::REALISTIC;
    let sc = load(name, set)?;
    let text = scenario_text(name)?;
    let metrics: Vec<String> = report_sweep::DEFAULT_METRICS
        .iter()
        .map(|s| s.to_string())
        .collect();
    let switching = "{kind=\"sign\"},{kind=\"tanh\",phi=0.001},{kind=\"tanh\",phi=0.01},{kind=\"tanh\",phi=0.03}";
    let noise_free = [
        "sensors.attitude_noise_deg=0".to_string(),
        "sensors.altitude_noise_m=0".to_string(),
    ];
    // (directory, title, swept key, values, extra overrides)
    let specs: [(&str, &str, &str, &str, &[String]); 3] = [
        (
            "sweep-rate",
            "Controller rate (realistic preset)",
            "controller.rate_hz",
            "100,250,500,1000,10000",
            &[],
        ),
        (
            "sweep-switching",
            "Attitude switching element (realistic preset)",
            "controller.attitude_switch",
            switching,
            &[],
        ),
        (
            "sweep-switching-noise-free",
            "Attitude switching element, sensor noise off",
            "controller.attitude_switch",
            switching,
            &noise_free,
        ),
    ];
    let (result, swept) = rayon::join(
        || execute(&sc, &out.join(name), with_figures, &format!("{name}/")),
        || {
            specs
                .par_iter()
                .map(|(dir, title, key, values, extra)| {
                    let (_, vals) = sweep::parse_param(&format!("{key}={values}"))?;
                    let mut base = set.to_vec();
                    base.extend(extra.iter().cloned());
                    let p = sweep::sweep(&text, &base, key, &vals)?;
                    let d = out.join(dir);
                    std::fs::create_dir_all(&d)
                        .with_context(|| format!("cannot create `{}`", d.display()))?;
                    let (md, svg) = report_sweep::write(&d, key, &p, &metrics)?;
                    Ok(((title.to_string(), md, format!("{dir}/sweep.svg"), svg), p))
                })
                .collect::<Result<Vec<_>>>()
        },
    );
    let (result, swept) = (result?, swept?);
    let reading = report::realism_reading(&result.metrics, &swept[0].1, &swept[1].1, &swept[2].1);
    let mut stopped: Vec<(String, String)> =
        stopped_run(name, &result.metrics).into_iter().collect();
    for ((dir, _, key, _, _), (_, points)) in specs.iter().zip(&swept) {
        stopped.extend(
            points
                .iter()
                .filter_map(|p| stopped_run(format!("{dir} {key}={}", p.value), &p.metrics)),
        );
    }
    Ok((
        report::Realism {
            result,
            sweeps: swept.into_iter().map(|(s, _)| s).collect(),
            reading,
        },
        stopped,
    ))
}

fn execute(
    sc: &Scenario,
    out: &Path,
    with_figures: bool,
    rel_prefix: &str,
) -> Result<PresetResult> {
    // `sc` was validated by `load`: a rejected scenario creates no output.
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory `{}`", out.display()))?;
    let analysis::Simulated {
        series: ts,
        metrics,
        ..
    } = analysis::simulate(sc)?;
    output::write_csv(&out.join("timeseries.csv"), &ts)?;
    output::write_summary(
        &out.join("summary.json"),
        &Summary {
            scenario: &sc.name,
            quadctl_version: VERSION,
            seed: sc.seed,
            metrics: &metrics,
        },
    )?;
    output::write_resolved(&out.join("resolved.toml"), sc, VERSION)?;
    let mut figs = Vec::new();
    if with_figures {
        let dir = out.join("figures");
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create `{}`", dir.display()))?;
        for f in figures::paper_figures(&ts, &sc.name) {
            let svg = figures::write(&f, &dir)?;
            figs.push((
                f.title.clone(),
                format!("{rel_prefix}figures/{}.svg", f.file_stem),
                svg,
            ));
        }
    }
    let verdicts = claims::evaluate(&metrics, sc);
    Ok(PresetResult {
        name: sc.name.clone(),
        description: sc.description.clone(),
        metrics,
        verdicts,
        figures: figs,
    })
}

/// Exit code of `quadctl check` when a condition is violated (like `cargo fmt --check`; 1 stays
/// "bad input", 2 "a run stopped by a guard").
const CHECK_VIOLATED: u8 = 3;

fn reproduce_cmd(out: &Path, set: &[String], no_figures: bool) -> Result<ExitCode> {
    let start = Instant::now();
    let scenarios = presets::REPRODUCE
        .iter()
        .map(|n| load(n, set))
        .collect::<Result<Vec<_>>>()?;
    let (results, realism) = rayon::join(
        || {
            use rayon::prelude::*;
            scenarios
                .par_iter()
                .map(|sc| {
                    execute(
                        sc,
                        &out.join(&sc.name),
                        !no_figures,
                        &format!("{}/", sc.name),
                    )
                })
                .collect::<Result<Vec<PresetResult>>>()
        },
        || realism_study(out, set, !no_figures),
    );
    let (results, (realism, realism_stopped)) = (results?, realism?);
    report::write(out, &results, Some(&realism), VERSION)?;
    print!("{}", report::terminal_table(&results));
    let m = &realism.result.metrics;
    println!(
        "{}: RMS ‖e_v‖ {:.2e}, RMS e_z {:.3} m, rotors saturated {:.2} s, integration {:.3} s",
        realism.result.name,
        m.ev_norm_rms_window,
        m.ez_rms_window_m,
        m.time_saturated_s,
        m.integrate_seconds
    );
    println!(
        "report: {} and {}; total {:.3} s",
        out.join("report.md").display(),
        out.join("report.html").display(),
        start.elapsed().as_secs_f64()
    );
    let mut stopped: Vec<(String, String)> = results
        .iter()
        .filter_map(|r| stopped_run(&r.name, &r.metrics))
        .collect();
    stopped.extend(realism_stopped);
    Ok(guard_exit(&stopped))
}

fn sweep_cmd(
    scenario: &str,
    param: &str,
    out: &Path,
    set: &[String],
    metrics: Vec<String>,
) -> Result<ExitCode> {
    let start = Instant::now();
    let metrics: Vec<String> = if metrics.is_empty() {
        report_sweep::DEFAULT_METRICS
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        metrics
    };
    report_sweep::check_metrics(&metrics).map_err(anyhow::Error::msg)?;
    let (key, values) = sweep::parse_param(param)?;
    let text = scenario_text(scenario)?;
    let points = sweep::sweep(&text, set, &key, &values)
        .with_context(|| format!("sweep of `{key}` on `{scenario}`"))?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory `{}`", out.display()))?;
    let (md, _) = report_sweep::write(out, &key, &points, &metrics)?;
    print!("{md}");
    println!(
        "{} points in {:.3} s; outputs in {}",
        points.len(),
        start.elapsed().as_secs_f64(),
        out.display()
    );
    let stopped: Vec<(String, String)> = points
        .iter()
        .filter_map(|p| stopped_run(format!("{key}={}", p.value), &p.metrics))
        .collect();
    Ok(guard_exit(&stopped))
}

#[allow(clippy::too_many_arguments)]
fn compare_cmd(
    scenario: &str,
    controllers: Vec<String>,
    suite: Option<Suite>,
    out: &Path,
    set: &[String],
    figures: bool,
    timeseries: bool,
) -> Result<ExitCode> {
    let start = Instant::now();
    let controllers: Vec<String> = if controllers.is_empty() {
        compare::controllers()
    } else {
        controllers
    };
    let base = load(scenario, set)?;
    let scenarios = match suite {
        None => vec![("paper".to_string(), Vec::new())],
        Some(Suite::Standard) => compare::standard_suite(),
    };
    let entries = compare::run(&base, &scenarios, &controllers)
        .with_context(|| format!("compare on `{scenario}`"))?;
    let names: Vec<String> = scenarios.iter().map(|(n, _)| n.clone()).collect();
    let md = report_compare::write(
        out,
        scenario,
        &entries,
        &names,
        &controllers,
        report_compare::Options {
            figures,
            timeseries,
        },
        VERSION,
    )?;
    let stopped = entries.iter().filter(|e| !e.metrics().completed).count();
    print!(
        "{}",
        md.lines()
            .filter(|l| l.starts_with('|') || l.starts_with("## "))
            .collect::<Vec<_>>()
            .join("\n")
    );
    println!(
        "\n{} runs ({} stopped by a guard) in {:.3} s; outputs in {} (compare.md, compare.csv, compare.json, compare.html)",
        entries.len(),
        stopped,
        start.elapsed().as_secs_f64(),
        out.display()
    );
    let stopped: Vec<(String, String)> = entries
        .iter()
        .filter_map(|e| stopped_run(format!("{} / {}", e.scenario, e.controller), e.metrics()))
        .collect();
    Ok(guard_exit(&stopped))
}

fn check_cmd(scenario: &str, set: &[String]) -> Result<ExitCode> {
    let sc = load(scenario, set)?;
    let conds = quadctl_sim::check::check(&sc)?;
    println!(
        "{}: the paper's sufficient conditions along the reference (nominal plant and disturbances)",
        sc.name
    );
    println!(
        "{:<36} {:>10} {:>10} {:>10} {:>8} {:>9}  {:<7} {:>9}",
        "condition", "‖·‖∞", "‖d/dt‖∞", "bound", "gain", "margin", "verdict", "suggest"
    );
    for c in &conds {
        println!(
            "{:<36} {:>10.3} {:>10.3} {:>10.3} {:>8.3} {:>9.3}  {:<7} {:>9.1}",
            c.name,
            c.sup,
            c.sup_rate,
            c.bound,
            c.gain,
            c.margin,
            if c.holds { "holds" } else { "VIOLATED" },
            c.suggested
        );
    }
    if let Some(t) = quadctl_sim::check::zddot_jump_s(&sc) {
        println!(
            "note: z̈_d jumps at t = {t} s (R9 makes z_d only C¹); the resulting impulse in Ṅ_zd is outside (82) and left out."
        );
    }
    println!(
        "(46): the desired-trajectory part, τ̄_d = n_d + ½B_vd⁻ᵀτ_d with n_d of (34) as erratum R17 corrects it (n_d = ½B_vd⁻ᵀN(ω_d) − ½Jω̇_d − ½S(ω_d)Jω_d)."
    );
    let violated: Vec<&str> = conds
        .iter()
        .filter(|c| !c.holds)
        .map(|c| c.name.as_str())
        .collect();
    if violated.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "quadctl check: {} condition(s) violated: {} (exit {CHECK_VIOLATED})",
            violated.len(),
            violated.join(", ")
        );
        Ok(ExitCode::from(CHECK_VIOLATED))
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.cmd {
        Cmd::Run {
            scenario,
            out,
            set,
            no_figures,
        } => {
            let start = Instant::now();
            let sc = load(&scenario, &set)?;
            let r = execute(&sc, &out, !no_figures, "")?;
            finish_run(&sc.name, &r.metrics, start, &out)
        }
        Cmd::Reproduce {
            out,
            set,
            no_figures,
        } => reproduce_cmd(&out, &set, no_figures),
        Cmd::Sweep {
            scenario,
            param,
            out,
            set,
            metrics,
        } => sweep_cmd(&scenario, &param, &out, &set, metrics),
        Cmd::Compare {
            scenario,
            controllers,
            suite,
            out,
            set,
            no_figures,
            timeseries,
        } => compare_cmd(
            &scenario,
            controllers,
            suite,
            &out,
            &set,
            !no_figures,
            timeseries,
        ),
        Cmd::Check { scenario, set } => check_cmd(&scenario, &set),
        Cmd::Campaign(a) => campaign_cmd(a),
        Cmd::Presets => {
            println!("scenarios (quadctl run/sweep/compare/check):");
            for (name, text) in presets::PRESETS {
                let sc = Scenario::from_toml(text)?;
                println!("  {name:<20} {}", sc.description);
            }
            println!("campaigns (quadctl campaign):");
            for (name, text) in presets::CAMPAIGNS {
                let c = quadctl_sim::campaign::CampaignConfig::from_toml(text)?;
                println!("  {name:<20} {} runs: {}", c.runs, c.description);
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Show { preset } => {
            let text = presets::text(&preset)
                .or_else(|| presets::campaign_text(&preset))
                .ok_or_else(|| quadctl_sim::ConfigError::UnknownPreset(preset.clone()))?;
            print!("{text}");
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    // A usage error is bad input (exit 1), like every other; clap's own code 2 would read as
    // "a run stopped by a guard". `--help` and `--version` still exit 0.
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 1 } else { 0 });
        }
    };
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
