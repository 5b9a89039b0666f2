//! Running a campaign: each draw flown and classified by its outcome, in chunks over threads (the
//! lock-step engine or runs one by one), at most a bounded window of chunks at a time, each
//! finished chunk handed to the caller.

use super::*;

/// Classifies a finished run.
pub fn classify(c: &OutcomeConfig, m: &Metrics) -> Outcome {
    if let Some(g) = &m.failure_guard {
        return Outcome::Guard(g.clone());
    }
    // The equivalent control (low-passed) decides for a thrust that left [0, rotor_max_n]
    // (a switching law's chattering); a thrust that stayed inside at every recorded sample is
    // feasible, whatever its low-pass does (a filter rings below a thrust clipped at 0).
    let outside = |[lo, hi]: [f64; 2]| lo < 0.0 || hi > c.rotor_max_n;
    if outside(m.rotor_lp_range_settled_n) && outside(m.rotor_range_settled_n) {
        return Outcome::InfeasibleThrust;
    }
    let position = m.pos_err_rms_window_m.is_none_or(|e| e < c.pos_rms_max_m);
    if m.ev_norm_rms_window < c.ev_rms_max && m.ez_rms_window_m < c.ez_rms_max_m && position {
        Outcome::Tracked
    } else {
        Outcome::NotTracked
    }
}

/// The guard an invalid initial state trips, or `None`: the outcome of a run rejected before
/// t = 0.
pub fn initial_guard(e: &ConfigError) -> Option<&'static str> {
    match e {
        ConfigError::InitialState { guard, .. } => Some(guard.name()),
        _ => None,
    }
}

/// Run `index` of a campaign as the campaign draws it: its draw and its scenario (not yet built;
/// [`initial_guard`] of the build error tells a run rejected before t = 0).
pub fn scenario_of(
    c: &CampaignConfig,
    base_text: &str,
    index: u64,
) -> Result<(Draw, Scenario), ConfigError> {
    if index >= c.runs {
        return Err(ConfigError::invalid(
            "--run",
            index,
            format!(
                "out of range: campaign `{}` has runs 0 … {}",
                c.name,
                c.runs - 1
            ),
        ));
    }
    let base_table = parse_table(base_text)?;
    let q_d0 = Scenario::from_table_with(&base_table, &[])?
        .reference
        .attitude
        .q_d0();
    let d = sample(c, &base_table, &q_d0, index)?;
    let sc = Scenario::from_table_with(&base_table, &d.set)?;
    Ok((d, sc))
}

/// What can be checked of a campaign before any run: its base scenario parses and every
/// `[[param]]` key exists there (with a numeric base value for a relative draw), by drawing run
/// `index`. A drawn value its scenario refuses is not an error here: that run is recorded as an
/// invalid draw.
pub fn check_draws(c: &CampaignConfig, base_text: &str, index: u64) -> Result<(), ConfigError> {
    let base_table = parse_table(base_text)?;
    let q_d0 = Scenario::from_table_with(&base_table, &[])?
        .reference
        .attitude
        .q_d0();
    sample(c, &base_table, &q_d0, index).map(|_| ())
}

/// The memory the final outputs hold per run: every run's row (≈ 90 numbers, its texts and
/// the table's bookkeeping; the peak resident memory of `robustness-paper` grows by 5.66 kB per
/// run from 2,000 to 20,000 runs), taken as 6 KiB.
pub const TABLE_BYTES_PER_RUN: u64 = 6144;

/// Refuses, before the first run, a campaign (or shard) of `runs` runs whose final outputs —
/// built from the run table held in memory — would need more than the memory limit
/// (`QUADCTL_MAX_RECORD_MB`, the limit of every series and table held at once): flying is
/// bounded, the final write of 10⁷ runs (≈ 61 GB) was not.
pub fn check_table_memory(runs: u64) -> Result<(), ConfigError> {
    let limit = crate::record::record_limit()?;
    let need = runs.saturating_mul(TABLE_BYTES_PER_RUN);
    if need > limit {
        return Err(ConfigError::invalid(
            "runs",
            runs,
            format!(
                "the final outputs hold every run's row (≈ 6 KiB each): {runs} runs would need ≈ {} of memory, over the limit of {}; raise QUADCTL_MAX_RECORD_MB where the machine has that memory, or run fewer",
                crate::record::size(need),
                crate::record::size(limit)
            ),
        ));
    }
    Ok(())
}

