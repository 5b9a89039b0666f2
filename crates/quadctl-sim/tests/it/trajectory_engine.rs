//! The engine flies position trajectories (issue #9): the presets with the paper's law inside
//! the output-feedback position loop, the SE(3) baseline's exactness through the engine, the
//! lock-step lanes against the runs alone, the configuration's errors and round trip.

use crate::common;

use quadctl_sim::analysis::{self, Engine, simulate_built};
use quadctl_sim::config::{LawConfig, Scenario, Timing, tuned};
use quadctl_sim::disturbance::{Disturbances, Signal};
use quadctl_sim::law::Measures;
use quadctl_sim::presets::{self, TRAJECTORIES};

fn preset(name: &str, set: &[&str]) -> Scenario {
    common::scenario(name, set)
}

/// The runs' bits, column by column (NaN compared as bits too).
fn same_series(a: &quadctl_sim::TimeSeries, b: &quadctl_sim::TimeSeries) -> Result<(), String> {
    if a.names != b.names || a.len() != b.len() {
        return Err("different columns or lengths".into());
    }
    for (k, (ca, cb)) in a.cols.iter().zip(&b.cols).enumerate() {
        if let Some(i) = (0..ca.len()).find(|&i| ca[i].to_bits() != cb[i].to_bits()) {
            return Err(format!(
                "column `{}` row {i}: {} vs {}",
                a.names[k], ca[i], cb[i]
            ));
        }
    }
    Ok(())
}

#[test]
fn every_trajectory_preset_flies_without_velocity_measurements() {
    // (preset, bound on RMS and max ‖p_d − p‖ over 10–20 s): 1.5–2.5× the measured values
    // (hover-gust 0.93/1.9 mm, step 0.79/1.5, circle 1.6/2.3, figure8 1.2/2.0, figure8-fast
    // 14/27, waypoints 1.1/2.4 mm).
    let bounds = [
        ("hover-gust", 2e-3, 4e-3),
        ("step", 2e-3, 3e-3),
        ("circle", 3e-3, 4e-3),
        ("figure8", 2.5e-3, 4e-3),
        ("figure8-fast", 0.03, 0.05),
        ("waypoints", 2.5e-3, 5e-3),
    ];
    assert_eq!(
        bounds.map(|b| b.0).as_slice(),
        TRAJECTORIES,
        "a bound per preset"
    );
    for (name, rms, max) in bounds {
        let sc = preset(name, &[]);
        let sim = sc.build().unwrap();
        assert_eq!(sim.controller().measures(), Measures::OutputOnly, "{name}");
        assert!(sim.trajectory().is_some(), "{name}");
        let r = analysis::simulate_one(&sc, &sim);
        let m = &r.metrics;
        assert!(m.completed, "{name}: {:?}", m.failure);
        let (er, em) = (
            m.pos_err_rms_window_m.unwrap(),
            m.pos_err_max_window_m.unwrap(),
        );
        eprintln!("{name}: RMS {er:.3e} m, max {em:.3e} m");
        assert!(er < rms && em < max, "{name}: RMS {er:e}, max {em:e}");
        // The reference is recorded: x_d, y_d, z_d of the trajectory at each row.
        let tr = sim.trajectory().unwrap();
        let (t, xd, zd) = (r.series.get("t"), r.series.get("x_d"), r.series.get("z_d"));
        for i in (0..t.len()).step_by(997) {
            let f = tr.at(t[i]);
            assert_eq!((xd[i], zd[i]), (f.p_m.x, f.p_m.z), "{name} at {}", t[i]);
        }
    }
    // The step settles within 5 cm before its end (2–4 s), and stays there.
    let m = common::run(&preset("step", &[])).1;
    let ts = m.t_settle_pos_5cm_s.unwrap();
    assert!(ts > 2.0 && ts < 4.0, "step settles at {ts}");
}

