#![allow(dead_code)]
use quadctl_sim::analysis::{self, Metrics};
use quadctl_sim::config::Scenario;
use quadctl_sim::presets;
use quadctl_sim::record::{FullRateStats, Recorder};
use quadctl_sim::{RunOutcome, TimeSeries};

pub fn scenario(name: &str, set: &[&str]) -> Scenario {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    presets::load(name, &set).expect("preset loads")
}

pub fn run(sc: &Scenario) -> (TimeSeries, Metrics, RunOutcome) {
    let sim = sc.build().expect("valid scenario");
    let [w0, w1] = sc.metrics.steady_window_s;
    let mut obs = (
        Recorder::new(sc.record_every(), 0),
        FullRateStats::new((w0, w1), sc.sim.step_s),
    );
    let out = sim.run(&mut obs);
    let (rec, stats) = obs;
    let mut ts = rec.series;
    analysis::add_lowpassed(&mut ts, sc.sim.record_rate_hz, sc.sim.lowpass_hz);
    let m = analysis::metrics(&ts, &stats, &out, &sc.metrics);
    (ts, m, out)
}

pub fn max3(a: [f64; 3]) -> f64 {
    a.into_iter().fold(f64::NAN, f64::max)
}
