//! `quadctl tune`: optimise gains of a scenario (or of a small campaign of it) for a cost, by
//! Nelder–Mead (see `quadctl_sim::tune` for the search space and the objective).

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use quadctl_report::tune_outputs;
use quadctl_sim::tune::{self, Objective, Stat, TuneSpec, TunedParam, Weights};

use crate::common::*;

/// Set by the first SIGINT/SIGTERM/SIGHUP: finish the iteration, write the best point so far.
static STOP: AtomicBool = AtomicBool::new(false);
static SIGNALS: AtomicU32 = AtomicU32::new(0);

const AFTER_HELP: &str = "\
Search: Nelder–Mead (argmin), derivative-free (the cost of sgn laws and guard stops is not \
smooth) and deterministic; each parameter is searched on [0, 1] between its bounds, in log space \
when lo > 0, bounds enforced by clamping (plus a penalty outside, never reported). The initial \
simplex is the start and, per axis, the start moved by 10 % of the range. A whole array key \
(`controller.k1`) is tuned as one multiplier of all its elements; `key[i]` tunes one element.

Objective (per run, weighted and summed): att = RMS ‖e_v‖ over metrics.steady_window_s; \
alt = RMS e_z (m); pos = RMS position error (m; 0 without a trajectory); effort = total \
variation per second of the controls over the window, tv_u/(m g) + Σ tv_τi/(m g l); \
saturation = time saturated / t_final; guard = 1 + (t_final − t_end)/t_final for a run stopped \
by a guard (or with non-finite metrics), 2 for a draw that cannot start. Default weights: \
att=1,alt=1,pos=1,effort=1e-4,saturation=1,guard=100 (`rms=W` sets att, alt and pos).

Robust: --draws N [--spread S] flies N draws of mass and inertia each ×U[1−S, 1+S] (default S \
0.3), or --campaign takes the draws of a campaign (its params, [attitude], seed and runs; not its \
base or set); the same draws for every trial (seeded: --seed), lock-step lanes in parallel; \
--stat mean|p95|max over the draws.

Outputs in --out DIR: tuned.toml (the full tuned scenario: `quadctl run DIR/tuned.toml`), \
convergence.csv (iteration, evaluations, best cost, parameters), convergence.png/svg, tune.json \
and summary.md (parameters and cost breakdown before/after). The same command writes the same \
bytes; the wall time is printed, not written. SIGINT/SIGTERM: the current iteration finishes, \
the best point so far is written, exit 128 + the signal (130 SIGINT, 143 SIGTERM, 129 SIGHUP).";

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub(crate) enum StatArg {
    Mean,
    P95,
    Max,
}

#[derive(clap::Args, Debug)]
#[command(after_long_help = AFTER_HELP)]
pub(crate) struct TuneArgs {
    /// Preset name or scenario TOML file: the start point.
    scenario: String,
    /// The tuned keys, comma separated, each with optional bounds `KEY=LO:HI`, e.g.
    /// `controller.k2=1:60,controller.k1z_n`. Default bounds [x0/10, 10·x0].
    #[arg(long, value_name = "KEY[=LO:HI],…")]
    params: String,
    /// Weights of the cost's terms, e.g. `rms=1,effort=0.01,saturation=1,guard=100` (terms:
    /// att, alt, pos, rms, effort, saturation, guard; unnamed terms keep their defaults).
    #[arg(long, value_name = "TERM=W,…", default_value = "")]
    objective: String,
    /// Statistic of the cost over the draws (of --draws or --campaign) [default: mean].
    #[arg(long, value_enum)]
    stat: Option<StatArg>,
    /// Draw the runs from a campaign (file or preset): its params, attitude, seed and runs.
    #[arg(long, value_name = "CAMPAIGN")]
    campaign: Option<String>,
    /// Fly N draws of mass and inertia (±--spread) per trial; with --campaign, its run count.
    #[arg(long, value_name = "N")]
    draws: Option<u64>,
    /// Relative spread of the mass and inertia draws of --draws [default: 0.3].
    #[arg(long)]
    spread: Option<f64>,
    /// Seed of the draws (default: the campaign's, 1 for --draws).
    #[arg(long)]
    seed: Option<u64>,
    /// Nelder–Mead iterations at most.
    #[arg(long, default_value_t = 40)]
    max_iters: u64,
    /// Stop when the simplex's costs agree to this fraction of the start cost (std).
    #[arg(long, default_value_t = 1e-6)]
    tol: f64,
    /// Output directory (created).
    #[arg(short, long)]
    out: PathBuf,
    #[command(flatten)]
    over: Overrides,
}

