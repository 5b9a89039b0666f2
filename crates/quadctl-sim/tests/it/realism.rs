//! Sensors, actuators and the 6-DOF plant (issue #3).

use crate::common;

/// A series' values as bits (the NaN of `x_d`, `y_d` without a trajectory compares equal).
fn bits(ts: &quadctl_sim::TimeSeries) -> Vec<Vec<u64>> {
    ts.cols
        .iter()
        .map(|c| c.iter().map(|v| v.to_bits()).collect())
        .collect()
}

#[test]
fn same_seed_same_run_other_seed_other_noise() {
    let run = |set: &[&str]| common::run(&common::scenario("xian2015-realistic", set)).0;
    let short = "sim.t_final_s=2";
    let (a, b, c) = (run(&[short]), run(&[short]), run(&[short, "seed=2"]));
    assert_eq!(bits(&a), bits(&b), "same seed: bit-identical series");
    assert_ne!(
        a.get("z_meas"),
        c.get("z_meas"),
        "another seed: other noise"
    );
    // The noise is there and has the configured size: σ = 2 cm per sample on altitude, 1 kHz
    // samples averaged in pairs for the 500 Hz controller, so σ/√2 at the controller.
    let dz: Vec<f64> = a
        .get("z_meas")
        .iter()
        .zip(a.get("z"))
        .map(|(m, z)| m - z)
        .collect();
    let sd = (dz.iter().map(|v| v * v).sum::<f64>() / dz.len() as f64).sqrt();
    let expect = 0.02 / 2f64.sqrt();
    assert!((sd - expect).abs() < 0.003, "altitude noise σ = {sd}");
}

#[test]
fn limited_rotors_stay_within_limits_and_lag_by_their_time_constant() {
    // Record every plant step to check the motor ODE step by step.
    let sc = common::scenario(
        "xian2015-realistic",
        &[
            "sim.t_final_s=2",
            "sim.record_rate_hz=10000",
            "sim.lowpass_hz=5",
        ],
    );
    let (ts, m, out) = common::run(&sc);
    assert!(out.error.is_none());
    assert!(
        m.time_saturated_s > 0.0,
        "the scenario should saturate at least once"
    );
    let (h, tau): (f64, f64) = (1e-4, 0.02);
    for r in 1..=4 {
        let (f, fc) = (ts.get(&format!("f{r}")), ts.get(&format!("f{r}_cmd")));
        assert!(
            fc.iter().all(|v| (0.0..=15.0).contains(v)),
            "commanded thrust outside 0…15 N"
        );
        assert!(
            f.iter().all(|v| (-1e-9..=15.0 + 1e-9).contains(v)),
            "produced thrust outside 0…15 N"
        );
        // f_cmd is held over each plant step (it changes only at ticks): the exact solution over
        // one step is f(t+h) = f_cmd + (f − f_cmd) e^{−h/τ}, which RK4 matches to ~1e-12.
        let decay = (-h / tau).exp();
        let worst = (0..f.len() - 1)
            .map(|i| (f[i + 1] - (fc[i] + (f[i] - fc[i]) * decay)).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-9,
            "rotor {r}: motor lag departs from τ = 20 ms by {worst:e} N"
        );
    }
}

#[test]
fn six_dof_with_zero_tilt_reduces_to_the_altitude_model() {
    let level = [
        "initial.q=[1,0,0,0]",
        "reference.attitude={kind=\"hold\",q_d=[1,0,0,0]}",
        "disturbance.torque_nm=[{kind=\"zero\"},{kind=\"zero\"},{kind=\"zero\"}]",
        "sim.t_final_s=5",
    ];
    let (alt, ..) = common::run(&common::scenario("xian2015", &level));
    let mut six = level.to_vec();
    six.push("plant.model=\"six-dof\"");
    let (s6, m6, _) = common::run(&common::scenario("xian2015", &six));
    assert_eq!(alt.get("z"), s6.get("z"));
    assert_eq!(m6.xy_drift_max_m, 0.0);
    // The paper's scenario tilts the thrust: z is the same, but the vehicle drifts sideways.
    let (p_alt, ..) = common::run(&common::scenario("xian2015", &["sim.t_final_s=5"]));
    let (p_six, m, _) = common::run(&common::scenario(
        "xian2015",
        &["sim.t_final_s=5", "plant.model=\"six-dof\""],
    ));
    assert_eq!(p_alt.get("z"), p_six.get("z"));
    assert!(m.xy_drift_max_m > 1.0, "drift {}", m.xy_drift_max_m);
}

#[test]
fn six_dof_thrust_direction_follows_the_body_z_axis() {
    // Hold a +10° roll: the body z axis is (0, −sin φ, cos φ) in inertial axes, so y decreases.
    let q = format!(
        "[{}, {}, 0, 0]",
        5f64.to_radians().cos(),
        5f64.to_radians().sin()
    );
    let set = [
        format!("initial.q={q}"),
        format!("reference.attitude={{kind=\"hold\",q_d={q}}}"),
        "plant.model=\"six-dof\"".into(),
        "sim.t_final_s=2".into(),
        "disturbance.torque_nm=[{kind=\"zero\"},{kind=\"zero\"},{kind=\"zero\"}]".into(),
    ];
    let set: Vec<&str> = set.iter().map(String::as_str).collect();
    let (ts, ..) = common::run(&common::scenario("xian2015", &set));
    let (x, y) = (ts.get("x"), ts.get("y"));
    let last = ts.len() - 1;
    assert!(
        y[last] < -0.5 && x[last].abs() < 1e-3 * y[last].abs(),
        "x {} y {}",
        x[last],
        y[last]
    );
}

