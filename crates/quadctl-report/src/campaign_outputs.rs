//! Campaign outputs (issue #5): one row per run in CSV and Parquet, a summary (success rate with a
//! Wilson 95 % interval, counts per outcome, quantiles of each metric), plots and a report. Works
//! on a columnar [`Table`] so that `quadctl campaign merge` can rebuild everything from shards.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::path::Path;
use std::sync::Arc;

use plotters::prelude::*;

use crate::figures::{Axis, right_margin};
use quadctl_sim::analysis::Metrics;
use quadctl_sim::campaign::{CampaignConfig, RunRow, wilson};
use quadctl_sim::metric_fields::{self, MetricKind};

use crate::report::md_to_html;
use crate::{ReportError, io_err};

/// The quadctl version written into the outputs (the workspace version).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Metrics a campaign summary lists quantiles of.
pub const SUMMARY_METRICS: &[&str] = &[
    "ev_norm_rms_window",
    "ez_rms_window_m",
    "t_settle_ev_inf_1em2_s",
    "t_settle_ez_5cm_s",
    "omega_max_abs_deg_s",
    "rotor_range_n[1]",
    "time_saturated_s",
    "tau_hf_power_window_nm2",
];

/// `started`: false for a run whose initial state was rejected before t = 0 (outside the law's
/// domain); such a run has no metrics.
pub const STARTED: &str = "started";

/// The type of a column of the run table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Unsigned integer (`run`, `steps`, counts).
    UInt,
    /// 64-bit float; NaN (null in Parquet) when missing.
    Float,
    /// Boolean (`started`, `completed`).
    Bool,
    /// Text; empty is none (null in Parquet).
    Text,
}

/// The type of the column `name` (the one rule for writing and for reading `runs.csv` back): a
/// metric's from its [`MetricKind`], a sampled parameter a float.
pub fn kind_of(name: &str) -> Kind {
    match name {
        "run" => Kind::UInt,
        STARTED => Kind::Bool,
        "outcome" => Kind::Text,
        _ => match metric_fields::info(name).map(|m| m.kind) {
            Some(MetricKind::Count) => Kind::UInt,
            Some(MetricKind::Bool) => Kind::Bool,
            Some(MetricKind::Text) => Kind::Text,
            _ => Kind::Float,
        },
    }
}

/// One typed column.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// An unsigned-integer column.
    UInt(Vec<u64>),
    /// A float column.
    Float(Vec<f64>),
    /// A boolean column.
    Bool(Vec<bool>),
    /// A text column (empty = none).
    Text(Vec<String>),
}

impl Column {
    fn empty(k: Kind) -> Self {
        match k {
            Kind::UInt => Column::UInt(Vec::new()),
            Kind::Float => Column::Float(Vec::new()),
            Kind::Bool => Column::Bool(Vec::new()),
            Kind::Text => Column::Text(Vec::new()),
        }
    }

    fn push(&mut self, c: Cell) {
        match (self, c) {
            (Column::UInt(v), Cell::UInt(x)) => v.push(x),
            (Column::Float(v), Cell::Float(x)) => v.push(x),
            (Column::Bool(v), Cell::Bool(x)) => v.push(x),
            (Column::Text(v), Cell::Text(x)) => v.push(x),
            (col, c) => unreachable!("cell {c:?} in a {col:?} column"),
        }
    }

    /// Appends `other` (of the same kind).
    fn extend(&mut self, other: Column) -> Result<(), String> {
        match (self, other) {
            (Column::UInt(a), Column::UInt(b)) => a.extend(b),
            (Column::Float(a), Column::Float(b)) => a.extend(b),
            (Column::Bool(a), Column::Bool(b)) => a.extend(b),
            (Column::Text(a), Column::Text(b)) => a.extend(b),
            _ => return Err("shards have columns of different types".into()),
        }
        Ok(())
    }

    /// The rows `order`, in that order.
    fn pick(&self, order: &[usize]) -> Column {
        fn p<T: Clone>(v: &[T], order: &[usize]) -> Vec<T> {
            order.iter().map(|&i| v[i].clone()).collect()
        }
        match self {
            Column::UInt(v) => Column::UInt(p(v, order)),
            Column::Float(v) => Column::Float(p(v, order)),
            Column::Bool(v) => Column::Bool(p(v, order)),
            Column::Text(v) => Column::Text(p(v, order)),
        }
    }
}