/// Most draws a trial flies (their scenarios are held: ≈ 11 kB each).
const MAX_DRAWS: u64 = 10_000;
/// Most iterations of the search (each keeps its point: ≈ 0.5 kB).
const MAX_ITERS: u64 = 100_000;

/// The handler of SIGINT, SIGTERM and SIGHUP: the first abandons the evaluation in flight
/// (between lane groups of runs) and ends the search, a
/// second exits at once (no file is half written: they are written at the end, atomically).
fn on_signals() {
    crate::signals::set_handler(|_| {
        if SIGNALS.fetch_add(1, Ordering::SeqCst) == 0 {
            STOP.store(true, Ordering::SeqCst);
            crate::status!(
                "stopping: abandoning the runs in flight, then writing the best point so far (signal again to stop at once)"
            );
        } else {
            crate::outlock::exit_now(i32::from(crate::signals::stopped_code()));
        }
    });
}

fn progress_bar(iters: u64) -> Option<indicatif::ProgressBar> {
    crate::ui::bar(
        iters,
        "{bar:40} {pos}/{len} iterations, {msg}, {elapsed_precise} ETA {eta}",
    )
}

pub(crate) fn tune_cmd(a: TuneArgs) -> Result<ExitCode> {
    let start_time = Instant::now();
    if !(a.tol.is_finite() && a.tol >= 0.0) {
        anyhow::bail!(
            "--tol {}: must be a finite number ≥ 0 (0: stop after --max-iters only)",
            a.tol
        );
    }
    if a.max_iters > MAX_ITERS {
        anyhow::bail!(
            "--max-iters {}: at most {MAX_ITERS} (the search keeps each iteration's point for convergence.csv/svg)",
            a.max_iters
        );
    }
    if let Some(n) = a.draws.filter(|&n| n > MAX_DRAWS) {
        anyhow::bail!(
            "--draws {n}: at most {MAX_DRAWS} (every trial flies every draw, and their scenarios are held)"
        );
    }
    // Settings of the draws, refused rather than ignored where there are none.
    let drawn = a.draws.is_some() || a.campaign.is_some();
    for (flag, given) in [("--stat", a.stat.is_some()), ("--seed", a.seed.is_some())] {
        if given && !drawn {
            anyhow::bail!("{flag} applies to the draws: give --draws N or --campaign");
        }
    }
    if a.spread.is_some() && (a.draws.is_none() || a.campaign.is_some()) {
        anyhow::bail!(
            "--spread applies to the mass and inertia draws of --draws N (a campaign's draws are its own [[param]])"
        );
    }
    let params = TunedParam::parse_list(&a.params).context("in --params")?;
    let weights = Weights::parse(&a.objective).context("in --objective")?;
    let stat = match a.stat.unwrap_or(StatArg::Mean) {
        StatArg::Mean => Stat::Mean,
        StatArg::P95 => Stat::P95,
        StatArg::Max => Stat::Max,
    };
    let campaign = match (&a.campaign, a.draws) {
        (Some(spec), runs) => {
            let (mut c, _) = crate::cmd::campaign::load_campaign(spec, runs)?;
            if c.runs > MAX_DRAWS {
                anyhow::bail!(
                    "campaign `{}` has {} runs: tune flies at most {MAX_DRAWS} draws per trial (give --draws N to take its first N)",
                    c.name,
                    c.runs
                );
            }
            // Its vehicle would be dropped as its base is: the gains tuned on another plant.
            if let Some(v) = &c.vehicle
                && a.over.vehicle.as_deref() != Some(v.as_str())
            {
                anyhow::bail!(
                    "campaign `{}` flies the vehicle `{v}`, but tune flies the tuned scenario's own plant (a --campaign gives its draws, not its base, set or vehicle): give --vehicle {v} to tune on it{}",
                    c.name,
                    a.over
                        .vehicle
                        .as_deref()
                        .map_or(String::new(), |o| format!(" (not {o})"))
                );
            }
            if !c.set.is_empty() {
                crate::status!(
                    "note: campaign `{}`: its base and `set` are not used (the tuned scenario is the base; apply them with --set)",
                    c.name
                );
            }
            if let Some(s) = a.seed {
                c.seed = s;
            }
            Some(c)
        }
        (None, Some(n)) => Some(tune::draws_campaign(
            n,
            a.spread.unwrap_or(0.3),
            a.seed.unwrap_or(1),
        )?),
        (None, None) => None,
    };
    let sc = load_with(&a.scenario, &a.over)?;
    let table = quadctl_sim::scenario::parse_table(&sc.to_toml())?;
    let spec = TuneSpec {
        params,
        objective: Objective {
            weights,
            stat,
            campaign,
        },
        max_iters: a.max_iters,
        tol_rel: a.tol,
    };
    // Refused before the search, not after it. Its own signal handler first (the first signal
    // ends the search gracefully), so the output's removes-on-signal one is not installed.
    on_signals();
    let mut inputs = crate::common::scenario_inputs(&a.scenario, &a.over, &sc);
    inputs.extend(a.campaign.iter().map(std::path::PathBuf::from));
    let od = crate::outdir::OutDir::begin(&a.out, "tune", &crate::outdir::paths(&inputs))?;
    let bar = progress_bar(a.max_iters);
    let r = match tune::tune(&table, &spec, &STOP, &mut |p| {
        if p.iter == 0 {
            let say = || {
                crate::note!(
                    "started: best cost {} after the first {} evaluations; searching (a signal ends the search and writes the best point so far)",
                    quadctl_sim::text::num(p.best),
                    p.evaluations
                )
            };
            match &bar {
                Some(b) => b.suspend(say),
                None => say(),
            }
        }
        if let Some(b) = &bar {
            b.set_position(p.iter);
            b.set_message(format!(
                "best {:.6e}, {} evaluations",
                p.best, p.evaluations
            ));
        }
    }) {
        Ok(r) => r,
        // Stopped before there was a best point: nothing to write.
        Err(_) if STOP.load(Ordering::SeqCst) => {
            crate::status!("interrupted before the start point's cost was known: nothing written");
            return Ok(ExitCode::from(crate::signals::stopped_code()));
        }
        Err(e) => return Err(e).with_context(|| format!("tune of `{}`", a.scenario)),
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let md = tune_outputs::write(od.path(), &spec, &r, &a.scenario, VERSION)?;
    od.commit()?;
    list_written(&a.out);
    if crate::ui::ui().json {
        crate::ui::print_json_file(&a.out.join("tune.json"))?;
    } else {
        print!("{md}");
    }
    crate::say!(
        "{} iterations, {} evaluations ({} runs) in {:.3} s; outputs in {} (`quadctl run {}` flies the tuned scenario)",
        r.iterations,
        r.evaluations,
        r.runs,
        start_time.elapsed().as_secs_f64(),
        a.out.display(),
        a.out.join("tuned.toml").display()
    );
    for (p, x) in r.params.iter().zip(&r.x_best) {
        // Within 1e-6 of the range of a bound: the optimum may lie beyond it.
        let near = |b: f64| (x - b).abs() <= 1e-6 * (p.hi - p.lo);
        if let Some((which, b)) = [("lower", p.lo), ("upper", p.hi)]
            .into_iter()
            .find(|(_, b)| near(*b))
        {
            crate::warn!(
                "`{}` ended at its {which} bound {} ({}): the best point may lie beyond it; widen its range in --params and tune again",
                p.key,
                quadctl_sim::text::num(b),
                quadctl_sim::text::num(*x)
            );
        }
    }
    if r.best.stopped > 0 {
        crate::warn!(
            "at the tuned point {} of {} runs stopped early ({})",
            r.best.stopped,
            r.best.runs,
            r.best.failure.as_deref().unwrap_or("")
        );
    }
    if r.stop == tune::StopReason::Interrupted {
        crate::status!("interrupted: the outputs hold the best point found so far");
        return Ok(ExitCode::from(crate::signals::stopped_code()));
    }
    Ok(ExitCode::SUCCESS)
}
