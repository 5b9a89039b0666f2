//! `quadctl campaign`: a seeded Monte-Carlo campaign, `campaign merge` of shards and `campaign
//! replay` of one run.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use quadctl_report::campaign_outputs;
use quadctl_report::output::{self};
use quadctl_sim::analysis::Engine;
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
    /// Worker threads (default: all cores; more than the cores are capped to the core count,
    /// with a note). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Continue the campaign whose output directory is DIR (its run log `runlog.csv`): the runs
    /// done are kept, the others run, and the final outputs are the bytes of an uninterrupted
    /// campaign. Running again with `--out DIR` of an unfinished campaign does the same.
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// Run only shard k of N (a contiguous slice of run indices), e.g. `--shard 3/10`.
    #[arg(long, value_name = "k/N")]
    shard: Option<String>,
    /// Override the number of runs.
    #[arg(long)]
    runs: Option<u64>,
    /// Execution engine. `batch` advances up to 4 runs in lock step (SIMD lanes) where they fit
    /// (the sampled-data paper loop, with any sensor and actuator models) and the rest one by one;
    /// `scalar` runs each alone. The results are the same bits.
    /// Default `batch` (on `--resume`, the campaign's own).
    #[arg(long, value_enum)]
    engine: Option<EngineArg>,
    /// Arithmetic of the loop. `f32` runs the plant, the law and its state in `f32` (the
    /// precision a flight computer runs the law in; the reference, disturbances, sensor noise and
    /// the mixer are evaluated in f64 and rounded): `batch` then advances 8 runs per SIMD batch,
    /// `scalar` runs each alone (the same bits). `campaign replay` of such a run is in f64. It takes only the lock-step paper loop (sampled); `summary.json`
    /// records `batch-f32`/`scalar-f32`.
    /// Default `f64` (on `--resume`, the campaign's own).
    #[arg(long, value_enum)]
    precision: Option<PrecisionArg>,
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
fn engine(e: EngineArg, p: PrecisionArg) -> Engine {
    Engine::new(
        matches!(e, EngineArg::Batch),
        matches!(p, PrecisionArg::F32),
    )
}

#[derive(Subcommand)]
pub(crate) enum CampaignAction {
    /// Join shard outputs into one campaign output.
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory (created; not one of the shards).
        #[arg(long)]
        out: PathBuf,
        /// Merge even when the shards do not cover the campaign: the summary lists the missing
        /// run ranges (`missing_runs`) and its statistics are over the longest completed prefix.
        #[arg(long)]
        allow_missing: bool,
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

/// Set by the first SIGINT, SIGTERM or SIGHUP: start no new run, finish those in flight.
pub(crate) static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
/// Set by a second signal: drop the runs in flight, write the outputs of the runs done, exit.
pub(crate) static ABORT: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
static SIGNALS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);

/// The exit code of a campaign stopped by a signal (outputs written, partial).
pub(crate) const EXIT_STOPPED: u8 = 130;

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
    output::atomic_write_bytes(&out.join("campaign.toml"), toml_text(cfg).as_bytes())?;
    if let Some(b) = base {
        output::atomic_write_bytes(&out.join("base.toml"), b.as_bytes())?;
    }
    Ok(())
}

