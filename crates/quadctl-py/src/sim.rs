//! Scenarios, runs, studies and campaigns: the same functions the CLI calls, with the GIL
//! released while they compute.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use quadctl_report::campaign_outputs::{Column, Table};
use quadctl_report::output::{self, Summary};
use quadctl_sim::analysis::{self, Engine, Metrics};
use quadctl_sim::campaign::{self, CampaignConfig, Hooks};
use quadctl_sim::reference::{AltitudeReference, AttitudeReference};
use quadctl_sim::{presets, vehicle};

use crate::convert::{self, config_error, error, scenario};

/// The version written into `summary.json` and `resolved.toml`: the CLI's.
const VERSION: &str = env!("CARGO_PKG_VERSION");

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(presets_list, m)?)?;
    m.add_function(wrap_pyfunction!(show, m)?)?;
    m.add_function(wrap_pyfunction!(resolve, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(reference, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(campaign_run, m)?)?;
    Ok(())
}

/// `{"scenarios": [(name, description)], "campaigns": [...], "vehicles": [...]}`.
#[pyfunction(name = "presets")]
fn presets_list(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("scenarios", presets::PRESETS.to_vec())?;
    d.set_item("campaigns", presets::CAMPAIGNS.to_vec())?;
    let vehicles: Vec<(&str, String)> = vehicle::VEHICLES
        .iter()
        .map(|(n, _)| {
            let v = vehicle::builtin(n)
                .map(|v| v.description)
                .unwrap_or_default();
            (*n, v)
        })
        .collect();
    d.set_item("vehicles", vehicles)?;
    Ok(d)
}

/// The TOML text of a scenario preset, a campaign preset, or `vehicle:NAME`.
#[pyfunction]
fn show(name: &str) -> PyResult<String> {
    if let Some(v) = name.strip_prefix("vehicle:") {
        return vehicle::vehicle_text(v)
            .map(str::to_string)
            .ok_or_else(|| config_error(format!("no built-in vehicle `{v}`")));
    }
    presets::text(name)
        .or_else(|| presets::campaign_text(name))
        .map(str::to_string)
        .ok_or_else(|| config_error(format!("no scenario or campaign preset `{name}`")))
}

/// The scenario as `quadctl run` would fly it (`set` and `vehicle` applied), as TOML.
#[pyfunction]
#[pyo3(signature = (scenario_spec, set=None, vehicle=None, vehicle_scaling="similar"))]
fn resolve(
    scenario_spec: &Bound<'_, PyAny>,
    set: Option<&Bound<'_, PyAny>>,
    vehicle: Option<&Bound<'_, PyAny>>,
    vehicle_scaling: &str,
) -> PyResult<String> {
    Ok(scenario(scenario_spec, set, vehicle, vehicle_scaling)?.to_toml())
}

/// `summary.json`'s text of a run.
fn summary_json(name: &str, seed: u64, m: &Metrics) -> String {
    serde_json::to_string(&Summary {
        scenario: name,
        quadctl_version: VERSION,
        seed,
        metrics: m,
    })
    .expect("metrics serialise")
}

/// One run: loads, builds (validating), integrates with the GIL released; with `out`, writes
/// `timeseries.csv`, `summary.json` and `resolved.toml` as `quadctl run` does (the same
/// writers). Returns the columns as numpy arrays (the recorded vectors moved into them).
#[pyfunction]
#[pyo3(signature = (scenario_spec, set=None, vehicle=None, vehicle_scaling="similar", out=None))]
fn run<'py>(
    py: Python<'py>,
    scenario_spec: &Bound<'py, PyAny>,
    set: Option<&Bound<'py, PyAny>>,
    vehicle: Option<&Bound<'py, PyAny>>,
    vehicle_scaling: &str,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = scenario(scenario_spec, set, vehicle, vehicle_scaling)?;
    let sim = sc.build().map_err(config_error)?;
    quadctl_sim::front::check_record_memory(&sc, &sim).map_err(config_error)?;
    let simulated = py.detach(|| analysis::simulate_one(&sc, &sim));
    if let Some(dir) = &out {
        let w = || -> Result<(), String> {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create output directory `{}`: {e}", dir.display()))?;
            output::write_run(dir, &sc, &simulated.series, &simulated.metrics, VERSION)
                .map_err(|e| e.to_string())
        };
        py.detach(w).map_err(|e| error("OutputError", e))?;
    }
    let m = &simulated.metrics;
    let d = PyDict::new(py);
    d.set_item("name", &sc.name)?;
    d.set_item("summary_json", summary_json(&sc.name, sc.seed, m))?;
    d.set_item("resolved", sc.to_toml())?;
    d.set_item("completed", m.completed)?;
    d.set_item("t_end_s", m.t_end_s)?;
    d.set_item("failure", m.failure.clone())?;
    d.set_item("guard", simulated.outcome.error.map(|e| e.guard_name()))?;
    d.set_item("steps", m.steps)?;
    d.set_item("integrate_seconds", m.integrate_seconds)?;
    let ts = simulated.series;
    let names = PyList::new(py, &ts.names)?;
    let arrays = PyList::empty(py);
    for c in ts.cols {
        arrays.append(c.into_pyarray(py))?;
    }
    d.set_item("columns", names)?;
    d.set_item("arrays", arrays)?;
    Ok(d)
}

