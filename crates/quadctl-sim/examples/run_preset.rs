//! Run an embedded preset with overrides, as `quadctl run` does, and read its metrics and record.
//!
//! `cargo run --release -p quadctl-sim --example run_preset -- xian2015 controller.k1z_n=28`

use quadctl_sim::{analysis, presets};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "xian2015".to_string());
    let overrides: Vec<String> = args.collect();
    let sc = presets::load(&name, &overrides)?;
    let run = analysis::simulate(&sc)?;
    let m = &run.metrics;
    match &m.failure {
        None => println!("{name}: completed {} steps", m.steps),
        Some(f) => println!("{name}: stopped {f}"),
    }
    println!(
        "RMS ‖e_v‖ over {:?} s: {:.3e}; RMS e_z: {:.3e} m; equivalent |τ| after {} s: {:.3?} N·m",
        m.window_s,
        m.ev_norm_rms_window,
        m.ez_rms_window_m,
        m.settle_after_s,
        m.tau_lp_max_abs_settled_nm
    );
    // The record is columnar: every column of timeseries.csv, at sim.record_rate_hz.
    let (t, e0) = (run.series.get("t"), run.series.get("e0"));
    let last = t.len() - 1;
    println!(
        "e0({:.1} s) = {:.6}; {} samples",
        t[last],
        e0[last],
        t.len()
    );
    Ok(())
}
