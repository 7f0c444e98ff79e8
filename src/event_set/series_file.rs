//! `series.parquet` (docs/events.md §8): the aligned per-sample series of every event, **one row group per trip**,
//! trips in trip-id order and each trip's events in `event_id` order. The footer's key-value entry
//! [`TRIPS_KEY`] lists the trip of every row group (a JSON array of strings), so `ndrisk merge` can pick a trip's
//! row group out of a shard file and splice it unchanged ([`super::parquet_io::append_row_groups`]).
//!
//! Writing: [`encode_trip`] turns one trip's series into a one-row-group fragment (done by the extraction
//! workers, in parallel); [`SeriesWriter`] splices fragments (or row groups of other series files) into the file
//! in order and renames it into place at [`SeriesWriter::finish`]. The bytes depend only on the series, never on
//! thread count or sharding.

use super::error::{TablesError, fmt_err, io};
use super::parquet_io::{self as pq, Column, Table, Values};
use crate::events::model::EventSeries;
use parquet::file::metadata::{KeyValue, ParquetMetaData};
use parquet::file::writer::SerializedFileWriter;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use super::files::SERIES_PARQUET;

/// Footer key listing the trip of every row group.
pub const TRIPS_KEY: &str = "ndrisk.row_group_trips";

/// The columns of `series.parquet`.
pub const SERIES_SCHEMA: &str = "message series {
  REQUIRED BYTE_ARRAY trip (STRING);
  REQUIRED INT32 event_id (INTEGER(32,false));
  REQUIRED DOUBLE t;
  REQUIRED DOUBLE v_host;
  REQUIRED DOUBLE a_host;
  REQUIRED DOUBLE v_target;
  REQUIRED DOUBLE gap;
  REQUIRED DOUBLE ittc;
  REQUIRED DOUBLE tm;
  REQUIRED DOUBLE thw;
  REQUIRED DOUBLE dy;
}";

/// Names of the nine value columns, in schema order after `trip` and `event_id`.
pub const VALUE_COLUMNS: [&str; 9] = ["t", "v_host", "a_host", "v_target", "gap", "ittc", "tm", "thw", "dy"];

fn columns(s: &EventSeries) -> [&Vec<f64>; 9] {
    [&s.t, &s.v_host, &s.a_host, &s.v_target, &s.gap, &s.ittc, &s.tm, &s.thw, &s.dy]
}

fn columns_mut(s: &mut EventSeries) -> [&mut Vec<f64>; 9] {
    [&mut s.t, &mut s.v_host, &mut s.a_host, &mut s.v_target, &mut s.gap, &mut s.ittc, &mut s.tm, &mut s.thw, &mut s.dy]
}

fn series_schema() -> pq::PqResult<Arc<parquet::schema::types::Type>> {
    pq::schema(SERIES_SCHEMA)
}

/// One trip's series (one trip id, any order) as a one-row-group Parquet fragment, events sorted by `event_id`;
/// `None` when there are no series. Columns of unequal length or two trip ids are an error.
pub fn encode_trip(series: &mut [EventSeries]) -> pq::PqResult<Option<Vec<u8>>> {
    let Some(first) = series.first() else { return Ok(None) };
    let trip = first.trip.clone();
    series.sort_by_key(|s| s.event_id);
    let mut n = 0usize;
    for (i, s) in series.iter().enumerate() {
        if s.trip != trip {
            return Err(format!("one trip's series hold two trip ids ({trip}, {})", s.trip));
        }
        if i > 0 && series[i - 1].event_id == s.event_id {
            return Err(format!("trip {trip}: event {} has two series", s.event_id));
        }
        let len = s.t.len();
        if columns(s).iter().any(|c| c.len() != len) {
            return Err(format!("series {} event {} has columns of unequal length", s.trip, s.event_id));
        }
        n += len;
    }
    let mut ids = Vec::with_capacity(n);
    for s in series.iter() {
        ids.extend(std::iter::repeat_n(s.event_id, s.t.len()));
    }
    let mut cols = vec![("trip", Values::Str(vec![trip.as_str(); n])), ("event_id", Values::U32(ids))];
    for (k, name) in VALUE_COLUMNS.iter().enumerate() {
        let mut v = Vec::with_capacity(n);
        for s in series.iter() {
            v.extend_from_slice(columns(s)[k]);
        }
        cols.push((name, Values::F64(v)));
    }
    pq::encode_fragment(&series_schema()?, &cols).map(Some)
}