/// The scenario's reference at times `t` (s), the engine's own: `omega_d`, `omega_d_dot` (n×3,
/// rad/s, rad/s²) of the attitude reference, `z_d`, `zdot_d`, `zddot_d` (n) of the altitude
/// reference; on a position trajectory `x_d`, `y_d`, `z_d` and their first two derivatives
/// (`xdot_d`, …, `zddot_d`) and `yaw_d` are the trajectory's, and `omega_d`, `omega_d_dot` are
/// NaN (the position loop makes the attitude reference from the measured state: a run records
/// it). Without a trajectory `x_d`, `y_d` (and their derivatives) and `yaw_d` are NaN.
#[pyfunction]
#[pyo3(signature = (scenario_spec, t, set=None))]
fn reference<'py>(
    py: Python<'py>,
    scenario_spec: &Bound<'py, PyAny>,
    t: Vec<f64>,
    set: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = scenario(scenario_spec, set, None, "similar")?;
    let sim = sc.build().map_err(config_error)?;
    let n = t.len();
    let (mut wd, mut wdd) = (Vec::with_capacity(3 * n), Vec::with_capacity(3 * n));
    // p_d, ṗ_d, p̈_d per axis, and ψ_d.
    let mut p: [[Vec<f64>; 3]; 3] = Default::default();
    let mut yaw = Vec::with_capacity(n);
    for &ti in &t {
        match sim.trajectory() {
            Some(tr) => {
                let f = tr.at(ti);
                for (k, v) in p.iter_mut().zip([f.p_m, f.v_m_s, f.a_m_s2]) {
                    for (axis, x) in k.iter_mut().zip(v.iter()) {
                        axis.push(*x);
                    }
                }
                yaw.push(f.yaw_rad);
                wd.extend([f64::NAN; 3]);
                wdd.extend([f64::NAN; 3]);
            }
            None => {
                let (w, a) = sim.attitude_ref().rates(ti);
                wd.extend([w.x, w.y, w.z]);
                wdd.extend([a.x, a.y, a.z]);
                let r = sim.altitude_ref().at(ti);
                for (k, v) in [r.z_m, r.zdot_m_s, r.zddot_m_s2].into_iter().enumerate() {
                    p[k][0].push(f64::NAN);
                    p[k][1].push(f64::NAN);
                    p[k][2].push(v);
                }
                yaw.push(f64::NAN);
            }
        }
    }
    let d = PyDict::new(py);
    d.set_item("omega_d", wd.into_pyarray(py).reshape([n, 3])?)?;
    d.set_item("omega_d_dot", wdd.into_pyarray(py).reshape([n, 3])?)?;
    for (k, order) in p.into_iter().zip(["", "dot", "ddot"]) {
        for (v, axis) in k.into_iter().zip(["x", "y", "z"]) {
            d.set_item(format!("{axis}{order}_d"), v.into_pyarray(py))?;
        }
    }
    d.set_item("yaw_d", yaw.into_pyarray(py))?;
    Ok(d)
}

