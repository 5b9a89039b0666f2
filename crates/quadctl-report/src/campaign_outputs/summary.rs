//! A campaign's summary: the success rate with a Wilson 95 % interval, counts per outcome, and
//! quantiles of each metric with its unit.

use super::*;

/// The unit of a column (SI; angles in deg where the name says so), `None` for dimensionless
/// values, counts, flags and text: a metric's from [`metric_fields::METRICS`], a sampled
/// parameter's from its key.
pub fn unit_of(name: &str) -> Option<&'static str> {
    if let Some(key) = name.strip_prefix("param.") {
        // A sampled key: the unit its last suffixed segment names (`plant.inertia_kg_m2[0]`,
        // `disturbance.torque_nm[1].amplitude`).
        return key.rsplit('.').find_map(|seg| {
            let seg = seg.split('[').next().unwrap_or(seg);
            [
                ("_kg_m2", "kg·m²"),
                ("_kg", "kg"),
                ("_nm", "N·m"),
                ("_n", "N"),
                ("_deg_s", "deg/s"),
                ("_deg", "deg"),
                ("_rad_s", "rad/s"),
                ("_rad", "rad"),
                ("_hz", "Hz"),
                ("_m", "m"),
                ("_s", "s"),
            ]
            .into_iter()
            .find(|(suffix, _)| seg.ends_with(suffix))
            .map(|(_, u)| u)
        });
    }
    metric_fields::info(name).and_then(|m| m.unit)
}

/// Float columns that carry no unit on purpose (the quaternion error is dimensionless).
pub const DIMENSIONLESS: &[&str] = &["ev_norm_max_window", "ev_norm_rms_window"];

pub(super) fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// The summary of a campaign.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Summary {
    /// The campaign's name.
    pub campaign: String,
    /// Runs planned (the campaign's, or the shard's range).
    pub runs_planned: u64,
    /// Rows in the table (finished runs, statistics or not).
    pub runs_done: usize,
    /// The campaign was stopped by a signal before every planned run finished.
    pub interrupted: bool,
    /// Runs with outcome `tracked`, among the statistics' runs.
    pub tracked: usize,
    /// `tracked / (runs_started + runs_rejected)` over the statistics' runs ([`Summary::statistics_over`]): runs rejected before t = 0 count as failures here, invalid draws do not count.
    pub success_rate: f64,
    /// Wilson 95 % interval of `success_rate`.
    pub success_ci95: [f64; 2],
    /// Runs per outcome name, among the statistics' runs (`invalid_draw` included).
    pub outcomes: BTreeMap<String, usize>,
    /// Per metric: `[p5, p25, p50, p75, p95]` over the runs that report it (an array metric:
    /// over each run's largest element, see [`Summary::quantile_reduction`]).
    pub quantiles: BTreeMap<String, [f64; 5]>,
    /// Per metric of [`Summary::quantiles`]: `[runs used, runs left out]` among the statistics'
    /// runs; a run is left out when it has no finite value (it never settled, the metric was
    /// not computed, or the run was rejected before t = 0).
    pub quantile_runs: BTreeMap<String, [usize; 2]>,
    /// Per array metric of [`Summary::quantiles`]: how a run's elements became one number
    /// (`max of N elements`).
    pub quantile_reduction: BTreeMap<String, String>,
    /// RK4 steps taken by all rows: the numerator of the throughput.
    pub drone_steps: f64,
    /// Wall-clock time of the campaign (s).
    pub wall_seconds: f64,
    /// `drone_steps / wall_seconds`; NaN without a wall time.
    pub drone_steps_per_second: f64,
    /// How the runs were executed (`batch`, `scalar`; empty for merged shards). The rows do not
    /// depend on it, only the throughput does.
    pub engine: String,
    /// Runs whose initial state the law accepted (they flew) and runs rejected before t = 0
    /// (outside the law's domain, e.g. `tilt_singular`), among the statistics' runs (with `runs_invalid_draw`, they add up to `statistics_runs`).
    pub runs_started: usize,
    /// Runs rejected before t = 0.
    pub runs_rejected: usize,
    /// `runs_started / (runs_started + runs_rejected)`, with its Wilson 95 % interval.
    pub start_rate: f64,
    /// Wilson 95 % interval of `start_rate`.
    pub start_ci95: [f64; 2],
    /// `tracked / runs_started`: the success rate among the runs that flew.
    pub success_rate_started: f64,
    /// Wilson 95 % interval of `success_rate_started`.
    pub success_ci95_started: [f64; 2],
    /// `outcomes` split into the runs that flew and those rejected before t = 0.
    pub outcomes_started: BTreeMap<String, usize>,
    /// Runs per outcome among those rejected before t = 0.
    pub outcomes_rejected: BTreeMap<String, usize>,
    /// Version of quadctl that wrote the summary.
    pub quadctl_version: String,
    /// The campaign's seed.
    pub seed: u64,
    /// The base scenario (preset name or file) of the campaign.
    pub base: String,
    /// The runs every count, rate, interval and quantile above is over: `all` (no planned run is
    /// missing), or `prefix` (an interrupted or incomplete campaign: the longest run of
    /// consecutive run indices from the first planned one, an unbiased sample; runs finished
    /// after a gap are in runs.csv but in no statistic).
    pub statistics_over: String,
    /// `[first, end)` run indices of the statistics, and their number.
    pub statistics_range: [u64; 2],
    /// Number of runs in `statistics_range`.
    pub statistics_runs: usize,
    /// Runs whose drawn scenario was invalid (outcome `invalid_draw`): counted apart, in no rate.
    pub runs_invalid_draw: usize,
    /// Planned run index ranges `[first, end)` with no row (interrupted, or shards missing).
    pub missing_runs: Vec<[u64; 2]>,
    /// FNV-1a (64 bit, hex) of the `runs.csv` written beside this summary, which `campaign merge`
    /// verifies (set when the files are written).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub runs_csv_fnv1a64: Option<String>,
}

