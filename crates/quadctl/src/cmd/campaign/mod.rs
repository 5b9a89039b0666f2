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

mod merge;
mod replay;
mod runlog;
mod session;

use merge::merge;
pub(crate) use replay::replay;
use session::run_campaign;

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub(crate) struct CampaignArgs {
    #[command(subcommand)]
    action: Option<CampaignAction>,
    /// Campaign file, or preset (`quadctl presets` lists them: robustness-paper, roa-attitude,
    /// robustness-figure8).
    campaign: Option<String>,
    /// Output directory (created).
    #[arg(short, long)]
    out: Option<PathBuf>,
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
    /// (the same law, reference, step and horizon; sampled or continuous, with any plant, gains,
    /// sensor and actuator models) and the rest one by one; `scalar` runs each alone. The results
    /// are the same bits.
    /// Default `batch` (on `--resume`, or `--out` of the same campaign's earlier output, the
    /// campaign's own).
    #[arg(long, value_enum)]
    engine: Option<EngineArg>,
    /// Arithmetic of the loop. `f32` runs the plant, the law and its state in `f32` (the
    /// precision a flight computer runs the law in; the reference, disturbances, sensor noise and
    /// the mixer are evaluated in f64 and rounded): `batch` then advances 8 runs per SIMD batch,
    /// `scalar` runs each alone (the same bits). `campaign replay` of such a run is in f64.
    /// `summary.json` records `batch-f32`/`scalar-f32`.
    /// Default `f64` (on `--resume`, or `--out` of the same campaign's earlier output, the
    /// campaign's own, with a warning when that is f32).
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
        #[arg(short, long)]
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
        #[arg(short, long)]
        out: PathBuf,
        /// Skip the figures.
        #[arg(long)]
        no_figures: bool,
    },
}

/// A file of a campaign's output directory, read with the bound of every input.
pub(crate) fn read_own(p: &Path) -> std::io::Result<String> {
    quadctl_sim::text::read_bounded(p, quadctl_sim::front::MAX_CONFIG_BYTES)
}

/// The campaign configuration and base scenario stored in a campaign output directory.
pub(crate) fn stored_campaign(
    d: &Path,
) -> Result<(quadctl_sim::campaign::CampaignConfig, Option<String>)> {
    let p = d.join("campaign.toml");
    let text = read_own(&p).with_context(|| {
        format!(
            "`{}` is not a campaign output (no campaign.toml)",
            d.display()
        )
    })?;
    let c = quadctl_sim::campaign::CampaignConfig::from_toml(&text)
        .with_context(|| format!("in {}", p.display()))?;
    // The resolved base every run is drawn from: a damaged one is named here, not later as
    // "cannot parse scenario" of no file.
    let b = d.join("base.toml");
    let base = match read_own(&b) {
        Ok(t) => Some(t),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(e).with_context(|| format!("cannot read `{}`", b.display())),
    };
    if let Some(t) = &base {
        quadctl_sim::Scenario::from_toml_with(t, &[]).with_context(|| {
            format!(
                "`{}` (the base scenario campaign `{}` was run from) is damaged",
                b.display(),
                c.name
            )
        })?;
    }
    // Edited since its run log began (another seed, another base): the logged runs are of
    // the other campaign; resuming or replaying would mix the two.
    if let Some(want) = runlog::read_meta(d)?.and_then(|m| m.files_fnv1a64)
        && want != runlog::files_check(&c, base.as_deref())
    {
        let csv = base
            .as_deref()
            .and_then(runlog::csv_of)
            .map(|c| format!(" or its CSV trajectory `{}`", c.display()))
            .unwrap_or_default();
        bail!(
            "`{}`, `{}`{csv} changed since its run log began (the runs logged in `{}` were flown from the files as they were): restore them, or run the campaign again into another --out",
            p.display(),
            b.display(),
            d.join(runlog::LOG).display()
        );
    }
    Ok((c, base))
}

/// A campaign file or preset, `--runs` applied, and its resolved base scenario text
/// ([`quadctl_sim::front::load_campaign`]).
pub(crate) fn load_campaign(
    spec: &str,
    runs: Option<u64>,
) -> Result<(quadctl_sim::campaign::CampaignConfig, String)> {
    use quadctl_sim::front;
    let src = front::source(spec, front::What::Campaign)?;
    Ok(front::load_campaign(&src, runs)?)
}

/// Creates a campaign output directory with its `campaign.toml` and, when known, the resolved
/// base scenario `base.toml` (what `campaign replay` needs besides campaign.toml).
fn write_campaign_files(
    out: &Path,
    cfg: &quadctl_sim::campaign::CampaignConfig,
    base: Option<&str>,
) -> Result<()> {
    quadctl_report::output::create_dir_all(out)
        .with_context(|| format!("cannot create `{}`", out.display()))?;
    crate::outdir::mark(out, "campaign")?;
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