#[test]
fn realistic_preset_tracks_with_bounded_feasible_thrusts() {
    let (_, m, out) = common::run(&common::scenario("xian2015-realistic", &[]));
    assert!(out.error.is_none(), "{:?}", out.error);
    assert_eq!(m.time_negative_thrust_s, 0.0);
    assert!(m.rotor_range_n[0] >= 0.0 && m.rotor_range_n[1] <= 15.0);
    // Tracks, with noise-limited accuracy: attitude within ~1°, altitude within ~10 cm RMS.
    assert!(m.ev_norm_rms_window < 0.02, "{}", m.ev_norm_rms_window);
    assert!(m.ez_rms_window_m < 0.15, "{}", m.ez_rms_window_m);
}

/// Issue 9 item 6: sensors faster than the controller oversample: each tick gets the mean of the
/// n = sensors.rate_hz / controller.rate_hz samples taken since the last one, so the measurement
/// noise variance drops by n; at the controller rate the run is the old one bit for bit.
#[test]
fn oversampling_sensors_average_down_the_noise() {
    let run = |rate: &str| {
        let set = [
            "sim.t_final_s=4",
            "sensors.latency_ticks=0",
            "controller.rate_hz=250",
            rate,
        ];
        common::run(&common::scenario("xian2015-realistic", &set)).0
    };
    let at_rate = run("sensors.rate_hz=250");
    assert_eq!(
        bits(&at_rate),
        bits(&run("sensors.rate_hz=0")),
        "a sensor at the controller rate is the one-sample-per-tick sensor, bit for bit"
    );
    // Also at the preset's own 500 Hz.
    let short = |rate: &str| {
        let set = ["sim.t_final_s=4", rate];
        common::run(&common::scenario("xian2015-realistic", &set)).0
    };
    assert_eq!(
        bits(&short("sensors.rate_hz=500")),
        bits(&short("sensors.rate_hz=0"))
    );
    // Residuals of the measurement at the tick instants (every 4th 1 kHz row at 250 Hz).
    let var = |ts: &quadctl_sim::TimeSeries| {
        let (zm, z) = (ts.get("z_meas"), ts.get("z"));
        let alt: Vec<f64> = (0..ts.len()).step_by(4).map(|i| zm[i] - z[i]).collect();
        let q = |p: &str, i: usize| {
            quadctl_core::Quat::from_array([0, 1, 2, 3].map(|c| ts.get(&format!("{p}{c}"))[i]))
        };
        let att: Vec<f64> = (0..ts.len())
            .step_by(4)
            .map(|i| (q("q", i).conj() * q("qm", i)).v.norm_squared())
            .collect();
        let ms = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64;
        (ms(&alt), att.iter().sum::<f64>() / att.len() as f64)
    };
    let (a1, q1) = var(&at_rate);
    for n in [2.0, 4.0] {
        let (an, qn) = var(&run(&format!("sensors.rate_hz={}", 250.0 * n)));
        for (what, r) in [("altitude", a1 / an), ("attitude", q1 / qn)] {
            assert!(
                (0.8 * n..1.25 * n).contains(&r),
                "{what}: variance ratio {r} for n = {n}"
            );
        }
    }
}

/// A sensor rate above the controller rate that is not a whole multiple of it, or whose period
/// is not whole plant steps, is rejected naming the key.
#[test]
fn sensor_rates_that_do_not_divide_into_ticks_are_rejected() {
    for rate in ["sensors.rate_hz=1250", "sensors.rate_hz=3000"] {
        let set: Vec<String> = vec![rate.into()];
        let e = quadctl_sim::presets::load("xian2015-realistic", &set)
            .and_then(|s| s.validate())
            .unwrap_err()
            .to_string();
        assert!(e.contains("sensors.rate_hz"), "{rate}: {e}");
    }
    // Below the controller rate any rate is sampled and held (at the first tick at or after each
    // sample instant j/rate): 300 Hz under a 500 Hz controller holds some samples for two ticks.
    let sc = common::scenario(
        "xian2015-realistic",
        &["sensors.rate_hz=300", "sim.t_final_s=1"],
    );
    let ts = common::run(&sc).0;
    let z = ts.get("z_meas");
    let ticks: Vec<f64> = (0..ts.len()).step_by(2).map(|i| z[i]).collect();
    let repeats = ticks.windows(2).filter(|w| w[0] == w[1]).count();
    let n = ticks.len() as f64;
    assert!(
        (0.3 * n..0.5 * n).contains(&(repeats as f64)),
        "{repeats} of {n} ticks reuse the last sample (expect ≈ 40 %)"
    );
}
