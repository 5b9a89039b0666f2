//! Issue #10: vehicles as data, gains from the vehicle, the similarity rule.

use quadctl_core::{Command, QuadMixer, RotorLayout};
use quadctl_sim::analysis::simulate;
use quadctl_sim::config::{LawConfig, Scenario, tuned};
use quadctl_sim::presets;
use quadctl_sim::transfer::{Similarity, VehicleScaling, scale_law};
use quadctl_sim::vehicle::{self, VEHICLES, VehicleConfig};

fn load(name: &str, set: &[&str]) -> Scenario {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    presets::load(name, &set).unwrap()
}

/// Every built-in vehicle loads, cites a source, and derives the plant's numbers by hand.
#[test]
fn builtin_vehicles_load_and_derive() {
    assert_eq!(VEHICLES.len(), 3);
    for (name, _) in VEHICLES {
        let v = vehicle::builtin(name).unwrap();
        assert_eq!(v.name, *name);
        assert!(!v.sources.is_empty(), "{name} cites no source");
        // A vehicle file round-trips.
        assert_eq!(VehicleConfig::from_toml(&v.to_toml()).unwrap(), v, "{name}");
    }
    let cf = vehicle::builtin("crazyflie2").unwrap();
    assert_eq!(cf.moment_arm_m(), 0.046 * std::f64::consts::FRAC_1_SQRT_2);
    assert_eq!(cf.yaw_coeff(), 0.005964552);
    // Förster's thrust map at full PWM, 2.130295e-11·65535² + 1.032633e-6·65535 + 5.484560e-4.
    let f_max = 2.130295e-11 * 65535f64.powi(2) + 1.032633e-6 * 65535.0 + 5.484560e-4;
    let [_, hi] = cf.thrust_limits_n().unwrap();
    assert!((hi - f_max).abs() < 1e-7, "{hi} vs {f_max}");
    assert!((cf.thrust_to_weight(9.81) - 4.0 * 0.1597147 / (0.027 * 9.81)).abs() < 1e-12);
    let hb = vehicle::builtin("hummingbird").unwrap();
    assert_eq!(hb.thrust_limits_n(), Some([0.0, 5.57e-6 * 1500.0 * 1500.0]));
    // The paper's vehicle is the plant of the paper's preset, key for key.
    let paper = load("xian2015", &[]);
    let mut p = paper.plant.clone();
    let mut a = paper.actuators.clone();
    vehicle::builtin("xian2015").unwrap().apply(&mut p, &mut a);
    assert_eq!(p, paper.plant);
    assert_eq!(a, paper.actuators);
}

/// The mixer of each layout against the geometry: `τ = Σ rᵢ × (fᵢ e3)` and `τ3 = c Σ ±fᵢ` with
/// the rotor positions of the layout, and allocation inverts it.
#[test]
fn mixer_layouts_match_rotor_geometry() {
    let (l, c) = (0.1, 0.02);
    // Rotor positions (x, y) and spin signs of the yaw row.
    let x_pos = [(l, -l), (-l, -l), (-l, l), (l, l)];
    let plus_pos = [(l, 0.0), (0.0, l), (-l, 0.0), (0.0, -l)];
    let spin = [-1.0, 1.0, -1.0, 1.0];
    for (layout, pos) in [(RotorLayout::X, x_pos), (RotorLayout::Plus, plus_pos)] {
        let m = QuadMixer::with_layout(layout, l, c).unwrap();
        let f = [0.3, 1.1, 0.7, 0.2];
        let w = m.wrench(&f);
        // r × (0, 0, f) = (y f, −x f, 0).
        let tx: f64 = (0..4).map(|i| pos[i].1 * f[i]).sum();
        let ty: f64 = (0..4).map(|i| -pos[i].0 * f[i]).sum();
        let tz: f64 = (0..4).map(|i| c * spin[i] * f[i]).sum();
        assert!((w.thrust_n - 2.3).abs() < 1e-15, "{layout:?}");
        assert!((w.torque_nm.x - tx).abs() < 1e-15, "{layout:?}");
        assert!((w.torque_nm.y - ty).abs() < 1e-15, "{layout:?}");
        assert!((w.torque_nm.z - tz).abs() < 1e-15, "{layout:?}");
        let back = m.allocate(&Command {
            thrust_n: w.thrust_n,
            torque_nm: w.torque_nm,
        });
        for i in 0..4 {
            assert!((back[i] - f[i]).abs() < 1e-14, "{layout:?} rotor {i}");
        }
    }
}

