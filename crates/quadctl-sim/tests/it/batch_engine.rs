//! The lock-step engine (`quadctl_sim::batch`) against the scalar runner: every lane must see,
//! record and stop exactly as the scalar run of the same scenario, bit for bit.

use quadctl_core::scalar::F32x8;
use quadctl_core::scalar::F64x4;
use quadctl_sim::analysis::observers;
use quadctl_sim::batch::{Batch, batchable};
use quadctl_sim::presets;
use quadctl_sim::record::{FullRateStats, Recorder};
use quadctl_sim::runner::{Observer, StartView, StepView};
use quadctl_sim::{RunOutcome, Scenario, Simulation};

const SAMPLED: [&str; 4] = [
    "controller.mode=\"sampled\"",
    "controller.rate_hz=1000",
    "sim.step_s=1e-3",
    "sim.record_rate_hz=100",
];

fn scenario(extra: &[&str]) -> Scenario {
    let sets: Vec<String> = SAMPLED.iter().chain(extra).map(|s| s.to_string()).collect();
    presets::load("xian2015", &sets).unwrap()
}

type Obs = (Recorder, FullRateStats);

/// Weak gains against a large initial error: the run diverges and a guard trips.
const WEAK_GAINS: [&str; 4] = [
    "controller.k1=[0.01, 0.01, 0.01]",
    "controller.k2=0.5",
    "initial.q=[0.15, 0.2, 0.1, 0.96]",
    "disturbance.torque_nm[0].amplitude=20.0",
];

fn same_outcome(a: &RunOutcome, b: &RunOutcome) {
    assert_eq!((a.steps, a.t_end_s, a.error), (b.steps, b.t_end_s, b.error));
}

fn check(scs: &[Scenario]) {
    let sims: Vec<Simulation> = scs.iter().map(|s| s.build().unwrap()).collect();
    batchable(&sims).unwrap();
    let batch = Batch::<F64x4>::new(&sims).unwrap();
    let mut obs: Vec<Obs> = scs
        .iter()
        .zip(&sims)
        .map(|(s, m)| observers(s, m))
        .collect();
    let outs = batch.run(&mut obs);
    // The baseline-ISA build of the kernel (SSE2 on x86-64) gives the same bits as the dispatched one.
    let mut obs_p: Vec<Obs> = scs
        .iter()
        .zip(&sims)
        .map(|(s, m)| observers(s, m))
        .collect();
    let outs_p = batch.run_portable(&mut obs_p);
    for (i, (a, b)) in obs.iter().zip(&obs_p).enumerate() {
        same_outcome(&outs[i], &outs_p[i]);
        assert_eq!(a.1, b.1, "lane {i}: portable vs dispatched statistics");
        let bits = |t: &quadctl_sim::TimeSeries| -> Vec<Vec<u64>> {
            t.cols
                .iter()
                .map(|c| c.iter().map(|x| x.to_bits()).collect())
                .collect()
        };
        assert_eq!(
            bits(&a.0.series()),
            bits(&b.0.series()),
            "lane {i}: portable vs dispatched series"
        );
    }
    for (i, (sc, sim)) in scs.iter().zip(&sims).enumerate() {
        let mut o = observers(sc, sim);
        let scalar = sim.run(&mut o);
        same_outcome(&outs[i], &scalar);
        same_series(&obs[i], &o, &format!("lane {i} vs scalar"));
        // The lock-step engine at width 1 is the scalar run too.
        let mut o1 = vec![observers(sc, sim)];
        let one = Batch::<f64>::new(std::slice::from_ref(sim))
            .unwrap()
            .run(&mut o1);
        same_outcome(&one[0], &scalar);
        same_series(&o1[0], &o, &format!("run {i}: width 1 vs scalar"));
    }
}

