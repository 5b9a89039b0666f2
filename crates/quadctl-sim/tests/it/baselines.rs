//! Baselines on the paper's scenario (issue #4): each tracks the reference within stated bounds,
//! and the NN ablation differs from the full controller.

use crate::common;
use quadctl_sim::compare;

fn fly(name: &str) -> (quadctl_sim::TimeSeries, quadctl_sim::analysis::Metrics) {
    let base = common::scenario("xian2015", &[]);
    let sc = compare::with_controller(&base, name).unwrap();
    let (ts, m, out) = common::run(&sc);
    assert!(out.error.is_none(), "{name}: {:?}", out.error);
    (ts, m)
}

#[test]
fn every_baseline_tracks_the_paper_reference() {
    // Bounds over the 10–20 s window. PD and geometric have no integral action: the 4 N
    // disturbance against k_p = 50 N/m leaves centimetres of altitude error.
    for (name, ev_rms, ez_rms) in [
        ("pd-fullstate", 5e-3, 0.1),
        ("geometric-so3", 2e-3, 0.1),
        ("rise-fullstate", 1e-5, 1e-3),
    ] {
        let (_, m) = fly(name);
        assert!(
            m.ev_norm_rms_window < ev_rms,
            "{name}: RMS ‖e_v‖ {}",
            m.ev_norm_rms_window
        );
        assert!(
            m.ez_rms_window_m < ez_rms,
            "{name}: RMS e_z {}",
            m.ez_rms_window_m
        );
        assert!(
            m.t_settle_ev_inf_1em2_s.unwrap() < 2.0,
            "{name}: {:?}",
            m.t_settle_ev_inf_1em2_s
        );
        // Full state, smooth laws: no switching terms in the command.
        if name != "rise-fullstate" {
            assert_eq!(m.switch_rate_hz_window, [0.0; 4]);
        }
    }
    // The geometric law's reference feed-forward beats plain PD on attitude.
    assert!(fly("geometric-so3").1.ev_norm_rms_window < fly("pd-fullstate").1.ev_norm_rms_window);
}

#[test]
fn nn_ablation_differs_from_the_full_controller() {
    let (a, ma) = fly("xian2015-ofb");
    let (b, mb) = fly("xian2015-ofb-nonn");
    assert!(
        b.get("nhat1").iter().all(|v| *v == 0.0),
        "ablation has no NN output"
    );
    assert!(a.get("nhat1").iter().any(|v| *v != 0.0));
    assert_ne!(a.get("tau1"), b.get("tau1"));
    let rel = (mb.ev_norm_rms_window - ma.ev_norm_rms_window).abs() / ma.ev_norm_rms_window;
    assert!(
        rel > 0.1,
        "the NN changes steady attitude accuracy by only {:.1} %",
        100.0 * rel
    );
}

#[test]
fn measurement_types_are_declared() {
    use quadctl_sim::law::Measures;
    let base = common::scenario("xian2015", &[]);
    // The paper's references: the laws that fly them (the full-pose laws need a trajectory).
    let all = compare::controllers();
    let attitude = compare::default_controllers(&base);
    assert_eq!(all.len(), attitude.len() + 2, "{all:?} / {attitude:?}");
    for c in attitude {
        let law = compare::with_controller(&base, &c).unwrap().law().unwrap();
        let expect = if c.starts_with("xian2015") {
            Measures::OutputOnly
        } else {
            Measures::FullState
        };
        assert_eq!(law.measures(), expect, "{c}");
    }
    assert!(compare::with_controller(&base, "lqr").is_err());
    // On a trajectory every controller flies: the attitude laws inside the position loop (which
    // adds the position to what they measure), the full-pose laws with velocity.
    let f8 = common::scenario("figure8", &[]);
    for c in compare::default_controllers(&f8) {
        let law = compare::with_controller(&f8, &c).unwrap().law().unwrap();
        let expect = match c.as_str() {
            "lee-se3" | "px4-cascade" => Measures::FullPose,
            c if c.starts_with("xian2015") => Measures::OutputOnly,
            _ => Measures::FullState,
        };
        assert_eq!(law.measures(), expect, "{c} on a trajectory");
        assert!(law.is_pose(), "{c} on a trajectory");
    }
}

