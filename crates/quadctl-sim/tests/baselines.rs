//! Baselines on the paper's scenario (issue #4): each tracks the reference within stated bounds,
//! and the NN ablation differs from the full controller.

mod common;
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
    for c in compare::CONTROLLERS {
        let law = compare::with_controller(&base, c).unwrap().law().unwrap();
        let expect = if c.starts_with("xian2015") {
            Measures::OutputOnly
        } else {
            Measures::FullState
        };
        assert_eq!(law.measures(), expect, "{c}");
    }
    assert!(compare::with_controller(&base, "lqr").is_err());
}
