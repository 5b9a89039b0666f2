//! Runner guards (issue 9): a run that diverges to absurd but finite values is stopped by a typed
//! guard that says when and which quantity, instead of "completing" at z = 1e297 m.

use crate::common;
use quadctl_sim::SimErrorKind;
use quadctl_sim::runner::{DIVERGENCE_OMEGA_RAD_S, DIVERGENCE_POSITION_M, DIVERGENCE_SPEED_M_S};

#[test]
fn an_absurd_but_finite_state_is_a_divergence_not_a_completed_run() {
    let huge = "disturbance.force_z_n={kind=\"sinusoid\",amplitude=1e300,freq_rad_s=1.0}";
    for mode in [
        &[][..],
        &["controller.mode=\"sampled\"", "controller.rate_hz=500"][..],
    ] {
        let mut set = vec![huge];
        set.extend_from_slice(mode);
        let sc = common::scenario("xian2015", &set);
        let (_, m, out) = common::run(&sc);
        let e = out.error.expect("a guard must stop the run");
        assert_eq!(e.guard_name(), "diverged", "{e}");
        assert_eq!(m.failure_guard.as_deref(), Some("diverged"));
        match e.kind {
            SimErrorKind::Diverged { value, bound, .. } => {
                assert!(value.abs() > bound && value.is_finite(), "{e}");
            }
            other => panic!("{other}"),
        }
        assert!(e.t_s < 0.01, "stopped at once: {e}");
        let msg = e.to_string();
        assert!(msg.contains("diverged") && msg.contains("t = "), "{msg}");
    }
    // The bounds are far beyond any physical run: the paper's scenario stays many orders below.
    let (ts, _, out) = common::run(&common::scenario("xian2015-literal", &[]));
    assert!(out.error.is_none());
    let max = |k: &str| ts.get(k).iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(max("z") < 1e-3 * DIVERGENCE_POSITION_M);
    assert!(max("zdot") < 1e-3 * DIVERGENCE_SPEED_M_S);
    for w in ["w1", "w2", "w3"] {
        assert!(max(w) < 1e-2 * DIVERGENCE_OMEGA_RAD_S, "{w}");
    }
}
