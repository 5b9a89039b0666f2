//! The files of a campaign's rows: `runs.csv` and `runs.parquet` (with its metadata).

use super::*;

/// The header of `runs.csv` (and the column order of `runs.parquet`).
pub(super) fn header(t: &Table) -> Vec<String> {
    let mut h = vec!["run".to_string(), "outcome".into(), "failure".into()];
    h.extend(t.names.iter().cloned());
    h
}

/// The last column of a run log: each row's [`fnv1a64`] of its other fields, so that a value
/// changed after it was written (a flipped digit) is found and named.
pub const ROW_CHECK: &str = "row_fnv1a64";

/// FNV-1a (64 bit) of `bytes`, as 16 hex digits: a check against accidental change (a damaged
/// disk, an edit), not against tampering.
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h = Fnv1a64::default();
    h.update(bytes);
    h.hex()
}

/// FNV-1a (64 bit) fed in pieces: [`fnv1a64`] of everything given to [`Fnv1a64::update`].
struct Fnv1a64(u64);

impl Default for Fnv1a64 {
    fn default() -> Self {
        Fnv1a64(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a64 {
    fn update(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

/// The check of one row's fields: [`fnv1a64`] of them joined by the unit separator (0x1F), so
/// that it does not depend on the CSV's quoting.
pub(super) fn row_check<'a>(fields: impl IntoIterator<Item = &'a str>) -> String {
    let mut joined = Vec::new();
    for (k, f) in fields.into_iter().enumerate() {
        if k > 0 {
            joined.push(0x1f);
        }
        joined.extend_from_slice(f.as_bytes());
    }
    fnv1a64(&joined)
}

/// Row `i`'s fields as runs.csv writes them.
fn fields(t: &Table, i: usize, buf: &mut ryu::Buffer) -> Vec<String> {
    let mut f = vec![
        t.run[i].to_string(),
        t.outcome[i].clone(),
        t.failure[i].clone(),
    ];
    for c in &t.columns {
        f.push(match c {
            Column::UInt(v) => v[i].to_string(),
            Column::Float(v) => buf.format(v[i]).to_string(),
            Column::Bool(v) => (if v[i] { "true" } else { "false" }).to_string(),
            Column::Text(v) => v[i].clone(),
        });
    }
    f
}

/// Writes `t` as CSV; with `checked`, each row ends with its [`ROW_CHECK`] (the run log).
pub(super) fn write_csv_to<W: std::io::Write>(
    out: W,
    t: &Table,
    with_header: bool,
    checked: bool,
) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    if with_header {
        let mut h = header(t);
        if checked {
            h.push(ROW_CHECK.into());
        }
        w.write_record(h)?;
    }
    let mut buf = ryu::Buffer::new();
    for i in 0..t.len() {
        let mut f = fields(t, i, &mut buf);
        if checked {
            let c = row_check(f.iter().map(String::as_str));
            f.push(c);
        }
        w.write_record(&f)?;
    }
    w.flush()?;
    Ok(())
}

/// Writes `runs.csv`; returns its [`fnv1a64`].
pub(super) fn write_csv(path: &Path, t: &Table) -> Result<String, ReportError> {
    /// A writer that hashes what passes through it ([`fnv1a64`] of the file).
    struct Hashing<W> {
        inner: W,
        h: Fnv1a64,
    }
    impl<W: std::io::Write> std::io::Write for Hashing<W> {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            let n = self.inner.write(buf)?;
            self.h.update(&buf[..n]);
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            self.inner.flush()
        }
    }
    let mut hash = String::new();
    crate::output::atomic_write(path, |f| {
        let mut w = Hashing {
            inner: std::io::BufWriter::new(f),
            h: Fnv1a64::default(),
        };
        write_csv_to(&mut w, t, true, false).map_err(std::io::Error::other)?;
        hash = w.h.hex();
        Ok(())
    })?;
    Ok(hash)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_has_the_published_values() {
        // The FNV reference vectors (Fowler, Noll, Vo: "FNV-1a", 64 bit).
        assert_eq!(fnv1a64(b""), "cbf29ce484222325");
        assert_eq!(fnv1a64(b"a"), "af63dc4c8601ec8c");
        assert_eq!(fnv1a64(b"foobar"), "85944171f73967e8");
        // A row's check does not depend on quoting, and changes with any one field.
        assert_eq!(row_check(["1", "a,b"]), fnv1a64(b"1\x1fa,b"));
        assert_ne!(row_check(["12", "3"]), row_check(["1", "23"]));
    }
}
