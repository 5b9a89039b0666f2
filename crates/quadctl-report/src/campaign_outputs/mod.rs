//! Campaign outputs: one row per run in CSV and Parquet, a summary (success rate with a
//! Wilson 95 % interval, counts per outcome, quantiles of each metric), plots and a report. Works
//! on a columnar [`Table`] so that `quadctl campaign merge` can rebuild everything from shards.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use plotters::prelude::*;

use crate::figures::{Axis, right_margin};
use quadctl_sim::analysis::Metrics;
use quadctl_sim::campaign::{CampaignConfig, RunRow, wilson};
use quadctl_sim::metric_fields::{self, MetricKind};

use crate::report::md_to_html;
use crate::{ReportError, io_err};

mod files;
mod markdown;
mod plots;
mod summary;

use files::*;
pub use files::{ROW_CHECK, fnv1a64};
use markdown::*;
use plots::*;
pub use summary::*;

/// A run log read by [`Table::read_run_log`].
#[derive(Debug)]
pub struct LogRead {
    /// Its complete rows.
    pub table: Table,
    /// The length in bytes of the complete part (a partial last row after it is cut).
    pub valid: u64,
    /// Its rows end with their check ([`ROW_CHECK`]).
    pub checked: bool,
}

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
        Ok(Self::read_csv_checked(path)?.0)
    }

    /// [`Table::read_csv`], and the file's [`fnv1a64`] (what `summary.json` records as
    /// `runs_csv_fnv1a64`), from one read.
    pub fn read_csv_checked(path: &Path) -> Result<(Self, String), ReportError> {
        let bytes = fs::read(path).map_err(io_err(path))?;
        Ok((Self::parse_csv(path, &bytes, false)?.0, fnv1a64(&bytes)))
    }

    /// Reads a run log (`runlog.csv`, rows appended as runs finish): the rows up to the last
    /// complete one (a process killed while appending leaves a partial last row, which is
    /// dropped), and the length in bytes of that complete part. An empty file is no rows.
    pub fn read_log(path: &Path) -> Result<(Self, u64), ReportError> {
        let r = Self::read_run_log(path)?;
        Ok((r.table, r.valid))
    }

    /// [`Table::read_log`], and whether the log's rows carry their check ([`ROW_CHECK`], written
    /// by [`Table::log_bytes`]; a log of an older quadctl has none). A row whose check does not
    /// match its values is an error naming the row, its run and the file.
    pub fn read_run_log(path: &Path) -> Result<LogRead, ReportError> {
        let bytes = match fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(io_err(path)(e)),
        };
        if bytes.is_empty() {
            return Ok(LogRead {
                table: Table::default(),
                valid: 0,
                checked: false,
            });
        }
        let (table, valid, checked) = Self::parse_checked(path, &bytes, true)?;
        Ok(LogRead {
            table,
            valid,
            checked,
        })
    }

    fn parse_csv(path: &Path, bytes: &[u8], tolerant: bool) -> Result<(Self, u64), ReportError> {
        let (t, valid, _) = Self::parse_checked(path, bytes, tolerant)?;
        Ok((t, valid))
    }

    fn parse_checked(
        path: &Path,
        bytes: &[u8],
        tolerant: bool,
    ) -> Result<(Self, u64, bool), ReportError> {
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
        let checked = header.last().is_some_and(|h| h == ROW_CHECK);
        let names = header[3..header.len() - usize::from(checked)].to_vec();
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
            if checked {
                let n = rec.len();
                let want = rec.get(n.saturating_sub(1)).unwrap_or("");
                let got = row_check(rec.iter().take(n.saturating_sub(1)));
                if n != header.len() || want != got {
                    return Err(bad(format!(
                        "row {row} (line {} of the file, run `{}`) does not match its check `{ROW_CHECK}` (its values were changed or damaged after they were written); delete that line, and `--resume` runs that run again",
                        rec.position().map_or(row as u64 + 1, |p| p.line()),
                        quadctl_sim::text::quoted(rec.get(0).unwrap_or(""))
                    )));
                }
            }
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
            // A record ended by CR LF (a log converted to CRLF line ends) is read up to its CR:
            // its LF is part of it, or the log would be cut inside it at the next append.
            if bytes.get(valid as usize) == Some(&b'\n') {
                valid += 1;
            }
        }
        Ok((t, valid, checked))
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
        write_csv_to(&mut out, self, header, false).expect("writing to memory");
        out
    }

    /// The row bytes of a run log: those of `runs.csv`, each row ending with its check
    /// ([`ROW_CHECK`]) that [`Table::read_run_log`] verifies.
    pub fn log_bytes(&self, header: bool) -> Vec<u8> {
        let mut out = Vec::new();
        write_csv_to(&mut out, self, header, true).expect("writing to memory");
        out
    }

    /// Row `i` as `runs.csv` writes it (no header).
    pub fn row_bytes(&self, i: usize) -> Vec<u8> {
        self.pick(&[i]).csv_bytes(false)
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

/// Writes runs.csv, runs.parquet, summary.json, plots and campaign.md/html into `dir`; returns the
/// markdown.
pub fn write(dir: &Path, t: &Table, s: &Summary) -> Result<String, ReportError> {
    crate::output::create_dir_all(dir.join("figures")).map_err(io_err(dir))?;
    let check = write_csv(&dir.join("runs.csv"), t)?;
    write_parquet(&dir.join("runs.parquet"), t, s)?;
    let s = &Summary {
        runs_csv_fnv1a64: Some(check),
        ..s.clone()
    };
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
