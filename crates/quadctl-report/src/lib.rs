//! # quadctl-report
//!
//! Everything quadctl writes: `timeseries.csv`, `summary.json`, `resolved.toml`, figures in the
//! spirit of the paper's Figs. 2–8 (PNG and SVG, plotters), the claims table of Section 5, and
//! markdown/HTML reports. Besides the CLI this is the only crate that touches the file system.

pub mod campaign;
pub mod claims;
pub mod compare;
pub mod figures;
pub mod output;
pub mod report;
pub mod sweep;

use std::path::PathBuf;

/// A failure to write an output, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write CSV {path}: {source}")]
    Csv { path: PathBuf, source: csv::Error },
    #[error("cannot read {path}: {message}")]
    Read { path: PathBuf, message: String },
    #[error("cannot draw figure {path}: {message}")]
    Plot { path: PathBuf, message: String },
}

pub(crate) fn io_err(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}