/// The `F32x8` batch of `scs` against each run alone in `f32` (`Batch<f32>`): the same outcome
/// and the same series, bit for bit. Returns the batch's observers and outcomes.
fn f32_lanes_match_alone(scs: &[Scenario], what: &str) -> (Vec<Obs>, Vec<RunOutcome>) {
    let sims: Vec<Simulation> = scs.iter().map(|s| s.build().unwrap()).collect();
    let mut obs: Vec<Obs> = scs
        .iter()
        .zip(&sims)
        .map(|(s, m)| observers(s, m))
        .collect();
    let outs = Batch::<F32x8>::new(&sims).unwrap().run(&mut obs);
    for (i, (sc, sim)) in scs.iter().zip(&sims).enumerate() {
        let mut o = vec![observers(sc, sim)];
        let one = Batch::<f32>::new(std::slice::from_ref(sim))
            .unwrap()
            .run(&mut o);
        same_outcome(&outs[i], &one[0]);
        same_series(&obs[i], &o[0], &format!("{what}: f32 lane {i} vs alone"));
    }
    (obs, outs)
}

/// The same statistics and the same recorded series, bit for bit.
fn same_series(a: &Obs, b: &Obs, what: &str) {
    assert_eq!(a.1, b.1, "{what}: full-rate statistics");
    let (b, s) = (&a.0.series(), &b.0.series());
    assert_eq!(b.len(), s.len(), "{what}: rows");
    for (name, (cb, cs)) in s.names.iter().zip(b.cols.iter().zip(&s.cols)) {
        for (k, (x, y)) in cb.iter().zip(cs).enumerate() {
            assert!(
                x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
                "{what}, column {name}, row {k}: {x:e} vs {y:e}"
            );
        }
    }
}

/// The `f32` engine: eight runs in one `F32x8` batch give, lane by lane, the bits of each run
/// alone in `f32` (`Batch<f32>`), guard stops included; and the `f32` runs track as the `f64`
/// runs do (the precision a flight computer runs the law in).
#[test]
fn f32_lanes_reproduce_their_scalar_f32_runs_and_track_like_f64() {
    let scs = [
        scenario(&[]),
        scenario(&["plant.mass_kg=2.5", "plant.inertia_kg_m2=[1.0, 1.4, 2.2]"]),
        scenario(&[
            "disturbance.force_z_n.amplitude=7.5",
            "initial.q=[0.3, 0.1, 0.1, 0.943]",
        ]),
        scenario(&[
            "controller.k1=[2.0, 1.5, 3.0]",
            "plant.damping_sign=\"dissipative\"",
        ]),
        scenario(&["disturbance.torque_nm[2].freq_rad_s=2.5"]),
        scenario(&WEAK_GAINS),
        scenario(&["controller.k2z=9.0", "initial.z_m=0.2"]),
    ];
    let (obs, outs) = f32_lanes_match_alone(&scs, "paper loop");
    assert!(
        outs[5].error.is_some(),
        "the weak-gain lane must trip a guard in f32 too"
    );
    for (i, (sc, sim)) in scs
        .iter()
        .zip(scs.iter().map(|s| s.build().unwrap()))
        .enumerate()
    {
        if i == 5 {
            continue;
        }
        // Against the f64 run: the same tracking to the f32 resolution of the states.
        let mut o64 = observers(sc, &sim);
        assert!(sim.run(&mut o64).error.is_none());
        let (a, b) = (&obs[i].0.series(), &o64.0.series());
        for name in ["e0", "z"] {
            let col = |t: &quadctl_sim::TimeSeries| {
                t.cols[t.names.iter().position(|n| n == name).unwrap()].clone()
            };
            let dev = col(a)
                .iter()
                .zip(col(b))
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(
                dev < 1e-3,
                "run {i}: {name} of f32 vs f64 differs by {dev:e}"
            );
            assert!(dev > 0.0, "run {i}: {name} of f32 is not computed in f32");
        }
    }
}

#[test]
fn lanes_reproduce_the_scalar_runs_bit_for_bit() {
    check(&[
        scenario(&[]),
        scenario(&["plant.mass_kg=2.5", "plant.inertia_kg_m2=[1.0, 1.4, 2.2]"]),
        scenario(&[
            "disturbance.force_z_n.amplitude=7.5",
            "disturbance.torque_nm[1].amplitude=0.05",
            "initial.q=[0.3, 0.1, 0.1, 0.943]",
        ]),
        scenario(&[
            "controller.k1=[2.0, 1.5, 3.0]",
            "controller.k2z=9.0",
            "plant.damping_sign=\"dissipative\"",
        ]),
    ]);
}

