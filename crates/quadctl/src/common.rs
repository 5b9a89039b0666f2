//! What the subcommands share: loading a scenario, running it with its outputs, the run line and
//! the guard exit code.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use quadctl_report::claims;
use quadctl_report::figures;
use quadctl_report::output;
use quadctl_report::report::PresetResult;
use quadctl_sim::analysis;
use quadctl_sim::config::Scenario;
use quadctl_sim::front;

/// `--set KEY=VALUE`, shared by every command that runs scenarios.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct Overrides {
    /// Override a key, e.g. `--set controller.k1z_n=28` (repeatable; values are TOML; applied to
    /// every run of the command, in order: of a key given twice the last is flown).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Fly on another vehicle: a built-in (`quadctl presets` lists them) or a vehicle file
    /// (`quadctl show vehicle:crazyflie2` shows the form). Applied after `--set`: it replaces
    /// the plant's and actuators' vehicle keys and moves gains and disturbances by the
    /// similarity rule of docs/vehicles.md (see --vehicle-scaling).
    #[arg(long, value_name = "NAME|FILE")]
    pub(crate) vehicle: Option<String>,
    /// With --vehicle: `similar` scales the gains and disturbances from the scenario's vehicle to
    /// the new one (the same error dynamics); `none` keeps them as written (N, N·m).
    #[arg(long, value_enum, default_value = "similar", requires = "vehicle")]
    pub(crate) vehicle_scaling: VehicleScalingArg,
}

/// `--vehicle-scaling`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub(crate) enum VehicleScalingArg {
    /// Gains and disturbances by the similarity rule.
    Similar,
    /// Gains and disturbances as written.
    None,
}

impl Overrides {
    /// The vehicle of `--vehicle`, if any: a built-in name or a vehicle file.
    pub(crate) fn vehicle(&self) -> Result<Option<quadctl_sim::vehicle::VehicleConfig>> {
        let Some(spec) = &self.vehicle else {
            return Ok(None);
        };
        Ok(Some(front::vehicle(spec).context("--vehicle")?))
    }

    fn scaling(&self) -> quadctl_sim::transfer::VehicleScaling {
        match self.vehicle_scaling {
            VehicleScalingArg::Similar => quadctl_sim::transfer::VehicleScaling::Similar,
            VehicleScalingArg::None => quadctl_sim::transfer::VehicleScaling::None,
        }
    }

    /// `sc` on the `--vehicle`, if one is given (validated).
    pub(crate) fn on_vehicle(&self, sc: Scenario) -> Result<Scenario> {
        let Some(v) = self.vehicle()? else {
            return Ok(sc);
        };
        front::on_vehicle(sc, &v, self.scaling()).map_err(|e| self.name_vehicle(e))
    }

    /// `e` with the `--vehicle` as given (a file's path) when the vehicle is its cause.
    fn name_vehicle(&self, e: front::FrontError) -> anyhow::Error {
        match (&e, &self.vehicle) {
            (front::FrontError::Moving { .. }, Some(spec)) => {
                anyhow::Error::new(e).context(format!("--vehicle `{spec}`"))
            }
            _ => e.into(),
        }
    }
}

/// Loads a scenario with `--set`, then moves it onto `--vehicle` ([`front::load_scenario`]).
pub(crate) fn load_with(spec: &str, over: &Overrides) -> Result<Scenario> {
    let src = front::source(spec, front::What::Scenario)?;
    let v = over.vehicle()?;
    let sc = front::load_scenario(&src, &over.set, v.as_ref(), over.scaling())
        .map_err(|e| over.name_vehicle(e))?;
    note_reference_ends(&sc);
    Ok(sc)
}

/// A reference that stops moving before the run ends (a CSV shorter than the run, held at its
/// last row; a step that starts after the end) is valid, and deserves a word.
fn note_reference_ends(sc: &Scenario) {
    use quadctl_sim::trajectory::TrajectoryRef;
    let t_final = sc.sim.t_final_s;
    let num = quadctl_sim::text::num;
    match &sc.reference.trajectory {
        Some(t @ TrajectoryRef::Csv { path, .. }) => {
            if let Ok(tr) = t.build("reference")
                && let Some([_, b]) = tr.knot_span_s()
                && b < t_final
            {
                crate::note!(
                    "the CSV trajectory `{path}` ends at {} s, before the run's end ({} s): it is held at its last row after it",
                    quadctl_sim::text::approx(b),
                    num(t_final)
                );
            }
        }
        Some(TrajectoryRef::Step { start_s, .. }) if *start_s >= t_final => {
            crate::note!(
                "the step starts at reference.start_s = {} s, at or after the run's end ({} s): the run holds its start point",
                num(*start_s),
                num(t_final)
            );
        }
        _ => {}
    }
}

