//! The claims table: a criterion that can fail does fail when the behaviour it measures is
//! absent.

use quadctl_report::claims::{evaluate, nn_bound};
use quadctl_sim::analysis::{self, metrics};
use quadctl_sim::config::LawConfig;
use quadctl_sim::presets;
use quadctl_sim::record::FullRateStats;

fn verdict(v: &[quadctl_report::claims::Verdict], id: &str) -> (bool, String) {
    let x = v.iter().find(|v| v.id == id).expect("claim");
    (x.holds, x.why.clone().unwrap_or_default())
}

/// "NN outputs bounded": holds on the paper's run; fails when n̂ is made to diverge (an NN whose
/// output grows exponentially, as it would with the leakage −ε1Ŵ of (38) of the wrong sign),
/// first by growth, then by exceeding the bound Σ T_i/ε1 that (38) implies.
#[test]
fn nn_claim_fails_when_the_nn_diverges() {
    let set = [
        "sim.t_final_s=14".to_string(),
        "metrics.steady_window_s=[10.0,14.0]".to_string(),
    ];
    let sc = presets::load("xian2015", &set).unwrap();
    let run = analysis::simulate(&sc).unwrap();
    let LawConfig::Xian2015Ofb(c) = &sc.controller.law else {
        panic!("paper law")
    };
    assert_eq!(nn_bound(c), 62.0);
    let stats = FullRateStats::new((10.0, 14.0), sc.sim.step_s);
    let m0 = metrics(
        &run.series,
        &stats,
        &run.outcome,
        &sc.metrics,
        sc.sim.lowpass_hz,
    );
    let (holds, why) = verdict(&evaluate(&m0, &sc), "nn");
    assert!(holds, "{why}");

    let diverge = |scale: f64| {
        let mut ts = run.series.clone();
        let i = ts.names.iter().position(|n| n == "nhat2").unwrap();
        let t = ts.get("t").to_vec();
        ts.cols[i] = t.iter().map(|t| scale * 1e-3 * t.exp()).collect();
        let m = metrics(&ts, &stats, &run.outcome, &sc.metrics, sc.sim.lowpass_hz);
        verdict(&evaluate(&m, &sc), "nn")
    };
    // Grows but stays below 62: e^14 · 1e-3 ≈ 1.2e3 · scale.
    let (holds, why) = diverge(1e-2);
    assert!(!holds && why.contains("grows"), "{why}");
    let (holds, why) = diverge(1.0);
    assert!(!holds && why.contains("exceeds"), "{why}");
}

/// "τ settles < 1 N·m" now holds on the best-match preset with the inverse dynamics in its
/// reason, derived from the scenario (not a hard-coded number): raising J33 raises τ*_3 and
/// the stated peak with it.
#[test]
fn tau_reason_is_derived_from_the_scenario() {
    let sc = presets::load("xian2015", &[]).unwrap();
    let run = analysis::simulate(&sc).unwrap();
    let (holds, why) = verdict(&evaluate(&run.metrics, &sc), "tau");
    assert!(holds, "{why}");
    assert!(why.contains("0.95") && why.contains("0.58"), "{why}");
    let d = quadctl_sim::check::demand(&sc, 5.0, 19.6).unwrap();
    let big = presets::load("xian2015", &["plant.inertia_kg_m2=[1.75,1.75,3.5]".into()]).unwrap();
    let d_big = quadctl_sim::check::demand(&big, 5.0, 19.6).unwrap();
    assert!(d_big.torque_max_abs_nm[2] > d.torque_max_abs_nm[2] + 0.25);
    // The tilt of the reference, not of q(0): ≈ 24°, cosθ_d cosφ_d ≥ 0.91.
    assert!((d.tilt_min - 0.91).abs() < 0.005, "{}", d.tilt_min);
    let (_, why_u) = verdict(&evaluate(&run.metrics, &sc), "u");
    assert!(why_u.contains("24°") && why_u.contains("0.91"), "{why_u}");
}