#[test]
fn partial_batches_six_dof_and_boundary_layers_match_too() {
    let six = [
        "plant.model=\"six-dof\"",
        "controller.attitude_switch={kind=\"tanh\",phi=0.02}",
        "controller.altitude_switch={kind=\"saturation\",phi=0.05}",
    ];
    let mut b: Vec<&str> = six.to_vec();
    b.push("initial.q=[0.15, 0.2, 0.1, 0.96]");
    check(&[scenario(&six), scenario(&b)]);
}

#[test]
fn a_lane_stopped_by_a_guard_stops_where_the_scalar_run_stops() {
    // The third lane's yaw disturbance has its own frequency: the batch then evaluates the
    // disturbances lane by lane instead of sharing one sine.
    let scs = [
        scenario(&[]),
        scenario(&WEAK_GAINS),
        scenario(&["disturbance.torque_nm[2].freq_rad_s=2.5"]),
    ];
    let sims: Vec<Simulation> = scs.iter().map(|s| s.build().unwrap()).collect();
    let mut o = observers(&scs[1], &sims[1]);
    assert!(
        sims[1].run(&mut o).error.is_some(),
        "the bad lane must trip a guard"
    );
    check(&scs);
}

#[test]
fn unbatchable_runs_say_why() {
    let a = scenario(&[]).build().unwrap();
    let cont = presets::load("xian2015", &[]).unwrap().build().unwrap();
    assert!(
        batchable(&[a.clone(), cont])
            .unwrap_err()
            .contains("controller.mode")
    );
    let other = scenario(&["sim.t_final_s=5"]).build().unwrap();
    assert!(
        batchable(&[a.clone(), other])
            .unwrap_err()
            .contains("t_final")
    );
    // Another trajectory (or none) is another reference.
    let f8 = presets::load("figure8", &[]).unwrap().build().unwrap();
    let circle = presets::load("circle", &[]).unwrap().build().unwrap();
    assert!(
        batchable(&[f8.clone(), circle])
            .unwrap_err()
            .contains("reference")
    );
    assert!(batchable(&[f8.clone(), f8]).is_ok());
    // Sensor and actuator models are per lane: such runs share a batch.
    let noisy = scenario(&[
        "sensors.attitude_noise_deg=0.1",
        "actuators.motor_time_constant_s=0.02",
    ])
    .build()
    .unwrap();
    batchable(&[a, noisy]).unwrap();
}

/// The realistic sampled-data loop — noisy, biased, quantised, delayed and oversampled
/// sensors (each run its own ChaCha stream), rotor limits with the saturation policy and motor
/// lag — in lock step: every lane the scalar run's bits, in f64; and in f32, the F32x8 lanes
/// the bits of each f32 run alone.
#[test]
fn noisy_sensors_and_lagged_limited_rotors_are_batchable_too() {
    let real = |extra: &[&str]| {
        let mut sets = vec!["sim.t_final_s=4".to_string()];
        sets.extend(extra.iter().map(|s| s.to_string()));
        presets::load("xian2015-realistic", &sets).unwrap()
    };
    let scs = [
        real(&[]),
        real(&["seed=7", "sensors.attitude_noise_deg=0.3"]),
        real(&["seed=11", "actuators.motor_time_constant_s=0.0"]),
        real(&[
            "seed=3",
            "plant.mass_kg=2.4",
            "initial.q=[0.3, 0.1, 0.1, 0.943]",
        ]),
    ];
    check(&scs);
    f32_lanes_match_alone(&scs, "realistic");
}