/// One value of a row.
#[derive(Clone, Debug, PartialEq)]
enum Cell {
    UInt(u64),
    Float(f64),
    Bool(bool),
    Text(String),
}

impl Cell {
    /// The value of a run that has none (a run rejected before it started).
    fn missing(k: Kind) -> Self {
        match k {
            Kind::UInt => Cell::UInt(0),
            Kind::Float => Cell::Float(f64::NAN),
            Kind::Bool => Cell::Bool(false),
            Kind::Text => Cell::Text(String::new()),
        }
    }

    fn parse(k: Kind, s: &str) -> Option<Self> {
        Some(match k {
            Kind::UInt => Cell::UInt(s.parse().ok()?),
            // An empty cell (or `null`) is a missing value; anything else must be a number
            // (`NaN` and `inf` as written): a damaged cell is an error, not a silent NaN.
            Kind::Float => Cell::Float(match s.trim() {
                "" | "null" => f64::NAN,
                t => t.parse().ok()?,
            }),
            Kind::Bool => Cell::Bool(s.parse().ok()?),
            Kind::Text => Cell::Text(s.to_string()),
        })
    }
}

/// The runs of a campaign, column by column.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Run index of each row.
    pub run: Vec<u64>,
    /// Outcome name of each row ([`quadctl_sim::campaign::Outcome::name`]).
    pub outcome: Vec<String>,
    /// The failure message, empty when none.
    pub failure: Vec<String>,
    /// The columns after `run, outcome, failure`: `param.<key>` for sampled parameters, `steps`,
    /// the metric columns (alphabetical) and `started`, each name once.
    pub names: Vec<String>,
    /// The columns of `names`, in the same order, one value per row.
    pub columns: Vec<Column>,
}

/// Metric fields left out of the table: `failure` and `steps` are columns already, and the wall
/// time is the one non-deterministic metric (the rows must not depend on threads or sharding).
const NOT_METRIC_COLUMNS: &[&str] = &["failure", "steps", "integrate_seconds", "not_computed"];

/// The metric columns of a `Metrics` (arrays as `name[i]`, typed by [`kind_of`]), in name order;
/// a non-finite number is NaN, as `summary.json` writes it as null.
fn metric_cells(m: &Metrics) -> Vec<(String, Cell)> {
    use quadctl_sim::metric_fields::{MetricValue as V, as_summary as finite};
    let mut fields = m.fields();
    fields.sort_by_key(|(k, _)| *k);
    let mut out = Vec::new();
    for (k, v) in fields {
        if NOT_METRIC_COLUMNS.contains(&k) {
            continue;
        }
        match v {
            V::Array(a) => {
                for (i, e) in a.iter().enumerate() {
                    out.push((format!("{k}[{i}]"), Cell::Float(finite(*e))));
                }
            }
            V::Bool(b) => out.push((k.to_string(), Cell::Bool(b))),
            V::Text(t) => out.push((k.to_string(), Cell::Text(t.unwrap_or_default().to_string()))),
            V::Count(c) => out.push((k.to_string(), Cell::UInt(c))),
            V::Num(_) | V::Maybe(_) => out.push((
                k.to_string(),
                Cell::Float(finite(v.scalar().unwrap_or(f64::NAN))),
            )),
        }
    }
    out
}

impl Table {
    /// The table of campaign rows, in their order.
    pub fn from_rows(rows: &[RunRow]) -> Self {
        let mut names: Vec<String> = Vec::new();
        for r in rows {
            for (k, _) in &r.params {
                let n = format!("param.{k}");
                if !names.contains(&n) {
                    names.push(n);
                }
            }
        }
        names.push("steps".into());
        names.extend(
            metric_cells(&Metrics::default())
                .into_iter()
                .map(|(k, _)| k),
        );
        names.push(STARTED.into());
        let mut columns: Vec<Column> = names.iter().map(|n| Column::empty(kind_of(n))).collect();
        for r in rows {
            let mut row: BTreeMap<String, Cell> = r
                .params
                .iter()
                .map(|(k, v)| (format!("param.{k}"), Cell::Float(*v)))
                .collect();
            row.insert("steps".into(), Cell::UInt(r.steps));
            row.insert(STARTED.into(), Cell::Bool(r.metrics.is_some()));
            match &r.metrics {
                Some(m) => row.extend(metric_cells(m)),
                // Rejected before t = 0: not completed, stopped by the guard of its outcome.
                None => {
                    row.insert("failure_guard".into(), Cell::Text(r.outcome.name()));
                }
            }
            for (col, name) in columns.iter_mut().zip(&names) {
                col.push(
                    row.remove(name.as_str())
                        .unwrap_or_else(|| Cell::missing(kind_of(name))),
                );
            }
        }
        Table {
            run: rows.iter().map(|r| r.index).collect(),
            outcome: rows.iter().map(|r| r.outcome.name()).collect(),
            failure: rows
                .iter()
                .map(|r| r.failure.clone().unwrap_or_default())
                .collect(),
            names,
            columns,
        }
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.run.len()
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.run.is_empty()
    }

