//! The files of a campaign's rows: `runs.csv` and `runs.parquet` (with its metadata).

use super::*;

/// The header of `runs.csv` (and the column order of `runs.parquet`).
pub(super) fn header(t: &Table) -> Vec<String> {
    let mut h = vec!["run".to_string(), "outcome".into(), "failure".into()];
    h.extend(t.names.iter().cloned());
    h
}

pub(super) fn write_csv_to<W: std::io::Write>(
    out: W,
    t: &Table,
    with_header: bool,
) -> Result<(), csv::Error> {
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

pub(super) fn write_csv(path: &Path, t: &Table) -> Result<(), ReportError> {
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

/// Rows per row group of `runs.parquet` (Parquet's default; a campaign of fewer runs is one).
pub(super) const RUNS_ROW_GROUP: usize = 1 << 20;

pub(super) fn write_parquet(path: &Path, t: &Table, s: &Summary) -> Result<(), ReportError> {
    use crate::parquet_file::{ParquetColumn, Values};
    // One NaN bit pattern, so that a merge (through runs.csv) writes the same bytes.
    let floats: Vec<Vec<f64>> = t
        .columns
        .iter()
        .filter_map(|c| match c {
            Column::Float(v) => Some(
                v.iter()
                    .map(|x| if x.is_nan() { f64::NAN } else { *x })
                    .collect(),
            ),
            _ => None,
        })
        .collect();
    let mut floats = floats.iter();
    let mut columns = vec![
        ParquetColumn {
            name: "run",
            unit: None,
            nullable: false,
            values: Values::U64(&t.run),
        },
        ParquetColumn {
            name: "outcome",
            unit: None,
            nullable: false,
            values: Values::Text(&t.outcome),
        },
        // Text columns: null where there is none.
        ParquetColumn {
            name: "failure",
            unit: None,
            nullable: true,
            values: Values::Text(&t.failure),
        },
    ];
    for (n, c) in t.names.iter().zip(&t.columns) {
        let (nullable, values) = match c {
            Column::UInt(v) => (false, Values::U64(v)),
            Column::Float(_) => (
                true,
                Values::F64(floats.next().expect("one per float column")),
            ),
            Column::Bool(v) => (false, Values::Bool(v)),
            Column::Text(v) => (true, Values::Text(v)),
        };
        columns.push(ParquetColumn {
            name: n,
            unit: unit_of(n),
            nullable,
            values,
        });
    }
    crate::parquet_file::write_parquet(path, &columns, parquet_metadata(t, s), RUNS_ROW_GROUP)
}
