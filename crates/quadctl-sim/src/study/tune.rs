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
                let num = |t: &str| {
                    t.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad(format!("bound `{}` is not a finite number", t.trim())))
                };
                let (lo, hi) = (num(lo)?, num(hi)?);
                if lo >= hi {
                    return Err(bad(format!("bounds need lo < hi (got {lo}:{hi})")));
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
        let v: Vec<Self> = list
            .split(',')
            .filter(|s| !s.trim().is_empty())
            .map(Self::parse)
            .collect::<Result<_, _>>()?;
        if v.is_empty() {
            return Err(ConfigError::Flag {
                flag: "--params",
                value: list.to_string(),
                reason: "no parameter to tune".into(),
            });
        }
        Ok(v)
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
        for item in list.split(',').filter(|s| !s.trim().is_empty()) {
            let bad = |reason: String| ConfigError::Flag {
                flag: "--objective",
                value: item.trim().to_string(),
                reason,
            };
            let (name, v) = item
                .split_once('=')
                .ok_or_else(|| bad("expected term=weight".into()))?;
            let v: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| bad("a weight must be a finite number ≥ 0".into()))?;
            match name.trim() {
                "att" => w.att = v,
                "alt" => w.alt = v,
                "pos" => w.pos = v,
                "rms" => (w.att, w.alt, w.pos) = (v, v, v),
                "effort" => w.effort = v,
                "saturation" => w.saturation = v,
                "guard" => w.guard = v,
                other => {
                    return Err(bad(format!(
                        "unknown objective term `{other}` (one of: rms, {})",
                        TERMS.join(", ")
                    )));
                }
            }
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
            if !seen.insert(p.key.clone()) {
                return Err(bad("the parameter is listed twice".into()));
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
                None if x0 > 0.0 && x0.is_finite() => [x0 / 10.0, x0 * 10.0],
                None => {
                    return Err(bad(format!(
                        "start value {x0} is not positive: give bounds (`{}=lo:hi`)",
                        p.key
                    )));
                }
            };
            if lo >= hi {
                return Err(bad(format!("bounds need lo < hi (got {lo}:{hi})")));
            }
            if !(lo..=hi).contains(&x0) {
                return Err(bad(format!(
                    "start value {x0} is outside the bounds [{lo}, {hi}]"
                )));
            }
            Ok(ResolvedParam {
                key: p.key.clone(),
                lo,
                hi,
                log: lo > 0.0,
                x0,
                array,
                path,
            })
        })
        .collect()
}

/// The raw terms of one run of `sc` ([`TERMS`] order) and whether it counts as stopped.
pub fn run_terms(sc: &Scenario, m: &Metrics) -> ([f64; 6], bool) {
    let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
    let mg = sc.plant.mass_kg * sc.plant.gravity_m_s2;
    let tau_scale = mg * sc.plant.arm_m;
    let effort = m.tv_u_per_s_window / mg + m.tv_tau_per_s_window.iter().sum::<f64>() / tau_scale;
    let t_final = sc.sim.t_final_s;
    let raw = [
        m.ev_norm_rms_window,
        m.ez_rms_window_m,
        m.pos_err_rms_window_m.unwrap_or(0.0),
        effort,
        m.time_saturated_s / t_final,
    ];
    let stopped = m.failure.is_some() || raw.iter().any(|v| !v.is_finite());
    let guard = if stopped {
        1.0 + fin((t_final - m.t_end_s) / t_final).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (
        raw.map(fin)
            .into_iter()
            .chain([guard])
            .collect::<Vec<_>>()
            .try_into()
            .expect("six"),
        stopped,
    )
}

/// One run's outcome: raw terms, stopped, failure text, and for a completed run whose
/// objective metrics are not finite, the metrics' reasons.
type RunCost = ([f64; 6], bool, Option<String>, Option<String>);

/// The terms of a run that could not start.
fn not_started(why: String) -> RunCost {
    ([0.0, 0.0, 0.0, 0.0, 0.0, 2.0], true, Some(why), None)
}

/// The metrics the objective reads.
const READ: [&str; 7] = [
    "ev_norm_rms_window",
    "ez_rms_window_m",
    "pos_err_rms_window_m",
    "tv_u_per_s_window",
    "tv_tau_per_s_window",
    "time_saturated_s",
    "t_end_s",
];

/// The objective prepared against the start table.
struct Ctx<'a> {
    base: &'a toml::Table,
    params: &'a [ResolvedParam],
    objective: &'a Objective,
    q_d0: quadctl_core::Quat<f64>,
}