    fn column(&self, name: &str) -> Option<&Column> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| &self.columns[i])
    }

    /// A float column.
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        match self.column(name)? {
            Column::Float(v) => Some(v),
            _ => None,
        }
    }

    /// A boolean column.
    pub fn bools(&self, name: &str) -> Option<&[bool]> {
        match self.column(name)? {
            Column::Bool(v) => Some(v),
            _ => None,
        }
    }

    /// An unsigned integer column.
    pub fn uints(&self, name: &str) -> Option<&[u64]> {
        match self.column(name)? {
            Column::UInt(v) => Some(v),
            _ => None,
        }
    }

    /// The float columns, with their names.
    fn floats(&self) -> impl Iterator<Item = (&String, &[f64])> {
        self.names
            .iter()
            .zip(&self.columns)
            .filter_map(|(n, c)| match c {
                Column::Float(v) => Some((n, v.as_slice())),
                _ => None,
            })
    }

    /// Whether each run started (true for all when the column is absent).
    pub fn started(&self) -> Vec<bool> {
        self.bools(STARTED)
            .map_or_else(|| vec![true; self.len()], <[bool]>::to_vec)
    }

    /// Reads `runs.csv` written by [`write()`].
    pub fn read_csv(path: &Path) -> Result<Self, ReportError> {
        let bytes = fs::read(path).map_err(io_err(path))?;
        Ok(Self::parse_csv(path, &bytes, false)?.0)
    }

    /// Reads a run log (`runlog.csv`, rows appended as runs finish): the rows up to the last
    /// complete one (a process killed while appending leaves a partial last row, which is
    /// dropped), and the length in bytes of that complete part. An empty file is no rows.
    pub fn read_log(path: &Path) -> Result<(Self, u64), ReportError> {
        let bytes = match fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(io_err(path)(e)),
        };
        if bytes.is_empty() {
            return Ok((Table::default(), 0));
        }
        Self::parse_csv(path, &bytes, true)
    }

    fn parse_csv(path: &Path, bytes: &[u8], tolerant: bool) -> Result<(Self, u64), ReportError> {
        let bad = |message: String| ReportError::Read {
            path: path.to_path_buf(),
            message,
        };
        // A log keeps only complete lines (each record ends with its newline).
        let bytes = if tolerant {
            &bytes[..bytes.iter().rposition(|b| *b == b'\n').map_or(0, |p| p + 1)]
        } else {
            bytes
        };
        let mut r = csv::Reader::from_reader(bytes);
        let header: Vec<String> = r
            .headers()
            .map_err(|e| bad(e.to_string()))?
            .iter()
            .map(String::from)
            .collect();
        if header.len() < 3
            || header[0] != "run"
            || header[1] != "outcome"
            || header[2] != "failure"
        {
            return Err(bad(
                "not a quadctl campaign runs.csv (expected run,outcome,failure,…)".into(),
            ));
        }
        let mut seen = std::collections::BTreeSet::new();
        if let Some(d) = header.iter().find(|h| !seen.insert(h.as_str())) {
            return Err(bad(format!(
                "column `{d}` appears twice (written by an older quadctl? run that campaign again)"
            )));
        }
        let names = header[3..].to_vec();
        let mut t = Table {
            columns: names.iter().map(|n| Column::empty(kind_of(n))).collect(),
            names,
            ..Default::default()
        };
        let mut valid = r.position().byte();
        let mut rec = csv::StringRecord::new();
        let mut row = 0;
        loop {
            // A log's bad record is a cut append only when it is the last one: with complete
            // records after it the log is damaged, and dropping it would drop them too.
            let damaged = |r: &mut csv::Reader<&[u8]>, what: String| {
                let more = r.read_record(&mut csv::StringRecord::new());
                (!matches!(more, Ok(false))).then(|| {
                    bad(format!(
                        "{what}; rows follow it, so the log is damaged, not cut (a resume cannot continue it: move it away)"
                    ))
                })
            };
            match r.read_record(&mut rec) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) if tolerant => match damaged(&mut r, format!("row {}: {e}", row + 1)) {
                    None => break,
                    Some(e) => return Err(e),
                },
                Err(e) => return Err(bad(e.to_string())),
            }
            row += 1;
            let parsed = (|| {
                let cell = |j: usize| rec.get(j).unwrap_or("");
                let run: u64 = cell(0)
                    .parse()
                    .map_err(|_| bad(format!("row {row}: bad run index `{}`", cell(0))))?;
                let mut cells = Vec::with_capacity(t.names.len());
                for (j, name) in t.names.iter().enumerate() {
                    let v = cell(j + 3);
                    cells.push(Cell::parse(kind_of(name), v).ok_or_else(|| {
                        bad(format!("row {row}: bad value `{v}` in column `{name}`"))
                    })?);
                }
                Ok::<_, ReportError>((run, cells))
            })();
            let (run, cells) = match parsed {
                Ok(p) => p,
                Err(ReportError::Read { message, .. }) if tolerant => {
                    match damaged(&mut r, message) {
                        None => break,
                        Some(e) => return Err(e),
                    }
                }
                Err(e) => return Err(e),
            };
            t.run.push(run);
            t.outcome.push(rec.get(1).unwrap_or("").to_string());
            t.failure.push(rec.get(2).unwrap_or("").to_string());
            for (col, c) in t.columns.iter_mut().zip(cells) {
                col.push(c);
            }
            valid = r.position().byte();
        }
        Ok((t, valid))
    }

    /// The first `k` rows.
    pub fn head(&self, k: usize) -> Table {
        let order: Vec<usize> = (0..k.min(self.len())).collect();
        self.pick(&order)
    }

    fn pick(&self, order: &[usize]) -> Table {
        let p = |v: &Vec<String>| order.iter().map(|&i| v[i].clone()).collect();
        Table {
            run: order.iter().map(|&i| self.run[i]).collect(),
            outcome: p(&self.outcome),
            failure: p(&self.failure),
            columns: self.columns.iter().map(|c| c.pick(order)).collect(),
            names: self.names.clone(),
        }
    }

    /// The rows sorted by run index, a run present more than once kept once (a run log can hold
    /// a run twice: rows are deterministic, so the copies are the same).
    pub fn sorted_unique(&self) -> Table {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&i| self.run[i]);
        order.dedup_by_key(|i| self.run[*i]);
        self.pick(&order)
    }

    /// The row bytes of `runs.csv` (with its header line when `header`).
    pub fn csv_bytes(&self, header: bool) -> Vec<u8> {
        let mut out = Vec::new();
        write_csv_to(&mut out, self, header).expect("writing to memory");
        out
    }

    /// Joins shard tables (same columns), sorted by run index; a run present twice is an error.
    pub fn merge(parts: Vec<Table>) -> Result<Self, String> {
        let mut it = parts.into_iter();
        let mut all = it.next().ok_or("nothing to merge")?;
        for p in it {
            if p.names != all.names {
                return Err("shards have different columns (not the same campaign?)".into());
            }
            all.run.extend(p.run);
            all.outcome.extend(p.outcome);
            all.failure.extend(p.failure);
            for (a, b) in all.columns.iter_mut().zip(p.columns) {
                a.extend(b)?;
            }
        }
        let mut order: Vec<usize> = (0..all.len()).collect();
        order.sort_by_key(|&i| all.run[i]);
        if let Some(w) = order.windows(2).find(|w| all.run[w[0]] == all.run[w[1]]) {
            return Err(format!("run {} appears in two shards", all.run[w[0]]));
        }
        Ok(all.pick(&order))
    }
}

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

