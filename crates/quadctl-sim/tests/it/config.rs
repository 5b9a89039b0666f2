//! Presets load and validate; bad configurations are errors that name the field.

use quadctl_sim::ConfigError;
use quadctl_sim::config::Scenario;
use quadctl_sim::presets;

#[test]
fn every_preset_loads_validates_and_round_trips() {
    for (name, text) in presets::PRESETS {
        let sc = Scenario::from_toml(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&sc.name, name);
        sc.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        sc.build().unwrap();
        let back = Scenario::from_toml(&sc.to_toml()).unwrap();
        assert_eq!(back, sc, "{name}: resolved TOML does not round-trip");
    }
    for name in presets::REPRODUCE {
        assert!(presets::text(name).is_some());
    }
}

#[test]
fn presets_differ_exactly_as_the_errata_defines() {
    let get = |n: &str| presets::load(n, &[]).unwrap();
    let (lit, cor, best) = (
        get("xian2015-literal"),
        get("xian2015-corrected"),
        get("xian2015"),
    );
    let c = |s: &Scenario| match &s.controller.law {
        quadctl_sim::config::LawConfig::Xian2015Ofb(c) => c.clone(),
        other => panic!("{} is not the paper's controller", other.kind()),
    };
    let (cl, cc, cb) = (c(&lit), c(&cor), c(&best));
    assert_eq!((cl.k1, cl.k1z_n, cl.mass_estimate_kg), ([5.0; 3], 3.0, 0.0));
    let mut expect = cl.clone();
    expect.k1z_n = 28.0;
    assert_eq!(cc, expect, "corrected = literal + k1z = 28 N only");
    assert_eq!(lit.plant, cor.plant);
    assert_eq!((cb.k1, cb.k1z_n, cb.mass_estimate_kg), ([1.0; 3], 9.0, 2.0));
    assert_eq!(
        cb.attitude_filter_init,
        quadctl_sim::config::FilterInitConfig::RfZero
    );
}

