//! Gain tuning (`quadctl tune`): minimise a cost over one scenario, or over a small seeded
//! campaign of it, by Nelder–Mead (argmin).
//!
//! # Parameters
//!
//! A tuned parameter is a scenario key holding a number (`controller.k2`, `controller.k1[0]`)
//! or an array of numbers (`controller.k1`). A whole array is tuned as **one** multiplier of all
//! its elements (start 1; its elements keep their ratios); tune its elements by index to move
//! them apart. Bounds are `key=lo:hi`; without them a positive start value `x0` gets
//! `[x0/10, 10·x0]` (an array multiplier `[0.1, 10]`), and a start value ≤ 0 is an error. Every
//! trial scenario is the start scenario's table with the parameters set as typed overrides
//! ([`Override`]), so a bad key is the same key-path error as `--set`, reported before any run.
//!
//! # Search space
//!
//! The optimiser works on normalised coordinates `s ∈ [0, 1]` per parameter: `s = 0` is `lo`,
//! `s = 1` is `hi`, linear in `ln x` when `lo > 0` (gains span decades: a step is a ratio) and
//! linear in `x` otherwise. Bounds are enforced by clamping `s` to `[0, 1]` before the scenario
//! is made, plus a quadratic penalty on the distance outside (`J_start · Σ excess²`) so that the
//! simplex comes back inside instead of drifting on the plateau; the penalty is never part of a
//! reported cost, and the best point found is always the clamped (feasible) one. The initial
//! simplex is the start point and, per axis, the start moved by +0.1 (10 % of the range, in
//! log space when logarithmic) — by −0.1 when that would leave the box. It is deterministic,
//! and so is Nelder–Mead: no random numbers are drawn by the optimiser.
//!
//! # Why Nelder–Mead
//!
//! The cost of a sliding-mode law is not smooth (`sgn` switching, guard stops that jump the cost
//! by a fixed penalty), so gradients are unusable; Nelder–Mead needs no derivatives, costs one to
//! two evaluations per iteration (a particle swarm needs tens per iteration for a handful of
//! parameters), and is deterministic given its initial simplex. The initial simplex's `n + 1`
//! points are evaluated in parallel; each later evaluation runs its campaign draws in parallel
//! (lock-step lanes, rayon over lane groups). The solver is driven iteration by iteration
//! ([`Solver::init`], [`Solver::next_iter`], [`Solver::terminate`]), so the caller sees the
//! progress and can stop between iterations (the best point so far is returned). It stops after
//! `max_iters` iterations, or when the standard deviation of the simplex's costs falls below
//! `tol_rel · J_start`.
//!
//! # Objective
//!
//! Each run gives six raw terms (all ≥ 0 and finite), weighted and summed in this order:
//!
//! | term | raw value |
//! |---|---|
//! | `att` | `ev_norm_rms_window` (RMS ‖e_v‖ over the steady window; ‖e_v‖ ≈ sin(angle/2), 0.01 ≈ 1.15°) |
//! | `alt` | `ez_rms_window_m` (RMS altitude error over the window, m) |
//! | `pos` | `pos_err_rms_window_m` (RMS position error, m; 0 without a position trajectory) |
//! | `effort` | total variation per second of the controls over the window, normalised: `tv_u/(m g) + Σ_i tv_τi/(m g l)` (1/s; `m` the run's mass, `g` its gravity, `l` its arm: hover thrust and the torque of the hover thrust at the arm) |
//! | `saturation` | `time_saturated_s / sim.t_final_s` (fraction of the horizon the actuators were saturated) |
//! | `guard` | 0 for a completed run; `1 + (t_final − t_end)/t_final` for a run a guard stopped (the earlier, the worse) or whose metrics are not finite; 2 for a draw whose scenario is invalid or whose initial state is rejected |
//!
//! For a stopped run the tracking and effort terms are taken where finite (else 0): the guard
//! term dominates. Default weights ([`Weights::default`]): `att = alt = pos = 1`,
//! `effort = 1e-4`, `saturation = 1`, `guard = 100`; `rms = w` sets `att`, `alt` and `pos`.
//!
//! Over several runs (a campaign) the cost is a statistic ([`Stat`]): `mean` (each term's mean;
//! the total is their sum), `p95` (the run at the 95th percentile of the total, nearest rank,
//! ties by index: its terms) or `max` (the worst run). In every case `total` is the sum of the
//! weighted terms in the order above, so a breakdown adds up exactly.
//!
//! # Robust tuning
//!
//! [`Objective::campaign`] draws the runs from a [`CampaignConfig`] (its `params` and
//! `[attitude]`, its `seed` and `runs`; its `base` and `set` are not used: the tuned scenario is
//! the base). The draws are the same for every trial (common random numbers: run `i` always
//! draws from stream `i` of the seed), so the cost is a deterministic function of the gains.
//! [`draws_campaign`] makes the usual one: mass and inertia each scaled by `U[1 − s, 1 + s]`.

