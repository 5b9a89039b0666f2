//! `quadctl tune`'s library part: the objective, the Nelder–Mead driver, determinism and errors.
//! Runs are cut to 3 s (steady window [2, 3] s) so that the file runs in well under a minute.

use std::sync::atomic::AtomicBool;

use quadctl_sim::analysis;
use quadctl_sim::config::{LawConfig, Scenario};
use quadctl_sim::presets;
use quadctl_sim::scenario::parse_table;
use quadctl_sim::tune::{
    self, Objective, Stat, StopReason, TERMS, TuneResult, TuneSpec, TunedParam, Weights,
};

const SHORT: &[&str] = &[
    "sim.t_final_s=3",
    "metrics.steady_window_s=[2.0,3.0]",
    "metrics.settle_after_s=2.0",
];

/// The resolved table of `xian2015`, shortened, with `extra` overrides.
fn table(extra: &[&str]) -> toml::Table {
    let set: Vec<String> = SHORT.iter().chain(extra).map(|s| s.to_string()).collect();
    let sc = presets::load("xian2015", &set).expect("preset loads");
    sc.validate().expect("valid");
    parse_table(&sc.to_toml()).unwrap()
}

fn one_run(weights: Weights) -> Objective {
    Objective {
        weights,
        stat: Stat::Mean,
        campaign: None,
    }
}

fn spec(params: &str, max_iters: u64, objective: Objective) -> TuneSpec {
    TuneSpec {
        params: TunedParam::parse_list(params).unwrap(),
        objective,
        max_iters,
        tol_rel: 1e-9,
    }
}

fn run_tune(base: &toml::Table, s: &TuneSpec) -> TuneResult {
    let stop = AtomicBool::new(false);
    tune::tune(base, s, &stop, &mut |_| {}).expect("tune runs")
}

fn xian(sc: &Scenario) -> (f64, f64) {
    match &sc.controller.law {
        LawConfig::Xian2015Ofb(c) => (c.k2, c.k1z_n),
        _ => panic!("xian2015 flies the paper's law"),
    }
}

/// The paper's scenario: a finite cost whose terms are the metrics of the run, weighted, and
/// add up to the total exactly.
#[test]
fn cost_of_the_paper_scenario_is_its_metrics_weighted() {
    let t = table(&[]);
    let w = Weights::default();
    let b = tune::evaluate(&t, &one_run(w.clone())).unwrap();
    let sc = Scenario::from_table_with(&t, &[]).unwrap();
    let m = analysis::simulate(&sc).unwrap().metrics;
    assert!(m.completed && b.stopped == 0 && b.runs == 1, "{b:?}");
    assert!(b.total.is_finite() && b.total > 0.0);
    let names: Vec<&str> = b.terms.iter().map(|t| t.name).collect();
    assert_eq!(names, TERMS);
    let sum = b.terms.iter().fold(0.0, |s, t| s + t.value);
    assert_eq!(sum.to_bits(), b.total.to_bits());
    let raw = |n: &str| b.terms.iter().find(|t| t.name == n).unwrap().raw;
    assert_eq!(raw("att"), m.ev_norm_rms_window);
    assert_eq!(raw("alt"), m.ez_rms_window_m);
    assert_eq!(raw("pos"), 0.0, "no position trajectory");
    assert_eq!(raw("guard"), 0.0);
    let mg = sc.plant.mass_kg * sc.plant.gravity_m_s2;
    let effort = m.tv_u_per_s_window / mg
        + m.tv_tau_per_s_window.iter().sum::<f64>() / (mg * sc.plant.arm_m);
    assert_eq!(raw("effort"), effort);
    assert!(effort > 0.0);
    assert_eq!(raw("saturation"), m.time_saturated_s / 3.0);
    for t in &b.terms {
        assert_eq!(t.value, t.weight * t.raw, "{}", t.name);
    }
    // A run a guard stops at once costs ≈ 2× the guard weight (1 + the horizon not flown).
    let huge = "disturbance.force_z_n={kind=\"sinusoid\",amplitude=1e300,freq_rad_s=1.0}";
    let g = tune::evaluate(&table(&[huge]), &one_run(w.clone())).unwrap();
    assert_eq!(g.stopped, 1);
    assert!(g.failure.as_deref().unwrap().contains("diverged"), "{g:?}");
    let guard = g.terms.iter().find(|t| t.name == "guard").unwrap();
    assert!(guard.raw > 1.99 && guard.raw <= 2.0, "{guard:?}");
    assert!(g.total >= 1.99 * w.guard && g.total.is_finite());
}

