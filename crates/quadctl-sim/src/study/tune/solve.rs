//! The Nelder–Mead driver (argmin's executor, iteration by iteration): the trial scenarios, the
//! log of iterations, progress, stopping and the result.

use super::*;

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
pub(super) struct Cost<'a> {
    pub(super) ctx: &'a Ctx<'a>,
    pub(super) penalty_scale: f64,
    pub(super) log: RefCell<Log>,
}

#[derive(Default)]
pub(super) struct Log {
    pub(super) cache: HashMap<Vec<u64>, f64>,
    pub(super) best: Option<(f64, Vec<f64>, Breakdown)>,
    pub(super) evaluations: u64,
    pub(super) runs: u64,
    pub(super) error: Option<ConfigError>,
}

impl Cost<'_> {
    pub(super) fn point(&self, s: &[f64]) -> Vec<f64> {
        self.ctx
            .params
            .iter()
            .zip(s)
            .map(|(p, v)| p.value_at(*v))
            .collect()
    }

    pub(super) fn excess(s: &[f64]) -> f64 {
        s.iter().map(|v| (v - v.clamp(0.0, 1.0)).powi(2)).sum()
    }

    pub(super) fn record(&self, x: Vec<f64>, b: Result<Breakdown, ConfigError>) -> f64 {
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

    pub(super) fn cached(&self, x: &[f64]) -> Option<f64> {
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
                // Abandoned by a signal: not a cost, not recorded; the loop ends after it.
                match self.ctx.evaluate(&x).transpose() {
                    Some(b) => self.record(x, b),
                    None => f64::INFINITY,
                }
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
    // A campaign that draws a tuned key overwrites the trial's value in every run: the cost
    // would not move, and the search would "converge" at its start.
    if let Some(c) = &spec.objective.campaign {
        for p in &params {
            if let Some((j, q)) = c
                .params
                .iter()
                .enumerate()
                .find(|(_, q)| KeyPath::overlap(&q.key, &p.key))
            {
                return Err(ConfigError::Flag {
                    flag: "--params",
                    value: p.key.clone(),
                    reason: format!(
                        "the --campaign draws `{}` (its param[{j}].key), which replaces the tuned value in every run: tune another key, or leave it out of the campaign's draws",
                        q.key
                    ),
                });
            }
        }
    }
    let ctx = context(base, &params, &spec.objective, stop)?;
    let x0: Vec<f64> = params.iter().map(|p| p.x0).collect();
    // The start: its table and scenarios must be valid (errors here are the user's).
    let start = start_cost(&ctx, &x0)?;
    check_bounds(&ctx, &params, &x0)?;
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
        if let Some(b) = b.transpose() {
            cost.record(x, b);
        }
    }

    let best_of = |cost: &Cost<'_>| -> (f64, Vec<f64>, u64) {
        let log = cost.log.borrow();
        let (t, x, _) = log.best.as_ref().expect("the start is recorded");
        (*t, x.clone(), log.evaluations)
    };
    let argmin_err = |e: ArgminError| ConfigError::Study(format!("optimiser: {e}"));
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
