//! The files of one run: `timeseries.csv`, `summary.json`, `resolved.toml`.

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
    let cerr = |e| e;
    let mut w = csv::WriterBuilder::new().from_writer(out);
    w.write_record(&ts.names).map_err(cerr)?;
    // ryu: the shortest text that round-trips, ~4× faster than `Display` on 10⁶ cells.
    let mut buf = ryu::Buffer::new();
    for i in 0..ts.len() {
        for c in &ts.cols {
            w.write_field(buf.format(c[i])).map_err(cerr)?;
        }
        w.write_record(std::iter::empty::<&[u8]>()).map_err(cerr)?;
    }
    w.flush()?;
    Ok(())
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
    atomic_write_bytes(path, (text + "\n").as_bytes())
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