/// Everything about a campaign that can be checked before a run is flown or a file written (the
/// CLI and Python alike): the final table's memory ([`check_table_memory`]), every `[[param]]`
/// key ([`check_draws`]), that some draw is a valid scenario ([`check_some_draw_is_valid`]), the
/// time series of the runs in flight on `threads` workers of `engine` (each lane records its
/// run's series until its metrics are computed), and that the `[outcome]` criteria apply to the
/// base scenario.
pub fn check_before_flying(
    c: &CampaignConfig,
    base_text: &str,
    runs: std::ops::Range<u64>,
    engine: Engine,
    threads: usize,
) -> Result<(), ConfigError> {
    check_table_memory(runs.end - runs.start)?;
    check_draws(c, base_text, runs.start)?;
    check_some_draw_is_valid(c, base_text, runs)?;
    let base = Scenario::from_table_with(&parse_table(base_text)?, &[])?;
    let [w0, w1] = base.metrics.steady_window_s;
    if w0 > base.sim.t_final_s {
        // No run would have a tracking error to classify: every one `not_tracked`.
        return Err(ConfigError::invalid(
            "metrics.steady_window_s",
            [w0, w1],
            format!(
                "starts after the runs end (sim.t_final_s = {} s): no run would have the RMS errors its outcome is decided by, and every one would count as not tracked; give a window inside the run (a campaign's `set` takes metrics.steady_window_s)",
                crate::text::num(base.sim.t_final_s)
            ),
        ));
    }
    match base.build() {
        Ok(sim) => {
            let held = threads.max(1) * engine.lanes().max(1);
            crate::record::check_held(std::iter::repeat_n((&base, &sim), held), held)?;
        }
        // The base's own initial state may be outside the law's domain (its draws are not).
        Err(ConfigError::InitialState { .. }) => {}
        Err(e) => return Err(e),
    }
    let pos = c.outcome.pos_rms_max_m;
    if base.reference.trajectory.is_none() && pos != OutcomeConfig::default().pos_rms_max_m {
        // Only a position trajectory records ‖p_d − p‖: the bound would be ignored.
        return Err(ConfigError::invalid(
            "outcome.pos_rms_max_m",
            pos,
            "applies to a position trajectory, and the base scenario tracks the attitude and altitude references (its runs are classified by outcome.ev_rms_max and outcome.ez_rms_max_m): remove it",
        ));
    }
    Ok(())
}

/// How many draws [`check_some_draw_is_valid`] tries.
pub const DRAWS_CHECKED: u64 = 64;

/// Refuses a campaign none of whose first draws of `runs` (at most [`DRAWS_CHECKED`]) is a
/// valid scenario — a `[[param]]` whose values never fit their key (a fraction for an integer,
/// a number for a table, a range past a bound), which would record every run as an invalid draw
/// and fly nothing. A run rejected by its initial state is a valid draw (an outcome).
pub fn check_some_draw_is_valid(
    c: &CampaignConfig,
    base_text: &str,
    runs: std::ops::Range<u64>,
) -> Result<(), ConfigError> {
    let base_table = parse_table(base_text)?;
    let q_d0 = Scenario::from_table_with(&base_table, &[])?
        .reference
        .attitude
        .q_d0();
    let sampler = Sampler::new(c, &base_table, &q_d0)?;
    let end = runs.end.min(runs.start.saturating_add(DRAWS_CHECKED));
    let mut first = None;
    for i in runs.start..end {
        match Scenario::from_table_with(&base_table, &sampler.draw(i).set)
            .and_then(|sc| sc.validate())
        {
            Ok(()) | Err(ConfigError::InitialState { .. }) => return Ok(()),
            Err(e) => {
                first.get_or_insert((i, e));
            }
        }
    }
    match first {
        Some((i, e)) => Err(ConfigError::invalid(
            "param",
            format!("runs {}..{end}", runs.start),
            format!(
                "none of these {} draws is a valid scenario, so the campaign would fly nothing (run {i}: {e}); give the [[param]] values its key takes",
                end - runs.start
            ),
        )),
        None => Ok(()),
    }
}

/// Progress hooks for the caller (a progress bar, a Ctrl-C flag).
pub struct Hooks<'a> {
    /// Set to stop starting new runs; the finished ones are kept.
    pub stop: &'a AtomicBool,
    /// Called after each run with (done, failed).
    pub progress: &'a (dyn Fn(u64, u64) + Sync),
}

