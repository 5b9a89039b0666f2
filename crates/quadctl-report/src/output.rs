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
#[derive(Serialize)]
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

/// Writes `summary.json` (pretty JSON, non-finite numbers as null), whole or not at all ([`atomic_write`]).
pub fn write_summary(path: &Path, s: &Summary<'_>) -> Result<(), ReportError> {
    let text = serde_json::to_string_pretty(s).expect("metrics serialise");
    atomic_write_bytes(path, (text + "\n").as_bytes())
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
    write_csv(&dir.join("timeseries.csv"), ts)?;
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

/// `resolved.toml`: the exact configuration run, with the seed and the quadctl version.
pub fn write_resolved(path: &Path, sc: &Scenario, version: &str) -> Result<(), ReportError> {
    let text = format!(
        "# resolved by quadctl {version}; seed = {}; `quadctl run {}` reproduces this run\n{}",
        sc.seed,
        path.display(),
        sc.to_toml()
    );
    atomic_write_bytes(path, text.as_bytes())
}