/// The summary of every row of `t` as one campaign of `runs_planned` runs, statistics over all rows (see [`summarise_planned`] for a table with missing runs).
pub fn summarise(
    t: &Table,
    cfg: &CampaignConfig,
    runs_planned: u64,
    interrupted: bool,
    wall_seconds: f64,
) -> Summary {
    let all: Vec<usize> = (0..t.len()).collect();
    summarise_rows(t, &all, cfg, runs_planned, interrupted, wall_seconds)
}

/// The planned index ranges `[first, end)` of `planned` with no row in `t` (sorted by run).
pub fn missing_ranges(t: &Table, planned: std::ops::Range<u64>) -> Vec<[u64; 2]> {
    let mut missing = Vec::new();
    let mut at = planned.start;
    for &r in &t.run {
        if r < at || r >= planned.end {
            continue;
        }
        if r > at {
            missing.push([at, r]);
        }
        at = r + 1;
    }
    if at < planned.end {
        missing.push([at, planned.end]);
    }
    missing
}

/// The summary of the runs `planned` (a campaign or a shard) of which `t` (sorted by run, one
/// row per run) holds the finished ones: over all of them when none is missing, else over the
/// longest completed prefix of run indices (see [`Summary::statistics_over`]); `interrupted`
/// says the campaign was stopped (by a signal), as opposed to shards missing from a merge.
pub fn summarise_planned(
    t: &Table,
    cfg: &CampaignConfig,
    planned: std::ops::Range<u64>,
    interrupted: bool,
    wall_seconds: f64,
) -> Summary {
    let missing = missing_ranges(t, planned.clone());
    let end = missing.first().map_or(planned.end, |m| m[0]);
    let rows: Vec<usize> = (0..t.len())
        .filter(|&i| (planned.start..end).contains(&t.run[i]))
        .collect();
    let n = planned.end - planned.start;
    let mut s = summarise_rows(t, &rows, cfg, n, interrupted, wall_seconds);
    if !missing.is_empty() {
        s.statistics_over = "prefix".into();
    }
    s.statistics_range = [planned.start, end];
    s.missing_runs = missing;
    s
}