#[test]
fn se3_stays_on_the_figure8_through_the_engine() {
    // The model known (no drag, no rotor damping, no disturbance), continuous loop: the flat
    // map's feed-forward is exact, so the vehicle started on the trajectory stays on it.
    let mut sc = preset(
        "figure8",
        &[
            "plant.kz_n_s_per_m=0.0",
            "plant.damping_g=[0.0,0.0,0.0,0.0,0.0,0.0]",
        ],
    );
    sc.controller.law = LawConfig::LeeSe3(tuned::se3());
    sc.controller.position = None;
    sc.controller.timing = Timing::Continuous;
    sc.disturbance = Disturbances {
        torque_nm: [Signal::Zero; 3],
        force_z_n: Signal::Zero,
    };
    let (ts, m, out) = common::run(&sc);
    assert!(out.error.is_none(), "{:?}", out.error);
    let e = m.pos_err_max_m.unwrap();
    eprintln!("SE(3) on the figure-8 through the engine: max ‖p_d − p‖ = {e:.2e} m");
    assert!(e < 1e-6, "max position error {e:e}");
    // Its attitude follows the flat map's q_d (recorded in qd0..3) as closely.
    let ev = ts.get("ev1").iter().fold(0f64, |a, v| a.max(v.abs()));
    assert!(ev < 1e-6, "max |e_v1| {ev:e}");
    // The recorded tilt is the measured attitude's, 1 − 2(q1² + q2²) (the record's q: ideal
    // sensors, and the evaluation of a continuous loop is at the recorded step).
    let (q1, q2, tilt) = (ts.get("q1"), ts.get("q2"), ts.get("tilt"));
    for i in 0..tilt.len() {
        let want = 1.0 - 2.0 * (q1[i] * q1[i] + q2[i] * q2[i]);
        assert!(
            (tilt[i] - want).abs() < 1e-12,
            "tilt at row {i}: {} vs {want}",
            tilt[i]
        );
    }
    assert!(
        tilt.iter().any(|t| *t < 0.9995),
        "the figure-8 tilts the vehicle"
    );
    // Mutation: the same run with the drag it does not model leaves the trajectory.
    sc.plant.kz_n_s_per_m = 0.5;
    let e_drag = common::run(&sc).1.pos_err_max_m.unwrap();
    assert!(e_drag > 1e-3, "drag unmodelled: {e_drag:e}");
}

#[test]
fn lock_step_lanes_are_the_runs_alone() {
    // Five runs of the figure-8 (one full batch of four and one alone) with other masses,
    // starts and disturbances, for every full-pose law.
    for kind in ["xian2015-ofb", "pd-fullstate", "lee-se3", "px4-cascade"] {
        let scs: Vec<Scenario> = (0..5)
            .map(|i| {
                let base = preset(
                    "figure8",
                    &[
                        &format!("plant.mass_kg={:.2}", 1.8 + 0.1 * i as f64),
                        &format!("initial.xy_m=[{:.2}, -0.1]", 0.05 * i as f64),
                        &format!("disturbance.force_z_n.amplitude={:.1}", 2.0 + i as f64),
                        "sim.t_final_s=3.0",
                        "metrics.steady_window_s=[1.0,3.0]",
                    ],
                );
                quadctl_sim::compare::with_controller(&base, kind).unwrap()
            })
            .collect();
        let runs: Vec<_> = scs.iter().map(|s| (s, s.build().unwrap())).collect();
        let sims: Vec<_> = runs.iter().map(|(_, s)| s.clone()).collect();
        quadctl_sim::batch::Batch::<quadctl_core::scalar::F64x4>::new(&sims[..4])
            .unwrap_or_else(|e| panic!("{kind}: not batchable: {e}"));
        let lanes = simulate_built(&runs, Engine::Batch);
        let alone = simulate_built(&runs, Engine::Scalar);
        for (i, (a, b)) in lanes.iter().zip(&alone).enumerate() {
            assert!(
                a.metrics.completed,
                "{kind} run {i}: {:?}",
                a.metrics.failure
            );
            same_series(&a.series, &b.series).unwrap_or_else(|e| panic!("{kind} run {i}: {e}"));
        }
        // The runs differ (the lanes are not one run repeated).
        assert_ne!(lanes[0].series.get("x"), lanes[3].series.get("x"), "{kind}");
    }
}