#[test]
fn campaign_rows_are_the_same_with_either_engine_including_mid_run_guards() {
    use quadctl_sim::analysis::Engine;
    use quadctl_sim::campaign::{self, CampaignConfig, Hooks};
    use std::sync::atomic::AtomicBool;
    // roa-attitude runs 440–499 and 590–599 hold an attitude-barrier stop at step 44 (455) and
    // at t = 0 (494), a norm-drift stop (498) and an e0 sign flip (596), among tracked runs.
    let c = CampaignConfig::from_toml(presets::campaign_text("roa-attitude").unwrap()).unwrap();
    let text = c.base_text(|_| unreachable!()).unwrap();
    let stop = AtomicBool::new(false);
    let hooks = Hooks {
        stop: &stop,
        progress: &|_, _| {},
    };
    for range in [440..500, 590..600] {
        let b = campaign::run_with(&c, &text, range.clone(), &hooks, Engine::Batch).unwrap();
        let s = campaign::run_with(&c, &text, range.clone(), &hooks, Engine::Scalar).unwrap();
        assert_eq!(b.len(), s.len());
        let mut kinds = std::collections::BTreeSet::new();
        // Wall time is the one field that differs.
        let untimed = |r: &campaign::RunRow| {
            let mut r = r.clone();
            if let Some(m) = &mut r.metrics {
                m.integrate_seconds = 0.0;
            }
            format!("{r:?}")
        };
        for (x, y) in b.iter().zip(&s) {
            assert_eq!(untimed(x), untimed(y), "run {}", x.index);
            kinds.insert(format!("{:?}", x.outcome));
        }
        assert!(
            kinds.len() >= 3,
            "the slice {range:?} exercises several outcomes: {kinds:?}"
        );
    }
}

/// A continuous-time campaign (the paper's loop at h = 1e-4, shortened to 2 s) gives the same
/// rows lock-step as one by one, over a slice of roa-attitude with guard stops among tracked runs.
#[test]
fn a_continuous_campaign_gives_the_same_rows_with_either_engine() {
    use quadctl_sim::analysis::Engine;
    use quadctl_sim::campaign::{self, CampaignConfig, Hooks};
    use std::sync::atomic::AtomicBool;
    let text = presets::campaign_text("roa-attitude").unwrap();
    let set = text.lines().find(|l| l.starts_with("set = ")).unwrap();
    let text = text.replace(
        set,
        r#"set = ["sim.t_final_s=2", "sim.record_rate_hz=100", "sim.lowpass_hz=5", "metrics.settle_after_s=1", "metrics.steady_window_s=[1.0, 2.0]"]"#,
    );
    let c = CampaignConfig::from_toml(&text).unwrap();
    let base = c.base_text(|_| unreachable!()).unwrap();
    let stop = AtomicBool::new(false);
    let hooks = Hooks {
        stop: &stop,
        progress: &|_, _| {},
    };
    let range = 480..500;
    let b = campaign::run_with(&c, &base, range.clone(), &hooks, Engine::Batch).unwrap();
    let s = campaign::run_with(&c, &base, range, &hooks, Engine::Scalar).unwrap();
    assert_eq!(b.len(), s.len());
    let untimed = |r: &campaign::RunRow| {
        let mut r = r.clone();
        if let Some(m) = &mut r.metrics {
            m.integrate_seconds = 0.0;
        }
        format!("{r:?}")
    };
    let mut kinds = std::collections::BTreeSet::new();
    for (x, y) in b.iter().zip(&s) {
        assert_eq!(untimed(x), untimed(y), "run {}", x.index);
        kinds.insert(format!("{:?}", x.outcome));
    }
    assert!(kinds.len() >= 2, "several outcomes: {kinds:?}");
}

/// Issue 9 item 8: a run that diverges to absurd but finite values is stopped by the divergence
/// guard, at the same step with the same error in a lane as in the scalar runner.
#[test]
fn a_diverging_lane_stops_where_the_scalar_run_stops() {
    let huge = ["disturbance.force_z_n={kind=\"sinusoid\",amplitude=1e300,freq_rad_s=1.0}"];
    let scs = [scenario(&[]), scenario(&huge)];
    let sims: Vec<Simulation> = scs.iter().map(|s| s.build().unwrap()).collect();
    let mut o = observers(&scs[1], &sims[1]);
    let out = sims[1].run(&mut o);
    let e = out.error.expect("the diverging lane must stop");
    assert_eq!(e.guard_name(), "diverged", "{e}");
    assert!(matches!(e.kind, quadctl_sim::SimErrorKind::Diverged { .. }));
    check(&scs);
}