fn quantile(sorted: &[f64], q: f64) -> f64 {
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
    /// Per metric: `[p5, p25, p50, p75, p95]` over the runs that report it.
    pub quantiles: BTreeMap<String, [f64; 5]>,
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
fn summarise_rows(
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
        let pc = |x: f64| 100.0 * x;
        format!(
            "tracked {:.1} % [{:.1}, {:.1}] (95 %) of all; {} of {} started ({:.1} % [{:.1}, {:.1}]), of those tracked {:.1} % [{:.1}, {:.1}]",
            pc(self.success_rate),
            pc(self.success_ci95[0]),
            pc(self.success_ci95[1]),
            self.runs_started,
            self.runs_started + self.runs_rejected,
            pc(self.start_rate),
            pc(self.start_ci95[0]),
            pc(self.start_ci95[1]),
            pc(self.success_rate_started),
            pc(self.success_ci95_started[0]),
            pc(self.success_ci95_started[1]),
        )
    }
}

/// The header of `runs.csv` (and the column order of `runs.parquet`).
fn header(t: &Table) -> Vec<String> {
    let mut h = vec!["run".to_string(), "outcome".into(), "failure".into()];
    h.extend(t.names.iter().cloned());
    h
}

fn write_csv_to<W: std::io::Write>(out: W, t: &Table, with_header: bool) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    if with_header {
        w.write_record(header(t))?;
    }
    let mut buf = ryu::Buffer::new();
    for i in 0..t.len() {
        w.write_field(t.run[i].to_string())?;
        w.write_field(&t.outcome[i])?;
        w.write_field(&t.failure[i])?;
        for c in &t.columns {
            match c {
                Column::UInt(v) => w.write_field(v[i].to_string()),
                Column::Float(v) => w.write_field(buf.format(v[i])),
                Column::Bool(v) => w.write_field(if v[i] { "true" } else { "false" }),
                Column::Text(v) => w.write_field(&v[i]),
            }?;
        }
        w.write_record(std::iter::empty::<&[u8]>())?;
    }
    w.flush()?;
    Ok(())
}

