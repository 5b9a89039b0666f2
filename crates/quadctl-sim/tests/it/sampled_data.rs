//! Sampled-data mode (issue #3): as the controller rate rises, the discrete-time loop converges
//! to the continuous-time one of the paper.

use crate::common;

/// Largest deviation of attitude (rad) and altitude (m) from the continuous run over 0–`t` s.
fn deviation(rate_hz: f64, t: f64) -> (f64, f64) {
    let tf = format!("sim.t_final_s={t}");
    let (c, _, oc) = common::run(&common::scenario("xian2015", &[&tf]));
    let rate = format!("controller.rate_hz={rate_hz}");
    let (s, _, os) = common::run(&common::scenario(
        "xian2015",
        &[&tf, "controller.mode=\"sampled\"", &rate],
    ));
    assert!(
        oc.error.is_none() && os.error.is_none(),
        "{:?} {:?}",
        oc.error,
        os.error
    );
    let (mut dq, mut dz) = (0.0f64, 0.0f64);
    for i in 0..c.len() {
        let d: f64 = ["q0", "q1", "q2", "q3"]
            .iter()
            .map(|n| (c.get(n)[i] - s.get(n)[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        dq = dq.max(2.0 * d); // ≈ rotation angle between the two attitudes
        dz = dz.max((c.get("z")[i] - s.get("z")[i]).abs());
    }
    (dq, dz)
}

#[test]
fn sampled_converges_to_continuous_as_the_rate_rises() {
    let rates = [250.0, 1000.0, 10000.0];
    let devs: Vec<(f64, f64)> = rates.iter().map(|r| deviation(*r, 6.0)).collect();
    eprintln!(
        "rate → (max attitude deviation rad, max altitude deviation m): {:?}",
        rates.iter().zip(&devs).collect::<Vec<_>>()
    );
    for w in devs.windows(2) {
        assert!(
            w[1].0 < w[0].0 && w[1].1 < w[0].1,
            "deviation does not shrink with the rate: {devs:?}"
        );
    }
    // First-order (ZOH) convergence: 10× the rate, ≥ 5× closer.
    assert!(
        devs[1].0 / devs[2].0 > 5.0 && devs[1].1 / devs[2].1 > 5.0,
        "{devs:?}"
    );
    let (dq, dz) = devs[2];
    assert!(
        dq < 5e-4 && dz < 1e-3,
        "10 kHz sampled still far from continuous: {dq} rad, {dz} m"
    );
}
