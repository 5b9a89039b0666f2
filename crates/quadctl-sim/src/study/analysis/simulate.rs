//! Flying a scenario with the standard observers (the recorder and the full-rate statistics) and
//! turning the record into a [`Simulated`]: one run alone, or many on the engine chosen
//! ([`Engine`]: lock-step batches of `f64` or `f32` lanes, or one by one).

use super::*;

/// A finished run: its recorded series (with the `_lp` columns), metrics and outcome.
pub struct Simulated {
    /// The recorded series, `_lp` columns included.
    pub series: TimeSeries,
    /// The metrics of `summary.json`.
    pub metrics: Metrics,
    /// How the run ended.
    pub outcome: RunOutcome,
}

/// The observers of the standard pipeline: the recorder at `sim.record_rate_hz` and the
/// full-rate statistics over the steady window.
pub fn observers(
    sc: &crate::config::Scenario,
    sim: &crate::Simulation,
) -> (crate::record::Recorder, FullRateStats) {
    let capacity = sim.step_count() as usize / sc.record_every() as usize + 2;
    let [w0, w1] = sc.metrics.steady_window_s;
    (
        crate::record::Recorder::new(sc.record_every(), capacity),
        FullRateStats::new((w0, w1), sc.sim.step_s),
    )
}

/// Low-passes the controls of a finished run and computes its metrics.
pub(super) fn finish(
    sc: &crate::config::Scenario,
    obs: (crate::record::Recorder, FullRateStats),
    outcome: RunOutcome,
) -> Simulated {
    let (rec, stats) = obs;
    let (mut series, means) = rec.into_parts();
    add_lowpassed(
        &mut series,
        &means,
        sc.sim.record_rate_hz,
        sc.sim.lowpass_hz,
    );
    let metrics = metrics(&series, &stats, &outcome, &sc.metrics, sc.sim.lowpass_hz);
    Simulated {
        series,
        metrics,
        outcome,
    }
}

/// Builds a scenario, runs it with the recorder and the full-rate statistics, low-passes the
/// controls and computes the metrics: the one pipeline behind `quadctl run` and the tests.
///
/// ```
/// use quadctl_sim::{analysis, presets};
/// let sc = presets::load("xian2015", &["sim.t_final_s=2".into(), "metrics.steady_window_s=[1.0,2.0]".into()])?;
/// let run = analysis::simulate(&sc)?;
/// assert!(run.outcome.error.is_none());
/// assert_eq!(run.series.get("t").len(), 2001); // 1 kHz record, both ends
/// assert!(run.metrics.ev_norm_rms_window < 0.2);
/// # Ok::<(), quadctl_sim::ConfigError>(())
/// ```
pub fn simulate(sc: &crate::config::Scenario) -> Result<Simulated, crate::ConfigError> {
    Ok(simulate_one(sc, &sc.build()?))
}

/// [`simulate`] of a scenario already built (`sim` is `sc.build()`), alone ([`crate::Simulation::run`]).
pub fn simulate_one(sc: &crate::config::Scenario, sim: &crate::Simulation) -> Simulated {
    let mut obs = observers(sc, sim);
    let outcome = sim.run(&mut obs);
    finish(sc, obs, outcome)
}

/// How a set of runs is executed. The `f64` engines give the same bits per run; the `f32`
/// engines give the same bits as each other (the plant, the law and its state in `f32`, the
/// precision a flight computer runs the law in; the reference, disturbances, sensor noise and the
/// mixer in f64, rounded to f32).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Engine {
    /// Up to [`crate::batch::LANES`] runs in lock step ([`crate::batch`]) when they fit (the
    /// same law, reference, step and horizon; any plant, gains, sensors and actuators, sampled
    /// or continuous); the others one by one.
    #[default]
    Batch,
    /// Every run on its own ([`crate::Simulation::run`]).
    Scalar,
    /// Eight runs in lock step in `f32` (`Batch<F32x8>`); every run must be batchable.
    BatchF32,
    /// Every run on its own in `f32` (`Batch<f32>`, the lock-step code at width 1).
    ScalarF32,
}

impl Engine {
    /// The engine that runs lock-step (`lock_step`) or one by one, in `f32` or `f64`.
    pub fn new(lock_step: bool, f32: bool) -> Engine {
        match (lock_step, f32) {
            (true, false) => Engine::Batch,
            (false, false) => Engine::Scalar,
            (true, true) => Engine::BatchF32,
            (false, true) => Engine::ScalarF32,
        }
    }

    /// The engine of a [`name`](Engine::name) (`summary.json`, a run log), if it is one.
    pub fn from_name(name: &str) -> Option<Engine> {
        [
            Engine::Batch,
            Engine::Scalar,
            Engine::BatchF32,
            Engine::ScalarF32,
        ]
        .into_iter()
        .find(|e| e.name() == name)
    }