fn write_csv(path: &Path, t: &Table) -> Result<(), ReportError> {
    crate::output::atomic_write(path, |f| {
        write_csv_to(std::io::BufWriter::new(f), t, true).map_err(std::io::Error::other)
    })
}

/// Key-value metadata of `runs.parquet`: `quadctl.version`, `quadctl.campaign`, `quadctl.seed`,
/// `quadctl.base`, `quadctl.runs_planned` and `quadctl.units` (a JSON object column → unit, also
/// each field's `unit`; the columns it leaves out are dimensionless, counts, flags or text).
pub fn parquet_metadata(t: &Table, s: &Summary) -> Vec<(String, String)> {
    let units: serde_json::Map<String, serde_json::Value> = t
        .names
        .iter()
        .filter_map(|n| unit_of(n).map(|u| (n.clone(), u.into())))
        .collect();
    vec![
        ("quadctl.version".into(), s.quadctl_version.clone()),
        ("quadctl.campaign".into(), s.campaign.clone()),
        ("quadctl.seed".into(), s.seed.to_string()),
        ("quadctl.base".into(), s.base.clone()),
        ("quadctl.runs_planned".into(), s.runs_planned.to_string()),
        (
            "quadctl.units".into(),
            serde_json::Value::Object(units).to_string(),
        ),
    ]
}

fn write_parquet(path: &Path, t: &Table, s: &Summary) -> Result<(), ReportError> {
    use arrow_array::{
        ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt64Array,
    };
    use arrow_schema::{DataType, Field, Schema};
    use parquet::basic::Compression;
    use parquet::file::metadata::KeyValue;
    use parquet::file::properties::WriterProperties;
    let perr = |e: String| ReportError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    };
    // Text columns: null where there is none.
    let text = |v: &[String]| {
        Arc::new(StringArray::from_iter(
            v.iter().map(|s| (!s.is_empty()).then_some(s.as_str())),
        )) as ArrayRef
    };
    let mut fields = vec![
        Field::new("run", DataType::UInt64, false),
        Field::new("outcome", DataType::Utf8, false),
        Field::new("failure", DataType::Utf8, true),
    ];
    let mut cols: Vec<ArrayRef> = vec![
        Arc::new(UInt64Array::from(t.run.clone())),
        Arc::new(StringArray::from(t.outcome.clone())),
        text(&t.failure),
    ];
    for (n, c) in t.names.iter().zip(&t.columns) {
        let (ty, nullable, a): (DataType, bool, ArrayRef) = match c {
            Column::UInt(v) => (
                DataType::UInt64,
                false,
                Arc::new(UInt64Array::from(v.clone())),
            ),
            Column::Float(v) => (
                DataType::Float64,
                true,
                // One NaN bit pattern, so that a merge (through runs.csv) writes the same bytes.
                Arc::new(Float64Array::from_iter_values(
                    v.iter().map(|x| if x.is_nan() { f64::NAN } else { *x }),
                )),
            ),
            Column::Bool(v) => (
                DataType::Boolean,
                false,
                Arc::new(BooleanArray::from(v.clone())),
            ),
            Column::Text(v) => (DataType::Utf8, true, text(v)),
        };
        let mut f = Field::new(n, ty, nullable);
        if let Some(u) = unit_of(n) {
            f = f.with_metadata([("unit", u)]);
        }
        fields.push(f);
        cols.push(a);
    }
    // The metadata goes into the Parquet footer and into the Arrow schema (which pyarrow and
    // polars show as the schema's metadata).
    let meta = parquet_metadata(t, s);
    let schema = Arc::new(Schema::new_with_metadata(
        fields,
        meta.iter().cloned().collect::<arrow_schema::Metadata>(),
    ));
    let batch = RecordBatch::try_new(schema.clone(), cols).map_err(|e| perr(e.to_string()))?;
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_key_value_metadata(Some(
            meta.into_iter().map(|(k, v)| KeyValue::new(k, v)).collect(),
        ))
        .build();
    crate::output::atomic_write(path, |file| {
        let err = |e: parquet::errors::ParquetError| std::io::Error::other(e.to_string());
        let mut w = parquet::arrow::ArrowWriter::try_new(file, schema, Some(props)).map_err(err)?;
        w.write(&batch).map_err(err)?;
        w.close().map_err(err)?;
        Ok(())
    })
    .map_err(|e| match e {
        ReportError::Io { source, .. } => perr(source.to_string()),
        e => e,
    })
}

