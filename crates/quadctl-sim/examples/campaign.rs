//! A small seeded Monte-Carlo campaign in-process, as `quadctl campaign` runs it: the embedded
//! `robustness-paper` campaign (±30 % mass and inertia, 0.5–2× disturbances, initial attitude
//! errors up to 120°), the first 32 runs, on the lock-step engine. Run *i* is the same bits for
//! any thread count, shard or engine.
//!
//! `cargo run --release -p quadctl-sim --example campaign`

use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

use quadctl_sim::campaign::{self, CampaignConfig, Hooks};
use quadctl_sim::presets;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let text = presets::campaign_text("robustness-paper").expect("embedded campaign");
    let cfg = CampaignConfig::from_toml(text)?;
    let base = cfg.base_text(|path| {
        Err(quadctl_sim::ConfigError::Parse(format!(
            "no files here: {path}"
        )))
    })?;
    let stop = AtomicBool::new(false);
    let hooks = Hooks {
        stop: &stop,
        progress: &|_, _| {},
    };
    let rows = campaign::run(&cfg, &base, 0..32, &hooks)?;
    let mut outcomes: BTreeMap<String, u64> = BTreeMap::new();
    for r in &rows {
        *outcomes.entry(r.outcome.name()).or_default() += 1;
    }
    let tracked = outcomes.get("tracked").copied().unwrap_or(0);
    let (p, lo, hi) = campaign::wilson(tracked, rows.len() as u64);
    println!("{} runs: {outcomes:?}", rows.len());
    println!(
        "tracked {:.1} % (Wilson 95 % [{:.1}, {:.1}])",
        100.0 * p,
        100.0 * lo,
        100.0 * hi
    );
    // Runs rejected before t = 0 (outside the law's domain) carry no metrics: judge the rest.
    let started = rows.iter().filter(|r| r.metrics.is_some()).count() as u64;
    let (p, lo, hi) = campaign::wilson(tracked, started);
    println!(
        "{started} started; tracked among them {:.1} % [{:.1}, {:.1}]",
        100.0 * p,
        100.0 * lo,
        100.0 * hi
    );
    // Each row carries the sampled parameters and, for runs that started, all metrics.
    if let Some(r) = rows.iter().find(|r| r.metrics.is_some()) {
        let m = r.metrics.as_ref().expect("started");
        println!(
            "run {}: {:?} → RMS ‖e_v‖ {:.2e}, outcome {}",
            r.index,
            r.params,
            m.ev_norm_rms_window,
            r.outcome.name()
        );
    }
    Ok(())
}
