//! Parquet I/O of the event tables on the `parquet` crate's column API (no Arrow, no query engine): typed columns
//! in, typed columns out (docs/events.md §8 lists the columns and their types).
//!
//! Two properties the rest of the crate relies on:
//!
//! - **Deterministic bytes.** A table is encoded one row group at a time by one thread with fixed writer
//!   properties (zstd, dictionaries for the string columns only, page statistics, `created_by` = [`CREATED_BY`]), so equal rows give equal
//!   bytes on any machine and thread count.
//! - **Row groups are spliced, not re-encoded.** `series.parquet` holds one row group per trip. A worker encodes
//!   its trip's series into a one-row-group *fragment* ([`encode_fragment`]) while other trips are still being
//!   read; the writer then copies the fragment's compressed column chunks into the file
//!   ([`append_row_groups`], the `parquet-concat` technique: column bytes copied, offsets in the footer and page
//!   indexes shifted). `ndrisk merge` copies the same chunks out of the shard files, so a merged file is byte for
//!   byte the file an unsharded run writes, without decoding a value.

use parquet::basic::{Compression, ZstdLevel};
use parquet::column::reader::ColumnReader;
use parquet::column::writer::{ColumnCloseResult, ColumnWriter};
use parquet::data_type::{ByteArray, ByteArrayType, DataType, DoubleType, Int32Type, Int64Type};
use parquet::errors::ParquetError;
use parquet::file::metadata::{PageIndexPolicy, ParquetMetaData, ParquetMetaDataReader};
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{ChunkReader, FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::{ColumnPath, Type};
use std::sync::Arc;

/// `created_by` in every footer ndrisk writes (fixed, so the bytes do not depend on the parquet crate's patch
/// version string).
pub const CREATED_BY: &str = "ndrisk (parquet-rs)";

/// zstd level of the tables (level 1: `series.parquet` is the largest output by far and level 1 is ≈ 3× faster
/// to write than level 3 for ≈ 5 % more bytes on the fixture series).
pub const ZSTD_LEVEL: i32 = 1;

/// A problem with a Parquet table: a message (the caller adds the file name).
pub type PqResult<T> = Result<T, String>;

fn pe(e: ParquetError) -> String {
    e.to_string()
}

/// The writer properties of every table (see the module docs).
pub fn properties() -> PqResult<Arc<WriterProperties>> {
    let level = ZstdLevel::try_new(ZSTD_LEVEL).map_err(pe)?;
    Ok(Arc::new(
        WriterProperties::builder()
            .set_compression(Compression::ZSTD(level))
            .set_created_by(CREATED_BY.to_string())
            // Dictionaries only where values repeat (ids and labels); for the measured doubles they cost time
            // and save nothing zstd does not.
            .set_dictionary_enabled(false)
            .set_column_dictionary_enabled(ColumnPath::from("trip"), true)
            .set_column_dictionary_enabled(ColumnPath::from("kind"), true)
            .set_column_dictionary_enabled(ColumnPath::from("label"), true)
            .set_column_dictionary_enabled(ColumnPath::from("section_at_onset"), true)
            .build(),
    ))
}

/// One column's values for [`write_row_group`]; the variant must match the schema's column.
#[derive(Debug)]
pub enum Values<'a> {
    /// Required UTF-8 strings.
    Str(Vec<&'a str>),
    /// Optional UTF-8 strings.
    OptStr(Vec<Option<&'a str>>),
    /// Required unsigned 32-bit integers (Parquet INT32 with the unsigned logical type).
    U32(Vec<u32>),
    /// Required 64-bit integers.
    I64(Vec<i64>),
    /// Required doubles (NaN and ±∞ are values, not nulls).
    F64(Vec<f64>),
    /// Optional doubles.
    OptF64(Vec<Option<f64>>),
}

/// Parses a schema in Parquet's message syntax (the schemas are constants of this crate).
pub fn schema(message: &str) -> PqResult<Arc<Type>> {
    parquet::schema::parser::parse_message_type(message).map(Arc::new).map_err(pe)
}

fn defs<T>(v: &[Option<T>]) -> Vec<i16> {
    v.iter().map(|x| i16::from(x.is_some())).collect()
}

fn write_column(w: &mut ColumnWriter<'_>, v: &Values<'_>, name: &str) -> PqResult<()> {
    let r = match (w, v) {
        (ColumnWriter::ByteArrayColumnWriter(c), Values::Str(s)) => {
            let b: Vec<ByteArray> = s.iter().map(|x| ByteArray::from(*x)).collect();
            c.write_batch(&b, None, None)
        }
        (ColumnWriter::ByteArrayColumnWriter(c), Values::OptStr(s)) => {
            let b: Vec<ByteArray> = s.iter().flatten().map(|x| ByteArray::from(*x)).collect();
            c.write_batch(&b, Some(&defs(s)), None)
        }
        (ColumnWriter::Int32ColumnWriter(c), Values::U32(v)) => {
            // Parquet stores UINT_32 in INT32 with the same bits.
            let b: Vec<i32> = v.iter().map(|x| i32::from_ne_bytes(x.to_ne_bytes())).collect();
            c.write_batch(&b, None, None)
        }
        (ColumnWriter::Int64ColumnWriter(c), Values::I64(v)) => c.write_batch(v, None, None),
        (ColumnWriter::DoubleColumnWriter(c), Values::F64(v)) => c.write_batch(v, None, None),
        (ColumnWriter::DoubleColumnWriter(c), Values::OptF64(v)) => {
            let b: Vec<f64> = v.iter().flatten().copied().collect();
            c.write_batch(&b, Some(&defs(v)), None)
        }
        _ => return Err(format!("column `{name}`: values do not match the schema's type")),
    };
    r.map(|_| ()).map_err(pe)
}

/// Writes one row group of `columns` (in schema order, all of one length).
pub fn write_row_group<W: std::io::Write + Send>(
    w: &mut SerializedFileWriter<W>,
    columns: &[(&str, Values<'_>)],
) -> PqResult<()> {
    let mut rg = w.next_row_group().map_err(pe)?;
    for (name, v) in columns {
        let Some(mut col) = rg.next_column().map_err(pe)? else {
            return Err(format!("column `{name}`: not in the schema"));
        };
        write_column(col.untyped(), v, name)?;
        col.close().map_err(pe)?;
    }
    if rg.next_column().map_err(pe)?.is_some() {
        return Err("fewer columns given than the schema has".into());
    }
    rg.close().map_err(pe)?;
    Ok(())
}

/// A whole file: `schema`, one row group per entry of `groups`, footer. Returns the bytes.
pub fn encode_file(schema: &Arc<Type>, groups: &[Vec<(&str, Values<'_>)>]) -> PqResult<Vec<u8>> {
    let mut w = SerializedFileWriter::new(Vec::new(), schema.clone(), properties()?).map_err(pe)?;
    for g in groups {
        write_row_group(&mut w, g)?;
    }
    w.into_inner().map_err(pe)
}

/// [`encode_file`] for one row group: a fragment whose row group [`append_row_groups`] splices into a file.
pub fn encode_fragment(schema: &Arc<Type>, columns: &[(&str, Values<'_>)]) -> PqResult<Vec<u8>> {
    let mut w = SerializedFileWriter::new(Vec::new(), schema.clone(), properties()?).map_err(pe)?;
    write_row_group(&mut w, columns)?;
    w.into_inner().map_err(pe)
}

/// The footer of a Parquet file, with its page indexes when present.
pub fn metadata<R: ChunkReader>(src: &R) -> PqResult<ParquetMetaData> {
    ParquetMetaDataReader::new().with_page_index_policy(PageIndexPolicy::Optional).parse_and_finish(src).map_err(pe)
}

/// Copies row groups `groups` of `src` (footer `meta`) into `w` without decoding: the compressed column chunks are
/// spliced and their offsets shifted. The schemas must be equal (checked per column).
pub fn append_row_groups<R: ChunkReader, W: std::io::Write + Send>(
    w: &mut SerializedFileWriter<W>,
    src: &R,
    meta: &ParquetMetaData,
    groups: impl IntoIterator<Item = usize>,
) -> PqResult<()> {
    for g in groups {
        let rg = meta.row_groups().get(g).ok_or_else(|| format!("row group {g} does not exist"))?;
        let ci = meta.column_index().and_then(|c| c.get(g));
        let oi = meta.offset_index().and_then(|o| o.get(g));
        let rows = u64::try_from(rg.num_rows()).map_err(|_| format!("row group {g}: negative row count"))?;
        let mut out = w.next_row_group().map_err(pe)?;
        for (j, col) in rg.columns().iter().enumerate() {
            let bytes = u64::try_from(col.compressed_size())
                .map_err(|_| format!("row group {g}, column {j}: negative size"))?;
            let close = ColumnCloseResult {
                bytes_written: bytes,
                rows_written: rows,
                metadata: col.clone(),
                bloom_filter: None,
                column_index: ci.and_then(|r| r.get(j)).cloned(),
                offset_index: oi.and_then(|r| r.get(j)).cloned(),
            };
            out.append_column(src, close).map_err(|e| format!("row group {g}, column {j}: {e}"))?;
        }
        out.close().map_err(pe)?;
    }
    Ok(())
}

/// A file opened for reading column by column.
pub struct Table<R: ChunkReader + 'static> {
    reader: SerializedFileReader<R>,
}

impl<R: ChunkReader + 'static> std::fmt::Debug for Table<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Table").field("row_groups", &self.reader.num_row_groups()).finish()
    }
}

/// One column of a row group, as read.
#[derive(Debug)]
pub enum Column {
    /// Required strings, as stored (UTF-8 checked by [`utf8`] where used).
    Utf8(Vec<ByteArray>),
    /// Optional strings (`None` = null).
    Str(Vec<Option<String>>),
    /// Integers of any width (`None` = null).
    Int(Vec<Option<i64>>),
    /// Optional doubles (`None` = null).
    F64(Vec<Option<f64>>),
    /// Required doubles.
    Dense(Vec<f64>),
}

impl Column {
    /// Number of rows.
    pub fn len(&self) -> usize {
        match self {
            Column::Utf8(v) => v.len(),
            Column::Str(v) => v.len(),
            Column::Int(v) => v.len(),
            Column::F64(v) => v.len(),
            Column::Dense(v) => v.len(),
        }
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A stored string as `&str`, or an error naming the column.
pub fn utf8<'a>(b: &'a ByteArray, name: &str) -> PqResult<&'a str> {
    b.as_utf8().map_err(|e| format!("column `{name}`: {e}"))
}

impl<R: ChunkReader + 'static> Table<R> {
    /// Opens `src` and checks that its columns are exactly `expected` (name, physical type) in order.
    pub fn open(src: R, expected: &Arc<Type>) -> PqResult<Self> {
        let reader = SerializedFileReader::new(src).map_err(pe)?;
        let have = reader.metadata().file_metadata().schema_descr();
        let want = parquet::schema::types::SchemaDescriptor::new(expected.clone());
        let cols = |d: &parquet::schema::types::SchemaDescriptor| {
            d.columns().iter().map(|c| format!("{} {}", c.name(), c.physical_type())).collect::<Vec<_>>()
        };
        if cols(have) != cols(&want) {
            return Err(format!("columns are [{}], expected [{}]", cols(have).join(", "), cols(&want).join(", ")));
        }
        // The footer's row counts decide how much is read: a claim beyond the limit is refused before any read.
        let rows: i128 = reader.metadata().row_groups().iter().map(|g| i128::from(g.num_rows())).sum();
        if !(0..=i128::from(MAX_TABLE_ROWS)).contains(&rows) {
            return Err(format!("the footer claims {rows} rows; at most {MAX_TABLE_ROWS} are read (a damaged file?)"));
        }
        Ok(Self { reader })
    }

    /// Number of row groups.
    pub fn row_groups(&self) -> usize {
        self.reader.num_row_groups()
    }

    /// The footer's key-value entry `key`.
    pub fn key_value(&self, key: &str) -> Option<&str> {
        let kv = self.reader.metadata().file_metadata().key_value_metadata()?;
        kv.iter().find(|e| e.key == key).and_then(|e| e.value.as_deref())
    }

    /// All columns of row group `g`, in schema order.
    pub fn read_group(&self, g: usize) -> PqResult<Vec<Column>> {
        let rg = self.reader.get_row_group(g).map_err(pe)?;
        let rows = usize::try_from(rg.metadata().num_rows()).map_err(|_| "negative row count".to_string())?;
        let ncols = rg.num_columns();
        let mut out = Vec::with_capacity(ncols);
        for j in 0..ncols {
            let descr = rg.metadata().column(j).column_descr_ptr();
            let name = descr.name().to_string();
            let max_def = descr.max_def_level();
            let col = match rg.get_column_reader(j).map_err(pe)? {
                r @ ColumnReader::ByteArrayColumnReader(_) => {
                    let (v, d) = read_typed::<ByteArrayType>(r, rows, max_def)?;
                    if max_def == 0 {
                        Column::Utf8(v)
                    } else {
                        let s: Vec<String> =
                            v.iter().map(|b| utf8(b, &name).map(str::to_string)).collect::<Result<_, _>>()?;
                        Column::Str(spread(s, &d, rows, max_def))
                    }
                }
                r @ ColumnReader::Int32ColumnReader(_) => {
                    let (v, d) = read_typed::<Int32Type>(r, rows, max_def)?;
                    let unsigned = descr.converted_type() == parquet::basic::ConvertedType::UINT_32;
                    let v: Vec<i64> = v
                        .into_iter()
                        .map(|x| if unsigned { i64::from(u32::from_ne_bytes(x.to_ne_bytes())) } else { i64::from(x) })
                        .collect();
                    Column::Int(spread(v, &d, rows, max_def))
                }
                r @ ColumnReader::Int64ColumnReader(_) => {
                    let (v, d) = read_typed::<Int64Type>(r, rows, max_def)?;
                    Column::Int(spread(v, &d, rows, max_def))
                }
                r @ ColumnReader::DoubleColumnReader(_) => {
                    let (v, d) = read_typed::<DoubleType>(r, rows, max_def)?;
                    if max_def == 0 { Column::Dense(v) } else { Column::F64(spread(v, &d, rows, max_def)) }
                }
                _ => return Err(format!("column `{name}`: unsupported physical type")),
            };
            let n = col.len();
            if n != rows {
                return Err(format!("column `{name}`: {n} values for {rows} rows"));
            }
            out.push(col);
        }
        Ok(out)
    }
}

/// Most rows read from one table file (events, series): 2·10⁸, about 20 GB of series values; a footer claiming
/// more is a damaged file (docs/reliability.md, "Other inputs").
pub const MAX_TABLE_ROWS: i64 = 200_000_000;

/// Rows reserved ahead of reading (the rest grows as values really arrive, so a footer's claim costs nothing).
const PREALLOCATED_ROWS: usize = 1 << 16;

/// Reads `rows` records of a flat column; the definition levels only when the column is optional.
fn read_typed<T: DataType>(r: ColumnReader, rows: usize, max_def: i16) -> PqResult<(Vec<T::T>, Vec<i16>)> {
    let mut r = T::get_column_reader(r).ok_or_else(|| "column type mismatch".to_string())?;
    let mut values = Vec::with_capacity(rows.min(PREALLOCATED_ROWS));
    let mut def = Vec::new();
    let mut got = 0;
    while got < rows {
        let d = if max_def > 0 { Some(&mut def) } else { None };
        let (records, _, _) = r.read_records(rows - got, d, None, &mut values).map_err(pe)?;
        if records == 0 {
            break;
        }
        got += records;
    }
    Ok((values, def))
}

/// Values + definition levels → one `Option` per row.
fn spread<T>(values: Vec<T>, def: &[i16], rows: usize, max_def: i16) -> Vec<Option<T>> {
    if max_def == 0 {
        return values.into_iter().map(Some).collect();
    }
    let mut it = values.into_iter();
    def.iter().take(rows).map(|&d| if d == max_def { it.next() } else { None }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCHEMA: &str = "message t { REQUIRED BYTE_ARRAY s (STRING); OPTIONAL DOUBLE x; \
                          REQUIRED INT32 id (INTEGER(32,false)); }";

    fn group<'a>(s: Vec<&'a str>, x: Vec<Option<f64>>, id: Vec<u32>) -> Vec<(&'static str, Values<'a>)> {
        vec![("s", Values::Str(s)), ("x", Values::OptF64(x)), ("id", Values::U32(id))]
    }

    #[test]
    fn round_trip_with_nulls_unsigned_and_nan() {
        let schema = schema(SCHEMA).unwrap();
        let bytes = encode_file(
            &schema,
            &[group(vec!["a", "ü"], vec![Some(f64::NAN), None], vec![7, u32::MAX]), group(vec![], vec![], vec![])],
        )
        .unwrap();
        let t = Table::open(bytes::Bytes::from(bytes), &schema).unwrap();
        assert_eq!(t.row_groups(), 2);
        let cols = t.read_group(0).unwrap();
        let Column::Utf8(s) = &cols[0] else { panic!("{cols:?}") };
        assert_eq!(s.iter().map(|b| utf8(b, "s").unwrap()).collect::<Vec<_>>(), ["a", "ü"]);
        let Column::F64(x) = &cols[1] else { panic!("{cols:?}") };
        assert!(x[0].is_some_and(f64::is_nan) && x[1].is_none());
        let Column::Int(id) = &cols[2] else { panic!("{cols:?}") };
        assert_eq!(id, &[Some(7), Some(i64::from(u32::MAX))]);
    }

    #[test]
    fn spliced_row_groups_equal_encoded_ones_byte_for_byte() {
        // Two fragments spliced into one file = the same file spliced again from that file's own row groups.
        let schema = schema(SCHEMA).unwrap();
        let f1 = bytes::Bytes::from(
            encode_fragment(&schema, &group(vec!["a"; 3], vec![Some(1.0); 3], vec![1, 2, 3])).unwrap(),
        );
        let f2 = bytes::Bytes::from(encode_fragment(&schema, &group(vec!["b"], vec![None], vec![9])).unwrap());
        let splice = |parts: &[(&bytes::Bytes, usize)]| {
            let mut w = SerializedFileWriter::new(Vec::new(), schema.clone(), properties().unwrap()).unwrap();
            for (src, g) in parts {
                append_row_groups(&mut w, *src, &metadata(*src).unwrap(), [*g]).unwrap();
            }
            bytes::Bytes::from(w.into_inner().unwrap())
        };
        let file = splice(&[(&f1, 0), (&f2, 0)]);
        let again = splice(&[(&file, 0), (&file, 1)]);
        assert_eq!(file, again);
        let t = Table::open(file, &schema).unwrap();
        let Column::Int(id) = &t.read_group(1).unwrap()[2] else { panic!() };
        assert_eq!(id, &[Some(9)]);
    }

    #[test]
    fn wrong_columns_are_named() {
        let schema = schema(SCHEMA).unwrap();
        let other = super::schema("message t { REQUIRED DOUBLE s; }").unwrap();
        let bytes = encode_file(&other, &[vec![("s", Values::F64(vec![1.0]))]]).unwrap();
        let e = Table::open(bytes::Bytes::from(bytes), &schema).unwrap_err();
        assert!(e.contains("columns are [s DOUBLE]"), "{e}");
        assert!(Table::open(bytes::Bytes::from_static(b"PAR1 not parquet"), &schema).is_err());
        let e = encode_file(&schema, &[vec![("s", Values::F64(vec![1.0]))]]).unwrap_err();
        assert!(e.contains("column `s`"), "{e}");
    }
}
