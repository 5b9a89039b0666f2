//! The one Parquet writer: typed columns (Snappy), the key-value metadata in the footer and in the
//! Arrow schema (which pyarrow and polars show as the schema's metadata), a column's unit as its
//! field's `unit`, written in row groups of a given number of rows.
//!
//! Written with the parquet crate's column writers, without its Arrow layer (which compiles the
//! Arrow kernels: most of this crate's build). The Arrow schema that Arrow readers take a file's
//! field metadata from is the footer entry `ARROW:schema`, encoded here as the Arrow writer does:
//! an IPC `Message` (a flatbuffer, Arrow's `Schema.fbs`/`Message.fbs`) behind the legacy length
//! prefix, in base64.

use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Compression, ConvertedType, LogicalType, Repetition, Type as Physical};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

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
    /// The Parquet schema node: the physical and logical types the Arrow writer gives Float64,
    /// UInt64, Boolean and Utf8.
    fn node(&self) -> parquet::errors::Result<Type> {
        let (physical, logical, converted) = match self.values {
            Values::F64(_) => (Physical::DOUBLE, None, ConvertedType::NONE),
            Values::U64(_) => (
                Physical::INT64,
                Some(LogicalType::integer(64, false)),
                ConvertedType::UINT_64,
            ),
            Values::Bool(_) => (Physical::BOOLEAN, None, ConvertedType::NONE),
            Values::Text(_) => (
                Physical::BYTE_ARRAY,
                Some(LogicalType::String),
                ConvertedType::UTF8,
            ),
        };
        let repetition = if self.nullable {
            Repetition::OPTIONAL
        } else {
            Repetition::REQUIRED
        };
        Type::primitive_type_builder(self.name, physical)
            .with_repetition(repetition)
            .with_logical_type(logical)
            .with_converted_type(converted)
            .build()
    }

    /// Writes rows `r` of the column to the row group's next column.
    fn write(
        &self,
        w: &mut parquet::file::writer::SerializedColumnWriter<'_>,
        r: std::ops::Range<usize>,
    ) -> parquet::errors::Result<()> {
        // Definition levels of a nullable column: 0 for a null (an empty string of a Utf8
        // column), 1 for a value; a column without nulls has none.
        let null = |i: usize| matches!(self.values, Values::Text(v) if v[i].is_empty());
        let def: Option<Vec<i16>> = self
            .nullable
            .then(|| r.clone().map(|i| i16::from(!null(i))).collect());
        let def = def.as_deref();
        match self.values {
            Values::F64(v) => w.typed::<DoubleType>().write_batch(&v[r], def, None)?,
            // UInt64 is stored as INT64 with the same bits (the logical type says unsigned).
            Values::U64(v) => {
                let bits: Vec<i64> = v[r].iter().map(|&x| x as i64).collect();
                w.typed::<Int64Type>().write_batch(&bits, def, None)?
            }
            Values::Bool(v) => w.typed::<BoolType>().write_batch(&v[r], def, None)?,
            // The values only (nulls are in the definition levels).
            Values::Text(v) => {
                let vals: Vec<ByteArray> = r
                    .filter(|&i| !(self.nullable && null(i)))
                    .map(|i| ByteArray::from(v[i].as_bytes().to_vec()))
                    .collect();
                w.typed::<ByteArrayType>().write_batch(&vals, def, None)?
            }
        };
        Ok(())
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
    assert!(row_group > 0, "row groups of at least one row");
    let err = |e: parquet::errors::ParquetError| std::io::Error::other(e.to_string());
    let arrow = arrow_schema(columns, &meta);
    let mut kv: Vec<KeyValue> = meta.into_iter().map(|(k, v)| KeyValue::new(k, v)).collect();
    kv.push(KeyValue::new("ARROW:schema".to_string(), arrow));
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_key_value_metadata(Some(kv))
        .build();
    crate::output::atomic_write(path, |file| {
        let fields = columns
            .iter()
            .map(|c| c.node().map(Arc::new))
            .collect::<Result<Vec<_>, _>>()
            .map_err(err)?;
        let schema = Type::group_type_builder("arrow_schema")
            .with_fields(fields)
            .build()
            .map_err(err)?;
        let mut w =
            SerializedFileWriter::new(file, Arc::new(schema), Arc::new(props)).map_err(err)?;
        let mut start = 0;
        loop {
            let end = (start + row_group).min(rows);
            let mut rg = w.next_row_group().map_err(err)?;
            for c in columns {
                let mut col = rg
                    .next_column()
                    .map_err(err)?
                    .expect("a column writer for each field of the schema");
                c.write(&mut col, start..end).map_err(err)?;
                col.close().map_err(err)?;
            }
            rg.close().map_err(err)?;
            if end == rows {
                break;
            }
            start = end;
        }
        w.close().map_err(err)?;
        Ok(())
    })
}

