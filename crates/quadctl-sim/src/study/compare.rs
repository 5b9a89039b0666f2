//! Fair comparison: the same scenario (plant, disturbances, sensors, actuators, reference,
//! integration) flown by several controllers, and a standard suite of scenarios.

use rayon::prelude::*;

use crate::analysis::{Metrics, Simulated, simulate_one};
use crate::config::{Ablate, LAWS, LawSpec, PlantConfig, Scenario};
use crate::error::ConfigError;
use crate::law::Measures;

/// The controllers `quadctl compare` knows, in table order: every law of [`LAWS`], each followed
/// by its ablations (`xian2015-ofb-nonn`).
pub fn controllers() -> Vec<String> {
    LAWS.iter()
        .flat_map(|s| {
            std::iter::once(s.kind.to_string()).chain(
                s.ablations
                    .iter()
                    .map(|(suffix, _)| format!("{}{suffix}", s.kind)),
            )
        })
        .collect()
}

/// The controllers a comparison on `base` flies by default: every controller of
/// [`controllers`] that can fly its reference (the full-pose laws need a position trajectory;
/// on one, the attitude laws fly inside the output-feedback position loop).
pub fn default_controllers(base: &Scenario) -> Vec<String> {
    let pose = base.reference.trajectory.is_some();
    controllers()
        .into_iter()
        .filter(|c| contender(c).is_some_and(|(s, _)| pose || !s.needs_trajectory))
        .collect()
}

/// Refuses a `--set` of a gain of the scenario's law (`controller.K`, but the keys every law
/// shares: `mode`, `rate_hz`, `position`, `kind`) when none of `controllers` flies the scenario's
/// gains: each flies its documented gains ([`with_controller`]), so the value would change
/// nothing.
pub fn check_set_reaches(
    base: &Scenario,
    set: &[String],
    controllers: &[String],
) -> Result<(), ConfigError> {
    let kind = base.controller.law.kind();
    let keeps =
        |c: &String| contender(c).is_some_and(|(s, _)| s.keeps_scenario_gains && s.kind == kind);
    if controllers.iter().any(keeps) {
        return Ok(());
    }
    for a in set {
        let key = crate::keypath::Override::key_of(a);
        let Some(rest) = key.strip_prefix("controller.") else {
            continue;
        };
        let first = rest.split(['.', '[']).next().unwrap_or("");
        if !matches!(first, "mode" | "rate_hz" | "position" | "kind") {
            return Err(ConfigError::Flag {
                flag: "--set",
                value: crate::text::quoted_at(a, 300),
                reason: format!(
                    "`{key}` sets a gain of the scenario's law `{kind}`, which none of the compared controllers ({}) flies: each flies its documented gains, so it would change nothing; compare `{kind}` too, or fly one controller with `quadctl run`",
                    controllers.join(", ")
                ),
            });
        }
    }
    Ok(())
}

/// The law and ablation of a controller name.
fn contender(name: &str) -> Option<(&'static LawSpec, Option<Ablate>)> {
    LAWS.iter().find_map(|s| {
        if name == s.kind {
            return Some((s, None));
        }
        let suffix = name.strip_prefix(s.kind)?;
        let (_, edit) = s.ablations.iter().find(|(x, _)| *x == suffix)?;
        Some((s, Some(*edit)))
    })
}

/// The scenario flown by controller `name`. The paper's controller keeps the scenario's own gains
/// when the scenario already flies it, else those of the `xian2015` preset; baselines get their
/// documented tuning ([`crate::config::tuned`]); every controller keeps the scenario's mode and
/// rate.
pub fn with_controller(base: &Scenario, name: &str) -> Result<Scenario, ConfigError> {
    let sc = unvalidated_with_controller(base, name, &base.plant)?;
    sc.validate()?;
    Ok(sc)
}

/// [`with_controller`] without its validation (for a caller that builds the scenario, which
/// validates it), the contender's default gains placed on `nominal`.
fn unvalidated_with_controller(
    base: &Scenario,
    name: &str,
    nominal: &PlantConfig,
) -> Result<Scenario, ConfigError> {
    let (spec, edit) = contender(name).ok_or_else(|| ConfigError::Flag {
        flag: "--controllers",
        value: name.to_string(),
        reason: format!("unknown controller (one of: {})", controllers().join(", ")),
    })?;
    let mut law = if spec.keeps_scenario_gains && base.controller.law.kind() == spec.kind {
        base.controller.law.clone()
    } else {
        (spec.defaults)(nominal)
    };
    if let Some(edit) = edit {
        edit(&mut law);
    }
    let mut sc = base.clone();
    sc.controller.law = law;
    if spec.needs_trajectory {
        // The position loop's gains are an attitude law's; a full-pose law has its own.
        sc.controller.position = None;
    }
    Ok(sc)
}

/// One controller on one scenario.
pub struct Entry {
    /// The case's name (`paper`, `disturbance-2x`, ...).
    pub scenario: String,
    /// The controller's name ([`controllers`]: a law's `kind`, or with an ablation suffix).
    pub controller: String,
    /// What the controller measures.
    pub measures: Measures,
    /// The scenario flown (the case with this controller's law).
    pub config: Scenario,
    /// The run's series, metrics and outcome.
    pub run: Simulated,
}