/// Whether `a` and `b` name the same directory (or `a` is inside `b`).
fn same_dir(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// `[a, b)` ranges as `a..b, c..d`.
fn ranges_text(r: &[[u64; 2]]) -> String {
    r.iter()
        .map(|[a, b]| format!("{a}..{b}"))
        .collect::<Vec<_>>()
        .join(", ")
}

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
        // A shard's summary is written last: without it the shard did not finish writing.
        let sp = d.join("summary.json");
        let text = std::fs::read_to_string(&sp).with_context(|| {
            format!(
                "`{}` has no summary.json: not a finished shard (still running, or killed before it wrote its outputs; `quadctl campaign --resume {}` finishes it)",
                d.display(),
                d.display()
            )
        })?;
        let s: serde_json::Value = serde_json::from_str(&text)
            .with_context(|| format!("`{}` is not a campaign summary", sp.display()))?;
        parts.push(campaign_outputs::Table::read_csv(&d.join("runs.csv"))?);
        wall += s
            .get("wall_seconds")
            .and_then(|v| v.as_f64())
            .unwrap_or(0.0);
    }
    let cfg = cfg.expect("at least one dir");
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
    write_campaign_files(out, &cfg, base.flatten().as_deref())?;
    let summary = campaign_outputs::summarise_planned(&table, &cfg, 0..cfg.runs, false, wall);
    campaign_outputs::write(out, &table, &summary)?;
    println!(
        "merged {} shards: {} of {} runs{}, success {:.1} % [{:.1}, {:.1}]; {} started ({} rejected before t = 0), of those tracked {:.1} % [{:.1}, {:.1}]; statistics over {}; {:.3} s; outputs in {}",
        dirs.len(),
        table.len(),
        cfg.runs,
        if missing.is_empty() {
            String::new()
        } else {
            format!(" (incomplete: runs {} missing)", ranges_text(&missing))
        },
        100.0 * summary.success_rate,
        100.0 * summary.success_ci95[0],
        100.0 * summary.success_ci95[1],
        summary.runs_started,
        summary.runs_rejected,
        100.0 * summary.success_rate_started,
        100.0 * summary.success_ci95_started[0],
        100.0 * summary.success_ci95_started[1],
        summary.statistics_label(),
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
        Some(CampaignAction::Merge {
            dirs,
            out,
            allow_missing,
        }) => merge(&dirs, &out, allow_missing),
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

/// What a run log belongs to: `runlog.json` next to `runlog.csv`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct LogMeta {
    /// The planned run indices `[first, end)` (a shard's slice).
    range: [u64; 2],
    /// The engine name (`batch`, `scalar`, `batch-f32`, `scalar-f32`).
    engine: String,
    /// Wall time of the sessions so far (s).
    #[serde(default)]
    wall_seconds: f64,
}

const LOG: &str = "runlog.csv";
const LOG_META: &str = "runlog.json";

/// Reads `DIR/runlog.json`, when there is one.
fn read_meta(dir: &Path) -> Result<Option<LogMeta>> {
    let p = dir.join(LOG_META);
    match std::fs::read_to_string(&p) {
        Ok(t) => {
            Ok(Some(serde_json::from_str(&t).with_context(|| {
                format!("`{}` is damaged", p.display())
            })?))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("cannot read `{}`", p.display())),
    }
}

fn write_meta(dir: &Path, m: &LogMeta) -> Result<()> {
    let text = serde_json::to_string_pretty(m).expect("json") + "\n";
    output::atomic_write_bytes(&dir.join(LOG_META), text.as_bytes())?;
    Ok(())
}

/// The run log: finished chunks appended as they complete, synced to disk at most every second
/// (and at the end), so that a killed campaign loses at most its runs in flight (and, on a power
/// loss, its last second).
struct RunLog {
    file: std::fs::File,
    path: PathBuf,
    /// The columns (from the header), once known.
    names: Option<Vec<String>>,
    synced: Instant,
}

impl RunLog {
    /// Opens `DIR/runlog.csv`, keeping its complete rows (returned) and cutting a partial last
    /// row.
    fn open(dir: &Path) -> Result<(Self, campaign_outputs::Table)> {
        use std::io::Seek;
        let path = dir.join(LOG);
        let (table, valid) = campaign_outputs::Table::read_log(&path)?;
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&path)
            .with_context(|| format!("cannot open the run log `{}`", path.display()))?;
        file.set_len(valid)
            .and_then(|_| file.seek(std::io::SeekFrom::End(0)).map(|_| ()))
            .with_context(|| format!("cannot write the run log `{}`", path.display()))?;
        let names = (valid > 0).then(|| table.names.clone());
        Ok((
            Self {
                file,
                path,
                names,
                synced: Instant::now(),
            },
            table,
        ))
    }

    fn append(&mut self, rows: &[quadctl_sim::campaign::RunRow]) -> Result<(), String> {
        use std::io::Write;
        let t = campaign_outputs::Table::from_rows(rows);
        let header = match &self.names {
            None => {
                self.names = Some(t.names.clone());
                true
            }
            Some(n) if *n == t.names => false,
            Some(_) => {
                return Err(format!(
                    "the run log `{}` has other columns than this campaign's runs",
                    self.path.display()
                ));
            }
        };
        self.file
            .write_all(&t.csv_bytes(header))
            .map_err(|e| format!("cannot append to `{}`: {e}", self.path.display()))?;
        if self.synced.elapsed().as_secs_f64() >= 1.0 {
            self.sync()?;
        }
        Ok(())
    }

    fn sync(&mut self) -> Result<(), String> {
        self.synced = Instant::now();
        self.file
            .sync_data()
            .map_err(|e| format!("cannot sync `{}`: {e}", self.path.display()))
    }
}