    /// The name used on the command line and in `summary.json`.
    pub fn name(&self) -> &'static str {
        match self {
            Engine::Batch => "batch",
            Engine::Scalar => "scalar",
            Engine::BatchF32 => "batch-f32",
            Engine::ScalarF32 => "scalar-f32",
        }
    }

    /// How many runs the engine advances together (campaigns group runs by it).
    pub fn lanes(&self) -> usize {
        match self {
            Engine::Batch => crate::batch::LANES,
            Engine::BatchF32 => 8,
            Engine::Scalar | Engine::ScalarF32 => 1,
        }
    }

    /// Whether the engine runs in `f32`.
    pub fn is_f32(&self) -> bool {
        matches!(self, Engine::BatchF32 | Engine::ScalarF32)
    }

    /// Why `sim` cannot run on this engine (`f32` engines take only batchable runs; the `f64`
    /// engines take every run).
    pub fn accepts(&self, sim: &crate::Simulation) -> Result<(), &'static str> {
        // The check is the batch itself (batchable, and the law's gains valid in f32).
        match self.is_f32() {
            true => crate::batch::Batch::<f32>::new(std::slice::from_ref(sim)).map(|_| ()),
            false => Ok(()),
        }
    }
}

/// The runs of `sims` advanced together on `engine`'s lock-step batch, when they fit.
pub(super) fn lockstep(sims: &[crate::Simulation], engine: Engine) -> Option<Box<dyn LockstepRun>> {
    use crate::batch::Batch;
    use quadctl_core::scalar::{F32x8, F64x4};
    fn boxed<T: LockstepRun + 'static>(r: Result<T, &'static str>) -> Option<Box<dyn LockstepRun>> {
        r.ok().map(|b| Box::new(b) as Box<dyn LockstepRun>)
    }
    match engine {
        // One run alone is cheaper at width 1 than in a batch of mostly empty lanes.
        Engine::Batch if sims.len() > 1 => boxed(Batch::<F64x4>::new(sims)),
        Engine::Batch | Engine::Scalar => None,
        Engine::BatchF32 if sims.len() > 1 => boxed(Batch::<F32x8>::new(sims)),
        Engine::BatchF32 | Engine::ScalarF32 => boxed(Batch::<f32>::new(sims)),
    }
}

/// The observers of a campaign run ([`observers`]).
pub(super) type Observers = (crate::record::Recorder, FullRateStats);

/// A lock-step batch of any lane type, run with the campaign's observers.
pub(super) trait LockstepRun {
    fn run_obs(&self, obs: &mut [Observers]) -> Vec<crate::RunOutcome>;
}

impl<S: crate::batch::EngineLane> LockstepRun for crate::batch::Batch<S> {
    fn run_obs(&self, obs: &mut [Observers]) -> Vec<crate::RunOutcome> {
        self.run(obs)
    }
}

/// [`simulate`] for scenarios already built, [`Engine::lanes`] at a time on the lock-step
/// engine where they fit; one result per run, in order. With an `f32` engine every run must be
/// accepted ([`Engine::accepts`]); a group that does not fit one batch runs one by one in `f32`.
pub fn simulate_built(
    runs: &[(&crate::config::Scenario, crate::Simulation)],
    engine: Engine,
) -> Vec<Simulated> {
    let lanes = engine.lanes();
    if runs.is_empty() {
        return Vec::new();
    }
    if runs.len() > lanes {
        return runs
            .chunks(lanes)
            .flat_map(|c| simulate_built(c, engine))
            .collect();
    }
    let sims: Vec<crate::Simulation> = runs.iter().map(|(_, s)| s.clone()).collect();
    let mut batch = lockstep(&sims, engine);
    if batch.is_none() && engine.is_f32() && runs.len() > 1 {
        return runs
            .chunks(1)
            .flat_map(|c| simulate_built(c, engine))
            .collect();
    }
    assert!(
        batch.is_some() || !engine.is_f32(),
        "an f32 engine was given a run it does not accept (check Engine::accepts first)"
    );
    let batch = batch.take();
    match batch {
        Some(b) => {
            let mut obs: Vec<_> = runs.iter().map(|(sc, s)| observers(sc, s)).collect();
            let outs = b.run_obs(&mut obs);
            runs.iter()
                .zip(obs)
                .zip(outs)
                .map(|(((sc, _), o), out)| finish(sc, o, out))
                .collect()
        }
        None => runs.iter().map(|(sc, sim)| simulate_one(sc, sim)).collect(),
    }
}