/// One campaign figure: scatter points (or histogram bars) and an optional line.
struct Plot<'a> {
    stem: &'a str,
    title: &'a str,
    xlabel: &'a str,
    ylabel: &'a str,
    points: &'a [(f64, f64)],
    line: &'a [(f64, f64)],
    bars: bool,
}

/// Draws a [`Plot`] into PNG and SVG; returns the SVG text.
fn figure(dir: &Path, p: &Plot<'_>) -> Result<String, ReportError> {
    crate::figures::write_png_svg(dir, p.stem, (800, 450), p)
}

impl crate::figures::Paint for Plot<'_> {
    fn paint<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String> {
        draw(
            root,
            self.title,
            self.xlabel,
            self.ylabel,
            self.points,
            self.line,
            self.bars,
        )
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xl: &str,
    yl: &str,
    pts: &[(f64, f64)],
    line: &[(f64, f64)],
    bars: bool,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let all: Vec<&(f64, f64)> = pts
        .iter()
        .chain(line)
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let (x0, x1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (y0, y1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    };
    let (y0, y1) = if y0.is_finite() && y1 > y0 {
        (y0.min(if bars { 0.0 } else { y0 }), y1)
    } else {
        (0.0, 1.0)
    };
    let (px, py) = ((x1 - x0) * 0.05, (y1 - y0) * 0.08);
    let xa = Axis::new(x0 - px, x1 + px, 8);
    let ya = Axis::new(y0 - py, y1 + py, 6);
    let (xfmt, yfmt) = (|v: &f64| xa.label(*v), |v: &f64| ya.label(*v));
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .margin_right(right_margin(&root, &xa.last_label(), 12))
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(xa.coord(), ya.coord())
        .map_err(e)?;
    c.configure_mesh()
        .x_desc(xl)
        .y_desc(yl)
        .label_style(("sans-serif", 12))
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .draw()
        .map_err(e)?;
    let blue = RGBColor(31, 119, 180);
    if bars {
        let w = if pts.len() > 1 {
            (pts[1].0 - pts[0].0) * 0.45
        } else {
            0.5
        };
        c.draw_series(
            pts.iter()
                .map(|p| Rectangle::new([(p.0 - w, 0.0), (p.0 + w, p.1)], blue.filled())),
        )
        .map_err(e)?;
    } else {
        c.draw_series(
            pts.iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|p| Circle::new(*p, 2, blue.mix(0.5).filled())),
        )
        .map_err(e)?;
    }
    if !line.is_empty() {
        let red = RGBColor(214, 39, 40);
        c.draw_series(LineSeries::new(line.to_vec(), red.stroke_width(2)))
            .map_err(e)?;
    }
    root.present().map_err(e)
}

fn histogram(v: &[f64], bins: usize) -> Vec<(f64, f64)> {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return Vec::new();
    }
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    let w = ((hi - lo) / bins as f64).max(1e-12);
    let mut c = vec![0.0; bins];
    for x in &v {
        c[(((x - lo) / w) as usize).min(bins - 1)] += 1.0;
    }
    c.iter()
        .enumerate()
        .map(|(i, n)| (lo + (i as f64 + 0.5) * w, *n))
        .collect()
}

