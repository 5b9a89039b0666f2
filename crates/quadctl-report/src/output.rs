//! The files of one run: `timeseries.csv`, `summary.json`, `resolved.toml`.
//!
//! ```
//! use quadctl_report::{figures, output};
//! use quadctl_sim::{analysis, presets};
//!
//! // The paper's scenario, cut to 0.2 s.
//! let set = ["sim.t_final_s=0.2".to_string(), "metrics.steady_window_s=[0.1,0.2]".to_string()];
//! let sc = presets::load("xian2015", &set)?;
//! let run = analysis::simulate(&sc)?;
//! assert!(run.outcome.error.is_none());
//!
//! let dir = std::env::temp_dir().join(format!("quadctl-report-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! output::write_csv(&dir.join("timeseries.csv"), &run.series)?;
//! let summary = output::Summary {
//!     scenario: &sc.name,
//!     quadctl_version: "doc",
//!     seed: sc.seed,
//!     metrics: &run.metrics,
//! };
//! output::write_summary(&dir.join("summary.json"), &summary)?;
//! output::write_resolved(&dir.join("resolved.toml"), &sc, "doc")?;
//! let svg = figures::write(&figures::paper_figures(&run.series, &sc.name)[0], &dir)?;
//!
//! // One CSV row per recorded sample (1 kHz, both ends), after the header.
//! let csv = std::fs::read_to_string(dir.join("timeseries.csv"))?;
//! assert!(csv.starts_with("t,"));
//! assert_eq!(csv.lines().count(), 1 + run.series.len());
//! let json: serde_json::Value =
//!     serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json"))?)?;
//! assert_eq!((json["scenario"].as_str(), json["completed"].as_bool()), (Some("xian2015"), Some(true)));
//! // `resolved.toml` reads back as the scenario that ran.
//! let resolved = std::fs::read_to_string(dir.join("resolved.toml"))?;
//! assert_eq!(quadctl_sim::Scenario::from_toml(&resolved)?, sc);
//! assert!(svg.starts_with("<svg"));
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fs;
use std::path::Path;

use quadctl_sim::TimeSeries;
use quadctl_sim::analysis::Metrics;
use quadctl_sim::config::Scenario;
use serde::Serialize;

use crate::{ReportError, io_err};

/// The sibling a file is written to before it is renamed into place: `NAME.partial`.
pub fn partial_path(path: &Path) -> std::path::PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// Writes `path` whole or not at all: `write` fills the sibling `NAME.partial`, which is synced
/// and renamed over `path`. On an error (a full disk) the partial file is removed and `path` keeps
/// its previous content.
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&mut fs::File) -> std::io::Result<()>,
) -> Result<(), ReportError> {
    let tmp = partial_path(path);
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        write(&mut f)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)?;
        // The rename itself made durable.
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            let _ = fs::File::open(dir).and_then(|d| d.sync_all());
        }
        Ok(())
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        io_err(path)(e)
    })
}

/// [`atomic_write`] of bytes.
pub fn atomic_write_bytes(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    use std::io::Write;
    atomic_write(path, |f| f.write_all(bytes))
}

/// Writes a time series as CSV with a header row (shortest round-trip float formatting), whole or
/// not at all ([`atomic_write`]).
pub fn write_csv(path: &Path, ts: &TimeSeries) -> Result<(), ReportError> {
    atomic_write(path, |f| {
        write_ts(std::io::BufWriter::with_capacity(1 << 20, f), ts).map_err(std::io::Error::other)
    })
}

fn write_ts<W: std::io::Write>(out: W, ts: &TimeSeries) -> Result<(), csv::Error> {
    let mut w = csv::WriterBuilder::new().from_writer(out);
    w.write_record(&ts.names)?;
    // ryu: the shortest text that round-trips, ~4× faster than `Display` on 10⁶ cells.
    let mut buf = ryu::Buffer::new();
    for i in 0..ts.len() {
        for c in &ts.cols {
            w.write_field(buf.format(c[i]))?;
        }
        w.write_record(std::iter::empty::<&[u8]>())?;
    }
    w.flush()?;
    Ok(())
}

/// `summary.json`: the scenario's name, how the run ended and its metrics.
#[derive(Serialize, schemars::JsonSchema)]
pub struct Summary<'a> {
    /// The scenario's name.
    pub scenario: &'a str,
    /// Version of quadctl that ran it.
    pub quadctl_version: &'a str,
    /// The scenario's seed.
    pub seed: u64,
    #[serde(flatten)]
    /// The run's metrics, written flat beside the fields above.
    pub metrics: &'a Metrics,
}