impl Entry {
    /// The run's metrics.
    pub fn metrics(&self) -> &Metrics {
        &self.run.metrics
    }
}

/// A change of the base scenario that makes one case of a suite.
#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    /// `initial.q`.
    InitialQ([f64; 4]),
    /// Every disturbance signal scaled.
    ScaleDisturbance(f64),
    /// `plant.mass_kg` and `plant.inertia_kg_m2` scaled.
    ScaleMassInertia(f64),
}

impl Edit {
    /// Applies the edit to `sc`.
    pub fn apply(&self, sc: &mut Scenario) {
        match *self {
            Edit::InitialQ(q) => sc.initial.q = q,
            Edit::ScaleDisturbance(k) => {
                let d = &mut sc.disturbance;
                d.torque_nm = d.torque_nm.map(|s| s.scaled(k));
                d.force_z_n = d.force_z_n.scaled(k);
            }
            Edit::ScaleMassInertia(k) => {
                sc.plant.mass_kg *= k;
                sc.plant.inertia_kg_m2 = sc.plant.inertia_kg_m2.map(|j| j * k);
            }
        }
    }
}

/// The standard suite: `(name, edits)` of the base scenario.
pub fn standard_suite() -> Vec<(String, Vec<Edit>)> {
    // 150° about (1, 1, 4)/√18 from q_d(0) = identity: a large error that keeps cosθcosφ ≈ 0.79.
    let (half, n) = (75f64.to_radians(), 18f64.sqrt());
    let (s, c) = half.sin_cos();
    let q150 = Edit::InitialQ([c, s / n, s / n, 4.0 * s / n]);
    vec![
        ("paper".to_string(), vec![]),
        ("attitude-150deg".to_string(), vec![q150]),
        (
            "disturbance-2x".to_string(),
            vec![Edit::ScaleDisturbance(2.0)],
        ),
        (
            "mass-inertia+30%".to_string(),
            vec![Edit::ScaleMassInertia(1.3)],
        ),
        (
            "mass-inertia-30%".to_string(),
            vec![Edit::ScaleMassInertia(0.7)],
        ),
    ]
}

/// The trajectory suite (`quadctl compare --suite trajectories`): every trajectory preset
/// ([`crate::presets::TRAJECTORIES`]) with the overrides `set`, as `(name, scenario)`.
pub fn trajectory_suite(set: &[String]) -> Result<Vec<(String, Scenario)>, ConfigError> {
    crate::presets::TRAJECTORIES
        .iter()
        .map(|n| {
            let sc = crate::presets::load(n, set).map_err(|e| {
                ConfigError::invalid("--suite", "trajectories", format!("preset `{n}`: {e}"))
            })?;
            Ok((n.to_string(), sc))
        })
        .collect()
}

/// Runs every controller on every case of the base scenario (all built, and so validated once
/// each, first), in parallel.
pub fn run(
    base: &Scenario,
    scenarios: &[(String, Vec<Edit>)],
    controllers: &[String],
) -> Result<Vec<Entry>, ConfigError> {
    let cases: Vec<(String, Scenario)> = scenarios
        .iter()
        .map(|(name, edits)| {
            let mut case = base.clone();
            for e in edits {
                e.apply(&mut case);
            }
            (name.clone(), case)
        })
        .collect();
    run_cases_nominal(&cases, Some(&base.plant), controllers)
}

/// Runs every controller on every `(name, scenario)` case (all built, and so validated once
/// each, first), in parallel.
pub fn run_cases(
    cases: &[(String, Scenario)],
    controllers: &[String],
) -> Result<Vec<Entry>, ConfigError> {
    run_cases_nominal(cases, None, controllers)
}

/// [`run_cases`] with the contenders' default gains placed on the `nominal` plant (the base's,
/// before a suite's edits: on `mass-inertia±30%` every law then flies a plant it was not placed
/// on); `None`: on each case's own plant.
pub fn run_cases_nominal(
    cases: &[(String, Scenario)],
    nominal: Option<&PlantConfig>,
    controllers: &[String],
) -> Result<Vec<Entry>, ConfigError> {
    let mut jobs = Vec::new();
    for (sname, case) in cases {
        for c in controllers {
            let config = unvalidated_with_controller(case, c, nominal.unwrap_or(&case.plant))?;
            let sim = config.build()?;
            jobs.push((sname.clone(), c.clone(), config, sim));
        }
    }
    // Every entry keeps its series until the tables and figures are written.
    crate::record::check_held(jobs.iter().map(|j| (&j.2, &j.3)), jobs.len())?;
    Ok(jobs
        .into_par_iter()
        .map(|(scenario, controller, config, sim)| {
            let run = simulate_one(&config, &sim);
            Entry {
                scenario,
                controller,
                measures: config.controller.law.spec().measures,
                config,
                run,
            }
        })
        .collect())
}