/// The paper's gain conditions (82) and (46) for the scenario, as `quadctl check`.
#[pyfunction]
#[pyo3(signature = (scenario_spec, set=None, vehicle=None, vehicle_scaling="similar"))]
fn check<'py>(
    py: Python<'py>,
    scenario_spec: &Bound<'py, PyAny>,
    set: Option<&Bound<'py, PyAny>>,
    vehicle: Option<&Bound<'py, PyAny>>,
    vehicle_scaling: &str,
) -> PyResult<Bound<'py, PyList>> {
    let sc = scenario(scenario_spec, set, vehicle, vehicle_scaling)?;
    let conditions = py
        .detach(|| quadctl_sim::check::check(&sc))
        .map_err(config_error)?;
    let out = PyList::empty(py);
    for c in conditions {
        let d = PyDict::new(py);
        d.set_item("name", c.name)?;
        d.set_item("sup", c.sup)?;
        d.set_item("sup_rate", c.sup_rate)?;
        d.set_item("bound", c.bound)?;
        d.set_item("gain", c.gain)?;
        d.set_item("margin", c.margin)?;
        d.set_item("holds", c.holds)?;
        d.set_item("suggested", c.suggested)?;
        out.append(d)?;
    }
    Ok(out)
}

/// Every controller on the scenario (each with its default gains on the scenario's plant, as
/// `quadctl compare`): rows of `(controller, measures, summary_json)`.
#[pyfunction]
#[pyo3(signature = (scenario_spec, controllers=None, set=None, vehicle=None, vehicle_scaling="similar"))]
fn compare<'py>(
    py: Python<'py>,
    scenario_spec: &Bound<'py, PyAny>,
    controllers: Option<Vec<String>>,
    set: Option<&Bound<'py, PyAny>>,
    vehicle: Option<&Bound<'py, PyAny>>,
    vehicle_scaling: &str,
) -> PyResult<Vec<(String, String, String)>> {
    let base = scenario(scenario_spec, set, vehicle, vehicle_scaling)?;
    let controllers =
        controllers.unwrap_or_else(|| quadctl_sim::compare::default_controllers(&base));
    quadctl_sim::compare::check_set_reaches(&base, &convert::overrides(set)?, &controllers)
        .map_err(config_error)?;
    let entries = py
        .detach(|| {
            quadctl_sim::compare::run(&base, &[(base.name.clone(), Vec::new())], &controllers)
        })
        .map_err(config_error)?;
    Ok(entries
        .iter()
        .map(|e| {
            (
                e.controller.clone(),
                format!("{:?}", e.measures),
                summary_json(&e.config.name, e.config.seed, e.metrics()),
            )
        })
        .collect())
}

