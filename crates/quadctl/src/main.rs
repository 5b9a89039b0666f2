//! `quadctl`: a thin command line over quadctl-sim (physics) and quadctl-report (files).
//!
//! Exit codes: 0 success; 1 bad input or an output that cannot be written; 2 a run that a guard
//! stopped early (its data up to the failure is written; `reproduce`, `compare` and `sweep` write
//! all their outputs first, then list each stopped run and why on stderr); 3 `check` found a
//! condition violated; 130, 143 or 129 a command stopped by SIGINT, SIGTERM or SIGHUP (128 + the
//! signal; a campaign's outputs are written, partial, and `campaign --resume DIR` continues it).

mod cmd;
mod common;
mod outdir;
mod outlock;
mod signals;
mod ui;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use crate::common::*;
use cmd::campaign::{CampaignArgs, campaign_cmd};
use cmd::check::check_cmd;
use cmd::compare::{Suite, compare_cmd, controllers_help};
use cmd::presets::{presets_cmd, show_cmd};
use cmd::reproduce::reproduce_cmd;
use cmd::run::run_cmd;
use cmd::sweep::sweep_cmd;
use cmd::tune::{TuneArgs, tune_cmd};

/// `quadctl --version`: the crate version and the git commit it was built from.
const LONG_VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (",
    env!("QUADCTL_GIT_COMMIT"),
    ")"
);

/// The flags every command takes (before or after the subcommand).
#[derive(clap::Args, Debug)]
struct Global {
    /// No progress bars and no notes (results, warnings and errors still print).
    #[arg(short, long, global = true)]
    quiet: bool,
    /// Say more: `-v` lists the files written.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// Colour on stderr: `auto` (a terminal, unless NO_COLOR is set), `always`, `never`.
    #[arg(
        long,
        value_enum,
        default_value = "auto",
        global = true,
        value_name = "WHEN"
    )]
    color: ui::ColorArg,
    /// Print the result as one JSON document on stdout (the summary or table the command
    /// writes), for scripts; the text table is not printed, messages stay on stderr.
    #[arg(long, global = true)]
    json: bool,
    /// Replace an --out that holds another command's output (a compare's by a run's), or only
    /// files quadctl writes without its marker; its files are deleted. An output of the same
    /// command is replaced without it; a directory holding anything quadctl does not write never
    /// is.
    #[arg(long, global = true)]
    force: bool,
    /// Worker threads (default: all cores; more than the cores are capped to the core count,
    /// with a note). Results do not depend on it.
    #[arg(short = 'j', long, global = true, value_name = "N")]
    threads: Option<usize>,
}

