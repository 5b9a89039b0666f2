//! The zero-phase low-pass of the `_lp` columns.

use crate::common;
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

/// A smooth signal with a known peak near t = 0 (no switching): the low-passed value at the
/// ends comes from the mirror padding, not from the signal, so the reported extremum must come
/// from the raw signal before the first switch and from the low-pass only away from the ends.
#[test]
fn extrema_skip_the_padding_and_keep_an_early_peak() {
    use quadctl_sim::analysis::LpSupport;
    let fs = 1000.0;
    let t: Vec<f64> = (0..5000).map(|i| i as f64 / fs).collect();
    // 11 N rising to a 16.4 N peak at t = 0.04 s, then settling to 7 N with a slow ripple.
    let x: Vec<f64> = t
        .iter()
        .map(|&t| {
            7.0 + 4.0 * (-t / 0.5).exp().min(1.0)
                + 5.67 * (-((t - 0.04) / 0.025).powi(2)).exp()
                + 0.3 * (2.0 * std::f64::consts::PI * 0.5 * t).sin()
        })
        .collect();
    let peak_raw = x.iter().copied().fold(f64::MIN, f64::max);
    assert!((peak_raw - 16.4).abs() < 0.05, "{peak_raw}");
    let y = lowpass_zero_phase(&x, fs, 5.0);
    // The plain low-passed maximum is wrong: the 5 Hz filter flattens the early peak.
    let peak_lp = y.iter().copied().fold(f64::MIN, f64::max);
    assert!(peak_lp < 15.0, "{peak_lp}");
    // The rule: raw before the first switch (none here), low-passed inside [0.4, 4.599] s.
    let sup = LpSupport::new(t[0], t[4999], 5.0, None);
    assert_eq!(sup.lp_valid_s, [0.4, 4.999 - 0.4]);
    let best = (0..5000)
        .flat_map(|i| sup.values(t[i], x[i], y[i]))
        .fold(f64::MIN, f64::max);
    assert_eq!(best, peak_raw);
    // With a switch at 0.1 s (chatter after it), raw values count only before it, and no
    // low-passed sample from the padded ends enters.
    let chat: Vec<f64> = (0..5000)
        .map(|i| {
            x[i] + if t[i] >= 0.1 {
                if i % 2 == 0 { 3.0 } else { -3.0 }
            } else {
                0.0
            }
        })
        .collect();
    let yc = lowpass_zero_phase(&chat, fs, 5.0);
    let sup = LpSupport::new(t[0], t[4999], 5.0, Some(0.1));
    let used: Vec<usize> = (0..5000)
        .filter(|&i| sup.values(t[i], chat[i], yc[i]).next().is_some())
        .collect();
    assert!(
        used.iter()
            .all(|&i| t[i] < 0.1 || (t[i] >= 0.4 && t[i] <= 4.599 + 1e-12))
    );
    let best = (0..5000)
        .flat_map(|i| sup.values(t[i], chat[i], yc[i]))
        .fold(f64::MIN, f64::max);
    assert_eq!(best, peak_raw, "the early raw peak, not the ±3 N chatter");
}

/// The equivalent control of a simulated run, from the 1 kHz record, equals the same low-pass
/// applied to the full-rate (10 kHz) signal: the record-interval means do not alias. Low-passing
/// the decimated samples (the old code) was off by ≈ 0.2 N·m on this preset.
#[test]
fn equivalent_control_from_the_record_matches_the_full_rate_signal() {
    let run = |rate: &str| {
        let sc = common::scenario(
            "xian2015",
            &[
                "sim.t_final_s=12",
                &format!("sim.record_rate_hz={rate}"),
                "metrics.steady_window_s=[10.0,12.0]",
            ],
        );
        common::run(&sc).0
    };
    let (rec, full) = (run("1000"), run("10000"));
    let (tr, tf) = (rec.get("t"), full.get("t"));
    let mut dev = [0.0f64; 8];
    for (i, &t) in tr.iter().enumerate() {
        if !(0.5..=11.5).contains(&t) {
            continue;
        }
        let j = 10 * i;
        assert!((tf[j] - t).abs() < 1e-9);
        for (k, name) in quadctl_sim::analysis::LOWPASSED.iter().enumerate() {
            let c = format!("{name}_lp");
            dev[k] = dev[k].max((rec.get(&c)[i] - full.get(&c)[j]).abs());
        }
    }
    eprintln!("1 kHz record vs 10 kHz signal, max |Δ| of tau1..3, u, f1..4 _lp: {dev:?}");
    assert!(dev[..3].iter().all(|d| *d < 2e-3), "τ_lp: {dev:?}");
    assert!(dev[3..].iter().all(|d| *d < 5e-3), "u_lp, f_lp: {dev:?}");
}

/// The record keeps the final time of the horizon even when it is off the record grid (the
/// Recorder's promise), with a finite equivalent control there.
#[test]
fn the_final_step_is_recorded_off_the_grid() {
    for (t_final, rows, last) in [
        ("1.0105", 1012, 1.0105),
        ("1.0103", 1012, 1.0103),
        ("1.01", 1011, 1.01),
    ] {
        let sc = common::scenario(
            "xian2015",
            &[
                &format!("sim.t_final_s={t_final}"),
                "metrics.steady_window_s=[0.5,1.0]",
            ],
        );
        let (ts, _, out) = common::run(&sc);
        assert!(out.error.is_none());
        let t = ts.get("t");
        assert_eq!(t.len(), rows, "{t_final}");
        assert!(
            (t[rows - 1] - last).abs() < 1e-12,
            "{t_final}: {}",
            t[rows - 1]
        );
        assert!((t[rows - 2] - 1.01).abs() < 1e-12 || rows == 1011);
        for c in ["tau1_lp", "u_lp", "f4_lp"] {
            assert!(ts.get(c).iter().all(|v| v.is_finite()), "{t_final}: {c}");
        }
    }
}