/// The report lines on the runs that started and those rejected before t = 0.
fn started_lines(s: &Summary) -> String {
    let rejected: Vec<String> = s
        .outcomes_rejected
        .iter()
        .map(|(k, v)| format!("`{k}` {v}"))
        .collect();
    format!(
        "- started: {} of {} — **{:.1} %** could start (95 % {:.1} … {:.1} %); rejected before t = 0 (initial state outside the law's domain): {}{}\n- among the {} runs that flew: success rate **{:.1} %** (Wilson 95 % interval {:.1} … {:.1} %)\n",
        s.runs_started,
        s.runs_started + s.runs_rejected,
        100.0 * s.start_rate,
        100.0 * s.start_ci95[0],
        100.0 * s.start_ci95[1],
        s.runs_rejected,
        if rejected.is_empty() {
            String::new()
        } else {
            format!(" ({})", rejected.join(", "))
        },
        s.runs_started,
        100.0 * s.success_rate_started,
        100.0 * s.success_ci95_started[0],
        100.0 * s.success_ci95_started[1],
    )
}

/// The head of campaign.md: the counts and rates, the outcomes and the quantiles of the metrics.
fn summary_md(s: &Summary) -> String {
    let mut md = format!("# Campaign `{}`\n\n", s.campaign);
    let _ = writeln!(
        md,
        "- runs: {} of {} planned{}{}\n- tracked: {} — success rate **{:.1} %** (Wilson 95 % interval {:.1} … {:.1} %) over {}\n{}- throughput: {:.3e} drone-steps in {:.2} s = **{:.3e} drone-steps/s**{}\n",
        s.runs_done,
        s.runs_planned,
        if s.interrupted {
            " (**interrupted**: the finished runs are kept)"
        } else if !s.missing_runs.is_empty() {
            " (**incomplete**: runs missing)"
        } else {
            ""
        },
        if s.runs_invalid_draw > 0 {
            format!(
                "; {} invalid draws (outcome `invalid_draw`, counted apart, in no rate)",
                s.runs_invalid_draw
            )
        } else {
            String::new()
        },
        s.tracked,
        100.0 * s.success_rate,
        100.0 * s.success_ci95[0],
        100.0 * s.success_ci95[1],
        s.statistics_label(),
        started_lines(s),
        s.drone_steps,
        s.wall_seconds,
        s.drone_steps_per_second,
        if s.engine.is_empty() {
            String::new()
        } else {
            format!(" ({} engine)", s.engine)
        }
    );
    md.push_str("| outcome | runs | of which rejected before t = 0 |\n|---|---|---|\n");
    for (k, v) in &s.outcomes {
        let r = s.outcomes_rejected.get(k).copied().unwrap_or(0);
        let _ = writeln!(md, "| `{k}` | {v} | {r} |");
    }
    md.push_str("\n| metric | p5 | p25 | p50 | p75 | p95 |\n|---|---|---|---|---|---|\n");
    for (k, q) in &s.quantiles {
        let _ = writeln!(
            md,
            "| `{}` | {} | {} | {} | {} | {} |",
            k.replace('|', "\\|"),
            crate::readable(q[0]),
            crate::readable(q[1]),
            crate::readable(q[2]),
            crate::readable(q[3]),
            crate::readable(q[4])
        );
    }
    md
}

/// `log10` of each value; NaN for a value that is not positive.
fn log10(v: &[f64]) -> Vec<f64> {
    v.iter()
        .map(|x| if *x > 0.0 { x.log10() } else { f64::NAN })
        .collect()
}

