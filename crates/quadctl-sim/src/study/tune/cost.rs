//! The cost of a trial: each run's six raw terms, weighted and combined over the runs by the
//! objective's statistic, with the breakdown that adds up to the total.

use super::*;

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
pub(super) type RunCost = ([f64; 6], bool, Option<String>, Option<String>);

/// The terms of a run that could not start.
pub(super) fn not_started(why: String) -> RunCost {
    ([0.0, 0.0, 0.0, 0.0, 0.0, 2.0], true, Some(why), None)
}

/// The metrics the objective reads.
pub(super) const READ: [&str; 7] = [
    "ev_norm_rms_window",
    "ez_rms_window_m",
    "pos_err_rms_window_m",
    "tv_u_per_s_window",
    "tv_tau_per_s_window",
    "time_saturated_s",
    "t_end_s",
];

/// The objective prepared against the start table.
pub(super) struct Ctx<'a> {
    pub(super) base: &'a toml::Table,
    pub(super) params: &'a [ResolvedParam],
    pub(super) objective: &'a Objective,
    pub(super) q_d0: quadctl_core::Quat<f64>,
    /// Set by a signal: a trial in flight is abandoned between lane groups.
    pub(super) stop: &'a std::sync::atomic::AtomicBool,
}

impl Ctx<'_> {
    pub(super) fn overrides(&self, x: &[f64]) -> Vec<Override> {
        self.params
            .iter()
            .zip(x)
            .map(|(p, v)| p.assign(*v))
            .collect()
    }

    /// The trial table at `x`.
    pub(super) fn table(&self, x: &[f64]) -> Result<toml::Table, ConfigError> {
        let mut t = self.base.clone();
        for o in self.overrides(x) {
            o.apply(&mut t)?;
        }
        Ok(t)
    }

    /// The runs of the trial at `x`: one scenario, or the campaign's draws.
    pub(super) fn scenarios(
        &self,
        x: &[f64],
    ) -> Result<Vec<Result<Scenario, ConfigError>>, ConfigError> {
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

    /// The trial's runs at `x` built: those that build (with their index), and the error of
    /// each that does not.
    pub(super) fn build(&self, x: &[f64]) -> Result<Trial, ConfigError> {
        let mut trial = Trial::default();
        for (i, sc) in self.scenarios(x)?.into_iter().enumerate() {
            match sc.and_then(|sc| sc.build().map(|sim| (sc, sim))) {
                Ok(r) => trial.built.push((i, r)),
                Err(e) => trial.failed.push((i, e)),
            }
        }
        Ok(trial)
    }

    /// The cost at `x` (in bounds), failing only on a config error of the trial table itself;
    /// `None` when [`Ctx::stop`] abandoned it.
    pub(super) fn evaluate(&self, x: &[f64]) -> Result<Option<Breakdown>, ConfigError> {
        Ok(self.fly(self.build(x)?))
    }

    /// The cost of a built trial: its runs flown, a run that did not build costing `guard = 2`;
    /// `None` when [`Ctx::stop`] was set before every lane group had flown.
    fn fly(&self, trial: Trial) -> Option<Breakdown> {
        let Trial { built, failed } = trial;
        let mut costs: Vec<Option<RunCost>> = vec![None; built.len() + failed.len()];
        for (i, e) in failed {
            costs[i] = Some(not_started(format!("run {i}: {e}")));
        }
        // Lane groups in parallel; the metrics are kept, the recorded series dropped at once.
        let lanes = Engine::Batch.lanes();
        let flown: Vec<Option<Vec<(usize, RunCost)>>> = built
            .par_chunks(lanes)
            .map(|group| {
                if self.stop.load(std::sync::atomic::Ordering::Relaxed) {
                    return None;
                }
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
                    .collect::<Vec<_>>()
                    .into()
            })
            .collect();
        for (i, c) in flown
            .into_iter()
            .collect::<Option<Vec<_>>>()?
            .into_iter()
            .flatten()
        {
            costs[i] = Some(c);
        }
        let costs: Vec<RunCost> = costs.into_iter().map(|c| c.expect("every run")).collect();
        Some(combine(
            &costs,
            &self.objective.weights,
            self.objective.stat,
        ))
    }
}