/// The full-pose laws in `f32`: nine runs of the figure-8 (a full batch of eight and one alone)
/// give, lane by lane, the bits of each run alone in `f32` (`Batch<f32>`), and track as their
/// `f64` runs do.
#[test]
fn f32_lanes_fly_every_full_pose_law_as_its_runs_alone_and_track_like_f64() {
    for kind in ["xian2015-ofb", "rise-fullstate", "lee-se3", "px4-cascade"] {
        let scs: Vec<Scenario> = (0..9)
            .map(|i| {
                let base = preset(
                    "figure8",
                    &[
                        &format!("plant.mass_kg={:.2}", 1.8 + 0.05 * i as f64),
                        &format!("initial.xy_m=[{:.2}, -0.1]", 0.03 * i as f64),
                        "sim.t_final_s=3.0",
                        "metrics.steady_window_s=[1.0,3.0]",
                    ],
                );
                quadctl_sim::compare::with_controller(&base, kind).unwrap()
            })
            .collect();
        let runs: Vec<_> = scs.iter().map(|s| (s, s.build().unwrap())).collect();
        for (_, sim) in &runs {
            Engine::BatchF32
                .accepts(sim)
                .unwrap_or_else(|e| panic!("{kind}: {e}"));
        }
        let lanes = simulate_built(&runs, Engine::BatchF32);
        let alone = simulate_built(&runs, Engine::ScalarF32);
        let f64s = simulate_built(&runs, Engine::Batch);
        for (i, ((a, b), c)) in lanes.iter().zip(&alone).zip(&f64s).enumerate() {
            assert!(
                a.metrics.completed,
                "{kind} run {i}: {:?}",
                a.metrics.failure
            );
            same_series(&a.series, &b.series).unwrap_or_else(|e| panic!("{kind} run {i}: {e}"));
            // f32 is not f64 (the lanes are not the f64 runs rounded at the end) …
            assert_ne!(a.series.get("x"), c.series.get("x"), "{kind} run {i}");
            // … but tracks as closely: the position error's RMS within 5 % (and 0.1 mm).
            let (e32, e64) = (
                a.metrics.pos_err_rms_window_m.unwrap(),
                c.metrics.pos_err_rms_window_m.unwrap(),
            );
            assert!(
                (e32 - e64).abs() <= 0.05 * e64 + 1e-4,
                "{kind} run {i}: position RMS {e32} (f32) vs {e64} (f64)"
            );
        }
    }
}

#[test]
fn trajectory_configuration_errors_name_the_key() {
    let msg = |sc: &Scenario| sc.validate().unwrap_err().to_string();
    // A full-pose law on the paper's references.
    let mut sc = preset("xian2015", &[]);
    sc.controller.law = LawConfig::LeeSe3(tuned::se3());
    assert!(msg(&sc).contains("controller.kind"), "{}", msg(&sc));
    // A trajectory on the altitude plant.
    let sc = preset("figure8", &["plant.model=\"altitude\""]);
    assert!(msg(&sc).contains("plant.model"), "{}", msg(&sc));
    // A trajectory's field, with its key path.
    let sc = preset("figure8", &["reference.amplitude_m=-1.0"]);
    assert!(msg(&sc).contains("reference.amplitude_m"), "{}", msg(&sc));
    // The position loop's gains given to a full-pose law.
    let mut sc = preset("figure8", &[]);
    sc.controller.law = LawConfig::LeeSe3(tuned::se3());
    assert!(msg(&sc).contains("controller.position"), "{}", msg(&sc));
    // A bad position gain, and an unknown key in the position table.
    let sc = preset("figure8", &["controller.position.k2=[8.0, -1.0, 15.0]"]);
    assert!(msg(&sc).contains("controller.position.k2"), "{}", msg(&sc));
    let e = presets::load("figure8", &["controller.position.k9=1.0".into()]).unwrap_err();
    assert!(e.to_string().contains("controller.position"), "{e}");
    // The position loop without a trajectory.
    let mut sc = preset("xian2015", &[]);
    sc.controller.position = Some(quadctl_core::position::OfbPositionParams::paper_like(2.0));
    assert!(msg(&sc).contains("controller.position"), "{}", msg(&sc));
}