impl Ctx<'_> {
    fn overrides(&self, x: &[f64]) -> Vec<Override> {
        self.params
            .iter()
            .zip(x)
            .map(|(p, v)| p.assign(*v))
            .collect()
    }

    /// The trial table at `x`.
    fn table(&self, x: &[f64]) -> Result<toml::Table, ConfigError> {
        let mut t = self.base.clone();
        for o in self.overrides(x) {
            o.apply(&mut t)?;
        }
        Ok(t)
    }

    /// The runs of the trial at `x`: one scenario, or the campaign's draws.
    fn scenarios(&self, x: &[f64]) -> Result<Vec<Result<Scenario, ConfigError>>, ConfigError> {
        let table = self.table(x)?;
        Ok(match &self.objective.campaign {
            None => vec![Scenario::from_table_with(&table, &[])],
            Some(c) => {
                let sampler = Sampler::new(c, &table, &self.q_d0)?;
                (0..c.runs)
                    .map(|i| Scenario::from_table_with(&table, &sampler.draw(i).set))
                    .collect()
            }
        })
    }

    /// The cost at `x` (in bounds), failing only on a config error of the trial table itself.
    fn evaluate(&self, x: &[f64]) -> Result<Breakdown, ConfigError> {
        let scenarios = self.scenarios(x)?;
        let mut costs: Vec<Option<RunCost>> = vec![None; scenarios.len()];
        let mut built = Vec::new();
        for (i, sc) in scenarios.into_iter().enumerate() {
            match sc.and_then(|sc| sc.build().map(|sim| (sc, sim))) {
                Ok(r) => built.push((i, r)),
                Err(e) => costs[i] = Some(not_started(format!("run {i}: {e}"))),
            }
        }
        // Lane groups in parallel; the metrics are kept, the recorded series dropped at once.
        let lanes = Engine::Batch.lanes();
        let flown: Vec<Vec<(usize, RunCost)>> = built
            .par_chunks(lanes)
            .map(|group| {
                let runs: Vec<(&Scenario, crate::Simulation)> = group
                    .iter()
                    .map(|(_, (sc, sim))| (sc, sim.clone()))
                    .collect();
                simulate_built(&runs, Engine::Batch)
                    .into_iter()
                    .zip(group)
                    .map(|(s, (i, (sc, _)))| {
                        let m = &s.metrics;
                        let (raw, stopped) = run_terms(sc, m);
                        let nc = (stopped && m.failure.is_none()).then(|| {
                            let why: Vec<String> = READ
                                .iter()
                                .filter_map(|k| {
                                    m.not_computed.get(*k).map(|w| format!("`{k}`: {w}"))
                                })
                                .collect();
                            format!("run {i}: objective metrics not finite ({})", why.join("; "))
                        });
                        let why = stopped.then(|| match &m.failure {
                            Some(f) => format!("run {i}: stopped {f}"),
                            None => nc.clone().unwrap_or_default(),
                        });
                        (*i, (raw, stopped, why, nc))
                    })
                    .collect()
            })
            .collect();
        for (i, c) in flown.into_iter().flatten() {
            costs[i] = Some(c);
        }
        let costs: Vec<RunCost> = costs.into_iter().map(|c| c.expect("every run")).collect();
        Ok(combine(
            &costs,
            &self.objective.weights,
            self.objective.stat,
        ))
    }
}