/// `vehicle = "…"` fills the plant and actuators; the scenario's own keys win; errors name the
/// key; the scenario round-trips.
#[test]
fn scenario_names_a_vehicle() {
    let base = presets::text("xian2015").unwrap();
    // The preset without its vehicle keys, naming the Crazyflie.
    let mut t: toml::Table = base.parse().unwrap();
    let plant = t["plant"].as_table_mut().unwrap();
    for k in [
        "mass_kg",
        "inertia_kg_m2",
        "kz_n_s_per_m",
        "damping_g",
        "arm_m",
        "yaw_coeff_m",
    ] {
        plant.remove(k);
    }
    t.insert("vehicle".into(), toml::Value::String("crazyflie2".into()));
    let sc = Scenario::from_table_with(&t, &[]).unwrap();
    let cf = vehicle::builtin("crazyflie2").unwrap();
    assert_eq!(sc.plant.mass_kg, 0.027);
    assert_eq!(sc.plant.arm_m, cf.moment_arm_m());
    assert_eq!(sc.actuators.thrust_limits_n, cf.thrust_limits_n());
    assert_eq!(sc.actuators.motor_time_constant_s, 0.005);
    assert_eq!(Scenario::from_toml(&sc.to_toml()).unwrap(), sc);
    // A key the scenario writes wins over the vehicle's.
    let o = quadctl_sim::Override::parse_all(&["plant.mass_kg=0.032".into()]).unwrap();
    assert_eq!(
        Scenario::from_table_with(&t, &o).unwrap().plant.mass_kg,
        0.032
    );
    // An unknown vehicle, a bad inline value: the key is named.
    t.insert("vehicle".into(), toml::Value::String("nope".into()));
    let e = Scenario::from_table_with(&t, &[]).unwrap_err().to_string();
    assert!(e.contains("`vehicle`") && e.contains("crazyflie2"), "{e}");
    let mut inline: toml::Table =
        toml::from_str(vehicle::vehicle_text("crazyflie2").unwrap()).unwrap();
    let mut v = inline.remove("vehicle").unwrap();
    v.as_table_mut()
        .unwrap()
        .insert("mass_kg".into(), toml::Value::Float(-1.0));
    t.insert("vehicle".into(), v);
    let e = Scenario::from_table_with(&t, &[]).unwrap_err().to_string();
    assert!(e.contains("vehicle.mass_kg"), "{e}");
}

/// The baselines' rule fed by the vehicle is the similarity rule applied to the paper's tuning:
/// pole placement gives `K ∝ J`, `k ∝ m`.
#[test]
fn pole_placement_is_the_similarity_rule() {
    for (name, _) in VEHICLES {
        let v = vehicle::builtin(name).unwrap();
        let (m, j) = (v.mass_kg, v.inertia_kg_m2);
        let k = Similarity::between((tuned::MASS_KG, tuned::INERTIA_KG_M2), (m, j));
        let close = |a: &LawConfig, b: &LawConfig| {
            let (ta, tb) = (
                toml::Table::try_from(a).unwrap(),
                toml::Table::try_from(b).unwrap(),
            );
            let flat = |t: &toml::Table| -> Vec<f64> {
                let mut out = Vec::new();
                fn walk(v: &toml::Value, out: &mut Vec<f64>) {
                    match v {
                        toml::Value::Float(f) => out.push(*f),
                        toml::Value::Integer(i) => out.push(*i as f64),
                        toml::Value::Array(a) => a.iter().for_each(|x| walk(x, out)),
                        toml::Value::Table(t) => t.values().for_each(|x| walk(x, out)),
                        _ => {}
                    }
                }
                t.values().for_each(|x| walk(x, &mut out));
                out
            };
            let (fa, fb) = (flat(&ta), flat(&tb));
            assert_eq!(fa.len(), fb.len(), "{name}");
            for (x, y) in fa.iter().zip(&fb) {
                assert!(
                    (x - y).abs() <= 1e-12 * x.abs().max(y.abs()),
                    "{name}: {x} vs {y}"
                );
            }
        };
        for (paper, own) in [
            (
                LawConfig::PdFullState(tuned::pd()),
                LawConfig::PdFullState(tuned::pd_for(m, j)),
            ),
            (
                LawConfig::GeometricSo3(tuned::geometric()),
                LawConfig::GeometricSo3(tuned::geometric_for(m, j)),
            ),
            (
                LawConfig::RiseFullstate(tuned::rise()),
                LawConfig::RiseFullstate(tuned::rise_for(m, j)),
            ),
            (
                LawConfig::LeeSe3(tuned::se3()),
                LawConfig::LeeSe3(tuned::se3_for(m, j)),
            ),
            (
                LawConfig::Px4Cascade(tuned::px4()),
                LawConfig::Px4Cascade(tuned::px4_for(m, j)),
            ),
        ] {
            let mut moved = paper.clone();
            scale_law(&mut moved, k);
            close(&moved, &own);
        }
    }
}

