//! `quadctl`: a thin command line over quadctl-sim (physics) and quadctl-report (files).
//!
//! Exit codes: 0 success; 1 bad input or an output that cannot be written; 2 a run that a guard
//! stopped early (its data up to the failure is written).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use quadctl_report::claims;
use quadctl_report::figures;
use quadctl_report::output::{self, Summary};
use quadctl_report::report::{self, PresetResult};
use quadctl_sim::analysis;
use quadctl_sim::config::Scenario;
use quadctl_sim::presets;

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
        /// Output directory (created): DIR/<preset>/, DIR/report.md, DIR/report.html.
        #[arg(long)]
        out: PathBuf,
        /// Override a key in every preset (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Skip the figures.
        #[arg(long)]
        no_figures: bool,
    },
    /// List the embedded presets.
    Presets,
    /// Print a preset as TOML.
    Show {
        /// Preset name.
        preset: String,
    },
}

/// Loads a scenario from a preset name or a file path.
fn load(spec: &str, set: &[String]) -> Result<Scenario> {
    let sc = if presets::text(spec).is_some() {
        presets::load(spec, set)?
    } else if spec.ends_with(".toml") || Path::new(spec).exists() {
        let text = std::fs::read_to_string(spec)
            .with_context(|| format!("cannot read scenario file `{spec}`"))?;
        Scenario::from_toml_with(&text, set)
            .with_context(|| format!("in scenario file `{spec}`"))?
    } else {
        let names: Vec<&str> = presets::PRESETS.iter().map(|(n, _)| *n).collect();
        bail!(
            "`{spec}` is neither a preset ({}) nor a scenario file",
            names.join(", ")
        );
    };
    sc.validate()?;
    Ok(sc)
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
            let m = &r.metrics;
            println!(
                "{}: {} RK4 steps integrated in {:.3} s ({:.0} ns/step); total {:.3} s; outputs in {}",
                sc.name,
                m.steps,
                m.integrate_seconds,
                1e9 * m.integrate_seconds / m.steps.max(1) as f64,
                start.elapsed().as_secs_f64(),
                out.display()
            );
            if let Some(f) = &m.failure {
                eprintln!(
                    "error: run stopped {f}; data up to the failure written to {}",
                    out.display()
                );
                return Ok(ExitCode::from(2));
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Reproduce {
            out,
            set,
            no_figures,
        } => {
            let start = Instant::now();
            let scenarios = presets::REPRODUCE
                .iter()
                .map(|n| load(n, &set))
                .collect::<Result<Vec<_>>>()?;
            let results: Vec<PresetResult> = {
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
                    .collect::<Result<Vec<_>>>()?
            };
            report::write(&out, &results, VERSION)?;
            print!("{}", report::terminal_table(&results));
            println!(
                "report: {} and {}; total {:.3} s",
                out.join("report.md").display(),
                out.join("report.html").display(),
                start.elapsed().as_secs_f64()
            );
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Presets => {
            for (name, text) in presets::PRESETS {
                let sc = Scenario::from_toml(text)?;
                println!("{name:<20} {}", sc.description);
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Show { preset } => {
            let text = presets::text(&preset)
                .ok_or_else(|| quadctl_sim::ConfigError::UnknownPreset(preset.clone()))?;
            print!("{text}");
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
