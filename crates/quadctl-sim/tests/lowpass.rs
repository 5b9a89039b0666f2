//! The zero-phase low-pass of the `_lp` columns.

use quadctl_sim::analysis::lowpass_zero_phase;

#[test]
fn constant_passes_unchanged_and_chatter_is_removed() {
    let c = vec![3.5; 2000];
    assert!(
        lowpass_zero_phase(&c, 1000.0, 5.0)
            .iter()
            .all(|v| (v - 3.5).abs() < 1e-9)
    );
    // ±2 square wave at 100 Hz around a 1 Hz sine: the output is the sine, not the chatter.
    let x: Vec<f64> = (0..4000)
        .map(|i| {
            let t = i as f64 / 1000.0;
            (2.0 * std::f64::consts::PI * t).sin() + if (i / 5) % 2 == 0 { 2.0 } else { -2.0 }
        })
        .collect();
    let y = lowpass_zero_phase(&x, 1000.0, 5.0);
    for (i, v) in y.iter().enumerate().skip(200).take(3600) {
        let s = (2.0 * std::f64::consts::PI * i as f64 / 1000.0).sin();
        // −6 dB at 5 Hz, ≈ −0.2 % at 1 Hz, no phase lag.
        assert!((v - s).abs() < 0.02, "t = {} ms: {v} vs {s}", i);
    }
    // Ends are not pinned to the raw switching value.
    assert!(
        y[0].abs() < 0.3 && y[3999].abs() < 0.3,
        "{} {}",
        y[0],
        y[3999]
    );
}
