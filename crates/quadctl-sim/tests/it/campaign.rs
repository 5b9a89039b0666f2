//! Campaign sampling and classification (issue #5).

use quadctl_sim::analysis::Metrics;
use quadctl_sim::campaign::{
    CampaignConfig, Outcome, OutcomeConfig, classify, sample, shard, wilson,
};
use quadctl_sim::presets;
use quadctl_sim::reference::AttitudeReference;

fn cfg(name: &str) -> CampaignConfig {
    CampaignConfig::from_toml(presets::campaign_text(name).unwrap()).unwrap()
}

#[test]
fn draws_are_per_run_streams_within_their_ranges() {
    let c = cfg("robustness-paper");
    let text = c.base_text(|_| unreachable!()).unwrap();
    let table: toml::Table = text.parse().unwrap();
    let q_d0 = quadctl_sim::Scenario::from_toml(&text)
        .unwrap()
        .reference
        .attitude
        .q_d0();
    let a = sample(&c, &table, &q_d0, 7).unwrap();
    assert_eq!(
        a.set,
        sample(&c, &table, &q_d0, 7).unwrap().set,
        "run 7 is reproducible"
    );
    assert_ne!(
        a.set,
        sample(&c, &table, &q_d0, 8).unwrap().set,
        "runs differ"
    );
    for i in 0..200 {
        let d = sample(&c, &table, &q_d0, i).unwrap();
        let (rec, angle) = (d.params, d.attitude_angle_deg);
        let get = |k: &str| rec.iter().find(|(n, _)| n == k).unwrap().1;
        assert!(
            (1.4..=2.6).contains(&get("plant.mass_kg")),
            "mass {}",
            get("plant.mass_kg")
        );
        let (j0, j2) = (get("plant.inertia_kg_m2[0]"), get("plant.inertia_kg_m2[2]"));
        assert!(
            (j2 / j0 - 2.0).abs() < 1e-12,
            "one draw scales the whole inertia"
        );
        assert!((2.0..=8.0).contains(&get("disturbance.force_z_n.amplitude")));
        assert!(angle.unwrap() <= 120.0 + 1e-9);
    }
    // Both quaternion hemispheres appear in the initial attitudes.
    let signs: Vec<bool> = (0..200)
        .map(|i| {
            sample(&c, &table, &q_d0, i)
                .unwrap()
                .set
                .iter()
                .find(|s| s.key.as_str() == "initial.q")
                .unwrap()
                .value
                .as_array()
                .unwrap()[0]
                .as_float()
                .unwrap()
                .is_sign_negative()
        })
        .collect();
    assert!(signs.iter().any(|s| *s) && signs.iter().any(|s| !*s));
}

#[test]
fn outcome_classes() {
    let o = OutcomeConfig::default();
    let mut m = Metrics {
        rotor_lp_range_settled_n: [1.0, 10.0],
        ev_norm_rms_window: 1e-4,
        ez_rms_window_m: 1e-3,
        ..Default::default()
    };
    assert_eq!(classify(&o, &m), Outcome::Tracked);
    m.ez_rms_window_m = 0.2;
    assert_eq!(classify(&o, &m), Outcome::NotTracked);
    // A low-pass below 0 of a thrust recorded inside [0, rotor_max_n]: the filter's ringing of
    // a thrust clipped at 0, feasible (it was infeasible, and the outcome moved with
    // sim.lowpass_hz for the same flights).
    m.rotor_lp_range_settled_n = [-1.0, 10.0];
    m.rotor_range_settled_n = [0.0, 12.0];
    assert_eq!(classify(&o, &m), Outcome::NotTracked);
    // A recorded thrust that left the range too (a switching law's chattering): the equivalent
    // control decides.
    m.rotor_range_settled_n = [-3.0, 12.0];
    assert_eq!(classify(&o, &m), Outcome::InfeasibleThrust);
    m.rotor_lp_range_settled_n = [1.0, 10.0];
    assert_eq!(classify(&o, &m), Outcome::NotTracked);
    m.rotor_lp_range_settled_n = [1.0, 31.0];
    m.rotor_range_settled_n = [0.5, 40.0];
    assert_eq!(classify(&o, &m), Outcome::InfeasibleThrust);
    m.failure_guard = Some("norm_drift".into());
    assert_eq!(classify(&o, &m), Outcome::Guard("norm_drift".into()));
}