/// The index ranges of `planned` that `done` (sorted by run) has no row for.
fn todo_ranges(
    done: &campaign_outputs::Table,
    planned: std::ops::Range<u64>,
) -> Vec<std::ops::Range<u64>> {
    campaign_outputs::missing_ranges(done, planned)
        .into_iter()
        .map(|[a, b]| a..b)
        .collect()
}

/// The worker threads for `--threads`: at most the cores (a note on stderr when capped).
fn worker_threads(asked: Option<usize>) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match asked {
        None | Some(0) => cores,
        Some(t) if t > cores => {
            eprintln!(
                "note: --threads {t} is more than the {cores} cores of this machine: using {cores} (more threads would not run faster, and each holds runs in memory)"
            );
            cores
        }
        Some(t) => t,
    }
}

/// Everything a campaign session needs to write its outputs from its run log.
struct Finish<'a> {
    out: &'a Path,
    cfg: &'a quadctl_sim::campaign::CampaignConfig,
    range: std::ops::Range<u64>,
    meta: LogMeta,
    start: Instant,
    threads: usize,
    shard: Option<&'a str>,
}

impl Finish<'_> {
    /// Writes runs.csv, runs.parquet, summary.json, figures and the report from the run log;
    /// returns the exit code.
    fn write(&self, log: &mut RunLog, stopped: bool) -> Result<ExitCode> {
        log.sync().map_err(anyhow::Error::msg)?;
        let (table, _) = campaign_outputs::Table::read_log(&log.path)?;
        let table = table.sorted_unique();
        let table = campaign_outputs::Table::merge(vec![table]).map_err(anyhow::Error::msg)?;
        let planned = self.range.end - self.range.start;
        let done = (table.len() as u64).min(planned);
        let interrupted = done < planned;
        let mut meta = self.meta.clone();
        meta.wall_seconds += self.start.elapsed().as_secs_f64();
        write_meta(self.out, &meta)?;
        let mut summary = campaign_outputs::summarise_planned(
            &table,
            self.cfg,
            self.range.clone(),
            interrupted,
            meta.wall_seconds,
        );
        summary.engine = meta.engine.clone();
        campaign_outputs::write(self.out, &table, &summary)?;
        println!(
            "{}: {} runs{} ({}) on {} threads in {:.2} s — {}{}; {:.3e} drone-steps/s ({} engine); outputs in {}",
            self.cfg.name,
            table.len(),
            if interrupted {
                format!(
                    " (interrupted{}: `quadctl campaign --resume {}` continues)",
                    if stopped { " by a signal" } else { "" },
                    self.out.display()
                )
            } else {
                String::new()
            },
            self.shard.map_or("all".to_string(), |s| format!(
                "shard {s}, runs {}..{}",
                self.range.start, self.range.end
            )),
            self.threads,
            meta.wall_seconds,
            summary.rates_line(),
            if interrupted {
                format!("; statistics over {}", summary.statistics_label())
            } else {
                String::new()
            },
            summary.drone_steps_per_second,
            summary.engine,
            self.out.display()
        );
        Ok(if interrupted {
            ExitCode::from(EXIT_STOPPED)
        } else {
            ExitCode::SUCCESS
        })
    }
}

/// What a campaign session runs: its output directory, the campaign, its base scenario text and
/// the run indices of this shard.
struct Target {
    out: PathBuf,
    cfg: quadctl_sim::campaign::CampaignConfig,
    base_text: String,
    range: std::ops::Range<u64>,
}