/// Runs `indices` of a campaign (in parallel on the current rayon pool); rows come back in index
/// order, each identical whatever the thread count. Uses the lock-step engine where the runs fit.
///
/// ```
/// use std::sync::atomic::AtomicBool;
/// use quadctl_sim::campaign::{self, CampaignConfig, Hooks};
/// use quadctl_sim::ConfigError;
///
/// // Four runs of the paper's scenario, cut to 0.2 s, with the mass drawn per run.
/// let c = CampaignConfig::from_toml(
///     r#"
///     name = "doc"
///     seed = 7
///     runs = 4
///     base = "xian2015"
///     set = ["sim.t_final_s=0.2", "metrics.steady_window_s=[0.1,0.2]"]
///     [[param]]
///     key = "plant.mass_kg"
///     dist = { kind = "uniform", low = 1.8, high = 2.2 }
///     "#,
/// )?;
/// let base = c.base_text(|path| Err(ConfigError::UnknownPreset(path.into())))?;
/// let stop = AtomicBool::new(false);
/// let hooks = Hooks { stop: &stop, progress: &|_done, _failed| {} };
/// let rows = campaign::run(&c, &base, 0..c.runs, &hooks)?;
/// assert_eq!(rows.iter().map(|r| r.index).collect::<Vec<_>>(), [0, 1, 2, 3]);
/// for r in &rows {
///     assert!(r.failure.is_none() && r.steps == 2000, "{:?}", r.failure);
///     let (key, mass) = &r.params[0];
///     assert!(key == "plant.mass_kg" && (1.8..2.2).contains(mass));
/// }
/// // Run `i` draws from its own stream: run 2 alone is run 2 of the campaign.
/// let again = campaign::run(&c, &base, 2..3, &hooks)?;
/// assert_eq!(again[0].params, rows[2].params);
/// # Ok::<(), ConfigError>(())
/// ```
pub fn run(
    c: &CampaignConfig,
    base_text: &str,
    indices: std::ops::Range<u64>,
    hooks: &Hooks<'_>,
) -> Result<Vec<RunRow>, ConfigError> {
    run_with(c, base_text, indices, hooks, Engine::Batch)
}

/// A drawn run: rejected by validation before it starts (a row already), or built.
pub(super) enum Prepared {
    Row(Box<RunRow>),
    Ready(Draw, Box<Scenario>, Box<crate::Simulation>),
}

/// The outcome of a run whose drawn scenario is not a valid scenario (e.g. a relative normal draw
/// that makes a mass negative): the campaign goes on, the run is counted apart.
pub const INVALID_DRAW: &str = "invalid_draw";

/// The row of run `i` whose drawn scenario is invalid: its index, the offending key and value in
/// `failure`.
pub(super) fn invalid_draw(i: u64, d: Draw, e: &ConfigError) -> RunRow {
    RunRow {
        index: i,
        params: d.params,
        attitude_angle_deg: d.attitude_angle_deg,
        outcome: Outcome::Guard(INVALID_DRAW.into()),
        failure: Some(format!("run {i}: invalid draw: {e}")),
        metrics: None,
        steps: 0,
    }
}

/// Draws and builds run `i`; a run whose initial state is outside the law's domain, or whose
/// drawn scenario is invalid, is its row.
pub(super) fn prepare(i: u64, sampler: &Sampler<'_>, base_table: &toml::Table) -> Prepared {
    let d = sampler.draw(i);
    let sc = match Scenario::from_table_with(base_table, &d.set) {
        Ok(sc) => sc,
        // The base is valid (checked before any run): the draw made it invalid.
        Err(e) => return Prepared::Row(Box::new(invalid_draw(i, d, &e))),
    };
    match sc.build() {
        Ok(sim) => Prepared::Ready(d, Box::new(sc), Box::new(sim)),
        Err(e) => match initial_guard(&e) {
            Some(g) => Prepared::Row(Box::new(RunRow {
                index: i,
                params: d.params,
                attitude_angle_deg: d.attitude_angle_deg,
                outcome: Outcome::Guard(g.into()),
                failure: Some(e.to_string()),
                metrics: None,
                steps: 0,
            })),
            None => Prepared::Row(Box::new(invalid_draw(i, d, &e))),
        },
    }
}

/// Flies one group of built runs (`(index, draw, run)`) together and classifies them.
pub(super) fn fly(
    c: &CampaignConfig,
    group: &[(u64, &Draw, (&Scenario, crate::Simulation))],
    engine: Engine,
) -> Vec<RunRow> {
    let runs: Vec<(&Scenario, crate::Simulation)> = group.iter().map(|g| g.2.clone()).collect();
    group
        .iter()
        .zip(simulate_built(&runs, engine))
        .map(|(&(i, d, _), s)| RunRow {
            index: i,
            params: d.params.clone(),
            attitude_angle_deg: d.attitude_angle_deg,
            outcome: classify(&c.outcome, &s.metrics),
            failure: s.metrics.failure.clone(),
            steps: s.outcome.steps,
            metrics: Some(s.metrics),
        })
        .collect()
}

