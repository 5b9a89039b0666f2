//! `quadctl`: a thin command line over quadctl-sim (physics) and quadctl-report (files).
//!
//! Exit codes: 0 success; 1 bad input or an output that cannot be written; 2 a run that a guard
//! stopped early (its data up to the failure is written; `reproduce`, `compare` and `sweep` write
//! all their outputs first, then list each stopped run and why on stderr); 3 `check` found a
//! condition violated; 130 a campaign stopped by SIGINT, SIGTERM or SIGHUP (outputs written,
//! partial; `campaign --resume DIR` continues it).

mod cmd;
mod common;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

use crate::common::*;
use cmd::campaign::{CampaignArgs, campaign_cmd};
use cmd::check::check_cmd;
use cmd::compare::{Suite, compare_cmd, controllers_help};
use cmd::presets::{presets_cmd, show_cmd};
use cmd::reproduce::reproduce_cmd;
use cmd::run::run_cmd;
use cmd::sweep::sweep_cmd;
use cmd::tune::{TuneArgs, tune_cmd};

#[derive(Parser)]
#[command(
    name = "quadctl",
    version,
    about = "Robust output-feedback quadrotor control: run, reproduce and report (Xian et al.)",
    after_help = "Exit codes: 0 success; 1 bad input or an output that cannot be written; 2 a run that a guard stopped early (its data is written); 3 `check` found a condition violated; 130 a campaign stopped by SIGINT, SIGTERM or SIGHUP (its outputs are written, partial; `quadctl campaign --resume DIR` continues it; a second signal stops at once)."
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// `--set` and `--no-figures`, of the commands that run presets with their figures.
#[derive(clap::Args, Debug, Clone)]
struct RunOptions {
    #[command(flatten)]
    over: Overrides,
    /// Skip the figures.
    #[arg(long)]
    no_figures: bool,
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
        #[command(flatten)]
        opts: RunOptions,
    },
    /// Run the three variants of the paper's Section 5 and write the claims report.
    Reproduce {
        /// Output directory (created): DIR/PRESET/, DIR/report.md, DIR/report.html.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        opts: RunOptions,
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
        #[command(flatten)]
        over: Overrides,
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
        /// attitude error, 2× disturbance, ±30 % mass and inertia) or `trajectories` (every
        /// trajectory preset on the 6-DOF plant; the scenario argument is not used).
        #[arg(long, value_enum)]
        suite: Option<Suite>,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        over: Overrides,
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
        #[command(flatten)]
        over: Overrides,
    },
    /// Seeded Monte-Carlo campaign (a campaign file or preset), `campaign merge` of shards, or
    /// `campaign replay` of one run.
    Campaign(CampaignArgs),
    /// Optimise gains (any numeric keys, with bounds) for a cost over one scenario or a seeded
    /// campaign of it (Nelder–Mead); writes the tuned scenario, convergence and cost breakdown.
    Tune(TuneArgs),
    /// List the embedded presets.
    Presets,
    /// Print a scenario or campaign preset as TOML.
    Show {
        /// Preset name.
        preset: String,
    },
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.cmd {
        Cmd::Run {
            scenario,
            out,
            opts,
        } => run_cmd(&scenario, &out, &opts.over, !opts.no_figures),
        Cmd::Reproduce { out, opts } => reproduce_cmd(&out, &opts.over.set, opts.no_figures),
        Cmd::Sweep {
            scenario,
            param,
            out,
            over,
            metrics,
        } => sweep_cmd(&scenario, &param, &out, &over.set, metrics),
        Cmd::Compare {
            scenario,
            controllers,
            suite,
            out,
            over,
            no_figures,
            timeseries,
        } => compare_cmd(
            &scenario,
            controllers,
            suite,
            &out,
            &over,
            !no_figures,
            timeseries,
        ),
        Cmd::Check { scenario, over } => check_cmd(&scenario, &over),
        Cmd::Campaign(a) => campaign_cmd(a),
        Cmd::Tune(a) => tune_cmd(a),
        Cmd::Presets => presets_cmd(),
        Cmd::Show { preset } => show_cmd(&preset),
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