#[test]
fn wilson_interval_and_shards() {
    let (p, lo, hi) = wilson(50, 100);
    assert!((p - 0.5).abs() < 1e-12 && (lo - 0.4038).abs() < 1e-3 && (hi - 0.5962).abs() < 1e-3);
    let (_, lo, hi) = wilson(0, 10);
    assert!(lo == 0.0 && hi > 0.2 && hi < 0.35);
    let parts: Vec<_> = (1..=3)
        .map(|k| shard(&format!("{k}/3"), 10).unwrap())
        .collect();
    assert_eq!(parts, vec![0..3, 3..6, 6..10]);
    assert!(shard("0/3", 10).is_err() && shard("4/3", 10).is_err() && shard("x", 10).is_err());
}

#[test]
fn every_campaign_preset_loads_and_samples() {
    for (name, text) in presets::CAMPAIGNS {
        let c = CampaignConfig::from_toml(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&c.name, name);
        let base = c
            .base_text(|_| unreachable!("presets use embedded bases"))
            .unwrap();
        let table: toml::Table = base.parse().unwrap();
        let q_d0 = quadctl_sim::Scenario::from_toml(&base)
            .unwrap()
            .reference
            .attitude
            .q_d0();
        let d = sample(&c, &table, &q_d0, 0).unwrap();
        quadctl_sim::Scenario::from_table_with(&table, &d.set).unwrap();
    }
}

/// Issue 9 item 8: `kind = "uniform-so3"` takes no fields; a stray one is an error, not a
/// silently ignored restriction.
#[test]
fn a_fieldless_attitude_sampling_rejects_fields() {
    let text = "name = \"t\"\nseed = 1\nruns = 2\nbase = \"xian2015\"\n[attitude]\nkind = \"uniform-so3\"\nmax_angle_deg = 10.0\n";
    let e = CampaignConfig::from_toml(text).unwrap_err().to_string();
    assert!(
        e.contains("attitude") && e.contains("unknown field") && e.contains("max_angle_deg"),
        "{e}"
    );
    let ok = text.replace("max_angle_deg = 10.0\n", "");
    let c = CampaignConfig::from_toml(&ok).unwrap();
    assert_eq!(
        CampaignConfig::from_toml(&toml::to_string(&c).unwrap()).unwrap(),
        c
    );
}

/// Shards of a campaign near `u64::MAX` runs do not wrap around: they tile `0..runs` in order.
#[test]
fn shard_arithmetic_does_not_overflow() {
    let runs = i64::MAX as u64;
    let parts: Vec<_> = (1..=3)
        .map(|k| shard(&format!("{k}/3"), runs).unwrap())
        .collect();
    assert_eq!(parts[0].start, 0);
    assert_eq!(parts[2].end, runs);
    assert!(
        parts
            .windows(2)
            .all(|w| w[0].end == w[1].start && w[0].start < w[0].end)
    );
    let all = shard("1/1", u64::MAX).unwrap();
    assert_eq!(all, 0..u64::MAX);
}

/// A sink that cannot take the rows (the CLI's run log on a full disk) ends the stream with the
/// sink's own message, not as a scenario parse error.
#[test]
fn a_failing_sink_is_its_own_error() {
    use quadctl_sim::analysis::Engine;
    use quadctl_sim::campaign::{Event, Stream, run_streaming};
    use std::sync::atomic::AtomicBool;
    let mut c = cfg("robustness-paper");
    c.set.push("sim.t_final_s=0.05".into());
    c.set.push("metrics.steady_window_s=[0.0,0.05]".into());
    c.set.push("metrics.settle_after_s=0.0".into());
    let text = c.base_text(|_| unreachable!()).unwrap();
    let (stop, abort) = (AtomicBool::new(false), AtomicBool::new(false));
    let err = run_streaming(
        &c,
        &text,
        vec![0..4, 4..8],
        Engine::Batch,
        &Stream {
            stop: &stop,
            abort: &abort,
            threads: 1,
        },
        &mut |e| match e {
            Event::Rows(_) => Err("cannot write `runlog.csv`: No space left on device".into()),
            Event::Abort => Ok(()),
        },
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "cannot write `runlog.csv`: No space left on device"
    );
}

