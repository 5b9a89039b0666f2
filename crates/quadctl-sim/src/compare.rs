//! Fair comparison: the same scenario (plant, disturbances, sensors, actuators, reference,
//! integration) flown by several controllers, and a standard suite of scenarios.

use rayon::prelude::*;

use crate::analysis::{Metrics, Simulated, simulate};
use crate::config::{LawConfig, Scenario, tuned};
use crate::error::ConfigError;
use crate::law::Measures;
use crate::presets;

/// The controllers `quadctl compare` knows, in table order.
pub const CONTROLLERS: &[&str] = &[
    "xian2015-ofb",
    "xian2015-ofb-nonn",
    "pd-fullstate",
    "geometric-so3",
    "rise-fullstate",
];

/// The scenario flown by controller `name`. The paper's controller keeps the scenario's own gains
/// when the scenario already flies it, else those of the `xian2015` preset; baselines get their
/// documented tuning ([`tuned`]); every controller keeps the scenario's mode and rate.
pub fn with_controller(base: &Scenario, name: &str) -> Result<Scenario, ConfigError> {
    let paper = || -> Result<crate::config::Xian2015Config, ConfigError> {
        match &base.controller.law {
            LawConfig::Xian2015Ofb(c) => Ok(c.clone()),
            _ => match presets::load("xian2015", &[])?.controller.law {
                LawConfig::Xian2015Ofb(c) => Ok(c),
                _ => unreachable!("the xian2015 preset flies the paper's controller"),
            },
        }
    };
    let law = match name {
        "xian2015-ofb" => LawConfig::Xian2015Ofb(paper()?),
        "xian2015-ofb-nonn" => {
            let mut c = paper()?;
            c.nn_enabled = false;
            LawConfig::Xian2015Ofb(c)
        }
        "pd-fullstate" => LawConfig::PdFullstate(tuned::pd()),
        "geometric-so3" => LawConfig::GeometricSo3(tuned::geometric()),
        "rise-fullstate" => LawConfig::RiseFullstate(tuned::rise()),
        other => {
            return Err(ConfigError::Override {
                assignment: format!("--controllers {other}"),
                reason: format!("unknown controller (one of: {})", CONTROLLERS.join(", ")),
            });
        }
    };
    let mut sc = base.clone();
    sc.controller.law = law;
    sc.validate()?;
    Ok(sc)
}

/// One controller on one scenario.
pub struct Entry {
    pub scenario: String,
    pub controller: String,
    pub measures: Measures,
    pub config: Scenario,
    pub run: Simulated,
}

impl Entry {
    pub fn metrics(&self) -> &Metrics {
        &self.run.metrics
    }
}

/// The standard suite: `(name, overrides)` relative to the base scenario.
pub fn standard_suite(base: &Scenario) -> Vec<(String, Vec<String>)> {
    let p = &base.plant;
    let scale = |k: f64| {
        vec![
            format!("plant.mass_kg={}", p.mass_kg * k),
            format!(
                "plant.inertia_kg_m2=[{}, {}, {}]",
                p.inertia_kg_m2[0] * k,
                p.inertia_kg_m2[1] * k,
                p.inertia_kg_m2[2] * k
            ),
        ]
    };
    // 150° about (1, 1, 4)/√18 from q_d(0) = identity: a large error that keeps cosθcosφ ≈ 0.79.
    let (half, n) = (75f64.to_radians(), 18f64.sqrt());
    let (s, c) = half.sin_cos();
    let q150 = format!("initial.q=[{c}, {}, {}, {}]", s / n, s / n, 4.0 * s / n);
    let d = &base.disturbance;
    let dist2 = vec![
        format!(
            "disturbance.torque_nm=[{}, {}, {}]",
            sig(&d.torque_nm[0].scaled(2.0)),
            sig(&d.torque_nm[1].scaled(2.0)),
            sig(&d.torque_nm[2].scaled(2.0))
        ),
        format!("disturbance.force_z_n={}", sig(&d.force_z_n.scaled(2.0))),
    ];
    vec![
        ("paper".to_string(), vec![]),
        ("attitude-150deg".to_string(), vec![q150]),
        ("disturbance-2x".to_string(), dist2),
        ("mass-inertia+30%".to_string(), scale(1.3)),
        ("mass-inertia-30%".to_string(), scale(0.7)),
    ]
}

fn sig(s: &crate::disturbance::Signal) -> String {
    toml::Value::try_from(s)
        .map(|v| v.to_string())
        .unwrap_or_default()
}

/// Runs every controller on every scenario (all validated first), in parallel.
pub fn run(
    base_text: &str,
    base_set: &[String],
    scenarios: &[(String, Vec<String>)],
    controllers: &[String],
) -> Result<Vec<Entry>, ConfigError> {
    let mut jobs = Vec::new();
    for (sname, set) in scenarios {
        let mut all = base_set.to_vec();
        all.extend(set.iter().cloned());
        let base = Scenario::from_toml_with(base_text, &all)?;
        base.validate()?;
        for c in controllers {
            let config = with_controller(&base, c)?;
            jobs.push((sname.clone(), c.clone(), config));
        }
    }
    jobs.into_par_iter()
        .map(|(scenario, controller, config)| {
            let law = config.law()?;
            let run = simulate(&config)?;
            Ok(Entry {
                scenario,
                controller,
                measures: law.measures(),
                config,
                run,
            })
        })
        .collect()
}