/// A trial's runs: those built, by index, and those that did not build, with their error.
#[derive(Default)]
pub(super) struct Trial {
    built: Vec<(usize, (Scenario, crate::Simulation))>,
    failed: Vec<(usize, ConfigError)>,
}

/// The sum of weighted terms, in order (the one definition of a total).
pub(super) fn weighted(raw: &[f64; 6], w: &[f64; 6]) -> (f64, Vec<Term>) {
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
pub(super) fn combine(costs: &[RunCost], weights: &Weights, stat: Stat) -> Breakdown {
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
pub(super) fn context<'a>(
    base: &'a toml::Table,
    params: &'a [ResolvedParam],
    objective: &'a Objective,
    stop: &'a std::sync::atomic::AtomicBool,
) -> Result<Ctx<'a>, ConfigError> {
    let start = Scenario::from_table_with(base, &[])?;
    start.validate()?;
    let ctx = Ctx {
        base,
        params,
        objective,
        q_d0: start.reference.attitude.q_d0(),
        stop,
    };
    Ok(ctx)
}

/// The cost at the start point `x0`, an error when it is not usable: a scenario that is not
/// valid or does not build, or a run whose objective metrics are not computed.
pub(super) fn start_cost(ctx: &Ctx<'_>, x0: &[f64]) -> Result<Breakdown, ConfigError> {
    // A draw whose initial state its law rejects costs `guard = 2` (a campaign draws such
    // attitudes on purpose); any other error is the configuration's, and so is no draw starting.
    let trial = ctx.build(x0)?;
    let mut rejected = None;
    for (i, e) in &trial.failed {
        match e {
            ConfigError::InitialState { .. } => rejected = rejected.or(Some((*i, e))),
            e if ctx.objective.campaign.is_some() => {
                return Err(ConfigError::invalid(
                    format!("run {i} of the draws"),
                    "",
                    e.to_string(),
                ));
            }
            e => return Err(e.clone()),
        }
    }
    if let Some((i, e)) = rejected.filter(|_| trial.built.is_empty()) {
        return Err(ConfigError::invalid(
            format!("run {i} of the draws"),
            "",
            format!(
                "no draw of the {} can start at the start point (the first: {e})",
                trial.failed.len()
            ),
        ));
    }
    let b = ctx.fly(trial).ok_or_else(interrupted)?;
    match &b.not_computed {
        Some(why) => Err(ConfigError::invalid(
            "metrics",
            "",
            format!("the objective cannot be computed at the start point: {why}"),
        )),
        None => Ok(b),
    }
}

/// Each parameter's bounds give a valid scenario (the others at their start values): a bound
/// beyond a key's valid range (`controller.k2=-1:60`) would make every trial past it cost a
/// guard without a word. A bound whose initial state the law rejects is a legitimate guard.
pub(super) fn check_bounds(
    ctx: &Ctx<'_>,
    params: &[ResolvedParam],
    x0: &[f64],
) -> Result<(), ConfigError> {
    for (k, p) in params.iter().enumerate() {
        for (which, b) in [("lower", p.lo), ("upper", p.hi)] {
            let mut x = x0.to_vec();
            x[k] = b;
            let built = ctx
                .table(&x)
                .and_then(|t| Scenario::from_table_with(&t, &[]))
                .and_then(|sc| sc.build().map(drop));
            match built {
                Ok(()) | Err(ConfigError::InitialState { .. }) => {}
                Err(e) => {
                    return Err(ConfigError::Flag {
                        flag: "--params",
                        value: format!("{}={}:{}", p.key, num(p.lo), num(p.hi)),
                        reason: format!(
                            "the {which} bound {} is not a value the scenario takes ({e}): give bounds inside the key's valid range",
                            num(b)
                        ),
                    });
                }
            }
        }
    }
    Ok(())
}

/// The cost of the scenario table `table` as it is (no parameters), e.g. a tuned scenario read
/// back: the same bits as the tune reported for it.
pub fn evaluate(table: &toml::Table, objective: &Objective) -> Result<Breakdown, ConfigError> {
    let never = std::sync::atomic::AtomicBool::new(false);
    start_cost(&context(table, &[], objective, &never)?, &[])
}

/// The error of a tune stopped before its start point's cost was known (the caller that set
/// the stop flag reports the signal, not this).
pub(super) fn interrupted() -> ConfigError {
    ConfigError::Study("stopped before the start point's cost was computed".into())
}