/// The campaign's figures, drawn into `fdir`: `(file stem, title, SVG text)` of each.
fn campaign_figures(fdir: &Path, t: &Table) -> Result<Vec<(String, String, String)>, ReportError> {
    let mut figs = Vec::new();
    // A figure without a line: histogram bars, or a scatter.
    let mut plot = |stem: String,
                    title: String,
                    xlabel: &str,
                    ylabel: &str,
                    points: &[(f64, f64)],
                    bars: bool| {
        let svg = figure(
            fdir,
            &Plot {
                stem: &stem,
                title: &title,
                xlabel,
                ylabel,
                points,
                line: &[],
                bars,
            },
        )?;
        figs.push((stem, title, svg));
        Ok::<_, ReportError>(())
    };
    for (m, label) in [
        ("ev_norm_rms_window", "log10 RMS ‖e_v‖ (10–20 s)"),
        ("ez_rms_window_m", "log10 RMS e_z (m)"),
    ] {
        if let Some(c) = t.col(m) {
            plot(
                format!("hist_{m}"),
                format!("histogram of {label}"),
                label,
                "runs",
                &histogram(&log10(c), 30),
                true,
            )?;
        }
    }
    if let Some(ev) = t.col("ev_norm_rms_window").map(log10) {
        for (name, col) in t.floats().filter(|(n, _)| n.starts_with("param.")) {
            let pts: Vec<(f64, f64)> = col.iter().copied().zip(ev.iter().copied()).collect();
            let stem = format!(
                "ev_vs_{}",
                name.trim_start_matches("param.")
                    .replace(['[', ']', '.'], "_")
            );
            plot(
                stem,
                format!("RMS ‖e_v‖ vs {name}"),
                name,
                "log10 RMS ‖e_v‖",
                &pts,
                false,
            )?;
        }
    }
    if let Some(angle) = t.col("param.attitude_angle_deg") {
        let (title, svg) = success_map(fdir, t, angle)?;
        figs.push(("success_vs_attitude_angle".into(), title, svg));
    }
    Ok(figs)
}

/// The success map over the initial attitude error; returns its title and SVG text.
fn success_map(fdir: &Path, t: &Table, angle: &[f64]) -> Result<(String, String), ReportError> {
    // Success map over the initial attitude error: each run that started (1 = tracked) and
    // the rate per 10° among them. Runs rejected before t = 0 (outside the law's domain) are
    // not failures of the law and stay out; the title counts them.
    let started = t.started();
    let pts: Vec<(f64, f64)> = angle
        .iter()
        .zip(&t.outcome)
        .zip(&started)
        .filter(|(_, s)| **s)
        .map(|((a, o), _)| (*a, if o == "tracked" { 1.0 } else { 0.0 }))
        .collect();
    let rejected = started.iter().filter(|s| !**s).count();
    let title = "runs that started: tracked (1) or not (0) vs initial error; line: rate per 10°";
    let rate: Vec<(f64, f64)> = (0..18)
        .filter_map(|b| {
            let (lo, hi) = (10.0 * b as f64, 10.0 * (b + 1) as f64);
            let inb: Vec<f64> = pts
                .iter()
                .filter(|p| p.0 >= lo && p.0 < hi)
                .map(|p| p.1)
                .collect();
            (!inb.is_empty()).then(|| (lo + 5.0, inb.iter().sum::<f64>() / inb.len() as f64))
        })
        .collect();
    let svg = figure(
        fdir,
        &Plot {
            stem: "success_vs_attitude_angle",
            title,
            xlabel: "initial attitude error (deg)",
            ylabel: "tracked",
            points: &pts,
            line: &rate,
            bars: false,
        },
    )?;
    Ok((
        format!(
            "success map over the initial attitude error ({rejected} runs rejected before t = 0 left out)"
        ),
        svg,
    ))
}

/// Writes runs.csv, runs.parquet, summary.json, plots and campaign.md/html into `dir`; returns the
/// markdown.
pub fn write(dir: &Path, t: &Table, s: &Summary) -> Result<String, ReportError> {
    fs::create_dir_all(dir.join("figures")).map_err(io_err(dir))?;
    write_csv(&dir.join("runs.csv"), t)?;
    write_parquet(&dir.join("runs.parquet"), t, s)?;
    let p = dir.join("summary.json");
    crate::output::atomic_write_bytes(
        &p,
        (serde_json::to_string_pretty(s).expect("json") + "\n").as_bytes(),
    )?;

    let mut md = summary_md(s);
    let mut svgs: Vec<(String, String)> = Vec::new();
    for (stem, title, svg) in campaign_figures(&dir.join("figures"), t)? {
        let rel = format!("figures/{stem}.svg");
        let _ = writeln!(md, "\n![{title}]({rel})");
        svgs.push((rel, svg));
    }
    let p = dir.join("campaign.md");
    crate::output::atomic_write_bytes(&p, md.as_bytes())?;
    let refs: Vec<(&str, &str)> = svgs.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    let p = dir.join("campaign.html");
    crate::output::atomic_write_bytes(
        &p,
        md_to_html(&md, &refs, &format!("quadctl campaign {}", s.campaign)).as_bytes(),
    )?;
    Ok(md)
}