#[test]
fn trajectory_scenarios_round_trip_and_paper_runs_have_no_position_metrics() {
    for name in TRAJECTORIES {
        let sc = preset(name, &[]);
        let back = Scenario::from_toml(&sc.to_toml()).unwrap();
        assert_eq!(back, sc, "{name}");
    }
    let sc = preset(
        "xian2015",
        &["sim.t_final_s=0.5", "metrics.steady_window_s=[0.1,0.5]"],
    );
    let (ts, m, _) = common::run(&sc);
    assert!(m.pos_err_rms_window_m.is_none() && m.t_settle_pos_5cm_s.is_none());
    assert!(ts.get("x_d").iter().all(|v| v.is_nan()));
}

/// A lane of a full-pose law stopped by the flat map's tilt guard (mid-run, or at its start for
/// the full-pose baselines, whose start off the path tilts most) stops where its run alone
/// stops, with the same error, in f64 and f32 lanes; the other lanes fly on.
#[test]
fn a_full_pose_lane_stopped_by_the_tilt_guard_stops_where_its_run_alone_stops() {
    // (law, the starts' step off the path in x, m): PX4's gentler gains need larger ones.
    for (kind, step) in [
        ("xian2015-ofb", 0.15),
        ("lee-se3", 0.15),
        ("px4-cascade", 0.6),
    ] {
        let scs: Vec<Scenario> = (0..5)
            .map(|i| {
                let base = preset(
                    "figure8",
                    &[
                        &format!("initial.xy_m=[{:.2}, 0.0]", step * i as f64),
                        "sim.t_final_s=3.0",
                        "metrics.steady_window_s=[1.0,3.0]",
                    ],
                );
                let mut sc = quadctl_sim::compare::with_controller(&base, kind).unwrap();
                // A limit the starts farther off the path exceed.
                match &mut sc.controller.law {
                    LawConfig::LeeSe3(p) => p.guard_tilt_max_deg = 10.0,
                    LawConfig::Px4Cascade(p) => p.guard_tilt_max_deg = 10.0,
                    _ => sc.controller.position.as_mut().unwrap().guard_tilt_max_deg = 10.0,
                }
                sc
            })
            .collect();
        let runs: Vec<_> = scs.iter().map(|s| (s, s.build().unwrap())).collect();
        for (lock_step, alone) in [
            (Engine::Batch, Engine::Scalar),
            (Engine::BatchF32, Engine::ScalarF32),
        ] {
            let lanes = simulate_built(&runs, lock_step);
            let each = simulate_built(&runs, alone);
            let mut stopped = 0;
            for (i, (a, b)) in lanes.iter().zip(&each).enumerate() {
                assert_eq!(
                    a.metrics.failure, b.metrics.failure,
                    "{kind} {lock_step:?} run {i}"
                );
                same_series(&a.series, &b.series)
                    .unwrap_or_else(|e| panic!("{kind} {lock_step:?} run {i}: {e}"));
                if let Some(f) = &a.metrics.failure {
                    assert!(f.contains("tilt"), "{kind} run {i}: {f}");
                    stopped += 1;
                }
            }
            assert!(
                (1..5).contains(&stopped),
                "{kind} {lock_step:?}: {stopped} of 5 runs stopped (the test needs both)"
            );
        }
    }
}