/// Draws, builds and flies the runs `indices` (one chunk), in lane groups of the runs that start;
/// rows in index order.
pub(super) fn run_chunk(
    c: &CampaignConfig,
    sampler: &Sampler<'_>,
    base_table: &toml::Table,
    indices: std::ops::Range<u64>,
    engine: Engine,
) -> Result<Vec<RunRow>, ConfigError> {
    let mut rows = Vec::new();
    let mut built = Vec::new();
    for i in indices {
        match prepare(i, sampler, base_table) {
            Prepared::Row(r) => rows.push(*r),
            Prepared::Ready(d, sc, sim) => {
                if let Err(why) = engine.accepts(&sim) {
                    return Err(ConfigError::invalid(
                        "engine",
                        engine.name(),
                        format!(
                            "run {i} cannot run in f32: {why} (the f32 engines fly the sampled-data loop, with parameters that fit f32)"
                        ),
                    ));
                }
                built.push((i, d, sc, sim));
            }
        }
    }
    let ready: Vec<(u64, &Draw, (&Scenario, crate::Simulation))> = built
        .iter()
        .map(|(i, d, sc, sim)| (*i, d, (sc.as_ref(), (**sim).clone())))
        .collect();
    for group in ready.chunks(engine.lanes().max(1)) {
        rows.extend(fly(c, group, engine));
    }
    rows.sort_by_key(|r| r.index);
    Ok(rows)
}

/// What the streaming engine tells its caller.
pub enum Event {
    /// The rows of one finished chunk of consecutive run indices (in index order); chunks arrive
    /// in completion order.
    Rows(Vec<RunRow>),
    /// `abort` was set: the caller may write what it has and end the process at once; if it
    /// returns, the engine waits for the chunks in flight (their rows are dropped).
    Abort,
}

/// How [`run_streaming`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    /// Every run was done.
    Complete,
    /// `stop` was set: no chunk was started after it, the chunks in flight were finished.
    Stopped,
    /// `abort` was set: the chunks in flight were dropped.
    Aborted,
}

/// Why [`run_streaming`] stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    /// A run could not be drawn or built for the engine (the campaign is not valid for it).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The sink refused a chunk's rows (e.g. the run log could not be written): its message.
    #[error("{0}")]
    Sink(String),
}

/// Control of [`run_streaming`].
pub struct Stream<'a> {
    /// Set to start no new chunk; the chunks in flight finish and are delivered.
    pub stop: &'a AtomicBool,
    /// Set to drop the chunks in flight ([`Event::Abort`]).
    pub abort: &'a AtomicBool,
    /// Worker threads (≥ 1).
    pub threads: usize,
}

/// Runs per chunk for `engine`: a whole number of lane groups.
pub fn chunk_len(engine: Engine) -> u64 {
    8 * engine.lanes().max(1) as u64
}

/// Chunks (ranges of at most `len` consecutive indices) of the sorted, disjoint `todo` ranges,
/// produced lazily.
pub(super) fn chunks(
    todo: Vec<std::ops::Range<u64>>,
    len: u64,
) -> impl Iterator<Item = std::ops::Range<u64>> {
    todo.into_iter().flat_map(move |r| {
        let mut s = r.start;
        std::iter::from_fn(move || {
            (s < r.end).then(|| {
                let e = s + (r.end - s).min(len);
                let c = s..e;
                s = e;
                c
            })
        })
    })
}