/// The sum of weighted terms, in order (the one definition of a total).
fn weighted(raw: &[f64; 6], w: &[f64; 6]) -> (f64, Vec<Term>) {
    let terms: Vec<Term> = (0..6)
        .map(|k| Term {
            name: TERMS[k],
            raw: raw[k],
            weight: w[k],
            value: w[k] * raw[k],
        })
        .collect();
    (terms.iter().fold(0.0, |s, t| s + t.value), terms)
}

/// The statistic of the runs' costs.
fn combine(costs: &[RunCost], weights: &Weights, stat: Stat) -> Breakdown {
    let w = weights.as_array();
    let n = costs.len();
    let stopped = costs.iter().filter(|c| c.1).count();
    let failure = costs.iter().find_map(|c| c.2.clone());
    let not_computed = costs.iter().find_map(|c| c.3.clone());
    let (raw, run) = if n == 1 || stat == Stat::Mean {
        let raw: [f64; 6] =
            core::array::from_fn(|k| costs.iter().fold(0.0, |s, c| s + c.0[k]) / n as f64);
        (raw, None)
    } else {
        let totals: Vec<f64> = costs.iter().map(|c| weighted(&c.0, &w).0).collect();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| totals[a].total_cmp(&totals[b]).then(a.cmp(&b)));
        let rank = match stat {
            Stat::P95 => ((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1,
            _ => n - 1,
        };
        let i = order[rank];
        (costs[i].0, Some(i as u64))
    };
    let (total, terms) = weighted(&raw, &w);
    Breakdown {
        total,
        terms,
        runs: n,
        stopped,
        run,
        failure,
        not_computed,
    }
}

/// Prepares the start table for [`evaluate`] and [`tune`]: checks the parameters, the start
/// scenario and the campaign's keys.
fn context<'a>(
    base: &'a toml::Table,
    params: &'a [ResolvedParam],
    objective: &'a Objective,
) -> Result<Ctx<'a>, ConfigError> {
    let start = Scenario::from_table_with(base, &[])?;
    start.validate()?;
    let ctx = Ctx {
        base,
        params,
        objective,
        q_d0: start.reference.attitude.q_d0(),
    };
    Ok(ctx)
}

/// The cost at the start point `x0`, an error when it is not usable: a scenario that is not
/// valid or does not build, or a run whose objective metrics are not computed.
fn start_cost(ctx: &Ctx<'_>, x0: &[f64]) -> Result<Breakdown, ConfigError> {
    for sc in ctx.scenarios(x0)? {
        sc?.build()?;
    }
    let b = ctx.evaluate(x0)?;
    match &b.not_computed {
        Some(why) => Err(ConfigError::invalid(
            "metrics",
            "",
            format!("the objective cannot be computed at the start point: {why}"),
        )),
        None => Ok(b),
    }
}

/// The cost of the scenario table `table` as it is (no parameters), e.g. a tuned scenario read
/// back: the same bits as the tune reported for it.
pub fn evaluate(table: &toml::Table, objective: &Objective) -> Result<Breakdown, ConfigError> {
    start_cost(&context(table, &[], objective)?, &[])
}

/// What the caller sees after each iteration.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// Iterations done (0: the initial simplex).
    pub iter: u64,
    /// The iteration limit.
    pub max_iters: u64,
    /// Distinct points evaluated so far.
    pub evaluations: u64,
    /// Best cost so far.
    pub best: f64,
}

/// One row of the convergence history (after each iteration).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IterRow {
    /// The iteration (0: the initial simplex).
    pub iter: u64,
    /// Distinct points evaluated so far.
    pub evaluations: u64,
    /// Best cost so far.
    pub best: f64,
    /// The best point so far.
    pub x: Vec<f64>,
}