/// The Arrow schema of `columns` with the schema metadata `meta` and each unit as its field's
/// `unit`, as the footer entry `ARROW:schema` holds it: base64 of `FF FF FF FF`, the message's
/// length (u32, little-endian) and the IPC `Message` (version V5, header `Schema`, no body).
fn arrow_schema(columns: &[ParquetColumn<'_>], meta: &[(String, String)]) -> String {
    use flatbuffers::{FlatBufferBuilder, WIPOffset};
    // A table's field `i` is at vtable offset 4 + 2 i (flatbuffers' layout).
    const fn slot(i: u16) -> u16 {
        4 + 2 * i
    }
    fn key_values<'a>(
        b: &mut FlatBufferBuilder<'a>,
        kv: &[(&str, &str)],
    ) -> WIPOffset<flatbuffers::Vector<'a, flatbuffers::ForwardsUOffset<()>>> {
        let items: Vec<_> = kv
            .iter()
            .map(|(k, v)| {
                let (k, v) = (b.create_string(k), b.create_string(v));
                // table KeyValue { key: string; value: string; }
                let t = b.start_table();
                b.push_slot_always(slot(0), k);
                b.push_slot_always(slot(1), v);
                WIPOffset::<()>::new(b.end_table(t).value())
            })
            .collect();
        b.create_vector(&items)
    }
    let mut b = FlatBufferBuilder::with_capacity(1024);
    let mut fields = Vec::with_capacity(columns.len());
    for c in columns {
        let name = b.create_string(c.name);
        // union Type { Int = 2, FloatingPoint = 3, Utf8 = 5, Bool = 6, .. } and its table:
        // Int { bitWidth: int; is_signed: bool }, FloatingPoint { precision: DOUBLE = 2 }.
        let t = b.start_table();
        let type_id: u8 = match c.values {
            Values::F64(_) => {
                b.push_slot::<i16>(slot(0), 2, 0);
                3
            }
            Values::U64(_) => {
                b.push_slot::<i32>(slot(0), 64, 0);
                b.push_slot::<bool>(slot(1), false, false);
                2
            }
            Values::Bool(_) => 6,
            Values::Text(_) => 5,
        };
        let ty = b.end_table(t);
        let children = b.create_vector::<WIPOffset<()>>(&[]);
        let unit = c.unit.map(|u| key_values(&mut b, &[("unit", u)]));
        // table Field { name; nullable: bool; type (type_type: u8, type); dictionary;
        // children: [Field]; custom_metadata: [KeyValue] }
        let f = b.start_table();
        b.push_slot_always(slot(0), name);
        b.push_slot::<bool>(slot(1), c.nullable, false);
        b.push_slot::<u8>(slot(2), type_id, 0);
        b.push_slot_always(slot(3), ty);
        b.push_slot_always(slot(5), children);
        if let Some(unit) = unit {
            b.push_slot_always(slot(6), unit);
        }
        fields.push(WIPOffset::<()>::new(b.end_table(f).value()));
    }
    let fields = b.create_vector(&fields);
    let pairs: Vec<(&str, &str)> = meta.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    let custom = key_values(&mut b, &pairs);
    // table Schema { endianness: Little = 0; fields: [Field]; custom_metadata: [KeyValue] }
    let s = b.start_table();
    b.push_slot_always(slot(1), fields);
    b.push_slot_always(slot(2), custom);
    let schema = b.end_table(s);
    // table Message { version: V5 = 4; header_type: Schema = 1; header; bodyLength: 0 }
    let m = b.start_table();
    b.push_slot::<i16>(slot(0), 4, 0);
    b.push_slot::<u8>(slot(1), 1, 0);
    b.push_slot_always(slot(2), schema);
    let m = b.end_table(m);
    b.finish_minimal(m);
    let msg = b.finished_data();
    let mut framed = Vec::with_capacity(msg.len() + 8);
    framed.extend_from_slice(&[0xff; 4]);
    framed.extend_from_slice(&(msg.len() as u32).to_le_bytes());
    framed.extend_from_slice(msg);
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(framed)
}