/// Runs the index ranges `todo` of a campaign on `ctl.threads` workers, generating runs lazily:
/// at most a bounded window of chunks (a few per worker) is drawn, built or flying at any
/// time, so memory does not grow with the number of runs. `sink` gets each finished chunk as it
/// completes. Every row is the same bits as [`run_with`] gives it (grouping, threads and chunking
/// do not change rows).
pub fn run_streaming(
    c: &CampaignConfig,
    base_text: &str,
    todo: Vec<std::ops::Range<u64>>,
    engine: Engine,
    ctl: &Stream<'_>,
    sink: &mut dyn FnMut(Event) -> Result<(), String>,
) -> Result<End, StreamError> {
    use std::sync::mpsc;
    let base_table = parse_table(base_text)?;
    let base = Scenario::from_table_with(&base_table, &[])?;
    // Keys parsed and base values read once (bad keys are config errors, not run failures).
    let sampler = Sampler::new(c, &base_table, &base.reference.attitude.q_d0())?;
    let threads = ctl.threads.max(1);
    // Chunks drawn, built or flying at once, and how far past the oldest one in flight a new one
    // may start (so that the finished runs stay close to a prefix).
    let window = 2 * threads;
    let span = 8 * threads as u64;
    let mut next = chunks(todo, chunk_len(engine)).enumerate().peekable();
    // `None`: skipped (the campaign was stopping when a worker took it).
    type Done = (usize, Result<Option<Vec<RunRow>>, ConfigError>);
    let (work_tx, work_rx) = mpsc::sync_channel::<(usize, std::ops::Range<u64>)>(window);
    let work_rx = std::sync::Mutex::new(work_rx);
    let (done_tx, done_rx) = mpsc::channel::<Done>();
    std::thread::scope(|s| {
        for _ in 0..threads {
            let (work_rx, done_tx) = (&work_rx, done_tx.clone());
            let (sampler, base_table) = (&sampler, &base_table);
            s.spawn(move || {
                loop {
                    let job = work_rx.lock().map(|rx| rx.recv());
                    let Ok(Ok((seq, range))) = job else { break };
                    if ctl.abort.load(Ordering::Relaxed) {
                        break;
                    }
                    let r = if ctl.stop.load(Ordering::Relaxed) {
                        Ok(None)
                    } else {
                        run_chunk(c, sampler, base_table, range, engine).map(Some)
                    };
                    if done_tx.send((seq, r)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(done_tx);
        let mut work_tx = Some(work_tx);
        let mut inflight = std::collections::BTreeSet::new();
        let mut result: Result<End, StreamError> = Ok(End::Complete);
        let mut skipped = false;
        loop {
            if ctl.abort.load(Ordering::Relaxed) {
                work_tx = None;
                if let Err(e) = sink(Event::Abort) {
                    result = Err(StreamError::Sink(e));
                } else {
                    result = Ok(End::Aborted);
                }
                break;
            }
            let stopping = ctl.stop.load(Ordering::Relaxed) || result.is_err();
            if stopping {
                work_tx = None;
            }
            if let Some(tx) = &work_tx {
                while inflight.len() < window {
                    let oldest = inflight.first().copied();
                    match next.peek() {
                        Some((seq, _)) if oldest.is_none_or(|o| (*seq - o) as u64 <= span) => {
                            let (seq, range) = next.next().expect("peeked");
                            inflight.insert(seq);
                            if tx.send((seq, range)).is_err() {
                                break;
                            }
                        }
                        _ => break,
                    }
                }
                if next.peek().is_none() {
                    work_tx = None;
                }
            }
            if inflight.is_empty() && (work_tx.is_none() || next.peek().is_none()) {
                if stopping && result.is_ok() && (skipped || next.peek().is_some()) {
                    result = Ok(End::Stopped);
                }
                break;
            }
            match done_rx.recv_timeout(std::time::Duration::from_millis(20)) {
                Ok((seq, r)) => {
                    inflight.remove(&seq);
                    match r {
                        Ok(None) => skipped = true,
                        Ok(Some(rows)) if result.is_ok() => {
                            if let Err(e) = sink(Event::Rows(rows)) {
                                result = Err(StreamError::Sink(e));
                            }
                        }
                        Ok(Some(_)) => {}
                        Err(e) => {
                            if result.is_ok() {
                                result = Err(e.into());
                            }
                        }
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        drop(work_tx);
        result
    })
}

/// [`run`] with a chosen engine. The runs whose scenario builds are grouped, in index order, by
/// [`Engine::lanes`] (runs rejected before they start, e.g. an inverted initial attitude,
/// take no lane); every row is the same bits with either engine of one precision and any
/// grouping, thread count or shard. An `f32` engine refuses a run it cannot fly
/// ([`Engine::accepts`]): the campaign stops with that error.
pub fn run_with(
    c: &CampaignConfig,
    base_text: &str,
    indices: std::ops::Range<u64>,
    hooks: &Hooks<'_>,
    engine: Engine,
) -> Result<Vec<RunRow>, ConfigError> {
    let never = AtomicBool::new(false);
    let (mut rows, mut done, mut failed) = (Vec::new(), 0u64, 0u64);
    run_streaming(
        c,
        base_text,
        vec![indices],
        engine,
        &Stream {
            stop: hooks.stop,
            abort: &never,
            threads: rayon::current_num_threads(),
        },
        &mut |e| {
            if let Event::Rows(r) = e {
                for row in &r {
                    done += 1;
                    failed += u64::from(row.outcome != Outcome::Tracked);
                    (hooks.progress)(done, failed);
                }
                rows.extend(r);
            }
            Ok(())
        },
    )
    .map_err(|e| match e {
        StreamError::Config(e) => e,
        StreamError::Sink(_) => unreachable!("this sink always takes the rows"),
    })?;
    rows.sort_by_key(|r| r.index);
    Ok(rows)
}
