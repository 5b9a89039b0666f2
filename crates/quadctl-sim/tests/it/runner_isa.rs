//! The scalar runner's AVX2 build (`Simulation::run`, dispatched at run time) against its
//! baseline-ISA build (`Simulation::run_portable`): the same bits, stops included.

use quadctl_sim::analysis::observers;
use quadctl_sim::presets;

/// Runs both builds; returns whether a guard stopped the run.
fn same_run(sets: &[&str]) -> bool {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let sc = presets::load("xian2015", &sets).unwrap();
    let sim = sc.build().unwrap();
    let (mut a, mut b) = (observers(&sc, &sim), observers(&sc, &sim));
    let (oa, ob) = (sim.run(&mut a), sim.run_portable(&mut b));
    assert_eq!(
        (oa.steps, oa.t_end_s, oa.error),
        (ob.steps, ob.t_end_s, ob.error)
    );
    assert_eq!(a.1, b.1, "{sets:?}: full-rate statistics");
    let bits = |t: &quadctl_sim::TimeSeries| -> Vec<Vec<u64>> {
        t.cols
            .iter()
            .map(|c| c.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    assert_eq!(bits(&a.0.series()), bits(&b.0.series()), "{sets:?}: series");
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
