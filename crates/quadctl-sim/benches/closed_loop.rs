//! Criterion bench of the closed-loop RK4 step of the paper scenario (plant + q_d + controller,
//! four stages, guards, no observer), reported per 1,000 steps.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use quadctl_sim::presets;
use quadctl_sim::runner::NoObserver;

fn bench(c: &mut Criterion) {
    let sc = presets::load("xian2015", &["sim.t_final_s=0.1".to_string()]).unwrap();
    let sim = sc.build().unwrap();
    let mut g = c.benchmark_group("closed_loop");
    g.throughput(Throughput::Elements(sim.step_count()));
    g.bench_function("xian2015_rk4_1000_steps", |b| {
        b.iter(|| sim.run(&mut NoObserver))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