#[derive(Parser)]
#[command(
    name = "quadctl",
    version = LONG_VERSION,
    about = "Robust output-feedback quadrotor control: run, reproduce and report (Xian et al.)",
    after_help = "Exit codes: 0 success; 1 bad input or an output that cannot be written; 2 a run that a guard stopped early (its data is written); 3 `check` found a condition violated; 130, 143, 129 a command stopped by SIGINT, SIGTERM or SIGHUP (128 + the signal; a campaign's or tune's outputs are written, partial; `quadctl campaign --resume DIR` continues it; a second signal stops at once)."
)]
struct Cli {
    #[command(flatten)]
    global: Global,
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

/// `run --format`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum FormatArg {
    Csv,
    Parquet,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run one scenario (a preset name or a TOML file) and write its outputs.
    Run {
        /// Preset name (see `quadctl presets`) or path to a scenario TOML file.
        scenario: String,
        /// Output directory (created; replaced whole when quadctl wrote it).
        #[arg(short, long)]
        out: PathBuf,
        #[command(flatten)]
        opts: RunOptions,
        /// The time series' file: `csv` (timeseries.csv) or `parquet` (timeseries.parquet:
        /// Float64 columns, Snappy, about half the CSV's bytes — 13.5 MB against 28.5 MB for
        /// `xian2015` — and read without parsing; the quaternion convention and the scenario in
        /// its metadata).
        #[arg(long, value_enum, default_value = "csv")]
        format: FormatArg,
    },
    /// Run the three variants of the paper's Section 5 and write the claims report.
    Reproduce {
        /// Output directory (created): DIR/PRESET/, DIR/report.md, DIR/report.html.
        #[arg(short, long)]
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
        #[arg(short, long)]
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
        #[arg(short, long)]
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
    /// Print a scenario or campaign preset as TOML; `vehicle:NAME` a vehicle;
    /// `controller:KIND` (or `controllers`) the default gains of a controller (or of all).
    Show {
        /// Preset name, `vehicle:NAME`, `controller:KIND` or `controllers`.
        preset: String,
    },
    /// Print a shell completion script: `quadctl completions bash > ~/.local/share/bash-completion/completions/quadctl`.
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff): `quadctl man | man -l -`; `--out DIR` writes one page per
    /// command (quadctl.1, quadctl-run.1, …).
    Man {
        /// Write quadctl.1 and a page per subcommand into DIR instead.
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Print the JSON Schema of `summary.json` (also shipped as docs/summary.schema.json).
    Schema,
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.cmd {
        Cmd::Run {
            scenario,
            out,
            opts,
            format,
        } => run_cmd(
            &scenario,
            &out,
            &opts.over,
            !opts.no_figures,
            match format {
                FormatArg::Csv => quadctl_report::output::SeriesFormat::Csv,
                FormatArg::Parquet => quadctl_report::output::SeriesFormat::Parquet,
            },
        ),
        Cmd::Reproduce { out, opts } => {
            if opts.over.vehicle.is_some() {
                anyhow::bail!(
                    "--vehicle: `reproduce` flies the paper's presets on the paper's vehicle, and its claims are the paper's numbers for it; fly another vehicle with `run`, `compare`, `check` or `sweep --vehicle`"
                );
            }
            reproduce_cmd(&out, &opts.over.set, opts.no_figures)
        }
        Cmd::Sweep {
            scenario,
            param,
            out,
            over,
            metrics,
        } => sweep_cmd(&scenario, &param, &out, &over, metrics),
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
        Cmd::Completions { .. } if ui::ui().json => {
            anyhow::bail!("--json: `completions` writes a shell script, not JSON; leave out --json")
        }
        Cmd::Man { .. } if ui::ui().json => {
            anyhow::bail!("--json: `man` writes man pages, not JSON; leave out --json")
        }
        Cmd::Completions { shell } => {
            let mut c = Cli::command();
            // Into memory, then written: clap_complete panics on a write error.
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut c, "quadctl", &mut script);
            std::io::Write::write_all(&mut std::io::stdout(), &script)
                .and_then(|()| std::io::Write::flush(&mut std::io::stdout()))
                .map_err(|e| anyhow::anyhow!("cannot write the completion script: {e}"))?;
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Man { out } => cmd::man::man_cmd(Cli::command(), out.as_deref()),
        Cmd::Schema => {
            ui::print_json(&quadctl_report::output::summary_schema());
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    // A closed pipe ends quadctl quietly (`quadctl presets | head -1`), as it ends other Unix
    // tools: the default action of SIGPIPE, which Rust's runtime sets to "ignore" (every print
    // would then panic). Files are never pipes: outputs are written (and committed) before the
    // summary lines are printed, and a campaign's run log stays resumable.
    // SAFETY: setting a signal's disposition to its default before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    print_errors_end_quadctl();
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let choice = ui::color_from_args(&args);
    let color = ui::color_enabled(choice);
    // A usage error is bad input (exit 1), like every other; clap's own code 2 would read as
    // "a run stopped by a guard". `--help` and `--version` still exit 0.
    let parsed = Cli::command()
        .color(ui::clap_color(choice))
        .try_get_matches_from(&args)
        .and_then(|m| Cli::from_arg_matches(&m));
    let cli = match parsed {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 1 } else { 0 });
        }
    };
    let g = &cli.global;
    ui::Ui {
        quiet: g.quiet,
        verbose: g.verbose,
        json: g.json,
        force: g.force,
        threads: g.threads,
        color,
    }
    .install();
    if let Err(e) = common::init_threads() {
        eprintln!("{} {e:#}", ui::error_prefix());
        return ExitCode::from(1);
    }
    match run(cli) {
        Ok(code)
            if code == ExitCode::SUCCESS
                && ui::WARNING_LOST.load(std::sync::atomic::Ordering::SeqCst) =>
        {
            ExitCode::from(1)
        }
        Ok(code) => code,
        Err(e) => {
            // A signal is removing this command's staging directory and ends the process.
            while outlock::exiting() {
                std::thread::park();
            }
            // Each line cut to a readable length (an input's line or value can be megabytes).
            let text = error_chain(&e)
                .lines()
                .map(|l| quadctl_sim::text::quoted_at(l, 1000))
                .collect::<Vec<_>>()
                .join("\n");
            eprintln!("{} {text}", ui::error_prefix());
            ExitCode::from(1)
        }
    }
}

/// A print to stdout or stderr that fails (a full disk, an I/O error; a closed pipe already
/// ends quadctl by SIGPIPE) ends it with exit 1 and one line saying so, where Rust's `println!`
/// panics (exit 101). Outputs are committed before their summary lines print; what a signal
/// would remove (a staging directory, the lock) is removed ([`outlock::exit_now`]); a
/// campaign's run log stays resumable. Any other panic is reported as before.
fn print_errors_end_quadctl() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let p = info.payload();
        let msg = p
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| p.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if let Some(what) = msg.strip_prefix("failed printing to ") {
            // Stderr may be what failed: then the line goes nowhere, and the status says it.
            let _ = std::io::Write::write_all(
                &mut std::io::stderr(),
                format!("error: cannot write to {what}\n").as_bytes(),
            );
            outlock::exit_now(1);
        }
        default(info)
    }));
}

/// The error and its causes, `: `-joined, each cause once: an error that prints its source
/// (an OS error) is not followed by that source again.
fn error_chain(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if text.contains(&c) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&c);
    }
    text
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_cause_already_in_the_message_is_not_repeated() {
        let io = std::io::Error::from_raw_os_error(20);
        let text = io.to_string();
        let report = quadctl_report::ReportError::Io {
            path: "x/y".into(),
            source: io,
        };
        let e = anyhow::Error::new(report).context("writing the outputs");
        let s = super::error_chain(&e);
        assert_eq!(s.matches(&text).count(), 1, "{s}");
        assert!(
            s.starts_with("writing the outputs: cannot write x/y"),
            "{s}"
        );
        let plain = anyhow::anyhow!("a").context("b");
        assert_eq!(super::error_chain(&plain), "b: a");
    }
}