/// Why the search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The simplex's costs agree to `tol_rel`.
    Converged,
    /// `max_iters` iterations were done.
    MaxIters,
    /// The caller asked to stop (the best point so far is the result).
    Interrupted,
}

/// The result of [`tune`].
#[derive(Clone, Debug)]
pub struct TuneResult {
    /// The parameters with their bounds and start values.
    pub params: Vec<ResolvedParam>,
    /// The start point.
    pub x0: Vec<f64>,
    /// The best point found.
    pub x_best: Vec<f64>,
    /// The cost at the start.
    pub start: Breakdown,
    /// The cost at the best point.
    pub best: Breakdown,
    /// The convergence history, one row per iteration.
    pub history: Vec<IterRow>,
    /// Distinct points evaluated (each a scenario or a campaign of draws).
    pub evaluations: u64,
    /// Runs simulated.
    pub runs: u64,
    /// Iterations done.
    pub iterations: u64,
    /// Why it ended.
    pub stop: StopReason,
    /// The tuned scenario (the start with the best parameters).
    pub tuned: Scenario,
}

/// The cost function argmin sees: normalised coordinates → cost (+ the box penalty), with a
/// cache of the points evaluated (bounds clamp distinct vertices onto one point).
struct Cost<'a> {
    ctx: &'a Ctx<'a>,
    penalty_scale: f64,
    log: RefCell<Log>,
}

#[derive(Default)]
struct Log {
    cache: HashMap<Vec<u64>, f64>,
    best: Option<(f64, Vec<f64>, Breakdown)>,
    evaluations: u64,
    runs: u64,
    error: Option<ConfigError>,
}

impl Cost<'_> {
    fn point(&self, s: &[f64]) -> Vec<f64> {
        self.ctx
            .params
            .iter()
            .zip(s)
            .map(|(p, v)| p.value_at(*v))
            .collect()
    }

    fn excess(s: &[f64]) -> f64 {
        s.iter().map(|v| (v - v.clamp(0.0, 1.0)).powi(2)).sum()
    }

    fn record(&self, x: Vec<f64>, b: Result<Breakdown, ConfigError>) -> f64 {
        let mut log = self.log.borrow_mut();
        let key: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
        let total = match b {
            Ok(b) => {
                log.evaluations += 1;
                log.runs += b.runs as u64;
                let t = b.total;
                if log.best.as_ref().is_none_or(|(bt, _, _)| t < *bt) {
                    log.best = Some((t, x, b));
                }
                t
            }
            Err(e) => {
                log.error.get_or_insert(e);
                f64::INFINITY
            }
        };
        log.cache.insert(key, total);
        total
    }

    fn cached(&self, x: &[f64]) -> Option<f64> {
        let key: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
        self.log.borrow().cache.get(&key).copied()
    }
}

impl CostFunction for Cost<'_> {
    type Param = DVector<f64>;
    type Output = f64;

    fn cost(&self, s: &DVector<f64>) -> Result<f64, ArgminError> {
        let s = s.as_slice();
        let x = self.point(s);
        let j = match self.cached(&x) {
            Some(j) => j,
            None => {
                let b = self.ctx.evaluate(&x);
                self.record(x, b)
            }
        };
        Ok(j + self.penalty_scale * Self::excess(s))
    }
}