/// What an observer is called with, in order.
#[derive(Debug, PartialEq)]
enum Call {
    Start(u64),
    Step(u64),
    Finish(u64, Option<quadctl_sim::SimError>),
}

#[derive(Default)]
struct Calls(Vec<Call>);

impl Observer for Calls {
    fn on_start(&mut self, s: &StartView<'_>) {
        self.0.push(Call::Start(s.steps));
    }
    fn on_step(&mut self, v: &StepView<'_>) {
        self.0.push(Call::Step(v.k));
    }
    fn on_finish(&mut self, o: &RunOutcome) {
        self.0.push(Call::Finish(o.steps, o.error));
    }
}

/// Both engines call each lane's observer the same way: start, every step, finish with the
/// outcome, also for a lane stopped by a guard (which the Recorder needs to close its means).
#[test]
fn observers_get_start_steps_and_finish_from_either_engine() {
    let scs = [scenario(&["sim.t_final_s=2"]), scenario(&WEAK_GAINS)];
    let sims: Vec<Simulation> = scs.iter().map(|s| s.build().unwrap()).collect();
    let mut lanes: Vec<Calls> = (0..sims.len()).map(|_| Calls::default()).collect();
    let outs = Batch::<F64x4>::new(&sims[..1])
        .unwrap()
        .run(&mut lanes[..1])
        .into_iter()
        .chain(
            Batch::<F64x4>::new(&sims[1..])
                .unwrap()
                .run(&mut lanes[1..]),
        )
        .collect::<Vec<_>>();
    for (i, sim) in sims.iter().enumerate() {
        let mut scalar = Calls::default();
        let out = sim.run(&mut scalar);
        same_outcome(&out, &outs[i]);
        assert_eq!(scalar.0, lanes[i].0, "run {i}: batch vs scalar calls");
        let calls = &scalar.0;
        assert_eq!(calls[0], Call::Start(sim.step_count()));
        assert_eq!(calls[calls.len() - 1], Call::Finish(out.steps, out.error));
        let steps: Vec<u64> = (0..calls.len() as u64 - 2).collect();
        let seen: Vec<u64> = calls[1..calls.len() - 1]
            .iter()
            .map(|c| match c {
                Call::Step(k) => *k,
                c => panic!("{c:?} between start and finish"),
            })
            .collect();
        assert_eq!(seen, steps, "run {i}: one call per step, in order");
        assert_eq!(out.error.is_some(), i == 1, "run {i}: {:?}", out.error);
    }
}

/// Every law flies lock-step: the full-state baselines (PD, SO(3), RISE) in sampled mode, with
/// per-lane plants, initial attitudes and sensors, give the scalar runs' bits in `f64`, and in
/// `f32` the `F32x8` lanes give each `f32` run alone.
#[test]
fn every_law_is_batchable() {
    use quadctl_sim::compare::with_controller;
    each_baseline(scenario, &["disturbance.torque_nm[2].freq_rad_s=2.5"]);
    // Runs of different laws do not share a batch.
    let a = scenario(&[]).build().unwrap();
    let pd = with_controller(&scenario(&[]), "pd-fullstate")
        .unwrap()
        .build()
        .unwrap();
    assert!(batchable(&[a, pd]).unwrap_err().contains("controller.kind"));
}