/// The summary with every statistic over the rows `sel` of `t` (the throughput over all rows).
pub(super) fn summarise_rows(
    t: &Table,
    sel: &[usize],
    cfg: &CampaignConfig,
    runs_planned: u64,
    interrupted: bool,
    wall_seconds: f64,
) -> Summary {
    let statistics_runs = sel.len();
    let invalid = sel
        .iter()
        .filter(|&&i| t.outcome[i] == quadctl_sim::campaign::INVALID_DRAW)
        .count();
    let all_started = t.started();
    // Invalid draws are counted apart: in no rate.
    let sel: Vec<usize> = sel
        .iter()
        .copied()
        .filter(|&i| t.outcome[i] != quadctl_sim::campaign::INVALID_DRAW)
        .collect();
    let n = sel.len();
    let tracked = sel.iter().filter(|&&i| t.outcome[i] == "tracked").count();
    let (p, lo, hi) = wilson(tracked as u64, n as u64);
    let started: Vec<bool> = sel.iter().map(|&i| all_started[i]).collect();
    let runs_started = started.iter().filter(|s| **s).count();
    let (ps, ps_lo, ps_hi) = wilson(runs_started as u64, n as u64);
    let (pf, pf_lo, pf_hi) = wilson(tracked as u64, runs_started as u64);
    let (mut outcomes, mut outcomes_started, mut outcomes_rejected) =
        (BTreeMap::new(), BTreeMap::new(), BTreeMap::new());
    if invalid > 0 {
        outcomes.insert(quadctl_sim::campaign::INVALID_DRAW.to_string(), invalid);
    }
    for (&i, s) in sel.iter().zip(&started) {
        let o = &t.outcome[i];
        *outcomes.entry(o.clone()).or_insert(0) += 1;
        let split = if *s {
            &mut outcomes_started
        } else {
            &mut outcomes_rejected
        };
        *split.entry(o.clone()).or_insert(0) += 1;
    }
    let mut quantiles = BTreeMap::new();
    let mut quantile_runs = BTreeMap::new();
    let mut quantile_reduction = BTreeMap::new();
    for m in SUMMARY_METRICS {
        // Array metrics are summarised by their largest element.
        let cols: Vec<&[f64]> = t
            .floats()
            .filter(|(n, _)| *n == m || n.strip_prefix(*m).is_some_and(|r| r.starts_with('[')))
            .map(|(_, v)| v)
            .collect();
        if cols.is_empty() {
            continue;
        }
        let mut v: Vec<f64> = sel
            .iter()
            .map(|&i| cols.iter().map(|c| c[i]).fold(f64::NAN, f64::max))
            .filter(|x| x.is_finite())
            .collect();
        v.sort_by(f64::total_cmp);
        quantiles.insert(
            m.to_string(),
            [0.05, 0.25, 0.5, 0.75, 0.95].map(|q| quantile(&v, q)),
        );
        quantile_runs.insert(m.to_string(), [v.len(), sel.len() - v.len()]);
        if cols.len() > 1 {
            quantile_reduction.insert(m.to_string(), format!("max of {} elements", cols.len()));
        }
    }
    let steps = t
        .uints("steps")
        .map_or(0.0, |c| c.iter().sum::<u64>() as f64);
    Summary {
        campaign: cfg.name.clone(),
        runs_planned,
        runs_done: t.len(),
        interrupted,
        tracked,
        success_rate: p,
        success_ci95: [lo, hi],
        outcomes,
        quantiles,
        quantile_runs,
        quantile_reduction,
        drone_steps: steps,
        wall_seconds,
        drone_steps_per_second: if wall_seconds > 0.0 {
            steps / wall_seconds
        } else {
            f64::NAN
        },
        engine: String::new(),
        runs_started,
        runs_rejected: n - runs_started,
        start_rate: ps,
        start_ci95: [ps_lo, ps_hi],
        success_rate_started: pf,
        success_ci95_started: [pf_lo, pf_hi],
        outcomes_started,
        outcomes_rejected,
        quadctl_version: VERSION.into(),
        seed: cfg.seed,
        base: cfg.base.clone(),
        statistics_over: "all".into(),
        statistics_range: [
            t.run.first().copied().unwrap_or(0),
            t.run.last().map_or(0, |r| r + 1),
        ],
        statistics_runs,
        runs_invalid_draw: invalid,
        missing_runs: Vec::new(),
        runs_csv_fnv1a64: None,
    }
}

impl Summary {
    /// Which runs the statistics are over, in words.
    pub fn statistics_label(&self) -> String {
        match self.statistics_over.as_str() {
            "all" => "all runs".into(),
            _ => format!(
                "the {} runs {}..{} (the longest completed prefix of run indices, an unbiased sample; {} runs done in all)",
                self.statistics_runs,
                self.statistics_range[0],
                self.statistics_range[1],
                self.runs_done
            ),
        }
    }

    /// The rates for a terminal line: `tracked P % [lo, hi] of all; S of N started (P % [lo, hi]),
    /// of those tracked P % [lo, hi]`.
    pub fn rates_line(&self) -> String {
        format!(
            "tracked {} (95 %) of all; {} of {} started ({}), of those tracked {}",
            rate_text(self.success_rate, self.success_ci95),
            self.runs_started,
            self.runs_started + self.runs_rejected,
            rate_text(self.start_rate, self.start_ci95),
            rate_text(self.success_rate_started, self.success_ci95_started),
        )
    }
}

/// `P % [lo, hi]` of a rate and its interval, or `n/a (no runs)` when it is over no run (NaN;
/// `summary.json` writes null).
pub fn rate_text(rate: f64, ci: [f64; 2]) -> String {
    if rate.is_nan() {
        "n/a (no runs)".into()
    } else {
        format!(
            "{:.1} % [{:.1}, {:.1}]",
            100.0 * rate,
            100.0 * ci[0],
            100.0 * ci[1]
        )
    }
}