/// An exactly similar vehicle — J = s·J_paper, m = r·m_paper, and every physical coefficient
/// scaled with them (damping by s, k_z by r, arm and yaw coefficient by s/r so that the rotor
/// torques scale by s with thrusts by r, rotor limits by r) — flies the paper's scenario moved
/// by the rule with the paper's error trajectory: `J⁻¹τ` and `u/m` are the paper's at every step.
/// A wrong exponent in any scale (e.g. `r` for `S`) gives errors of order 1.
#[test]
fn similar_vehicle_flies_the_papers_error_dynamics() {
    let (s, r) = (1e-3, 0.05);
    // Continuous switching (tanh) so that rounding cannot flip a held sign; realistic rotors.
    let set = [
        "controller.attitude_switch={kind=\"tanh\",phi=0.01}",
        "controller.altitude_switch={kind=\"tanh\",phi=0.05}",
        "actuators.thrust_limits_n=[0.0,15.0]",
        "actuators.motor_time_constant_s=0.02",
        "sim.t_final_s=10",
        "metrics.steady_window_s=[5.0,10.0]",
    ];
    let paper = load("xian2015", &set);
    let mut v = vehicle::builtin("xian2015").unwrap();
    v.name = "similar".into();
    v.mass_kg *= r;
    v.inertia_kg_m2 = v.inertia_kg_m2.map(|j| j * s);
    v.damping_g = v.damping_g.map(|g| g * s);
    v.drag_z_n_s_per_m *= r;
    v.arm_length_m *= s / r;
    v.yaw_coeff_m = v.yaw_coeff_m.map(|c| c * s / r);
    v.rotor_thrust_limits_n = Some([0.0, 15.0 * r]);
    v.motor_time_constant_s = 0.02;
    let moved = paper.on_vehicle(&v, VehicleScaling::Similar).unwrap();
    let (a, b) = (simulate(&paper).unwrap(), simulate(&moved).unwrap());
    assert!(a.outcome.error.is_none() && b.outcome.error.is_none());
    let mut worst = 0.0f64;
    for col in ["e0", "ev1", "ev2", "ev3", "z"] {
        let (ca, cb) = (a.series.get(col), b.series.get(col));
        for (x, y) in ca.iter().zip(cb) {
            worst = worst.max((x - y).abs());
        }
    }
    eprintln!("similar vehicle: largest |Δ| of e_q, z = {worst:e}");
    // Measured 8.9e-16 (the rounding of the scaled products); a wrong scale gives O(1).
    assert!(
        worst < 1e-12,
        "similar vehicle departs from the paper by {worst:e}"
    );
    // The torque is S times the paper's.
    let (ta, tb) = (a.series.get("tau1"), b.series.get("tau1"));
    let i = ta.len() / 2;
    assert!(
        (tb[i] / ta[i] - s).abs() < 1e-9 * s,
        "{} vs {}",
        tb[i],
        ta[i] * s
    );
    // Without the scaling the same vehicle is a different system.
    let raw = paper.on_vehicle(&v, VehicleScaling::None).unwrap();
    let c = simulate(&raw).unwrap();
    assert!(
        c.outcome.error.is_some()
            || c.metrics.ev_norm_rms_window > 10.0 * a.metrics.ev_norm_rms_window,
        "unscaled gains on a 1000x lighter inertia should not fly like the paper"
    );
}