/// Every distribution kind with extreme finite bounds: refused naming `param[0]`, or drawn and
/// built (the run then accepted or refused by the scenario's own checks), never a panic.
#[test]
fn extreme_distribution_bounds_never_panic() {
    let big = [
        0.0,
        1e-300,
        -1e-300,
        1.0,
        -1.0,
        1e300,
        -1e300,
        1e308,
        -1e308,
        f64::MAX,
        -f64::MAX,
        f64::MIN_POSITIVE,
    ];
    let base = cfg("robustness-paper");
    let text = base.base_text(|_| unreachable!()).unwrap();
    let mut dists = Vec::new();
    for &a in &big {
        for &b in &big {
            dists.push(format!(
                "{{ kind = \"uniform\", low = {a:e}, high = {b:e} }}"
            ));
            dists.push(format!(
                "{{ kind = \"log-uniform\", low = {a:e}, high = {b:e} }}"
            ));
            dists.push(format!(
                "{{ kind = \"normal\", mean = {a:e}, std = {b:e} }}"
            ));
        }
    }
    for key in ["plant.mass_kg", "disturbance.torque_nm[0].amplitude"] {
        for relative in [false, true] {
            for d in &dists {
                let toml = format!(
                    "name = \"x\"\nseed = 1\nruns = 3\nbase = \"xian2015\"\n[[param]]\nkey = \"{key}\"\ndist = {d}\nrelative = {relative}\n"
                );
                let got = std::panic::catch_unwind(|| {
                    let c = CampaignConfig::from_toml(&toml).map_err(|e| e.to_string())?;
                    for i in 0..3 {
                        let (_, sc) = quadctl_sim::campaign::scenario_of(&c, &text, i)
                            .map_err(|e| e.to_string())?;
                        let _ = sc.build();
                    }
                    Ok::<(), String>(())
                });
                match got {
                    Err(_) => panic!("{d} ({key}, relative {relative}) panicked"),
                    Ok(Err(e)) => assert!(
                        e.contains("param[0]") || e.contains(key) || e.contains("plant."),
                        "{d}: the message names neither the parameter nor the key: {e}"
                    ),
                    Ok(Ok(())) => {}
                }
            }
        }
    }
}

/// A choice of values that are not numbers is recorded as the index of the drawn value (it was
/// NaN in every row), and it is the value flown; `per_element` on a key of one value is refused.
#[test]
fn a_choice_of_words_records_which_was_drawn() {
    let base = presets::load("xian2015", &[]).unwrap().to_toml();
    let toml = "name = \"x\"\nseed = 3\nruns = 16\nbase = \"xian2015\"\n[[param]]\nkey = \"controller.attitude_filter_init\"\ndist = { kind = \"choice\", values = [\"p-zero\", \"rf-zero\"] }\n";
    let c = CampaignConfig::from_toml(toml).unwrap();
    let table: toml::Table = base.parse().unwrap();
    let q_d0 = quadctl_sim::Scenario::from_toml(&base)
        .unwrap()
        .reference
        .attitude
        .q_d0();
    let mut seen = [0; 2];
    for i in 0..16 {
        let d = sample(&c, &table, &q_d0, i).unwrap();
        let idx = d.params[0].1;
        assert!(idx == 0.0 || idx == 1.0, "run {i}: recorded {idx}");
        seen[idx as usize] += 1;
        let (_, sc) = quadctl_sim::campaign::scenario_of(&c, &base, i).unwrap();
        let flown = toml::to_string(&sc).unwrap();
        let want = ["p-zero", "rf-zero"][idx as usize];
        assert!(
            flown.contains(&format!("attitude_filter_init = \"{want}\"")),
            "run {i}: {want} recorded, not flown"
        );
    }
    assert!(seen[0] > 0 && seen[1] > 0, "{seen:?}");
    let bad = "name = \"x\"\nseed = 3\nruns = 2\nbase = \"xian2015\"\n[[param]]\nkey = \"controller.k2\"\nper_element = true\ndist = { kind = \"uniform\", low = 1.0, high = 2.0 }\n";
    let c = CampaignConfig::from_toml(bad).unwrap();
    let e = quadctl_sim::campaign::scenario_of(&c, &base, 0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("controller.k2") && e.contains("per_element"),
        "{e}"
    );
}