impl Target {
    /// The target of `--resume DIR`: the campaign stored there (a campaign or `--runs` given as
    /// well must be the same).
    fn resumed(a: &CampaignArgs, dir: &Path) -> Result<Target> {
        if let Some(o) = &a.out
            && !same_dir(o, dir)
        {
            bail!(
                "--resume {} writes into that directory: leave out --out, or give the same one",
                dir.display()
            );
        }
        let (cfg, base) = stored_campaign(dir)?;
        let meta = read_meta(dir)?.ok_or_else(|| {
            anyhow::anyhow!(
                "`{}` has no run log ({LOG_META}): not a campaign output of this quadctl, nothing to resume",
                dir.display()
            )
        })?;
        let base = base.ok_or_else(|| anyhow::anyhow!("`{}` has no base.toml", dir.display()))?;
        if let Some(spec) = &a.campaign {
            let (c, b) = load_campaign(spec, a.runs)?;
            if c != cfg || b != base {
                bail!(
                    "`{}` holds another campaign than `{spec}` (campaign.toml or base.toml differ)",
                    dir.display()
                );
            }
        }
        if a.runs.is_some_and(|r| r != cfg.runs) {
            bail!(
                "--runs differs from the campaign in `{}` ({} runs)",
                dir.display(),
                cfg.runs
            );
        }
        Ok(Target {
            out: dir.to_path_buf(),
            cfg,
            base_text: base,
            range: meta.range[0]..meta.range[1],
        })
    }

    /// The target of the command line: `--resume DIR`, or `CAMPAIGN --out DIR [--shard k/N]`.
    fn new(a: &CampaignArgs) -> Result<Target> {
        let t = match &a.resume {
            Some(dir) => Target::resumed(a, dir)?,
            None => Target::fresh(a)?,
        };
        if t.range.is_empty() {
            bail!(
                "shard {} of campaign `{}` has no runs: {} runs cannot fill that many shards (use at most {} shards)",
                a.shard.as_deref().unwrap_or("?"),
                t.cfg.name,
                t.cfg.runs,
                t.cfg.runs
            );
        }
        Ok(t)
    }

    /// The target of `quadctl campaign CAMPAIGN --out DIR [--shard k/N]`.
    fn fresh(a: &CampaignArgs) -> Result<Target> {
        let spec = a.campaign.clone().ok_or_else(|| anyhow::anyhow!("name a campaign file or preset (robustness-paper, roa-attitude), --resume DIR, or use `campaign merge`"))?;
        let out = a
            .out
            .clone()
            .ok_or_else(|| anyhow::anyhow!("--out DIR is required"))?;
        let (cfg, base_text) = load_campaign(&spec, a.runs)?;
        let range = match &a.shard {
            Some(s) => quadctl_sim::campaign::shard(s, cfg.runs)?,
            None => 0..cfg.runs,
        };
        Ok(Target {
            out,
            cfg,
            base_text,
            range,
        })
    }

    /// The run log's metadata for this session: a new one, or the one in `out` when it belongs
    /// to the same campaign and shard. On a resume the engine may change (batch and scalar give
    /// the same bits), the precision not.
    fn log_meta(&self, a: &CampaignArgs) -> Result<LogMeta> {
        let asked = engine(
            a.engine.unwrap_or(EngineArg::Batch),
            a.precision.unwrap_or(PrecisionArg::F64),
        );
        let range = [self.range.start, self.range.end];
        let Some(p) = read_meta(&self.out)? else {
            return Ok(LogMeta {
                range,
                engine: asked.name().into(),
                wall_seconds: 0.0,
            });
        };
        let out = self.out.display();
        let (c, b) = stored_campaign(&self.out)?;
        if c != self.cfg || b.as_deref() != Some(self.base_text.as_str()) {
            bail!(
                "`{out}` holds another campaign's run log (campaign.toml or base.toml differ): choose another --out, or delete it"
            );
        }
        if p.range != range {
            bail!(
                "`{out}` holds the run log of runs {}..{}, not {}..{}: choose another --out (or the same --shard)",
                p.range[0],
                p.range[1],
                range[0],
                range[1]
            );
        }
        let stored = Engine::from_name(&p.engine).unwrap_or_default();
        if a.precision.is_some() && asked.is_f32() != stored.is_f32() {
            bail!(
                "`{out}` was run with the {} engine: resuming in another precision would mix rows of two precisions (give the same --precision, or none)",
                p.engine
            );
        }
        let lock_step = match a.engine {
            Some(e) => matches!(e, EngineArg::Batch),
            None => stored.lanes() > 1,
        };
        Ok(LogMeta {
            engine: Engine::new(lock_step, stored.is_f32()).name().into(),
            ..p
        })
    }
}

