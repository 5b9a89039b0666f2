//! The files of one run: `timeseries.csv`, `summary.json`, `resolved.toml`.

use std::fs;
use std::path::Path;

use quadctl_sim::TimeSeries;
use quadctl_sim::analysis::Metrics;
use quadctl_sim::config::Scenario;
use serde::Serialize;

use crate::{ReportError, io_err};

/// Writes a time series as CSV with a header row (shortest round-trip float formatting).
pub fn write_csv(path: &Path, ts: &TimeSeries) -> Result<(), ReportError> {
    let cerr = |source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::WriterBuilder::new().from_path(path).map_err(cerr)?;
    w.write_record(&ts.names).map_err(cerr)?;
    // ryu: the shortest text that round-trips, ~4× faster than `Display` on 10⁶ cells.
    let mut buf = ryu::Buffer::new();
    for i in 0..ts.len() {
        for c in &ts.cols {
            w.write_field(buf.format(c[i])).map_err(cerr)?;
        }
        w.write_record(std::iter::empty::<&[u8]>()).map_err(cerr)?;
    }
    w.flush().map_err(io_err(path))
}

/// `summary.json`: the scenario's name, how the run ended and its metrics.
#[derive(Serialize)]
pub struct Summary<'a> {
    pub scenario: &'a str,
    pub quadctl_version: &'a str,
    pub seed: u64,
    #[serde(flatten)]
    pub metrics: &'a Metrics,
}

pub fn write_summary(path: &Path, s: &Summary<'_>) -> Result<(), ReportError> {
    let text = serde_json::to_string_pretty(s).expect("metrics serialise");
    fs::write(path, text + "\n").map_err(io_err(path))
}

/// `resolved.toml`: the exact configuration run, with the seed and the quadctl version.
pub fn write_resolved(path: &Path, sc: &Scenario, version: &str) -> Result<(), ReportError> {
    let text = format!(
        "# resolved by quadctl {version}; seed = {}; `quadctl run {}` reproduces this run\n{}",
        sc.seed,
        path.display(),
        sc.to_toml()
    );
    fs::write(path, text).map_err(io_err(path))
}