/// The JSON Schema (draft 2020-12) of `summary.json`, derived from [`Summary`] and
/// [`Metrics`]: their doc comments are the descriptions. Every number may also be `null`
/// ([`write_summary`] writes a non-finite number as null: a metric that could not be computed).
pub fn summary_schema() -> serde_json::Value {
    fn nullable_numbers(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                if m.get("type").and_then(|t| t.as_str()) == Some("number") {
                    m.insert("type".into(), serde_json::json!(["number", "null"]));
                }
                m.values_mut().for_each(nullable_numbers);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(nullable_numbers),
            _ => {}
        }
    }
    let mut v =
        serde_json::to_value(schemars::schema_for!(Summary<'static>)).expect("a schema serialises");
    nullable_numbers(&mut v);
    if let Some(m) = v.as_object_mut() {
        m.insert(
            "description".into(),
            serde_json::json!(
                "summary.json of `quadctl run` (and of each run of compare, sweep and campaign replay): the scenario, the quadctl version, the seed and the run's metrics, flat. Non-finite numbers are written as null; a metric that could not be computed is null and named in `not_computed` with the reason. Quaternions are scalar first; R(q) maps world to body."
            ),
        );
    }
    v
}

/// Writes `summary.json` (pretty JSON, non-finite numbers as null), whole or not at all ([`atomic_write`]).
pub fn write_summary(path: &Path, s: &Summary<'_>) -> Result<(), ReportError> {
    let text = serde_json::to_string_pretty(s).expect("metrics serialise");
    atomic_write_bytes(path, (text + "\n").as_bytes())
}

/// The quaternion convention, as the data files state it (Parquet metadata `quadctl.quaternion`).
pub const QUATERNION_CONVENTION: &str = "unit quaternions scalar first, q = [q0, q1, q2, q3] (columns q0..q3, qd0..qd3); R(q) maps world to body (Xian et al., eq. (3))";

/// Rows per Parquet row group of a time series (bounds the memory of a copy to 64 Ki rows).
const SERIES_ROW_GROUP: usize = 1 << 16;

/// `timeseries.parquet`: the columns of `timeseries.csv` as Float64 (Snappy), with key-value
/// metadata `quadctl.version`, `quadctl.scenario`, `quadctl.seed` and `quadctl.quaternion`
/// ([`QUATERNION_CONVENTION`]). Written in row groups of 65 536 rows.
pub fn write_timeseries_parquet(
    path: &Path,
    ts: &TimeSeries,
    sc: &Scenario,
    version: &str,
) -> Result<(), ReportError> {
    use crate::parquet_file::{ParquetColumn, Values, write_parquet};
    let meta: Vec<(String, String)> = vec![
        ("quadctl.version".into(), version.into()),
        ("quadctl.scenario".into(), sc.name.clone()),
        ("quadctl.seed".into(), sc.seed.to_string()),
        ("quadctl.quaternion".into(), QUATERNION_CONVENTION.into()),
    ];
    let columns: Vec<ParquetColumn<'_>> = ts
        .names
        .iter()
        .zip(&ts.cols)
        .map(|(n, c)| ParquetColumn {
            name: n,
            unit: None,
            nullable: false,
            values: Values::F64(c),
        })
        .collect();
    write_parquet(path, &columns, meta, SERIES_ROW_GROUP)
}

/// How a run's time series is written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SeriesFormat {
    /// `timeseries.csv`.
    #[default]
    Csv,
    /// `timeseries.parquet`.
    Parquet,
}

/// [`write_run`] with the time series in `format`.
pub fn write_run_as(
    dir: &Path,
    sc: &Scenario,
    ts: &TimeSeries,
    metrics: &Metrics,
    version: &str,
    format: SeriesFormat,
) -> Result<(), ReportError> {
    match format {
        SeriesFormat::Csv => write_csv(&dir.join("timeseries.csv"), ts)?,
        SeriesFormat::Parquet => {
            write_timeseries_parquet(&dir.join("timeseries.parquet"), ts, sc, version)?
        }
    }
    write_summary(
        &dir.join("summary.json"),
        &Summary {
            scenario: &sc.name,
            quadctl_version: version,
            seed: sc.seed,
            metrics,
        },
    )?;
    write_resolved(&dir.join("resolved.toml"), sc, version)
}

/// The files of one run in `dir` (which exists): `timeseries.csv`, `summary.json` and
/// `resolved.toml` — what `quadctl run` and `quadctl.run(..., out=)` write.
pub fn write_run(
    dir: &Path,
    sc: &Scenario,
    ts: &TimeSeries,
    metrics: &Metrics,
    version: &str,
) -> Result<(), ReportError> {
    write_run_as(dir, sc, ts, metrics, version, SeriesFormat::Csv)
}