/// Streams row groups into `dir/series.parquet` (see the module docs); nothing is left behind on error.
pub struct SeriesWriter {
    path: PathBuf,
    tmp: crate::atomic::AtomicFile,
    writer: SerializedFileWriter<std::io::BufWriter<std::fs::File>>,
    trips: Vec<String>,
    pending: Vec<EventSeries>,
}

impl std::fmt::Debug for SeriesWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SeriesWriter").field("path", &self.path).field("trips", &self.trips.len()).finish()
    }
}

impl SeriesWriter {
    /// Opens a temporary file next to `dir/series.parquet` (creating `dir`).
    pub fn create(dir: &Path) -> Result<Self, TablesError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let path = dir.join(SERIES_PARQUET);
        let mut tmp = crate::atomic::AtomicFile::create(&path).map_err(io(&path))?;
        let file = tmp.file().try_clone().map_err(io(&path))?;
        let props = pq::properties().map_err(|e| fmt_err(&path, e))?;
        let schema = series_schema().map_err(|e| fmt_err(&path, e))?;
        let writer = SerializedFileWriter::new(std::io::BufWriter::with_capacity(1 << 20, file), schema, props)
            .map_err(|e| fmt_err(&path, e))?;
        Ok(Self { path, tmp, writer, trips: Vec::new(), pending: Vec::new() })
    }

    fn check_order(&self, trip: &str) -> Result<(), TablesError> {
        match self.trips.last() {
            Some(last) if last.as_str() >= trip => Err(fmt_err(
                &self.path,
                format!("trips are not in order: {trip} after {last} (each trip once, sorted by trip id)"),
            )),
            _ => Ok(()),
        }
    }

    /// Appends the row group of a fragment from [`encode_trip`] (the next trip in trip-id order).
    pub fn push_fragment(&mut self, trip: &str, fragment: Vec<u8>) -> Result<(), TablesError> {
        self.flush_pending()?;
        self.check_order(trip)?;
        let src = bytes::Bytes::from(fragment);
        let meta = pq::metadata(&src).map_err(|e| fmt_err(&self.path, format!("trip {trip}: {e}")))?;
        let groups = 0..meta.num_row_groups();
        pq::append_row_groups(&mut self.writer, &src, &meta, groups)
            .map_err(|e| fmt_err(&self.path, format!("trip {trip}: {e}")))?;
        self.trips.push(trip.to_string());
        Ok(())
    }

    /// Copies trip `trip`'s row group out of another series file (see [`SeriesFile`]).
    pub fn copy_trip(&mut self, src: &SeriesFile, trip: &str) -> Result<bool, TablesError> {
        self.flush_pending()?;
        let Some(g) = src.trips.iter().position(|t| t == trip) else { return Ok(false) };
        self.check_order(trip)?;
        pq::append_row_groups(&mut self.writer, &src.file, &src.meta, [g])
            .map_err(|e| fmt_err(&src.path, format!("trip {trip}: {e}")))?;
        self.trips.push(trip.to_string());
        Ok(true)
    }

    /// Adds one event's series, in (trip, event_id) order; a trip's series are encoded when the next trip starts.
    pub fn push(&mut self, s: EventSeries) -> Result<(), TablesError> {
        if self.pending.first().is_some_and(|p| p.trip != s.trip) {
            self.flush_pending()?;
        }
        self.pending.push(s);
        Ok(())
    }

    fn flush_pending(&mut self) -> Result<(), TablesError> {
        let mut pending = std::mem::take(&mut self.pending);
        let Some(trip) = pending.first().map(|s| s.trip.clone()) else { return Ok(()) };
        if let Some(f) = encode_trip(&mut pending).map_err(|e| fmt_err(&self.path, e))? {
            self.push_fragment(&trip, f)?;
        }
        Ok(())
    }

    /// Writes the footer and renames the file into place.
    pub fn finish(mut self) -> Result<(), TablesError> {
        self.flush_pending()?;
        let trips = serde_json::to_string(&self.trips).map_err(|e| fmt_err(&self.path, e))?;
        self.writer.append_key_value_metadata(KeyValue::new(TRIPS_KEY.to_string(), trips));
        let mut buf = self.writer.into_inner().map_err(|e| fmt_err(&self.path, e))?;
        buf.flush().map_err(io(&self.path))?;
        drop(buf);
        let path = self.path;
        self.tmp.commit().map_err(io(&path))
    }
}