/// Issue 9 item 5: runner-level guards belong to the laws whose math needs them. The SO(3) law is
/// smooth through an attitude error of 180° (e_R = 2e0e_v is just 0 there), so a yaw spin through
/// it is flown, not stopped as a "quaternion sign discontinuity"; PD is continuous there too.
#[test]
fn only_laws_singular_at_e0_zero_are_stopped_when_e0_changes_sign() {
    let spin = [
        "initial.q=[0.08715574274765814,0.0,0.0,0.9961946980917455]",
        "initial.omega_rad_s=[0.0,0.0,6.0]",
    ];
    let base = common::scenario("xian2015", &spin);
    // PD stops that spin before 180°; started at e0(0) < 0 (same attitude error, the other
    // hemisphere) it drives e0 → +1 through e0 = 0, continuously.
    let unwind = common::scenario(
        "xian2015",
        &["initial.q=[-0.08715574274765814,0.0,0.0,0.9961946980917455]"],
    );
    for (name, base) in [("geometric-so3", &base), ("pd-fullstate", &unwind)] {
        let sc = compare::with_controller(base, name).unwrap();
        let (ts, _, out) = common::run(&sc);
        assert!(out.error.is_none(), "{name}: {:?}", out.error);
        let e0 = ts.get("e0");
        assert!(
            e0.windows(2).any(|w| w[0] * w[1] < 0.0),
            "{name}: the run must pass 180°"
        );
    }
    // The laws that are singular there declare it, and their messages cite their own equations.
    use quadctl_core::Controller;
    let law = |n: &str| compare::with_controller(&base, n).unwrap().law().unwrap();
    assert!(law("xian2015-ofb").runner_guards().e0_sign_flip.is_some());
    assert!(law("rise-fullstate").runner_guards().e0_sign_flip.is_some());
    assert!(law("pd-fullstate").runner_guards().e0_sign_flip.is_none());
    assert!(law("geometric-so3").runner_guards().e0_sign_flip.is_none());
    // The paper's barrier pushes back harder than RISE: it needs a faster spin to be overrun.
    let fast = common::scenario("xian2015", &[spin[0], "initial.omega_rad_s=[0.0,0.0,60.0]"]);
    for (name, base, cites, not) in [
        ("rise-fullstate", &base, "(14)", "(29)/(39)"),
        ("xian2015-ofb", &fast, "(29)/(39)", "(14)"),
    ] {
        let sc = compare::with_controller(base, name).unwrap();
        let (_, _, out) = common::run(&sc);
        let e = out.error.unwrap_or_else(|| panic!("{name} must stop"));
        let msg = e.to_string();
        assert!(
            msg.contains(cites) && !msg.contains(not),
            "{name}: {msg} ({})",
            e.guard_name()
        );
    }
    // Validation of q(0) near 180° cites the law's own equations too.
    let near = "initial.q=[0.001,0.0,0.0,0.9999995]";
    let text = quadctl_sim::presets::text("xian2015").unwrap();
    let base = quadctl_sim::Scenario::from_toml_with(text, &[near.into()]).unwrap();
    for (name, cites, not) in [
        ("rise-fullstate", "(14)", "(29)/(39)"),
        ("xian2015-ofb", "(29)/(39)", "(14)"),
    ] {
        let e = compare::with_controller(&base, name)
            .and_then(|sc| sc.validate())
            .unwrap_err()
            .to_string();
        assert!(e.contains(cites) && !e.contains(not), "{name} {near}: {e}");
    }
    for name in ["pd-fullstate", "geometric-so3"] {
        compare::with_controller(&base, name)
            .unwrap()
            .validate()
            .unwrap();
    }
}