use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};

use argmin::core::{CostFunction, Error as ArgminError, IterState, Problem, Solver, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::DVector;
use rayon::prelude::*;
use serde::Serialize;

use crate::analysis::{Engine, Metrics, simulate_built};
use crate::campaign::{CampaignConfig, Dist, ParamSpec as DrawSpec, Sampler};
use crate::config::Scenario;
use crate::error::ConfigError;
use crate::keypath::{KeyPath, Override};
use crate::reference::AttitudeReference;
use crate::text::num;

mod cost;
mod solve;

pub use cost::*;
pub use solve::*;

/// The names of the objective's terms, in summation order.
pub const TERMS: [&str; 6] = ["att", "alt", "pos", "effort", "saturation", "guard"];

/// A parameter as asked for: a key and optional bounds (`key` or `key=lo:hi`).
#[derive(Clone, Debug, PartialEq)]
pub struct TunedParam {
    /// The scenario key (`controller.k2`, `controller.k1[0]`, `controller.k1`).
    pub key: String,
    /// `[lo, hi]`, or `None` for the default `[x0/10, 10·x0]`.
    pub bounds: Option<[f64; 2]>,
}

impl TunedParam {
    /// Parses `key` or `key=lo:hi`.
    pub fn parse(spec: &str) -> Result<Self, ConfigError> {
        let bad = |reason: String| ConfigError::Flag {
            flag: "--params",
            value: spec.trim().to_string(),
            reason,
        };
        let (key, bounds) = match spec.split_once('=') {
            None => (spec.trim(), None),
            Some((k, b)) => {
                let (lo, hi) = b
                    .split_once(':')
                    .ok_or_else(|| bad("expected bounds lo:hi after `=`".into()))?;
                let bound = |t: &str| {
                    t.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad(format!("bound `{}` is not a finite number", t.trim())))
                };
                let (lo, hi) = (bound(lo)?, bound(hi)?);
                if lo >= hi {
                    return Err(bad(format!(
                        "bounds need lo < hi (got {}:{})",
                        num(lo),
                        num(hi)
                    )));
                }
                (k.trim(), Some([lo, hi]))
            }
        };
        KeyPath::parse(key).map_err(bad)?;
        Ok(Self {
            key: key.to_string(),
            bounds,
        })
    }

    /// Parses a comma-separated list (`controller.k2=1:60,controller.k1z_n`).
    pub fn parse_list(list: &str) -> Result<Vec<Self>, ConfigError> {
        let flag = |reason: &str| ConfigError::Flag {
            flag: "--params",
            value: list.to_string(),
            reason: reason.into(),
        };
        if list.trim().is_empty() {
            return Err(flag("no parameter to tune"));
        }
        if list.split(',').any(|s| s.trim().is_empty()) {
            return Err(flag(
                "an empty parameter (a comma too many?): give key[=lo:hi],…",
            ));
        }
        list.split(',').map(Self::parse).collect()
    }
}