/// The files a scenario command reads: the scenario file (not a preset name), the `--vehicle`
/// file and a CSV trajectory. Its `--out` may not be, hold or lie inside any of them
/// ([`crate::outdir::check_inputs`]).
pub(crate) fn scenario_inputs(spec: &str, over: &Overrides, sc: &Scenario) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = [Some(spec), over.vehicle.as_deref()]
        .into_iter()
        .flatten()
        .map(PathBuf::from)
        .filter(|p| p.is_file())
        .collect();
    if let Some(quadctl_sim::trajectory::TrajectoryRef::Csv { path, .. }) = &sc.reference.trajectory
    {
        v.push(PathBuf::from(path));
    }
    v
}

pub(crate) const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The TOML text of a preset name or a scenario file.
pub(crate) fn scenario_text(spec: &str) -> Result<String> {
    Ok(front::source(spec, front::What::Scenario)?.text)
}

/// `; did you mean `x`?` for the nearest of `names` to `given`, or nothing.
pub(crate) fn did_you_mean<'a>(given: &str, names: impl IntoIterator<Item = &'a str>) -> String {
    front::did_you_mean(given, names)
}

/// Sizes rayon's pool for `-j N` (capped to the cores, with a note); all cores without it.
pub(crate) fn init_threads() -> Result<()> {
    let Some(asked) = crate::ui::ui().threads else {
        return Ok(());
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let n = match asked {
        0 => anyhow::bail!("--threads 0: give at least 1 (leave it out for all {cores} cores)"),
        t if t > cores => {
            crate::note!(
                "--threads {t} is more than the {cores} cores of this machine: using {cores} (more threads would not run faster, and each holds runs in memory)"
            );
            cores
        }
        t => t,
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .context("cannot start the worker threads")
}

/// Lists the files under `dir` on stderr (`-v`).
pub(crate) fn list_written(dir: &Path) {
    if crate::ui::ui().verbose == 0 {
        return;
    }
    fn walk(d: &Path, out: &mut Vec<std::path::PathBuf>) {
        let Ok(rd) = std::fs::read_dir(d) else {
            return;
        };
        let mut entries: Vec<_> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, out);
            } else {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(dir, &mut files);
    eprintln!("wrote {} files in {}:", files.len(), dir.display());
    for f in files {
        let size = std::fs::metadata(&f).map_or(0, |m| m.len());
        eprintln!("  {} ({size} B)", f.display());
    }
}

/// Loads a scenario from a preset name or a file path, with `set`, validated.
pub(crate) fn load(spec: &str, set: &[String]) -> Result<Scenario> {
    let src = front::source(spec, front::What::Scenario)?;
    Ok(front::load_scenario(
        &src,
        set,
        None,
        quadctl_sim::transfer::VehicleScaling::None,
    )?)
}

pub(crate) fn toml_text<T: serde::Serialize>(v: &T) -> String {
    quadctl_sim::text::compact_toml_floats(&toml::to_string(v).expect("config serialises"))
}

/// Runs a scenario and writes the outputs of `quadctl run` into `out`.
pub(crate) fn execute(
    sc: &Scenario,
    out: &Path,
    with_figures: bool,
    rel_prefix: &str,
) -> Result<PresetResult> {
    // `sc` was validated by `load`: a rejected scenario creates no output.
    execute_built(sc, &sc.build()?, out, with_figures, rel_prefix)
}

/// Refuses, before it starts, a run whose time series would not fit in memory
/// ([`front::check_record_memory`]).
pub(crate) fn check_record_memory(sc: &Scenario, sim: &quadctl_sim::Simulation) -> Result<()> {
    Ok(front::check_record_memory(sc, sim)?)
}

/// [`execute_built`] with the time series written in `format`.
pub(crate) fn execute_as(
    sc: &Scenario,
    out: &Path,
    with_figures: bool,
    format: output::SeriesFormat,
) -> Result<PresetResult> {
    execute_built_as(sc, &sc.build()?, out, with_figures, "", format)
}

/// [`execute`] of a scenario already built (`sim` is `sc.build()`).
pub(crate) fn execute_built(
    sc: &Scenario,
    sim: &quadctl_sim::Simulation,
    out: &Path,
    with_figures: bool,
    rel_prefix: &str,
) -> Result<PresetResult> {
    execute_built_as(
        sc,
        sim,
        out,
        with_figures,
        rel_prefix,
        output::SeriesFormat::Csv,
    )
}

fn execute_built_as(
    sc: &Scenario,
    sim: &quadctl_sim::Simulation,
    out: &Path,
    with_figures: bool,
    rel_prefix: &str,
    format: output::SeriesFormat,
) -> Result<PresetResult> {
    check_record_memory(sc, sim)?;
    quadctl_report::output::create_dir_all(out)
        .with_context(|| format!("cannot create output directory `{}`", out.display()))?;
    let analysis::Simulated {
        series: ts,
        metrics,
        ..
    } = analysis::simulate_one(sc, sim);
    output::write_run_as(out, sc, &ts, &metrics, VERSION, format)?;
    let mut figs = Vec::new();
    if with_figures {
        let dir = out.join("figures");
        quadctl_report::output::create_dir_all(&dir)
            .with_context(|| format!("cannot create `{}`", dir.display()))?;
        // A position trajectory: its path (from above, from the side, in 3-D) and error first.
        if let Some(pf) = quadctl_report::paths::path_figure(&ts, &sc.name) {
            let [views, three] = pf.write(&dir)?;
            for (stem, svg) in [("path_views", views), ("path_3d", three)] {
                let rel = format!("{rel_prefix}figures/{stem}.svg");
                figs.push((format!("{} ({stem})", pf.title), rel, svg));
            }
        }
        let error = quadctl_report::paths::error_figure(&ts, &sc.name);
        for f in error
            .into_iter()
            .chain(figures::paper_figures(&ts, &sc.name))
        {
            let svg = figures::write(&f, &dir)?;
            figs.push((
                f.title.clone(),
                format!("{rel_prefix}figures/{}.svg", f.file_stem),
                svg,
            ));
        }
    }
    let verdicts = claims::evaluate_built(&metrics, sc, Some(sim));
    Ok(PresetResult {
        name: sc.name.clone(),
        description: sc.description.clone(),
        metrics,
        verdicts,
        figures: figs,
    })
}

/// The terminal line of `quadctl run` (and replay); exit 2 when a guard stopped the run.
pub(crate) fn finish_run(
    name: &str,
    m: &quadctl_sim::analysis::Metrics,
    start: Instant,
    out: &Path,
) -> Result<ExitCode> {
    list_written(out);
    if crate::ui::ui().json {
        crate::ui::print_json_file(&out.join("summary.json"))?;
    }
    // A run stopped before its first step has no time per step to show.
    let per_step = if m.steps == 0 {
        String::new()
    } else {
        format!(
            " ({:.0} ns/step)",
            1e9 * m.integrate_seconds / m.steps as f64
        )
    };
    crate::say!(
        "{}: {} RK4 steps integrated in {:.3} s{per_step}; total {:.3} s; outputs in {}",
        name,
        m.steps,
        m.integrate_seconds,
        start.elapsed().as_secs_f64(),
        out.display()
    );
    warn_not_computed(name, m);
    if let Some(f) = &m.failure {
        eprintln!(
            "{} run stopped {f}; data up to the failure written to {}",
            crate::ui::error_prefix(),
            out.display()
        );
        return Ok(ExitCode::from(2));
    }
    Ok(ExitCode::SUCCESS)
}

/// Says which metrics could not be computed (null in `summary.json`) and why.
pub(crate) fn warn_not_computed(name: &str, m: &quadctl_sim::analysis::Metrics) {
    let mut by_reason: std::collections::BTreeMap<&str, Vec<&str>> = Default::default();
    for (k, why) in &m.not_computed {
        by_reason.entry(why.as_str()).or_default().push(k.as_str());
    }
    for (why, keys) in by_reason {
        crate::warn!("{name}: not computed ({why}): {}", keys.join(", "));
    }
    // A window the run covers in part: its metrics are over that part, which deserves a word
    // (one wholly after the end is not computed, above).
    let [w0, w1] = m.window_s;
    let num = quadctl_sim::text::num;
    if w0 < m.t_end_s && w1 > m.t_end_s * (1.0 + 1e-9) {
        crate::warn!(
            "{name}: the steady window [{}, {}] s ends after the run ({} s): its metrics are over [{}, {}] s",
            num(w0),
            num(w1),
            num(m.t_end_s),
            num(w0),
            num(m.t_end_s)
        );
    }
}

/// The exit of a command that ran several scenarios, once all its outputs are written: 0, or 2
/// when a guard stopped any run, with each stopped run and its reason on stderr.
pub(crate) fn guard_exit(stopped: &[(String, String)]) -> ExitCode {
    if stopped.is_empty() {
        return ExitCode::SUCCESS;
    }
    eprintln!(
        "{} {} run{} stopped early by a guard (data up to each failure written):",
        crate::ui::error_prefix(),
        stopped.len(),
        if stopped.len() == 1 { "" } else { "s" }
    );
    for (who, why) in stopped {
        eprintln!("  {who}: stopped {why}");
    }
    ExitCode::from(2)
}

/// `(label, failure)` of a run that a guard stopped.
pub(crate) fn stopped_run(
    label: impl Into<String>,
    m: &analysis::Metrics,
) -> Option<(String, String)> {
    m.failure.as_ref().map(|f| (label.into(), f.clone()))
}