/// From a deliberately bad start (k2 = 2, k1z = 1 N), tuning k2 and k1z lowers the cost by a
/// large factor, within the bounds; the tuned scenario, read back, costs the reported bits.
#[test]
fn tune_improves_a_bad_start_within_bounds_and_reproduces_its_cost() {
    let base = table(&["controller.k2=2", "controller.k1z_n=1"]);
    let s = spec(
        "controller.k2=1:60,controller.k1z_n=0.5:30",
        12,
        one_run(Weights::default()),
    );
    let r = run_tune(&base, &s);
    let factor = r.start.total / r.best.total;
    eprintln!(
        "start {} -> tuned {} (×{factor:.2}) at {:?}, {} evaluations, {} iterations",
        r.start.total, r.best.total, r.x_best, r.evaluations, r.iterations
    );
    // Measured: ×3.36 (0.2005 → 0.0597 at k2 ≈ 3.11, k1z ≈ 3.54 N: the altitude error goes
    // from 0.17 m to 0.03 m); about half of it is required.
    assert!(factor >= 1.7, "improvement ×{factor}");
    assert_eq!(r.x0, [2.0, 1.0]);
    for (p, x) in r.params.iter().zip(&r.x_best) {
        assert!(
            p.lo <= *x && *x <= p.hi,
            "{} = {x} outside [{}, {}]",
            p.key,
            p.lo,
            p.hi
        );
        assert!(p.log);
    }
    assert_eq!(xian(&r.tuned), (r.x_best[0], r.x_best[1]));
    // The history: one row per iteration, the best cost never rises, ends at the best.
    assert_eq!(r.history.len() as u64, r.iterations + 1);
    assert!(r.history.windows(2).all(|w| w[1].best <= w[0].best));
    assert_eq!(r.history.last().unwrap().best, r.best.total);
    assert_eq!(r.history[0].iter, 0);
    // tuned.toml as written, read back: the same cost, bit for bit.
    let text = r.tuned.to_toml();
    let again = tune::evaluate(&parse_table(&text).unwrap(), &s.objective).unwrap();
    assert_eq!(again.total.to_bits(), r.best.total.to_bits());
    assert_eq!(again, r.best);
}

/// Robust tuning over draws of mass and inertia: the same draws for every trial, so two tunes
/// give identical histories; p95 is a draw's cost and is at least the mean.
#[test]
fn robust_tune_is_deterministic_and_p95_is_a_draw() {
    let base = table(&["controller.k2=5"]);
    let draws = tune::draws_campaign(4, 0.3, 7).unwrap();
    let obj = |stat| Objective {
        weights: Weights::default(),
        stat,
        campaign: Some(draws.clone()),
    };
    let p95 = tune::evaluate(&base, &obj(Stat::P95)).unwrap();
    let mean = tune::evaluate(&base, &obj(Stat::Mean)).unwrap();
    let max = tune::evaluate(&base, &obj(Stat::Max)).unwrap();
    assert_eq!((p95.runs, mean.runs), (4, 4));
    assert!(p95.run.is_some() && mean.run.is_none());
    // Nearest rank of 95 % of 4 runs is the 4th: the worst.
    assert_eq!(p95, max);
    assert!(p95.total > mean.total, "{} vs {}", p95.total, mean.total);
    // The draws matter: the nominal run alone costs something else.
    let nominal = tune::evaluate(&base, &one_run(Weights::default())).unwrap();
    assert_ne!(nominal.total, mean.total);

    let s = spec("controller.k2", 3, obj(Stat::P95));
    let a = run_tune(&base, &s);
    let b = run_tune(&base, &s);
    assert_eq!(a.history, b.history);
    assert_eq!(a.x_best, b.x_best);
    assert_eq!(a.best, b.best);
    assert_eq!(a.evaluations, b.evaluations);
    assert!(a.best.total <= a.start.total);
    assert_eq!(a.params[0].lo, 0.5);
    assert_eq!(a.params[0].hi, 50.0);
    assert!(matches!(
        a.stop,
        StopReason::MaxIters | StopReason::Converged
    ));
}

/// A whole array is one multiplier of its elements.
#[test]
fn an_array_key_is_one_multiplier() {
    let base = table(&["controller.k1=[1.0, 2.0, 3.0]"]);
    let params = tune::resolve(&base, &TunedParam::parse_list("controller.k1").unwrap()).unwrap();
    assert_eq!(params[0].x0, 1.0);
    assert_eq!((params[0].lo, params[0].hi), (0.1, 10.0));
    assert_eq!(params[0].array.as_deref(), Some(&[1.0, 2.0, 3.0][..]));
    let o = params[0].assign(2.0);
    let sc = Scenario::from_table_with(&base, &[o]).unwrap();
    match &sc.controller.law {
        LawConfig::Xian2015Ofb(c) => assert_eq!(c.k1, [2.0, 4.0, 6.0]),
        _ => unreachable!(),
    }
}