/// The weights of the objective's terms ([`TERMS`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Weights {
    /// RMS ‖e_v‖ over the steady window.
    pub att: f64,
    /// RMS altitude error (m).
    pub alt: f64,
    /// RMS position error (m).
    pub pos: f64,
    /// Normalised total variation of the controls (1/s).
    pub effort: f64,
    /// Fraction of the horizon saturated.
    pub saturation: f64,
    /// A guard stop (1 + the fraction of the horizon not flown).
    pub guard: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            att: 1.0,
            alt: 1.0,
            pos: 1.0,
            effort: 1e-4,
            saturation: 1.0,
            guard: 100.0,
        }
    }
}

impl Weights {
    /// The weights in [`TERMS`] order.
    pub fn as_array(&self) -> [f64; 6] {
        [
            self.att,
            self.alt,
            self.pos,
            self.effort,
            self.saturation,
            self.guard,
        ]
    }

    /// The defaults with `name=w,…` applied (`att`, `alt`, `pos`, `rms` = all three, `effort`,
    /// `saturation`, `guard`; weights finite and ≥ 0).
    pub fn parse(list: &str) -> Result<Self, ConfigError> {
        let mut w = Self::default();
        if list.trim().is_empty() {
            return Ok(w);
        }
        let mut named: Vec<&str> = Vec::new();
        for item in list.split(',') {
            let bad = |reason: String| ConfigError::Flag {
                flag: "--objective",
                value: item.trim().to_string(),
                reason,
            };
            if item.trim().is_empty() {
                return Err(ConfigError::Flag {
                    flag: "--objective",
                    value: list.to_string(),
                    reason: "an empty term (a comma too many?): give term=weight,…".into(),
                });
            }
            let (name, v) = item
                .split_once('=')
                .ok_or_else(|| bad("expected term=weight".into()))?;
            let name = name.trim();
            let slot: &mut f64 = match name {
                "att" => &mut w.att,
                "alt" => &mut w.alt,
                "pos" => &mut w.pos,
                // Set below with att and alt.
                "rms" => &mut w.pos,
                "effort" => &mut w.effort,
                "saturation" => &mut w.saturation,
                "guard" => &mut w.guard,
                other => {
                    return Err(bad(format!(
                        "unknown objective term `{other}` (one of: rms, {})",
                        TERMS.join(", ")
                    )));
                }
            };
            let v: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| bad("a weight must be a finite number ≥ 0".into()))?;
            *slot = v;
            if name == "rms" {
                (w.att, w.alt) = (v, v);
            }
            // `rms` weights att, alt and pos: each of those named at most once, either way.
            let covers: &[&str] = if name == "rms" {
                &["att", "alt", "pos"]
            } else {
                &[name]
            };
            if let Some(twice) = covers.iter().find(|t| named.contains(t)) {
                let why = if name == "rms" || named.contains(&"rms") {
                    " (`rms` weights att, alt and pos)"
                } else {
                    ""
                };
                return Err(bad(format!(
                    "the term `{twice}` is weighted twice{why}: give each once"
                )));
            }
            named.extend(covers);
            if name == "rms" {
                named.push("rms");
            }
        }
        if w.as_array().iter().all(|&v| v == 0.0) {
            return Err(ConfigError::Flag {
                flag: "--objective",
                value: list.trim().to_string(),
                reason: "every weight is 0: the objective would be 0 at every point, and the search could not move".into(),
            });
        }
        Ok(w)
    }
}

/// The statistic of the per-run costs over a campaign's runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Stat {
    /// The mean of each term (the total is their sum).
    #[default]
    Mean,
    /// The run at the 95th percentile of the total (nearest rank).
    P95,
    /// The worst run.
    Max,
}

impl Stat {
    /// `mean`, `p95` or `max`.
    pub fn name(&self) -> &'static str {
        match self {
            Stat::Mean => "mean",
            Stat::P95 => "p95",
            Stat::Max => "max",
        }
    }
}

/// What a trial point costs.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    /// The weights of the terms.
    pub weights: Weights,
    /// The statistic over the campaign's runs (irrelevant for one run).
    pub stat: Stat,
    /// The campaign whose draws each trial flies (`None`: the scenario alone).
    pub campaign: Option<CampaignConfig>,
}

