#![allow(dead_code)]
use quadctl_sim::analysis::{self, Metrics};
use quadctl_sim::config::Scenario;
use quadctl_sim::presets;
use quadctl_sim::{RunOutcome, TimeSeries};

pub fn scenario(name: &str, set: &[&str]) -> Scenario {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    presets::load(name, &set).expect("preset loads")
}

pub fn run(sc: &Scenario) -> (TimeSeries, Metrics, RunOutcome) {
    let r = analysis::simulate(sc).expect("valid scenario");
    (r.series, r.metrics, r.outcome)
}

pub fn max3(a: [f64; 3]) -> f64 {
    a.into_iter().fold(f64::NAN, f64::max)
}