/// A directory name for `name` that is safe in a shell and a URL: `+` becomes `plus`, `%`
/// `pct`, and anything but ASCII letters, digits, `.`, `_` and `-` a `-`
/// (`mass-inertia+30%` → `mass-inertia-plus30pct`).
pub fn safe_dir_name(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        match c {
            '+' => out.push_str(if out.ends_with('-') { "plus" } else { "-plus" }),
            '%' => out.push_str("pct"),
            c if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') => out.push(c),
            _ => out.push('-'),
        }
    }
    if out.is_empty() || out.starts_with('.') {
        out.insert(0, '_');
    }
    out
}

/// Whether directories may still be created ([`close_dirs`] sets it). A mutex, not a flag: a
/// creation in progress ends before [`close_dirs`] returns.
static DIRS_CLOSED: std::sync::Mutex<bool> = std::sync::Mutex::new(false);

/// Runs `f` unless [`close_dirs`] was called (then `Interrupted`).
fn while_open(f: impl FnOnce() -> std::io::Result<()>) -> std::io::Result<()> {
    let closed = DIRS_CLOSED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if *closed {
        return Err(std::io::Error::new(
            std::io::ErrorKind::Interrupted,
            "the process is ending",
        ));
    }
    f()
}

/// `std::fs::create_dir_all`, refused once [`close_dirs`] was called. Every directory the
/// writers create goes through it (or [`create_dir`]): a process that a signal ends closes
/// them and then removes its staging directory, which nothing can then create again.
pub fn create_dir_all(path: impl AsRef<Path>) -> std::io::Result<()> {
    while_open(|| fs::create_dir_all(path))
}

/// `std::fs::create_dir` (the parent must exist), refused once [`close_dirs`] was called.
pub fn create_dir(path: impl AsRef<Path>) -> std::io::Result<()> {
    while_open(|| fs::create_dir(path))
}

/// From now on [`create_dir_all`] and [`create_dir`] create nothing; one in progress has ended
/// when this returns.
pub fn close_dirs() {
    *DIRS_CLOSED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner) = true;
}

/// The marker in a staging directory's name (see [`staging_dir`]).
pub const STAGING: &str = ".quadctl-partial-";

/// The sibling directory a command writes its outputs into before it renames it to `dir`
/// (`out/` → `.out.quadctl-partial-PID-NANOS/`), so that no half-written `dir` ever looks complete.
pub fn staging_dir(dir: &Path) -> std::path::PathBuf {
    let name = dir
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    // The process id and the clock: unique also between hosts sharing a file system.
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() % 1_000_000_000_000);
    dir.with_file_name(format!(".{name}{STAGING}{}-{nanos}", std::process::id()))
}

/// `path` as it will be once its staging directory (if it is in one) is renamed to its final
/// name: what files that name their own path (`resolved.toml`) say.
pub fn shown(path: &Path) -> std::path::PathBuf {
    path.components()
        .map(|c| {
            let s = c.as_os_str().to_string_lossy();
            match (s.strip_prefix('.'), s.find(STAGING)) {
                (Some(_), Some(i)) if i > 0 => std::ffi::OsString::from(&s[1..i]),
                _ => c.as_os_str().to_os_string(),
            }
        })
        .collect()
}

/// `resolved.toml`: the exact configuration run, with the seed and the quadctl version.
pub fn write_resolved(path: &Path, sc: &Scenario, version: &str) -> Result<(), ReportError> {
    let text = format!(
        "# resolved by quadctl {version}; seed = {}; `quadctl run {}` reproduces this run\n{}",
        sc.seed,
        shown(path).display(),
        sc.to_toml()
    );
    atomic_write_bytes(path, text.as_bytes())
}

/// What a command flew besides its scenario (its `--set` overrides and `--vehicle`), written
/// into outputs whose tables would otherwise not say it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Given<'a> {
    /// The `--set` assignments, as given.
    pub set: &'a [String],
    /// The `--vehicle`, as given.
    pub vehicle: Option<&'a str>,
}

impl Given<'_> {
    /// A markdown paragraph naming the overrides and the vehicle (empty when there are none).
    pub fn markdown(&self) -> String {
        let code = |s: &str| format!("`{}`", s.replace('`', "'"));
        let mut parts = Vec::new();
        if !self.set.is_empty() {
            let set: Vec<String> = self.set.iter().map(|a| code(a)).collect();
            parts.push(format!("`--set` {}", set.join(", ")));
        }
        if let Some(v) = self.vehicle {
            parts.push(format!("`--vehicle` {}", code(v)));
        }
        if parts.is_empty() {
            String::new()
        } else {
            format!(
                "**Flown with** {}: every number below is of the runs as flown.\n\n",
                parts.join("; ")
            )
        }
    }

    /// `set` (a list) and `vehicle` (a string or null), for the outputs' JSON.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({ "set": self.set, "vehicle": self.vehicle })
    }
}
