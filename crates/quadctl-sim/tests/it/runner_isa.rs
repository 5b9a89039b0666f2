//! The engine's AVX2 copy (dispatched at run time) against its baseline-ISA copy
//! (`Batch::run_portable`), on lock-step `F64x4` lanes flying one run (the padding lanes repeat
//! it): the same bits, stops included, and the bits of the run alone, dispatched
//! (`Simulation::run`) and baseline (`Simulation::run_portable`).

use quadctl_core::scalar::F64x4;
use quadctl_sim::analysis::observers;
use quadctl_sim::batch::Batch;
use quadctl_sim::presets;

/// Runs the run alone and both copies of its batch; returns whether a guard stopped the run.
fn same_run(sets: &[&str]) -> bool {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let sc = presets::load("xian2015", &sets).unwrap();
    let sim = sc.build().unwrap();
    let batch = Batch::<F64x4>::new(core::slice::from_ref(&sim)).unwrap();
    let (mut a, mut b, mut c, mut d) = (
        [observers(&sc, &sim)],
        [observers(&sc, &sim)],
        observers(&sc, &sim),
        observers(&sc, &sim),
    );
    let (oa, ob) = (
        batch.run(&mut a).remove(0),
        batch.run_portable(&mut b).remove(0),
    );
    let oc = sim.run(&mut c);
    let od = sim.run_portable(&mut d);
    let bits = |t: &quadctl_sim::TimeSeries| -> Vec<Vec<u64>> {
        t.cols
            .iter()
            .map(|c| c.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    for (what, o, x) in [
        ("portable", &ob, &b[0]),
        ("alone", &oc, &c),
        ("alone portable", &od, &d),
    ] {
        assert_eq!(
            (oa.steps, oa.t_end_s, oa.error),
            (o.steps, o.t_end_s, o.error),
            "{sets:?}: dispatched vs {what}"
        );
        assert_eq!(
            a[0].1, x.1,
            "{sets:?}: full-rate statistics, dispatched vs {what}"
        );
        assert_eq!(
            bits(&a[0].0.series()),
            bits(&x.0.series()),
            "{sets:?}: series, dispatched vs {what}"
        );
    }
    oa.error.is_some()
}

#[test]
fn the_dispatched_runner_gives_the_portable_bits() {
    // The paper's continuous loop.
    assert!(!same_run(&["sim.t_final_s=1.0"]));
    // Noisy sensors, limited lagging rotors, sampled-data control.
    assert!(!same_run(&[
        "sim.t_final_s=1.0",
        "controller.mode=\"sampled\"",
        "controller.rate_hz=1000",
        "sim.step_s=1e-3",
        "sensors.attitude_noise_deg=0.5",
        "sensors.altitude_noise_m=0.01",
        "actuators.thrust_limits_n=[0.0, 12.0]",
        "actuators.motor_time_constant_s=0.02",
    ]));
    // A run that a guard stops.
    assert!(same_run(&[
        "controller.k2=0.5",
        "initial.q=[0.15, 0.2, 0.1, 0.96]",
        "disturbance.torque_nm[0].amplitude=20.0",
    ]));
}