/// Bad keys, bounds and weights: clear errors naming the key, before any run.
#[test]
fn bad_parameters_are_clear_errors() {
    let base = table(&[]);
    let err = |params: &str| -> String {
        let s = TuneSpec {
            params: match TunedParam::parse_list(params) {
                Ok(p) => p,
                Err(e) => return e.to_string(),
            },
            objective: one_run(Weights::default()),
            max_iters: 5,
            tol_rel: 1e-9,
        };
        let stop = AtomicBool::new(false);
        let mut calls = 0;
        let e = tune::tune(&base, &s, &stop, &mut |_| calls += 1)
            .expect_err("an error")
            .to_string();
        assert_eq!(calls, 0, "no iteration before the error");
        e
    };
    let e = err("controller.k9=1:2");
    assert!(
        e.contains("controller.k9") && e.contains("no key `k9`"),
        "{e}"
    );
    let e = err("controller.k2=5:1");
    assert!(e.contains("controller.k2") && e.contains("lo < hi"), "{e}");
    let e = err("controller.k2=5:5");
    assert!(e.contains("lo < hi"), "{e}");
    let e = err("controller.k2=a:5");
    assert!(
        e.contains("controller.k2") && e.contains("not a finite number"),
        "{e}"
    );
    let e = err("controller.kind");
    assert!(
        e.contains("controller.kind") && e.contains("not a number"),
        "{e}"
    );
    let e = err("controller.attitude_filter_init=0:1");
    assert!(e.contains("not a number"), "{e}");
    let e = err("initial.omega_rad_s[0]");
    assert!(
        e.contains("initial.omega_rad_s[0]") && e.contains("not positive"),
        "{e}"
    );
    let e = err("controller.k1[5]");
    assert!(
        e.contains("controller.k1[5]") && e.contains("out of range"),
        "{e}"
    );
    let e = err("controller.k2=30:60");
    assert!(e.contains("outside the bounds"), "{e}");
    let e = err("controller.k2,controller.k2");
    assert!(e.contains("twice"), "{e}");
    // Bounds across zero: searched linearly.
    let p = tune::resolve(
        &base,
        &TunedParam::parse_list("controller.k2=-1:40").unwrap(),
    )
    .unwrap();
    assert!(!p[0].log);
    let e = Weights::parse("rms=1,speed=2").unwrap_err().to_string();
    assert!(e.contains("unknown objective term `speed`"), "{e}");
    let w = Weights::parse("rms=2,effort=0.01").unwrap();
    assert_eq!((w.att, w.alt, w.pos, w.effort), (2.0, 2.0, 2.0, 0.01));
    assert_eq!(w.guard, Weights::default().guard);
    assert!(Weights::parse("guard=-1").is_err());
    // The term is named before its weight is read; `rms` is blamed only when it was given.
    let e = Weights::parse("speed=-1").unwrap_err().to_string();
    assert!(e.contains("unknown objective term `speed`"), "{e}");
    let e = Weights::parse("att=1,att=2").unwrap_err().to_string();
    assert!(
        e.contains("`att` is weighted twice") && !e.contains("rms"),
        "{e}"
    );
    let e = Weights::parse("rms=1,alt=2").unwrap_err().to_string();
    assert!(e.contains("`alt` is weighted twice (`rms`"), "{e}");
    let e = Weights::parse("alt=2,rms=1").unwrap_err().to_string();
    assert!(e.contains("`alt` is weighted twice (`rms`"), "{e}");
    // An empty item is a typo, not a default; an empty list is the defaults.
    let e = Weights::parse("att=1,").unwrap_err().to_string();
    assert!(e.contains("an empty term"), "{e}");
    assert_eq!(Weights::parse(" ").unwrap(), Weights::default());
    let e = TunedParam::parse_list("controller.k2,")
        .unwrap_err()
        .to_string();
    assert!(e.contains("an empty parameter"), "{e}");
    let e = TunedParam::parse_list("").unwrap_err().to_string();
    assert!(e.contains("no parameter to tune"), "{e}");
    assert!(tune::draws_campaign(4, 1.5, 1).is_err());
}

/// Issue #10's "done when": on the Crazyflie (the paper's scenario moved by the similarity rule),
/// a deliberately bad start (k2 = 2, k1z = 1 N) is improved by tuning. Measured ×5.20 in 12
/// iterations on the 3-s run (×45 on the full 20-s run, README); asserted at half of it. The
/// tuned point stays on the Crazyflie and costs the reported value when re-evaluated.
#[test]
fn tune_improves_a_bad_start_on_the_crazyflie() {
    let set: Vec<String> = SHORT
        .iter()
        .chain(&["controller.k2=2", "controller.k1z_n=1"])
        .map(|s| s.to_string())
        .collect();
    let cf = quadctl_sim::vehicle::builtin("crazyflie2").unwrap();
    let sc = presets::load("xian2015", &set)
        .unwrap()
        .on_vehicle(&cf, quadctl_sim::transfer::VehicleScaling::Similar)
        .unwrap();
    sc.validate().unwrap();
    let base = parse_table(&sc.to_toml()).unwrap();
    let s = spec(
        "controller.k2=1:60,controller.k1z_n=0.5:30",
        12,
        one_run(Weights::default()),
    );
    let r = run_tune(&base, &s);
    let factor = r.start.total / r.best.total;
    assert!(factor >= 2.6, "Crazyflie bad start improved only ×{factor}");
    assert_eq!(r.tuned.plant.mass_kg, 0.027);
    let again = tune::evaluate(&parse_table(&r.tuned.to_toml()).unwrap(), &s.objective).unwrap();
    assert_eq!(again.total.to_bits(), r.best.total.to_bits());
}