fn err(set: &[&str]) -> String {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    match presets::load("xian2015", &set).and_then(|s| s.validate().map(|_| s)) {
        Ok(_) => panic!("{set:?} accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_values_name_the_field() {
    assert!(err(&["plant.mass_kg=-2"]).contains("plant.mass_kg"));
    assert!(err(&["plant.mass_kg=nan"]).contains("plant.mass_kg"));
    assert!(err(&["sim.step_s=0"]).contains("sim.step_s"));
    assert!(err(&["sim.t_final_s=-1"]).contains("sim.t_final_s"));
    assert!(err(&["initial.q=[0,0,0,0]"]).contains("zero norm"));
    assert!(err(&["initial.q=[0,1,0,0]"]).contains("180°"));
    assert!(err(&["controller.k1=[1,-1,1]"]).contains("controller.k1[1]"));
    assert!(err(&["sim.record_rate_hz=3000"]).contains("sim.record_rate_hz"));
    assert!(err(&["sim.lowpass_hz=600"]).contains("sim.lowpass_hz"));
    let e = err(&["plant.masss_kg=2"]);
    assert!(e.contains("unknown field") && e.contains("masss_kg"), "{e}");
    let e = err(&["controller.k2=\"twenty\""]);
    assert!(e.contains("controller.k2"), "{e}");
    // Issue #3: sampled mode, sensors, actuators.
    let samp = "controller.mode=\"sampled\"";
    assert!(err(&[samp, "controller.rate_hz=0"]).contains("controller.rate_hz"));
    assert!(err(&[samp, "controller.rate_hz=300"]).contains("sim.step_s"));
    assert!(err(&["controller.rate_hz=500"]).contains("sampled"));
    assert!(err(&["sensors.attitude_noise_deg=-0.1"]).contains("sensors.attitude_noise_deg"));
    assert!(err(&["sensors.altitude_noise_m=-1"]).contains("sensors.altitude_noise_m"));
    assert!(err(&["sensors.latency_ticks=2"]).contains("sensors.latency_ticks"));
    assert!(err(&["actuators.thrust_limits_n=[10,5]"]).contains("actuators.thrust_limits_n[1]"));
    assert!(err(&["actuators.thrust_limits_n=[-1,5]"]).contains("actuators.thrust_limits_n[0]"));
    assert!(
        err(&["actuators.motor_time_constant_s=1e-5"]).contains("actuators.motor_time_constant_s")
    );
    assert!(
        err(&["controller.attitude_switch={kind=\"tanh\",phi=0}"])
            .contains("controller.attitude_switch.phi")
    );
    assert!(err(&["sensors.noise=1"]).contains("unknown field"));
    assert!(matches!(
        presets::load("nope", &[]),
        Err(ConfigError::UnknownPreset(_))
    ));
    assert!(matches!(
        presets::load("xian2015", &["novalue".into()]),
        Err(ConfigError::Override { .. })
    ));
}

/// Issue 9 item 8: a `kind` without fields still rejects unknown keys, naming the key path and
/// the field (serde's `deny_unknown_fields` skips unit variants of internally tagged enums).
#[test]
fn unknown_keys_of_fieldless_kinds_are_rejected() {
    for (set, path, field) in [
        (
            "controller.attitude_switch={kind=\"sign\",phi=0.01}",
            "controller.attitude_switch",
            "phi",
        ),
        (
            "controller.altitude_switch={kind=\"sign\",phi=0.01}",
            "controller.altitude_switch",
            "phi",
        ),
        (
            "disturbance.force_z_n={kind=\"zero\",amplitude=400.0}",
            "disturbance.force_z_n",
            "amplitude",
        ),
        (
            "disturbance.torque_nm[1]={kind=\"zero\",amplitude=1.0}",
            "disturbance.torque_nm",
            "amplitude",
        ),
        (
            "controller.vbar={kind=\"xian2015\",foo=1}",
            "controller.vbar",
            "foo",
        ),
    ] {
        let e = err(&[set]);
        assert!(
            e.contains("unknown field") && e.contains(field) && e.contains(path),
            "{set}: {e}"
        );
    }
    // The fieldless kinds themselves still load, and round-trip.
    let sc = presets::load(
        "xian2015",
        &[
            "controller.attitude_switch={kind=\"sign\"}".into(),
            "disturbance.force_z_n={kind=\"zero\"}".into(),
        ],
    )
    .unwrap();
    assert_eq!(Scenario::from_toml(&sc.to_toml()).unwrap(), sc);
}

/// Issue 9 item 8: principal moments of inertia of a rigid body obey J_i ≤ J_j + J_k.
#[test]
fn an_inertia_no_rigid_body_has_is_rejected() {
    let e = err(&["plant.inertia_kg_m2=[0.1, 0.1, 2.5]"]);
    assert!(
        e.contains("plant.inertia_kg_m2") && e.contains("triangle"),
        "{e}"
    );
    let e = err(&["plant.inertia_kg_m2=[3.0, 1.0, 1.5]"]);
    assert!(e.contains("plant.inertia_kg_m2"), "{e}");
    // A flat plate (J_3 = J_1 + J_2) is a rigid body.
    presets::load(
        "xian2015",
        &["plant.inertia_kg_m2=[1.25, 1.25, 2.5]".into()],
    )
    .unwrap()
    .validate()
    .unwrap();
}

/// Issue 10: a typed override is the same assignment as its `--set` text; keys are checked when
/// parsed; an error inside `[controller]` names its full key path; the law registry agrees with
/// the laws it builds.
#[test]
fn typed_overrides_and_the_law_registry() {
    use quadctl_sim::config::{LAWS, LawSpec};
    use quadctl_sim::{KeyPath, Override};
    let text = presets::text("xian2015").unwrap();
    let table = quadctl_sim::scenario::parse_table(text).unwrap();
    let set = [
        "plant.mass_kg=2.5",
        "disturbance.torque_nm[1].amplitude=0.3",
        "initial.q=[1, 0, 0, 0]",
    ];
    let a = Scenario::from_toml_with(text, &set.map(String::from)).unwrap();
    let key = |k: &str| KeyPath::parse(k).unwrap();
    let q = [1.0, 0.0, 0.0, 0.0].map(toml::Value::Float).to_vec();
    let typed = [
        Override::new(key("plant.mass_kg"), 2.5),
        Override::new(key("disturbance.torque_nm[1].amplitude"), 0.3),
        Override::new(key("initial.q"), q),
    ];
    assert_eq!(Scenario::from_table_with(&table, &typed).unwrap(), a);
    assert_eq!(
        Override::parse(set[0]).unwrap(),
        Override::new(key("plant.mass_kg"), 2.5)
    );
    for bad in ["a..b", "a[x]", "", "b[1"] {
        assert!(KeyPath::parse(bad).is_err(), "{bad}");
    }
    let e = Scenario::from_toml_with(text, &["controller.k2=\"x\"".into()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`controller.k2`") && !e.contains(char::from(1u8)),
        "{e}"
    );
    let e = Scenario::from_toml_with(text, &["controller.vbar.kind=\"nope\"".into()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`controller.vbar.kind`") && e.contains("nope"),
        "{e}"
    );
    for spec in &LAWS {
        let mut sc = a.clone();
        sc.controller.law = (spec.defaults)(&a.plant);
        assert_eq!(sc.controller.law.kind(), spec.kind);
        assert_eq!(sc.law().unwrap().measures(), spec.measures, "{}", spec.kind);
        assert!(std::ptr::eq(LawSpec::find(spec.kind).unwrap(), spec));
        let back = Scenario::from_toml(&sc.to_toml()).unwrap();
        assert_eq!(back, sc, "{}", spec.kind);
    }
}

/// Issue 10: a law's `[controller]` table is read into the core's params type itself (feature
/// `serde` of quadctl-core). For every registered law its documented gains write and read back
/// to the same value; the baselines' tables have exactly the keys of the TOML contract (the
/// nominal g is not written); a non-nominal g is written and read back; a bad gain is refused by
/// the law's constructor, naming the key.
#[test]
fn law_tables_are_the_core_params_and_round_trip() {
    use quadctl_sim::config::{ControllerConfig, LAWS, LawConfig, Timing};
    let table = |law: LawConfig| {
        toml::Table::try_from(ControllerConfig {
            timing: Timing::Continuous,
            law,
            position: None,
        })
        .unwrap()
    };
    let keys = |t: &toml::Table| {
        let mut k: Vec<String> = Vec::new();
        for (name, v) in t {
            match v {
                toml::Value::Table(sub) => k.extend(sub.keys().map(|s| format!("{name}.{s}"))),
                _ => k.push(name.clone()),
            }
        }
        k.join(" ")
    };
    for spec in &LAWS {
        let law = (spec.defaults)(&quadctl_sim::presets::load("xian2015", &[]).unwrap().plant);
        let t = table(law.clone());
        let back = ControllerConfig::from_value(toml::Value::Table(t.clone())).unwrap();
        assert_eq!(back.law, law, "{}", spec.kind);
        let expect = match spec.kind {
            "pd-fullstate" => {
                "altitude.kd_n_s_per_m altitude.kp_n_per_m altitude.mass_estimate_kg guard_tilt_min inertia_estimate_kg_m2 kd_nm_s kind kp_nm"
            }
            "geometric-so3" => {
                "altitude.kd_n_s_per_m altitude.kp_n_per_m altitude.mass_estimate_kg guard_tilt_min inertia_estimate_kg_m2 k_omega_nm_s k_r_nm kind"
            }
            "rise-fullstate" => {
                "altitude.alpha1 altitude.alpha2 altitude.beta altitude.ks attitude.alpha1 attitude.alpha2 attitude.beta attitude.ks guard_e0_min guard_tilt_min kind mass_estimate_kg"
            }
            _ => continue,
        };
        assert_eq!(keys(&t), expect, "{}", spec.kind);
    }
    // A gravity other than the nominal one is written, and read back.
    let mut rise = quadctl_sim::config::tuned::rise();
    rise.gravity_m_s2 = 9.80665;
    let t = table(LawConfig::RiseFullstate(rise));
    assert_eq!(t["gravity_m_s2"].as_float(), Some(9.80665));
    let back = ControllerConfig::from_value(toml::Value::Table(t)).unwrap();
    assert_eq!(back.law, LawConfig::RiseFullstate(rise));
    // Read as written; refused by the constructor, with the key.
    for (set, key) in [
        ("controller.kp_nm=[1.0,-1.0,1.0]", "controller.kp_nm[1]"),
        ("controller.guard_tilt_min=1.5", "controller.guard_tilt_min"),
        (
            "controller.altitude.kd_n_s_per_m=0",
            "controller.altitude.kd_n_s_per_m",
        ),
        ("controller.kp_nm=[1.0,1.0]", "controller.kp_nm"),
    ] {
        let set = vec![
            "controller={kind=\"pd-fullstate\",kp_nm=[2.0,2.0,5.0],kd_nm_s=[1.0,1.0,2.0],inertia_estimate_kg_m2=[1.25,1.25,2.5],altitude={kp_n_per_m=50.0,kd_n_s_per_m=20.0,mass_estimate_kg=2.0}}".to_string(),
            set.to_string(),
        ];
        let e = match presets::load("xian2015", &set).and_then(|s| s.validate().map(|_| s)) {
            Ok(_) => panic!("{set:?} accepted"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(key), "{set:?}: {e}");
    }
}

/// Issue 10: the switching element is the core's `Switching`, read without allocating: `phi`
/// is required by the boundary layers, and any other key is refused with its name.
#[test]
fn switching_tables_need_phi_and_nothing_else() {
    for (set, word) in [
        ("controller.attitude_switch={kind=\"tanh\"}", "phi"),
        (
            "controller.attitude_switch={kind=\"saturation\",phi=0.1,width=2}",
            "width",
        ),
        ("controller.altitude_switch={phi=0.1}", "kind"),
        ("controller.altitude_switch={kind=\"sgn\"}", "sgn"),
    ] {
        let e = err(&[set]);
        assert!(e.contains("controller.") && e.contains(word), "{set}: {e}");
    }
}

/// quadctl-core's V̄ tables (for firmware and the C API, which read no files) are the shipped
/// CSV's values: the f64 table exactly, the f32 table as the config's rounding of it.
#[test]
fn vbar_table_equals_the_shipped_csv() {
    use quadctl_core::ofb::{XIAN2015_VBAR, XIAN2015_VBAR_F32};
    use quadctl_sim::config::scenario::{XIAN2015_VBAR_CSV, parse_vbar};
    let m = parse_vbar(XIAN2015_VBAR_CSV).unwrap();
    for i in 0..m.nrows() {
        for k in 0..m.ncols() {
            assert_eq!(
                XIAN2015_VBAR[i][k].to_bits(),
                m[(i, k)].to_bits(),
                "({i}, {k})"
            );
            assert_eq!(
                XIAN2015_VBAR_F32[i][k].to_bits(),
                (m[(i, k)] as f32).to_bits(),
                "({i}, {k})"
            );
        }
    }
}