/// The paper's continuous-time preset, shortened to `t_final_s` (h = 1e-4, recorded at 100 Hz).
fn continuous(t_final_s: f64, extra: &[&str]) -> Scenario {
    let mut sets = vec![
        format!("sim.t_final_s={t_final_s}"),
        "sim.record_rate_hz=100".to_string(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    presets::load("xian2015", &sets).unwrap()
}

/// The continuous-time loop (the law inside the joint RK4, its `sgn` terms held per step) in
/// lock step: every lane the scalar run's bits in f64 — per-lane plants, noisy sensors (one
/// draw per step, held over the stages), lagged limited rotors, a guard that trips inside a
/// step (at a stage's time) — and in f32 the `F32x8` lanes the bits of each f32 run alone.
#[test]
fn the_continuous_loop_is_batchable_with_noise_lag_and_guards_inside_a_step() {
    let scs = [
        continuous(1.0, &[]),
        continuous(
            1.0,
            &["plant.mass_kg=2.4", "initial.q=[0.3, 0.1, 0.1, 0.943]"],
        ),
        continuous(
            1.0,
            &[
                "seed=5",
                "sensors.attitude_noise_deg=0.2",
                "sensors.altitude_noise_m=0.01",
                "actuators.thrust_limits_n=[0.0, 15.0]",
                "actuators.saturation=\"preserve-thrust-roll-pitch\"",
                "actuators.motor_time_constant_s=0.02",
            ],
        ),
        // Weak gains against a roll torque: the tilt guard of (67) trips at a stage (t ≈ 0.81 s).
        continuous(
            1.0,
            &[
                "controller.k1=[0.01, 0.01, 0.01]",
                "controller.k2=0.5",
                "disturbance.torque_nm[0].amplitude=50.0",
            ],
        ),
    ];
    let sims: Vec<Simulation> = scs.iter().map(|s| s.build().unwrap()).collect();
    let mut o = observers(&scs[3], &sims[3]);
    let out = sims[3].run(&mut o);
    let e = out.error.expect("the weak-gain run must trip a guard");
    assert_eq!(e.guard_name(), "tilt_singular", "{e}");
    // A later stage of step `steps` (t > steps·h), not the evaluation at its start.
    let h = sims[3].step().step_s;
    assert!(
        e.t_s > (out.steps as f64 + 0.25) * h,
        "the guard trips at a stage inside a step: {e} at step {}",
        out.steps
    );
    check(&scs);
    let (_, outs) = f32_lanes_match_alone(&scs, "continuous");
    assert!(outs[..3].iter().all(|o| o.error.is_none()), "{outs:?}");
}

/// Every law in the continuous loop, lock-step: PD, SO(3) and RISE (its `sgn` term held per
/// step) give the runs' bits alone, noisy and lagged lanes included.
#[test]
fn every_law_is_batchable_in_the_continuous_loop() {
    each_baseline(|extra| continuous(0.5, extra), &[]);
}

/// The law's state at every step (an observer that reads it: the default of
/// `Observer::reads_law_state`).
#[derive(Default)]
struct LawStates(Vec<quadctl_sim::law::AnyState>);

impl Observer for LawStates {
    fn on_step(&mut self, v: &StepView<'_>) {
        self.0.push(v.state.ctrl);
    }
}

/// The engine copies the law's state into a view only for observers that read it (the
/// recorder and the statistics do not): one that does sees it current at every step, the same
/// in a lane as alone, also when paired with one that does not; in the continuous loop it
/// moves at every step, in the 1 kHz sampled loop at every tick (every step).
#[test]
fn an_observer_that_reads_the_law_state_sees_it_at_every_step() {
    for (what, base) in [
        ("sampled", scenario(&["sim.t_final_s=0.3"])),
        ("continuous", continuous(0.03, &[])),
    ] {
        let other = {
            let mut s = base.clone();
            s.plant.mass_kg = 2.4;
            s
        };
        let sims = [base.build().unwrap(), other.build().unwrap()];
        let mut lanes: Vec<(Recorder, LawStates)> = sims
            .iter()
            .zip([&base, &other])
            .map(|(m, s)| (observers(s, m).0, LawStates::default()))
            .collect();
        Batch::<F64x4>::new(&sims).unwrap().run(&mut lanes);
        for (i, sim) in sims.iter().enumerate() {
            let mut alone = LawStates::default();
            sim.run(&mut alone);
            assert_eq!(alone.0.len() as u64, sim.step_count() + 1, "{what}");
            assert_eq!(lanes[i].1.0, alone.0, "{what} run {i}: lane vs alone");
            let moved = alone.0.windows(2).filter(|w| w[0] != w[1]).count();
            assert_eq!(
                moved as u64,
                sim.step_count(),
                "{what} run {i}: a new state every step"
            );
        }
    }
}

/// The details of the view (input, diagnostics, disturbance) at the steps an observer reads
/// them: every `every`-th step (`every = 1`: the default, every step).
struct DetailsAt {
    every: u64,
    seen: Vec<(
        u64,
        quadctl_sim::law::SensorReading,
        quadctl_sim::law::CommonDiag,
        [f64; 4],
    )>,
}

impl DetailsAt {
    fn new(every: u64) -> Self {
        Self {
            every,
            seen: Vec::new(),
        }
    }
}

impl Observer for DetailsAt {
    fn on_step(&mut self, v: &StepView<'_>) {
        if v.k.is_multiple_of(self.every) {
            let d = v.disturbance;
            let dist = [d.torque_nm.x, d.torque_nm.y, d.torque_nm.z, d.force_z_n];
            self.seen.push((v.k, *v.input, *v.diag, dist));
        }
    }
    fn reads_details(&self, k: u64) -> bool {
        self.every == 1 || k.is_multiple_of(self.every)
    }
}

/// The engine extracts a view's details only at the steps where an observer reads them
/// (`Observer::reads_details`; the statistics never, the recorder at its rows): an observer
/// that reads them every 7th step sees there what one reading them at every step sees — the
/// last tick's input (its measurement with noise, the plant's rates at the tick) and
/// diagnostics between ticks of a 250 Hz law on a 1 kHz plant, and the step's disturbance —
/// in a lane as alone, paired with observers that read none, sampled and continuous.
#[test]
fn an_observer_that_reads_the_details_sees_them_current() {
    let noisy = [
        "sensors.attitude_noise_deg=0.2",
        "sensors.altitude_noise_m=0.02",
    ];
    for (what, base) in [
        (
            "sampled 250 Hz",
            scenario(
                &[
                    &["controller.rate_hz=250", "sim.t_final_s=0.3"][..],
                    &noisy[..],
                ]
                .concat(),
            ),
        ),
        ("continuous", continuous(0.03, &noisy)),
    ] {
        let other = {
            let mut s = base.clone();
            s.plant.mass_kg = 2.4;
            s
        };
        let sims = [base.build().unwrap(), other.build().unwrap()];
        let mut lanes: Vec<((FullRateStats, Recorder), DetailsAt)> = sims
            .iter()
            .zip([&base, &other])
            .map(|(m, s)| {
                let (rec, stats) = observers(s, m);
                ((stats, rec), DetailsAt::new(7))
            })
            .collect();
        Batch::<F64x4>::new(&sims).unwrap().run(&mut lanes);
        for (i, sim) in sims.iter().enumerate() {
            let mut alone = DetailsAt::new(1);
            sim.run(&mut alone);
            let want: Vec<_> = alone
                .seen
                .iter()
                .filter(|s| s.0 % 7 == 0)
                .copied()
                .collect();
            assert_eq!(want.len() as u64, sim.step_count() / 7 + 1, "{what}");
            assert_eq!(lanes[i].1.seen, want, "{what} run {i}: lane vs alone");
            // The details move between the sparse reads (a stale view would repeat one).
            let moved = want
                .windows(2)
                .filter(|w| w[0].1 != w[1].1 && w[0].2 != w[1].2);
            assert_eq!(moved.count(), want.len() - 1, "{what} run {i}");
        }
    }
}

/// The full-state baselines (PD, SO(3), RISE) on `base`: lanes with a perturbed plant and
/// attitude, with noisy sensors and lagged rotors (and `extra`'s, when given) give the runs' bits
/// alone, in f64 and in f32.
fn each_baseline(base: impl Fn(&[&str]) -> Scenario, extra: &[&str]) {
    use quadctl_sim::compare::with_controller;
    for law in ["pd-fullstate", "geometric-so3", "rise-fullstate"] {
        let on = |sets: &[&str]| with_controller(&base(sets), law).unwrap();
        let mut scs = vec![
            on(&[]),
            on(&["plant.mass_kg=2.5", "initial.q=[0.3, 0.1, 0.1, 0.943]"]),
            on(&[
                "sensors.attitude_noise_deg=0.2",
                "actuators.motor_time_constant_s=0.02",
            ]),
        ];
        if !extra.is_empty() {
            scs.push(on(extra));
        }
        check(&scs);
        f32_lanes_match_alone(&scs, law);
    }
}
