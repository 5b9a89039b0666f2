//! The one Parquet writer: typed columns (Snappy), the key-value metadata in the footer and in the
//! Arrow schema (which pyarrow and polars show as the schema's metadata), a column's unit as its
//! field's `unit`, written in row groups of a given number of rows.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use crate::ReportError;

/// One column's values (all columns of a file have the same length).
#[derive(Clone, Copy)]
pub(crate) enum Values<'a> {
    /// Float64.
    F64(&'a [f64]),
    /// UInt64.
    U64(&'a [u64]),
    /// Boolean.
    Bool(&'a [bool]),
    /// Utf8; in a nullable column an empty string is written as null.
    Text(&'a [String]),
}

impl Values<'_> {
    fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::U64(v) => v.len(),
            Values::Bool(v) => v.len(),
            Values::Text(v) => v.len(),
        }
    }
}

/// A column of a Parquet file: its name, unit (field metadata `unit`), whether it may hold nulls,
/// and its values.
pub(crate) struct ParquetColumn<'a> {
    pub name: &'a str,
    pub unit: Option<&'a str>,
    pub nullable: bool,
    pub values: Values<'a>,
}

impl ParquetColumn<'_> {
    fn field(&self) -> Field {
        let ty = match self.values {
            Values::F64(_) => DataType::Float64,
            Values::U64(_) => DataType::UInt64,
            Values::Bool(_) => DataType::Boolean,
            Values::Text(_) => DataType::Utf8,
        };
        let f = Field::new(self.name, ty, self.nullable);
        match self.unit {
            Some(u) => f.with_metadata([("unit", u)]),
            None => f,
        }
    }

    /// Rows `r` of the column as an Arrow array.
    fn array(&self, r: std::ops::Range<usize>) -> ArrayRef {
        match self.values {
            Values::F64(v) => Arc::new(Float64Array::from(v[r].to_vec())),
            Values::U64(v) => Arc::new(UInt64Array::from(v[r].to_vec())),
            Values::Bool(v) => Arc::new(BooleanArray::from(v[r].to_vec())),
            Values::Text(v) if self.nullable => Arc::new(StringArray::from_iter(
                v[r].iter().map(|s| (!s.is_empty()).then_some(s.as_str())),
            )),
            Values::Text(v) => Arc::new(StringArray::from_iter_values(v[r].iter())),
        }
    }
}

/// Writes `columns` to `path` (atomically: [`crate::output::atomic_write`]) with the key-value
/// metadata `meta`, in row groups of `row_group` rows (one, empty, for no rows).
pub(crate) fn write_parquet(
    path: &Path,
    columns: &[ParquetColumn<'_>],
    meta: Vec<(String, String)>,
    row_group: usize,
) -> Result<(), ReportError> {
    let rows = columns.first().map_or(0, |c| c.values.len());
    assert!(
        columns.iter().all(|c| c.values.len() == rows),
        "columns of one length"
    );
    let schema = Arc::new(Schema::new_with_metadata(
        columns.iter().map(ParquetColumn::field).collect::<Vec<_>>(),
        meta.iter().cloned().collect::<arrow_schema::Metadata>(),
    ));
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_max_row_group_row_count(Some(row_group))
        .set_key_value_metadata(Some(
            meta.into_iter().map(|(k, v)| KeyValue::new(k, v)).collect(),
        ))
        .build();
    crate::output::atomic_write(path, |file| {
        let err = |e: String| std::io::Error::other(e);
        let mut w = parquet::arrow::ArrowWriter::try_new(file, schema.clone(), Some(props))
            .map_err(|e| err(e.to_string()))?;
        let mut start = 0;
        loop {
            let end = (start + row_group).min(rows);
            let cols = columns.iter().map(|c| c.array(start..end)).collect();
            let batch =
                RecordBatch::try_new(schema.clone(), cols).map_err(|e| err(e.to_string()))?;
            w.write(&batch).map_err(|e| err(e.to_string()))?;
            w.flush().map_err(|e| err(e.to_string()))?;
            if end == rows {
                break;
            }
            start = end;
        }
        w.close().map_err(|e| err(e.to_string()))?;
        Ok(())
    })
}
