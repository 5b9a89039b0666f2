//! Criterion benches of the closed loop:
//! * the continuous-time paper loop (plant + q_d + controller in one RK4 step, h = 1e-4 s),
//!   1,000 steps;
//! * the sampled-data loop at 1 kHz with a 1 kHz plant step (issue #3's target: one 20 s run,
//!   20,000 ticks, in under 20 ms of integration).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use quadctl_sim::presets;
use quadctl_sim::runner::NoObserver;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("closed_loop");
    let sc = presets::load("xian2015", &["sim.t_final_s=0.1".to_string()]).unwrap();
    let sim = sc.build().unwrap();
    g.throughput(Throughput::Elements(sim.step_count()));
    g.bench_function("xian2015_rk4_1000_steps", |b| {
        b.iter(|| sim.run(&mut NoObserver))
    });

    let set: Vec<String> = [
        "controller.mode=\"sampled\"",
        "controller.rate_hz=1000",
        "sim.step_s=1e-3",
        "sim.record_rate_hz=1000",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let sc = presets::load("xian2015", &set).unwrap();
    let sim = sc.build().unwrap();
    g.throughput(Throughput::Elements(sim.step_count()));
    g.sample_size(20);
    g.bench_function("xian2015_sampled_1khz_20s", |b| {
        b.iter(|| sim.run(&mut NoObserver))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
