//! # quadctl-report
//!
//! Everything quadctl writes: `timeseries.csv`, `summary.json`, `resolved.toml`, figures in the
//! spirit of the paper's Figs. 2–8 (PNG and SVG, plotters), the claims table of Section 5, and
//! markdown/HTML reports. Besides the CLI this is the only crate that touches the file system.
#![warn(missing_docs)]

pub mod campaign_outputs;
pub mod claims;
pub mod compare_outputs;
pub mod figures;
pub mod output;
mod parquet_file;
pub mod paths;
pub mod report;
pub mod sweep_outputs;
pub mod tune_outputs;

use std::path::PathBuf;

/// A failure to write an output, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Creating, writing, syncing or renaming a file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Writing a CSV file failed.
    #[error("cannot write CSV {path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The CSV writer's error.
        source: csv::Error,
    },
    /// A file read back (`runs.csv`, a run log) is malformed.
    #[error("cannot read {path}: {message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// plotters could not draw or encode a figure.
    #[error("cannot draw figure {path}: {message}")]
    Plot {
        /// The figure file (PNG or SVG).
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
}

pub(crate) fn io_err(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A CSV file of text rows under `header`.
pub(crate) fn write_rows_csv(
    path: &std::path::Path,
    header: &[String],
    rows: &[Vec<String>],
) -> Result<(), ReportError> {
    let cerr = |source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_path(path).map_err(cerr)?;
    w.write_record(header).map_err(cerr)?;
    for r in rows {
        w.write_record(r).map_err(cerr)?;
    }
    w.flush().map_err(io_err(path))
}

/// The head of a markdown table: the `lead` cells as they are, one `` `name` `` cell per name,
/// then the separator row.
pub(crate) fn md_table_header(lead: &[&str], names: &[String]) -> String {
    let mut md = String::from("|");
    for c in lead {
        md.push_str(&format!(" {c} |"));
    }
    for n in names {
        md.push_str(&format!(" `{n}` |"));
    }
    md.push_str("\n|");
    md.push_str(&"---|".repeat(lead.len() + names.len()));
    md.push('\n');
    md
}

/// A number in a markdown table: `decimals` fixed decimals, scientific with one fewer for
/// magnitudes below 1e-2 or from 1e4 on, "—" for NaN.
pub(crate) fn fmt_cell(v: f64, decimals: usize) -> String {
    if v.is_nan() {
        "—".into()
    } else if v != 0.0 && (v.abs() < 1e-2 || v.abs() >= 1e4) {
        format!("{v:.*e}", decimals - 1)
    } else {
        format!("{v:.decimals$}")
    }
}

/// A number for a reader: four significant digits in plain notation from 0.001 to 99 999
/// (`0.01234`, `12.35`, `1235`), scientific outside it (`1.235e-5`), `—` for NaN.
pub fn readable(x: f64) -> String {
    if x.is_nan() {
        return "—".into();
    }
    if x == 0.0 || x.is_infinite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        let digits = 3 - a.log10().floor() as i32;
        let t = format!("{x:.*}", digits.max(0) as usize);
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    } else {
        let t = format!("{x:.3e}");
        // 1.200e-5 → 1.2e-5
        match t.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => t,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::readable;

    #[test]
    fn readable_numbers() {
        for (x, s) in [
            (0.012346, "0.01235"),
            (12.3456, "12.35"),
            (1234.56, "1235"),
            (99999.0, "99999"),
            (1.0, "1"),
            (-0.5, "-0.5"),
            (1.2e-5, "1.2e-5"),
            (3.4567e7, "3.457e7"),
            (0.0, "0"),
            (f64::NAN, "—"),
        ] {
            assert_eq!(readable(x), s, "{x}");
        }
        // Round-trips to within the four digits shown.
        for x in [0.0012345f64, 0.98765, 5.5555, 77777.7, 1.5e-9] {
            let y: f64 = readable(x).parse().unwrap();
            assert!(((y - x) / x).abs() < 5e-4, "{x} -> {y}");
        }
    }
}