/// One key over values (TOML text each), as `quadctl sweep`: rows of `(value, summary_json)`.
#[pyfunction]
#[pyo3(signature = (scenario_spec, key, values, set=None))]
fn sweep(
    py: Python<'_>,
    scenario_spec: &Bound<'_, PyAny>,
    key: &str,
    values: Vec<String>,
    set: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<(String, String)>> {
    let src = convert::source(scenario_spec, quadctl_sim::front::What::Scenario)?;
    let set = convert::overrides(set)?;
    let points = py
        .detach(|| quadctl_sim::sweep::sweep(&src.text, &set, key, &values))
        .map_err(config_error)?;
    Ok(points
        .iter()
        .map(|p| {
            (
                p.value.clone(),
                summary_json(&p.scenario.name, p.scenario.seed, &p.metrics),
            )
        })
        .collect())
}

/// Reads a campaign (preset, file or dict) and its base scenario.
fn load_campaign(spec: &Bound<'_, PyAny>, runs: Option<u64>) -> PyResult<(CampaignConfig, String)> {
    let src = convert::source(spec, quadctl_sim::front::What::Campaign)?;
    quadctl_sim::front::load_campaign(&src, runs).map_err(config_error)
}

/// A campaign's rows as columns `{name: numpy array or list}` in the order of `runs.csv`, the
/// runs done and failed. Runs on rayon (`threads`, default all cores) with the GIL released;
/// Ctrl-C (or any Python signal handler that raises) stops starting new runs, and the error is
/// `quadctl.errors.Interrupted` with the finished rows attached.
#[pyfunction]
#[pyo3(signature = (spec, runs=None, precision="f64", engine="batch", threads=None))]
fn campaign_run<'py>(
    py: Python<'py>,
    spec: &Bound<'py, PyAny>,
    runs: Option<u64>,
    precision: &str,
    engine: &str,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let (cfg, base) = load_campaign(spec, runs)?;
    let f32 = match precision {
        "f64" => false,
        "f32" => true,
        p => {
            return Err(config_error(format!(
                "precision `{p}`: expected \"f64\" or \"f32\""
            )));
        }
    };
    let batch = match engine {
        "batch" => true,
        "scalar" => false,
        e => {
            return Err(config_error(format!(
                "engine `{e}`: expected \"batch\" or \"scalar\""
            )));
        }
    };
    let eng = Engine::new(batch, f32);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| config_error(format!("threads: {e}")))?;
    // Checked as the CLI checks it (the rows come back whole, as the CLI's final outputs hold
    // them: bounded the same way).
    campaign::check_before_flying(&cfg, &base, 0..cfg.runs, eng, pool.current_num_threads())
        .map_err(config_error)?;
    let stop = AtomicBool::new(false);
    let done = AtomicU64::new(0);
    let progress = |d: u64, _failed: u64| done.store(d, Ordering::Relaxed);
    let start = Instant::now();
    // The campaign runs on a worker thread; this (Python's) thread looks at its signals between
    // naps with the GIL released, and turns a raised KeyboardInterrupt into a stop.
    let (result, interrupted) = std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let hooks = Hooks {
                stop: &stop,
                progress: &progress,
            };
            pool.install(|| campaign::run_with(&cfg, &base, 0..cfg.runs, &hooks, eng))
        });
        let mut interrupted = None;
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(20)));
            if interrupted.is_none()
                && let Err(e) = py.check_signals()
            {
                stop.store(true, Ordering::Relaxed);
                interrupted = Some(e);
            }
        }
        (worker.join(), interrupted)
    });
    let rows = match result {
        Ok(r) => r.map_err(config_error)?,
        Err(_) => return Err(error("QuadctlError", "the campaign's worker panicked")),
    };
    let table = Table::from_rows(&rows);
    let d = table_dict(py, table)?;
    d.set_item("name", cfg.name.clone())?;
    d.set_item("wall_seconds", start.elapsed().as_secs_f64())?;
    d.set_item("planned", cfg.runs)?;
    if let Some(e) = interrupted {
        let exc = error(
            "Interrupted",
            format!(
                "campaign `{}` stopped after {} of {} runs",
                cfg.name.clone(),
                rows.len(),
                cfg.runs
            ),
        );
        exc.value(py).setattr("partial", d)?;
        exc.value(py).setattr("cause", e.value(py))?;
        return Err(exc);
    }
    Ok(d)
}

/// The table's columns: `run` (uint64), `outcome`, `failure` (str), then every named column
/// (float64 / uint64 / bool arrays, str lists), under `columns` (ordered names) and `data`.
fn table_dict(py: Python<'_>, t: Table) -> PyResult<Bound<'_, PyDict>> {
    let names = PyList::empty(py);
    let data = PyDict::new(py);
    names.append("run")?;
    data.set_item("run", t.run.into_pyarray(py))?;
    names.append("outcome")?;
    data.set_item("outcome", t.outcome)?;
    names.append("failure")?;
    data.set_item("failure", t.failure)?;
    for (n, c) in t.names.into_iter().zip(t.columns) {
        names.append(&n)?;
        match c {
            Column::Float(v) => data.set_item(&n, v.into_pyarray(py))?,
            Column::UInt(v) => data.set_item(&n, v.into_pyarray(py))?,
            Column::Bool(v) => data.set_item(&n, v.into_pyarray(py))?,
            Column::Text(v) => data.set_item(&n, v)?,
        }
    }
    let d = PyDict::new(py);
    d.set_item("columns", names)?;
    d.set_item("data", data)?;
    Ok(d)
}