/// A campaign of `runs` draws scaling `plant.mass_kg` and `plant.inertia_kg_m2` (one factor for
/// the three elements) each by `U[1 − spread, 1 + spread]`, seeded by `seed`.
pub fn draws_campaign(runs: u64, spread: f64, seed: u64) -> Result<CampaignConfig, ConfigError> {
    if runs == 0 {
        return Err(ConfigError::invalid(
            "--draws",
            runs,
            "must be at least 1 (leave it out to tune on the scenario alone)",
        ));
    }
    if !(spread > 0.0 && spread < 1.0) {
        return Err(ConfigError::invalid(
            "--spread",
            spread,
            "must lie in (0, 1)",
        ));
    }
    let rel = |key: &str| DrawSpec {
        key: key.into(),
        dist: Dist::Uniform {
            low: 1.0 - spread,
            high: 1.0 + spread,
        },
        relative: true,
        per_element: false,
    };
    let c = CampaignConfig {
        name: "tune-draws".into(),
        description: format!("mass and inertia ×U[{}, {}]", 1.0 - spread, 1.0 + spread),
        seed,
        runs,
        base: String::new(),
        set: Vec::new(),
        vehicle: None,
        params: vec![rel("plant.mass_kg"), rel("plant.inertia_kg_m2")],
        attitude: None,
        outcome: Default::default(),
    };
    c.validate()?;
    Ok(c)
}

/// What to tune and how.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneSpec {
    /// The parameters, in the order of the search vector.
    pub params: Vec<TunedParam>,
    /// The cost.
    pub objective: Objective,
    /// Nelder–Mead iterations at most (after the initial simplex).
    pub max_iters: u64,
    /// Stop when the standard deviation of the simplex's costs is below `tol_rel · J_start`.
    pub tol_rel: f64,
}

/// One weighted term of a cost.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Term {
    /// Its name ([`TERMS`]).
    pub name: &'static str,
    /// The raw value (the statistic of the runs' raw values).
    pub raw: f64,
    /// Its weight.
    pub weight: f64,
    /// `weight · raw`.
    pub value: f64,
}

/// The cost of one trial point, term by term.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Breakdown {
    /// The cost: the sum of the terms' values, in [`TERMS`] order.
    pub total: f64,
    /// The terms.
    pub terms: Vec<Term>,
    /// Runs flown.
    pub runs: usize,
    /// Runs a guard stopped (or that could not start, or whose metrics were not finite).
    pub stopped: usize,
    /// For `p95` and `max` over several runs: the run whose terms these are.
    pub run: Option<u64>,
    /// The first stopped run's failure, as text.
    pub failure: Option<String>,
    /// The first completed run whose objective metrics are not finite, and why (e.g. a steady
    /// window past the horizon); such a run is counted as stopped.
    pub not_computed: Option<String>,
}

impl Breakdown {
    /// The value of term `name` (0 if it is not a term).
    pub fn value(&self, name: &str) -> f64 {
        self.terms
            .iter()
            .find(|t| t.name == name)
            .map_or(0.0, |t| t.value)
    }
}

/// A parameter resolved against the start scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResolvedParam {
    /// The key.
    pub key: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Searched in `ln x` (`lo > 0`).
    pub log: bool,
    /// The value in the start scenario (1 for an array multiplier).
    pub x0: f64,
    /// For a whole array: its start elements, which the value multiplies.
    pub array: Option<Vec<f64>>,
    #[serde(skip)]
    path: KeyPath,
}

impl ResolvedParam {
    /// The override that sets the parameter to `x`.
    pub fn assign(&self, x: f64) -> Override {
        let v = match &self.array {
            Some(a) => toml::Value::Array(a.iter().map(|e| toml::Value::Float(e * x)).collect()),
            None => toml::Value::Float(x),
        };
        Override::new(self.path.clone(), v)
    }

    fn unit_of(&self, x: f64) -> f64 {
        if self.log {
            (x.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (x - self.lo) / (self.hi - self.lo)
        }
    }

    fn value_at(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, 1.0);
        let x = if self.log {
            (self.lo.ln() + s * (self.hi.ln() - self.lo.ln())).exp()
        } else {
            self.lo + s * (self.hi - self.lo)
        };
        x.clamp(self.lo, self.hi)
    }
}

fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// Resolves the parameters against the start table: keys exist and hold numbers, bounds.
pub fn resolve(
    base: &toml::Table,
    params: &[TunedParam],
) -> Result<Vec<ResolvedParam>, ConfigError> {
    let mut seen = std::collections::BTreeSet::new();
    params
        .iter()
        .map(|p| {
            let bad = |reason: String| ConfigError::Flag {
                flag: "--params",
                value: p.key.clone(),
                reason,
            };
            // A key and an element of it (`controller.k1` with `controller.k1[0]`): the later
            // assignment replaces the earlier, so one of them would be searched for nothing.
            if let Some(o) = seen
                .iter()
                .find(|o: &&String| **o != p.key && KeyPath::overlap(o, &p.key))
            {
                return Err(bad(format!(
                    "`{}` and `{o}` overlap (one is part of the other): the later would overwrite the earlier, which would be tuned for nothing; list one of them",
                    p.key
                )));
            }
            if !seen.insert(p.key.clone()) {
                return Err(bad("the parameter is listed twice".into()));
            }
            // The run's own settings are not gains: a shorter horizon or a coarser record
            // "improves" every cost.
            if let Some(t) = ["sim.", "metrics."].iter().find(|t| p.key.starts_with(**t)) {
                return Err(bad(format!(
                    "`{}` is a setting of the run ({t}…), not a gain: the cost would be compared over different runs; tune controller, plant or actuator keys",
                    p.key
                )));
            }
            let path = KeyPath::parse(&p.key).map_err(bad)?;
            let cur = path.get(base).map_err(bad)?;
            let (x0, array) = match cur {
                toml::Value::Array(a) => {
                    let els: Option<Vec<f64>> = a.iter().map(number).collect();
                    let els = els.filter(|e| !e.is_empty()).ok_or_else(|| {
                        bad(format!("`{}` is not an array of numbers: {cur}", p.key))
                    })?;
                    (1.0, Some(els))
                }
                v => (
                    number(v).ok_or_else(|| {
                        bad(format!("`{}` is not a number: {} = {v}", p.key, p.key))
                    })?,
                    None,
                ),
            };
            let [lo, hi] = match p.bounds {
                Some(b) => b,
                None if x0 > 0.0 && (x0 * 10.0).is_finite() && (x0 / 10.0).is_normal() => {
                    [x0 / 10.0, x0 * 10.0]
                }
                None if x0 > 0.0 => {
                    return Err(bad(format!(
                        "start value {} has no finite, normal default bounds [x0/10, 10·x0]: give bounds (`{}=lo:hi`)",
                        num(x0),
                        p.key
                    )));
                }
                None => {
                    return Err(bad(format!(
                        "start value {} is not positive: give bounds (`{}=lo:hi`)",
                        num(x0),
                        p.key
                    )));
                }
            };
            if lo >= hi {
                return Err(bad(format!(
                    "bounds need lo < hi (got {}:{})",
                    num(lo),
                    num(hi)
                )));
            }
            if !(lo..=hi).contains(&x0) {
                return Err(bad(format!(
                    "start value {} is outside the bounds [{}, {}]",
                    num(x0),
                    num(lo),
                    num(hi)
                )));
            }
            let r = ResolvedParam {
                key: p.key.clone(),
                lo,
                hi,
                log: lo > 0.0,
                x0,
                array,
                path,
            };
            // A whole-number key (`seed`, `sensors.latency_ticks`) refuses the real values the
            // search tries; an integer written for a real gain (`k2 = 7`) takes them.
            if matches!(cur, toml::Value::Integer(_)) {
                let mut t = base.clone();
                r.assign(x0).apply(&mut t)?;
                if Scenario::from_table_with(&t, &[]).is_err() {
                    return Err(bad(format!(
                        "`{}` takes whole numbers and tune searches real values: sweep it instead (`quadctl sweep SCENARIO --param {}=V1,V2,…`)",
                        p.key, p.key
                    )));
                }
            }
            Ok(r)
        })
        .collect()
}