/// `quadctl check` on every vehicle: with the rule the conditions are the paper's in the law's
/// units (margins scale with S and r, verdicts agree); only the gyroscopic term's J3/J1 differs.
#[test]
fn check_works_on_every_vehicle() {
    let paper = load("xian2015-corrected", &[]);
    let base = quadctl_sim::check::check(&paper).unwrap();
    for (name, _) in VEHICLES {
        let v = vehicle::builtin(name).unwrap();
        let sc = paper.on_vehicle(&v, VehicleScaling::Similar).unwrap();
        let c = quadctl_sim::check::check(&sc).unwrap();
        assert_eq!(c.len(), base.len());
        for (x, y) in c.iter().zip(&base) {
            assert_eq!(x.holds, y.holds, "{name}: {}", x.name);
            assert_eq!(x.gain, y.gain, "{name}: {}", x.name);
            // Only the gyroscopic term's J3/J1 differs (paper 2.0, Crazyflie 1.77, Hummingbird
            // 1.93): measured at most 2.1 % (Crazyflie, K1[1]); a missing S⁻¹ would be 10⁵×.
            assert!(
                (x.bound - y.bound).abs() <= 0.04 * y.bound,
                "{name}: {} {} vs {}",
                x.name,
                x.bound,
                y.bound
            );
        }
    }
}

/// `compare --suite standard` places the contenders' default gains on the base's (nominal)
/// plant: on `mass-inertia+30%` a baseline's estimates are the nominal J and m, not the
/// perturbed plant's (which would make the mismatch case an oracle). The first version placed
/// them on each case's own plant; this fails on it.
#[test]
fn compare_places_default_gains_on_the_nominal_plant() {
    use quadctl_sim::compare::{run, standard_suite};
    let base = load(
        "xian2015",
        &[
            "sim.t_final_s=0.5",
            "metrics.steady_window_s=[0.25,0.5]",
            "metrics.settle_after_s=0.25",
            "metrics.omega_after_s=0.25",
        ],
    );
    let entries = run(
        &base,
        &standard_suite(),
        &["pd-fullstate".to_string(), "rise-fullstate".to_string()],
    )
    .unwrap();
    let case = |name: &str, c: &str| {
        entries
            .iter()
            .find(|e| e.scenario == name && e.controller == c)
            .unwrap()
            .config
            .clone()
    };
    let plus = case("mass-inertia+30%", "pd-fullstate");
    assert!(
        (plus.plant.mass_kg - 2.6).abs() < 1e-12,
        "the case perturbs the plant"
    );
    match plus.controller.law {
        LawConfig::PdFullState(p) => {
            assert_eq!(p, tuned::pd(), "PD placed on the perturbed plant");
        }
        _ => unreachable!(),
    }
    match case("mass-inertia-30%", "rise-fullstate").controller.law {
        LawConfig::RiseFullstate(p) => assert_eq!(p, tuned::rise()),
        _ => unreachable!(),
    }
}

/// A vehicle without rotor limits or motor lag (the paper's) keeps the scenario's; under the
/// rule the limits move like a force.
#[test]
fn a_vehicle_without_limits_keeps_the_scenarios() {
    let real = load("xian2015-realistic", &[]);
    let paper = vehicle::builtin("xian2015").unwrap();
    let back = real.on_vehicle(&paper, VehicleScaling::Similar).unwrap();
    assert_eq!(back.actuators, real.actuators);
    let mut light = paper.clone();
    light.name = "light".into();
    light.mass_kg = 1.0;
    let moved = real.on_vehicle(&light, VehicleScaling::Similar).unwrap();
    assert_eq!(moved.actuators.thrust_limits_n, Some([0.0, 7.5]));
    assert_eq!(moved.actuators.motor_time_constant_s, 0.02);
    // A vehicle with limits replaces them.
    let cf = vehicle::builtin("crazyflie2").unwrap();
    let on_cf = real.on_vehicle(&cf, VehicleScaling::Similar).unwrap();
    assert_eq!(on_cf.actuators.thrust_limits_n, cf.thrust_limits_n());
    assert_eq!(on_cf.actuators.motor_time_constant_s, 0.005);
}
