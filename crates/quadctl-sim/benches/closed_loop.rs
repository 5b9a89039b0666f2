//! Criterion benches of the closed loop:
//! * the continuous-time paper loop (plant + q_d + controller in one RK4 step, h = 1e-4 s),
//!   1,000 steps;
//! * the sampled-data loop at 1 kHz with a 1 kHz plant step (issue #3's target: one 20 s run,
//!   20,000 ticks, in under 20 ms of integration);
//! * eight campaign runs of that loop (different plants and initial attitudes) with the
//!   campaign's observers (recorder at 100 Hz, full-rate statistics), run one by one on the
//!   scalar runner and together on the lock-step engine (issue #5's throughput headline);
//! * the 1 m/s figure-8 with the position loop beside the sampled attitude-altitude run at the
//!   same plant step (issue #9's target: at most 1.5× its cost).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use quadctl_sim::analysis::observers;
use quadctl_sim::batch::{Batch, LANES};
use quadctl_sim::presets;
use quadctl_sim::runner::NoObserver;
use quadctl_sim::{Scenario, Simulation};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("closed_loop");
    let sc = presets::load("xian2015", &["sim.t_final_s=0.1".to_string()]).unwrap();
    let sim = sc.build().unwrap();
    g.throughput(Throughput::Elements(sim.step_count()));
    g.bench_function("xian2015_rk4_1000_steps", |b| {
        b.iter(|| sim.run(&mut NoObserver))
    });
    // The same run on the lock-step engine at width 1 (`Batch<f64>`).
    let one = Batch::<f64>::new(std::slice::from_ref(&sim)).unwrap();
    g.bench_function("xian2015_rk4_1000_steps_width1", |b| {
        b.iter(|| one.run(&mut [NoObserver]))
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

    // Issue #9's speed target, side by side at the trajectory presets' plant step (1e-4 s,
    // 200,000 steps, 20,000 ticks): today's sampled attitude-altitude run, and the 1 m/s
    // figure-8 with the position loop around the paper's law on the 6-DOF plant.
    let paper = presets::load(
        "xian2015",
        &[
            "controller.mode=\"sampled\"".to_string(),
            "controller.rate_hz=1000".to_string(),
        ],
    )
    .unwrap()
    .build()
    .unwrap();
    let figure8 = presets::load("figure8", &[]).unwrap().build().unwrap();
    g.throughput(Throughput::Elements(figure8.step_count()));
    g.sample_size(10);
    g.bench_function("attitude_altitude_sampled_1khz_h1e-4_20s", |b| {
        b.iter(|| paper.run(&mut NoObserver))
    });
    g.bench_function("figure8_position_loop_sampled_1khz_h1e-4_20s", |b| {
        b.iter(|| figure8.run(&mut NoObserver))
    });

    let lanes: Vec<Scenario> = [
        [
            "plant.mass_kg=1.6",
            "initial.q=[0.9486, 0.1826, 0.1826, 0.1826]",
        ],
        ["plant.mass_kg=2.4", "initial.q=[0.6, 0.3, -0.2, 0.714]"],
        ["plant.mass_kg=2.0", "initial.q=[0.3, 0.1, 0.1, 0.943]"],
        ["plant.mass_kg=1.8", "initial.q=[0.8, -0.4, 0.3, 0.332]"],
        ["plant.mass_kg=2.2", "initial.q=[0.9, 0.2, -0.3, 0.245]"],
        ["plant.mass_kg=1.5", "initial.q=[0.5, -0.1, 0.2, 0.837]"],
        ["plant.mass_kg=2.6", "initial.q=[0.7, 0.3, 0.3, 0.583]"],
        ["plant.mass_kg=1.9", "initial.q=[0.95, -0.2, -0.2, 0.1]"],
    ]
    .iter()
    .map(|extra| {
        let mut s = set.clone();
        s[3] = "sim.record_rate_hz=100".into();
        s.extend(extra.iter().map(|e| e.to_string()));
        presets::load("xian2015", &s).unwrap()
    })
    .collect();
    let sims: Vec<Simulation> = lanes.iter().map(|s| s.build().unwrap()).collect();
    g.throughput(Throughput::Elements(
        sims.iter().map(|s| s.step_count()).sum(),
    ));
    g.bench_function("campaign_8_runs_scalar", |b| {
        b.iter(|| {
            for (sc, sim) in lanes.iter().zip(&sims) {
                sim.run(&mut observers(sc, sim));
            }
        })
    });
    let batches: Vec<Batch> = sims.chunks(LANES).map(|c| Batch::new(c).unwrap()).collect();
    g.bench_function("campaign_8_runs_batch", |b| {
        b.iter(|| {
            for (batch, (sc, sm)) in batches
                .iter()
                .zip(lanes.chunks(LANES).zip(sims.chunks(LANES)))
            {
                let mut obs: Vec<_> = sc.iter().zip(sm).map(|(s, m)| observers(s, m)).collect();
                batch.run(&mut obs);
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