/// A `series.parquet` opened for splicing: its footer and the trip of every row group.
#[derive(Debug)]
pub struct SeriesFile {
    path: PathBuf,
    file: std::fs::File,
    meta: ParquetMetaData,
    /// Trip of each row group.
    pub trips: Vec<String>,
}

impl SeriesFile {
    /// Opens `dir/series.parquet` and reads its footer.
    pub fn open(dir: &Path) -> Result<Self, TablesError> {
        let path = dir.join(SERIES_PARQUET);
        let file = super::tables::open_table(&path)?;
        let meta = pq::metadata(&file).map_err(|e| fmt_err(&path, e))?;
        let table = Table::open(file.try_clone().map_err(io(&path))?, &series_schema().map_err(|e| fmt_err(&path, e))?)
            .map_err(|e| fmt_err(&path, e))?;
        let trips = row_group_trips(&table, &path)?;
        Ok(Self { path, file, meta, trips })
    }

    /// Rows of trip `trip`'s row group, `None` when the file has no series of that trip.
    pub fn rows_of(&self, trip: &str) -> Option<u64> {
        let g = self.trips.iter().position(|t| t == trip)?;
        self.meta.row_groups().get(g).and_then(|rg| u64::try_from(rg.num_rows()).ok())
    }
}

fn row_group_trips<R: parquet::file::reader::ChunkReader>(
    t: &Table<R>,
    path: &Path,
) -> Result<Vec<String>, TablesError> {
    let text = t.key_value(TRIPS_KEY).ok_or_else(|| fmt_err(path, format!("no `{TRIPS_KEY}` in the footer")))?;
    let trips: Vec<String> =
        serde_json::from_str(text).map_err(|e| fmt_err(path, format!("footer `{TRIPS_KEY}`: {e}")))?;
    if trips.len() != t.row_groups() {
        return Err(fmt_err(path, format!("footer lists {} trips for {} row groups", trips.len(), t.row_groups())));
    }
    Ok(trips)
}

fn need<T>(v: Option<T>, path: &Path, col: &str, row: usize) -> Result<T, TablesError> {
    v.ok_or_else(|| fmt_err(path, format!("column `{col}`, row {row}: missing value")))
}

/// Reads every series of `path`, in file order. Columns are copied in runs of one series, not row by row.
pub fn read_series(path: &Path) -> Result<Vec<EventSeries>, TablesError> {
    let file = super::tables::open_table(path)?;
    let table = Table::open(file, &series_schema().map_err(|e| fmt_err(path, e))?).map_err(|e| fmt_err(path, e))?;
    let mut out: Vec<EventSeries> = Vec::new();
    let mut row0 = 0usize;
    for g in 0..table.row_groups() {
        let bad = |m: String| fmt_err(path, format!("row group {g}: {m}"));
        let cols = table.read_group(g).map_err(bad)?;
        let [Column::Utf8(trip), Column::Int(id), values @ ..] = cols.as_slice() else {
            return Err(bad("unexpected column types".into()));
        };
        let mut vals: Vec<&[f64]> = Vec::with_capacity(VALUE_COLUMNS.len());
        for c in values {
            let Column::Dense(v) = c else { return Err(bad("unexpected column types".into())) };
            vals.push(v);
        }
        let mut start = 0usize;
        for r in 0..=trip.len() {
            let key = if r < trip.len() {
                let row = row0 + r;
                let tr = pq::utf8(&trip[r], "trip").map_err(|e| bad(format!("row {row}: {e}")))?;
                let ev = u32::try_from(need(id[r], path, "event_id", row)?)
                    .map_err(|_| fmt_err(path, format!("column `event_id`, row {row}: out of range")))?;
                Some((tr, ev))
            } else {
                None
            };
            let same = |s: &EventSeries| key.is_some_and(|(tr, ev)| s.trip == tr && s.event_id == ev);
            if r > start && out.last().is_some_and(same) {
                continue;
            }
            if r > start
                && let Some(s) = out.last_mut()
            {
                for (dst, src) in columns_mut(s).into_iter().zip(&vals) {
                    dst.extend_from_slice(&src[start..r]);
                }
            }
            if let Some((tr, ev)) = key {
                out.push(EventSeries { trip: tr.to_string(), event_id: ev, ..Default::default() });
            }
            start = r;
        }
        row0 += trip.len();
    }
    Ok(out)
}