/// Installs the handler of SIGINT, SIGTERM and SIGHUP: the first sets [`STOP`], a second [`ABORT`].
fn on_signals() {
    use std::sync::atomic::Ordering;
    let _ = ctrlc::set_handler(|| {
        if SIGNALS.fetch_add(1, Ordering::SeqCst) == 0 {
            STOP.store(true, Ordering::SeqCst);
            eprintln!(
                "stopping: finishing the runs in flight, then writing the outputs (signal again to stop at once)"
            );
        } else {
            ABORT.store(true, Ordering::SeqCst);
        }
    });
}

/// `quadctl campaign CAMPAIGN`: the runs of the campaign (or of one shard) and their outputs.
fn run_campaign(a: CampaignArgs) -> Result<ExitCode> {
    use quadctl_sim::campaign;
    let t = Target::new(&a)?;
    let meta = t.log_meta(&a)?;
    let engine = Engine::from_name(&meta.engine).unwrap_or_default();
    write_campaign_files(&t.out, &t.cfg, Some(&t.base_text))?;
    write_meta(&t.out, &meta)?;
    let (mut log, done) = RunLog::open(&t.out)?;
    let todo = todo_ranges(&done.sorted_unique(), t.range.clone());
    let planned = t.range.end - t.range.start;
    let already = planned - todo.iter().map(|r| r.end - r.start).sum::<u64>();
    if already > 0 {
        eprintln!(
            "resuming `{}`: {already} of {planned} runs already done",
            t.out.display()
        );
    }
    let threads = worker_threads(a.threads);
    on_signals();
    let bar = progress_bar(planned);
    if let Some(b) = &bar {
        b.set_position(already);
    }
    let finish = Finish {
        out: &t.out,
        cfg: &t.cfg,
        range: t.range.clone(),
        meta,
        start: Instant::now(),
        threads,
        shard: a.shard.as_deref(),
    };
    let (mut n, mut failed) = (already, 0u64);
    // A marker for scripts and tests: the log is open, runs are starting.
    eprintln!(
        "started: {} runs to do, run log {}",
        planned - already,
        t.out.join(LOG).display()
    );
    let end = campaign::run_streaming(
        &t.cfg,
        &t.base_text,
        todo,
        engine,
        &campaign::Stream {
            stop: &STOP,
            abort: &ABORT,
            threads,
        },
        &mut |e| match e {
            campaign::Event::Rows(rows) => {
                log.append(&rows)?;
                n += rows.len() as u64;
                failed += rows
                    .iter()
                    .filter(|r| r.outcome != campaign::Outcome::Tracked)
                    .count() as u64;
                if let Some(b) = &bar {
                    b.set_position(n);
                    b.set_message(format!("{failed} not tracked"));
                }
                Ok(())
            }
            campaign::Event::Abort => {
                // A second signal: the runs in flight are dropped; the outputs of the runs done
                // are written and the process ends now.
                if let Some(b) = &bar {
                    b.finish_and_clear();
                }
                eprintln!("stopping at once: the runs in flight are dropped");
                let code = match finish.write(&mut log, true) {
                    Ok(_) => EXIT_STOPPED as i32,
                    Err(e) => {
                        eprintln!("error: {e:#}");
                        1
                    }
                };
                std::process::exit(code)
            }
        },
    );
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match end {
        Ok(end) => finish.write(&mut log, end != campaign::End::Complete),
        Err(e) => {
            // The runs done stay in the run log; a resume continues after a fix.
            let _ = log.sync();
            Err(e.into())
        }
    }
}