/// Tunes the parameters of `spec` on the scenario table `base` (a resolved scenario). The start
/// point is evaluated first (an error there — a bad key, an invalid start scenario, a steady
/// window the run does not reach — is returned before any search); then Nelder–Mead runs
/// until convergence, `max_iters`, or `stop`. `progress` is called after each iteration. The
/// same inputs give the same result, bit for bit (whatever the thread count).
pub fn tune(
    base: &toml::Table,
    spec: &TuneSpec,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(&Progress),
) -> Result<TuneResult, ConfigError> {
    if spec.max_iters == 0 {
        return Err(ConfigError::invalid("--max-iters", 0, "must be at least 1"));
    }
    let params = resolve(base, &spec.params)?;
    let ctx = context(base, &params, &spec.objective)?;
    let x0: Vec<f64> = params.iter().map(|p| p.x0).collect();
    // The start: its table and scenarios must be valid (errors here are the user's).
    let start = start_cost(&ctx, &x0)?;
    let cost = Cost {
        ctx: &ctx,
        penalty_scale: start.total.abs().max(1e-12),
        log: RefCell::new(Log::default()),
    };
    cost.record(x0.clone(), Ok(start.clone()));

    // The initial simplex, evaluated in parallel (then read from the cache).
    let s0: Vec<f64> = params.iter().zip(&x0).map(|(p, x)| p.unit_of(*x)).collect();
    let step = 0.1;
    let mut simplex = vec![DVector::from_vec(s0.clone())];
    for k in 0..params.len() {
        let mut v = s0.clone();
        v[k] += if v[k] + step <= 1.0 { step } else { -step };
        simplex.push(DVector::from_vec(v));
    }
    let fresh: Vec<Vec<f64>> = simplex
        .iter()
        .map(|s| cost.point(s.as_slice()))
        .filter(|x| cost.cached(x).is_none())
        .collect();
    let evaluated: Vec<_> = fresh.par_iter().map(|x| ctx.evaluate(x)).collect();
    for (x, b) in fresh.into_iter().zip(evaluated) {
        cost.record(x, b);
    }

    let best_of = |cost: &Cost<'_>| -> (f64, Vec<f64>, u64) {
        let log = cost.log.borrow();
        let (t, x, _) = log.best.as_ref().expect("the start is recorded");
        (*t, x.clone(), log.evaluations)
    };
    let argmin_err = |e: ArgminError| ConfigError::Parse(format!("optimiser: {e}"));
    let mut solver: NelderMead<DVector<f64>, f64> = NelderMead::new(simplex)
        .with_sd_tolerance(spec.tol_rel.max(0.0) * start.total.abs())
        .map_err(argmin_err)?;
    let mut problem = Problem::new(cost);
    let state: IterState<DVector<f64>, (), (), (), (), f64> = IterState::new();
    let (mut state, _) = solver.init(&mut problem, state).map_err(argmin_err)?;
    let mut history = Vec::new();
    let mut push = |iter: u64, cost: &Cost<'_>, history: &mut Vec<IterRow>| {
        let (best, x, evaluations) = best_of(cost);
        progress(&Progress {
            iter,
            max_iters: spec.max_iters,
            evaluations,
            best,
        });
        history.push(IterRow {
            iter,
            evaluations,
            best,
            x,
        });
    };
    push(0, problem.problem.as_ref().expect("the cost"), &mut history);
    let mut reason = StopReason::MaxIters;
    let mut iterations = 0;
    for iter in 1..=spec.max_iters {
        if stop.load(Ordering::Relaxed) {
            reason = StopReason::Interrupted;
            break;
        }
        if Solver::<Cost<'_>, _>::terminate(&mut solver, &state).terminated() {
            reason = StopReason::Converged;
            break;
        }
        let (next, _) = solver.next_iter(&mut problem, state).map_err(argmin_err)?;
        state = next;
        iterations = iter;
        push(
            iter,
            problem.problem.as_ref().expect("the cost"),
            &mut history,
        );
    }
    let cost = problem.take_problem().expect("the cost");
    let log = cost.log.into_inner();
    if let Some(e) = log.error {
        return Err(e);
    }
    let (_, x_best, best) = log.best.expect("the start is recorded");
    let tuned = Scenario::from_table_with(base, &ctx.overrides(&x_best))?;
    Ok(TuneResult {
        params: params.clone(),
        x0,
        x_best,
        start,
        best,
        history,
        evaluations: log.evaluations,
        runs: log.runs,
        iterations,
        stop: reason,
        tuned,
    })
}
