//! Writing and reading the event tables (docs/events.md §8):
//!
//! - `events.parquet` and `events.csv` — one row per event;
//! - `onsets.csv` — one row per event with a braking onset (values at the onset sample);
//! - `series.parquet` — the aligned per-sample series of every event.
//!
//! Column names are those of docs/events.md §8. Every file is written to a temporary file in the same folder and
//! renamed into place
//! (atomic). Rows are written in the order of [`EventTables`] (sorted by trip, event_id by
//! [`super::merge`]), so equal tables give byte-identical files. Parquet is written with zstd and without
//! parallel column encoding, which keeps the bytes independent of the thread count.

use super::model::{Event, EventKind, EventSeries, EventTables, Label, Onset};
use polars::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

/// File names in the output folder.
pub const EVENTS_PARQUET: &str = "events.parquet";
/// Events as CSV.
pub const EVENTS_CSV: &str = "events.csv";
/// Onsets.
pub const ONSETS_CSV: &str = "onsets.csv";
/// Series.
pub const SERIES_PARQUET: &str = "series.parquet";

/// A problem writing or reading event tables; names the file.
#[derive(Debug, thiserror::Error)]
pub enum TablesError {
    /// Filesystem.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Content.
    #[error("{path}: {message}")]
    Format {
        /// File.
        path: PathBuf,
        /// What is wrong (column, row, value).
        message: String,
    },
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> TablesError + '_ {
    move |source| TablesError::Io { path: path.to_path_buf(), source }
}

fn fmt_err(path: &Path, message: impl std::fmt::Display) -> TablesError {
    TablesError::Format { path: path.to_path_buf(), message: message.to_string() }
}

/// Write `bytes` (produced by `fill`) to `dir/name` atomically.
fn write_atomic(
    dir: &Path,
    name: &str,
    fill: impl FnOnce(&mut std::fs::File) -> Result<(), String>,
) -> Result<(), TablesError> {
    let path = dir.join(name);
    let mut tmp = crate::atomic::temp_file_in(dir).map_err(io(&path))?;
    fill(tmp.as_file_mut()).map_err(|m| fmt_err(&path, m))?;
    tmp.as_file_mut().flush().map_err(io(&path))?;
    tmp.persist(&path).map_err(|e| TablesError::Io { path: path.clone(), source: e.error })?;
    Ok(())
}

fn events_frame(events: &[Event]) -> PolarsResult<DataFrame> {
    let col_f =
        |name: &str, f: &dyn Fn(&Event) -> f64| Column::new(name.into(), events.iter().map(f).collect::<Vec<_>>());
    let col_o = |name: &str, f: &dyn Fn(&Event) -> Option<f64>| {
        Column::new(name.into(), events.iter().map(f).collect::<Vec<_>>())
    };
    DataFrame::new_infer_height(vec![
        Column::new("trip".into(), events.iter().map(|e| e.trip.as_str()).collect::<Vec<_>>()),
        Column::new("event_id".into(), events.iter().map(|e| e.event_id).collect::<Vec<_>>()),
        Column::new("kind".into(), events.iter().map(|e| e.kind.as_str()).collect::<Vec<_>>()),
        Column::new("label".into(), events.iter().map(|e| e.label.as_str()).collect::<Vec<_>>()),
        col_f("t_start", &|e| e.t_start),
        col_f("t_end", &|e| e.t_end),
        Column::new("lead_id".into(), events.iter().map(|e| e.lead_id).collect::<Vec<_>>()),
        col_o("onset_t", &|e| e.onset_t),
        col_f("peak_decel", &|e| e.peak_decel),
        col_f("min_ttc", &|e| e.min_ttc),
        col_f("min_tm", &|e| e.min_tm),
        col_f("min_thw", &|e| e.min_thw),
        col_o("crossing_t", &|e| e.crossing_t),
        Column::new(
            "section_at_onset".into(),
            events.iter().map(|e| e.section_at_onset.as_deref()).collect::<Vec<_>>(),
        ),
    ])
}

fn series_frame(series: &[EventSeries]) -> PolarsResult<DataFrame> {
    let n: usize = series.iter().map(|s| s.t.len()).sum();
    let mut trip: Vec<&str> = Vec::with_capacity(n);
    let mut id: Vec<u32> = Vec::with_capacity(n);
    for s in series {
        trip.extend(std::iter::repeat_n(s.trip.as_str(), s.t.len()));
        id.extend(std::iter::repeat_n(s.event_id, s.t.len()));
    }
    let cat = |f: &dyn Fn(&EventSeries) -> &Vec<f64>| {
        let mut v = Vec::with_capacity(n);
        for s in series {
            v.extend_from_slice(f(s));
        }
        v
    };
    DataFrame::new_infer_height(vec![
        Column::new("trip".into(), trip),
        Column::new("event_id".into(), id),
        Column::new("t".into(), cat(&|s| &s.t)),
        Column::new("v_host".into(), cat(&|s| &s.v_host)),
        Column::new("a_host".into(), cat(&|s| &s.a_host)),
        Column::new("v_target".into(), cat(&|s| &s.v_target)),
        Column::new("gap".into(), cat(&|s| &s.gap)),
        Column::new("ittc".into(), cat(&|s| &s.ittc)),
        Column::new("tm".into(), cat(&|s| &s.tm)),
        Column::new("thw".into(), cat(&|s| &s.thw)),
        Column::new("dy".into(), cat(&|s| &s.dy)),
    ])
}

fn write_parquet(dir: &Path, name: &str, df: PolarsResult<DataFrame>) -> Result<(), TablesError> {
    let mut df = df.map_err(|e| fmt_err(&dir.join(name), e))?;
    write_atomic(dir, name, |f| {
        ParquetWriter::new(f).set_parallel(false).finish(&mut df).map(|_| ()).map_err(|e| e.to_string())
    })
}

fn write_csv<T: serde::Serialize>(dir: &Path, name: &str, rows: &[T], header: &[&str]) -> Result<(), TablesError> {
    write_atomic(dir, name, |f| {
        let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(std::io::BufWriter::new(f));
        // Explicit header so an empty table still has its columns.
        w.write_record(header).map_err(|e| e.to_string())?;
        for r in rows {
            w.serialize(r).map_err(|e| e.to_string())?;
        }
        w.flush().map_err(|e| e.to_string())
    })
}

/// Column names of `events.csv` / `events.parquet`.
pub const EVENT_COLUMNS: [&str; 14] = [
    "trip",
    "event_id",
    "kind",
    "label",
    "t_start",
    "t_end",
    "lead_id",
    "onset_t",
    "peak_decel",
    "min_ttc",
    "min_tm",
    "min_thw",
    "crossing_t",
    "section_at_onset",
];
/// Column names of `onsets.csv`.
pub const ONSET_COLUMNS: [&str; 10] =
    ["trip", "event_id", "label", "onset_t", "v_host", "v_target", "gap", "ittc", "tm", "thw"];

/// Write the four files into `dir` (created when missing), each atomically.
pub fn write_tables(dir: &Path, tables: &EventTables) -> Result<(), TablesError> {
    write_event_rows(dir, tables)?;
    let mut w = SeriesWriter::create(dir)?;
    for s in &tables.series {
        w.push(s.clone())?;
    }
    w.finish()
}

/// Write `events.parquet`, `events.csv` and `onsets.csv` into `dir` (created when missing), each atomically;
/// `tables.series` is not used (see [`SeriesWriter`]).
pub fn write_event_rows(dir: &Path, tables: &EventTables) -> Result<(), TablesError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    write_parquet(dir, EVENTS_PARQUET, events_frame(&tables.events))?;
    write_csv(dir, EVENTS_CSV, &tables.events, &EVENT_COLUMNS)?;
    write_csv(dir, ONSETS_CSV, &tables.onsets, &ONSET_COLUMNS)?;
    Ok(())
}

/// Rows per row group of `series.parquet` (polars' default row-group size): series are buffered until a batch
/// holds at least this many rows, so memory stays at one batch whatever the dataset size.
pub const SERIES_BATCH_ROWS: usize = 262_144;

/// zstd level of `series.parquet` (the largest output by far): level 1 instead of polars' default 3.
pub const SERIES_ZSTD_LEVEL: i32 = 1;

/// Streams event series into `dir/series.parquet`: push them in (trip, event_id) order, then
/// [`SeriesWriter::finish`] renames the file into place (atomic; nothing is left behind on error). The bytes
/// depend only on the series pushed, not on how they were produced.
pub struct SeriesWriter {
    path: PathBuf,
    tmp: tempfile::NamedTempFile,
    writer: polars::io::parquet::write::BatchedWriter<std::fs::File>,
    pending: Vec<EventSeries>,
    pending_rows: usize,
    ready: Vec<DataFrame>,
    batch_rows: usize,
}

impl std::fmt::Debug for SeriesWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SeriesWriter").field("path", &self.path).field("pending_rows", &self.pending_rows).finish()
    }
}

impl SeriesWriter {
    /// Opens a temporary file next to `dir/series.parquet` (creating `dir`).
    pub fn create(dir: &Path) -> Result<Self, TablesError> {
        Self::with_batch_rows(dir, SERIES_BATCH_ROWS)
    }

    /// [`SeriesWriter::create`] with another row-group size (rows per batch, at least 1).
    pub fn with_batch_rows(dir: &Path, batch_rows: usize) -> Result<Self, TablesError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let path = dir.join(SERIES_PARQUET);
        let tmp = crate::atomic::temp_file_in(dir).map_err(io(&path))?;
        let file = tmp.as_file().try_clone().map_err(io(&path))?;
        let schema = series_frame(&[]).map_err(|e| fmt_err(&path, e))?.schema().clone();
        let level = polars_parquet::write::ZstdLevel::try_new(SERIES_ZSTD_LEVEL).map_err(|e| fmt_err(&path, e))?;
        let writer = ParquetWriter::new(file)
            .with_compression(ParquetCompression::Zstd(Some(level)))
            .set_parallel(false)
            .batched(&schema)
            .map_err(|e| fmt_err(&path, e))?;
        Ok(Self {
            path,
            tmp,
            writer,
            pending: Vec::new(),
            pending_rows: 0,
            ready: Vec::new(),
            batch_rows: batch_rows.max(1),
        })
    }

    /// Adds one event's series (after the previous one in (trip, event_id) order).
    pub fn push(&mut self, s: EventSeries) -> Result<(), TablesError> {
        self.pending_rows += s.t.len();
        self.pending.push(s);
        if self.pending_rows >= self.batch_rows { self.flush_batch() } else { Ok(()) }
    }

    /// Turns the pending series into one batch; once there is a batch per worker thread, encodes and compresses
    /// them in parallel (each batch is one row group, encoded independently, so the bytes do not depend on the
    /// thread count) and appends them in order.
    fn flush_batch(&mut self) -> Result<(), TablesError> {
        if !self.pending.is_empty() {
            let df = series_frame(&self.pending).map_err(|e| fmt_err(&self.path, e))?;
            self.ready.push(df);
            self.pending.clear();
            self.pending_rows = 0;
        }
        if self.ready.len() >= rayon::current_num_threads() {
            self.write_ready()?;
        }
        Ok(())
    }

    fn write_ready(&mut self) -> Result<(), TablesError> {
        use rayon::prelude::*;
        let writer = &self.writer;
        let encoded: Vec<_> = self
            .ready
            .par_iter()
            .map(|df| writer.encode_and_compress(df).collect::<PolarsResult<Vec<_>>>())
            .collect::<PolarsResult<Vec<_>>>()
            .map_err(|e| fmt_err(&self.path, e))?;
        for groups in encoded {
            self.writer.write_row_groups(groups).map_err(|e| fmt_err(&self.path, e))?;
        }
        self.ready.clear();
        Ok(())
    }

    /// Writes the last batch and the footer and renames the file into place.
    pub fn finish(mut self) -> Result<(), TablesError> {
        // An empty table still gets its (empty) row group, as the one-shot writer wrote it.
        if self.pending.is_empty() && self.ready.is_empty() {
            let df = series_frame(&[]).map_err(|e| fmt_err(&self.path, e))?;
            self.writer.write_batch(&df).map_err(|e| fmt_err(&self.path, e))?;
        }
        self.flush_batch()?;
        self.write_ready()?;
        self.writer.finish().map_err(|e| fmt_err(&self.path, e))?;
        self.tmp.as_file_mut().flush().map_err(io(&self.path))?;
        let path = self.path;
        self.tmp.persist(&path).map_err(|e| TablesError::Io { path: path.clone(), source: e.error })?;
        Ok(())
    }
}

fn read_parquet(path: &Path) -> Result<DataFrame, TablesError> {
    let f = std::fs::File::open(path).map_err(io(path))?;
    ParquetReader::new(f).finish().map_err(|e| fmt_err(path, e))
}

fn f64s(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<Option<f64>>, TablesError> {
    let c = df.column(name).map_err(|e| fmt_err(path, e))?;
    let c = c.cast(&DataType::Float64).map_err(|e| fmt_err(path, format!("column `{name}`: {e}")))?;
    Ok(c.f64().map_err(|e| fmt_err(path, e))?.iter().collect())
}

fn strs(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<Option<String>>, TablesError> {
    let c = df.column(name).map_err(|e| fmt_err(path, e))?;
    Ok(c.str()
        .map_err(|e| fmt_err(path, format!("column `{name}`: {e}")))?
        .iter()
        .map(|s| s.map(str::to_string))
        .collect())
}

fn ints(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<Option<i64>>, TablesError> {
    let c = df.column(name).map_err(|e| fmt_err(path, e))?;
    let c = c.cast(&DataType::Int64).map_err(|e| fmt_err(path, format!("column `{name}`: {e}")))?;
    Ok(c.i64().map_err(|e| fmt_err(path, e))?.iter().collect())
}

fn need<T>(v: Option<T>, path: &Path, col: &str, row: usize) -> Result<T, TablesError> {
    v.ok_or_else(|| fmt_err(path, format!("column `{col}`, row {row}: missing value")))
}

fn read_events(path: &Path) -> Result<Vec<Event>, TablesError> {
    let df = read_parquet(path)?;
    let (trip, kind, label, section) = (
        strs(&df, "trip", path)?,
        strs(&df, "kind", path)?,
        strs(&df, "label", path)?,
        strs(&df, "section_at_onset", path)?,
    );
    let (id, lead) = (ints(&df, "event_id", path)?, ints(&df, "lead_id", path)?);
    let f = |n| f64s(&df, n, path);
    let (t0, t1, onset, peak, ttc, tm, thw, cross) = (
        f("t_start")?,
        f("t_end")?,
        f("onset_t")?,
        f("peak_decel")?,
        f("min_ttc")?,
        f("min_tm")?,
        f("min_thw")?,
        f("crossing_t")?,
    );
    let mut out = Vec::with_capacity(df.height());
    for r in 0..df.height() {
        let k = need(kind[r].clone(), path, "kind", r)?;
        let l = need(label[r].clone(), path, "label", r)?;
        out.push(Event {
            trip: need(trip[r].clone(), path, "trip", r)?,
            event_id: u32::try_from(need(id[r], path, "event_id", r)?)
                .map_err(|_| fmt_err(path, format!("column `event_id`, row {r}: out of range")))?,
            kind: EventKind::parse(&k).ok_or_else(|| fmt_err(path, format!("column `kind`, row {r}: `{k}`")))?,
            label: Label::parse(&l).ok_or_else(|| fmt_err(path, format!("column `label`, row {r}: `{l}`")))?,
            t_start: need(t0[r], path, "t_start", r)?,
            t_end: need(t1[r], path, "t_end", r)?,
            lead_id: need(lead[r], path, "lead_id", r)?,
            onset_t: onset[r],
            peak_decel: need(peak[r], path, "peak_decel", r)?,
            min_ttc: need(ttc[r], path, "min_ttc", r)?,
            min_tm: need(tm[r], path, "min_tm", r)?,
            min_thw: need(thw[r], path, "min_thw", r)?,
            crossing_t: cross[r],
            section_at_onset: section[r].clone(),
        });
    }
    Ok(out)
}

fn read_series(path: &Path) -> Result<Vec<EventSeries>, TablesError> {
    let df = read_parquet(path)?;
    let mut out: Vec<EventSeries> = Vec::new();
    append_series_rows(&df, path, &mut out)?;
    Ok(out)
}

/// A float column as values, nulls as NaN (one copy when the column has no nulls).
fn f64_values(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<f64>, TablesError> {
    let c = df.column(name).map_err(|e| fmt_err(path, e))?;
    let c = c.cast(&DataType::Float64).map_err(|e| fmt_err(path, format!("column `{name}`: {e}")))?;
    let ca = c.f64().map_err(|e| fmt_err(path, e))?.rechunk();
    match ca.cont_slice() {
        Ok(v) => Ok(v.to_vec()),
        Err(_) => Ok(ca.iter().map(|v| v.unwrap_or(f64::NAN)).collect()),
    }
}

/// Appends rows `a..b` of the nine value columns to the last series of `out`.
fn extend_last(out: &mut [EventSeries], cols: &[Vec<f64>], a: usize, b: usize) {
    let Some(s) = out.last_mut() else { return };
    for (dst, src) in [
        &mut s.t,
        &mut s.v_host,
        &mut s.a_host,
        &mut s.v_target,
        &mut s.gap,
        &mut s.ittc,
        &mut s.tm,
        &mut s.thw,
        &mut s.dy,
    ]
    .into_iter()
    .zip(cols)
    {
        dst.extend_from_slice(&src[a..b]);
    }
}

/// Appends the rows of a `series.parquet` frame to `out`, continuing the last series when the first rows belong to
/// it (a series split across row groups). Columns are copied in runs of one series, not row by row.
fn append_series_rows(df: &DataFrame, path: &Path, out: &mut Vec<EventSeries>) -> Result<(), TablesError> {
    let trip = df.column("trip").map_err(|e| fmt_err(path, e))?;
    let trip = trip.str().map_err(|e| fmt_err(path, format!("column `trip`: {e}")))?;
    let id = df.column("event_id").map_err(|e| fmt_err(path, e))?;
    let id = id.cast(&DataType::Int64).map_err(|e| fmt_err(path, format!("column `event_id`: {e}")))?;
    let id = id.i64().map_err(|e| fmt_err(path, e))?;
    let names = ["t", "v_host", "a_host", "v_target", "gap", "ittc", "tm", "thw", "dy"];
    let mut cols = Vec::with_capacity(names.len());
    for n in names {
        cols.push(f64_values(df, n, path)?);
    }
    let mut start = 0usize;
    for (r, (tr, ev)) in trip.iter().zip(id.iter()).enumerate() {
        let tr = need(tr, path, "trip", r)?;
        let ev = u32::try_from(need(ev, path, "event_id", r)?)
            .map_err(|_| fmt_err(path, format!("column `event_id`, row {r}: out of range")))?;
        if !out.last().is_some_and(|s| s.trip == tr && s.event_id == ev) {
            extend_last(out, &cols, start, r);
            start = r;
            out.push(EventSeries { trip: tr.to_string(), event_id: ev, ..Default::default() });
        }
    }
    extend_last(out, &cols, start, df.height());
    Ok(())
}

/// Reads `dir/series.parquet` one row group at a time and hands out its series in file order, so memory stays at
/// about one row group ([`SERIES_BATCH_ROWS`] rows) whatever the file size (used by `ndrisk merge`).
pub struct SeriesReader {
    path: PathBuf,
    metadata: polars::io::parquet::metadata::FileMetadataRef,
    group_rows: Vec<usize>,
    next_group: usize,
    offset: usize,
    buffered: std::collections::VecDeque<EventSeries>,
}

impl std::fmt::Debug for SeriesReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SeriesReader").field("path", &self.path).field("next_group", &self.next_group).finish()
    }
}

impl SeriesReader {
    /// Opens `dir/series.parquet` and reads its footer.
    pub fn open(dir: &Path) -> Result<Self, TablesError> {
        let path = dir.join(SERIES_PARQUET);
        let f = std::fs::File::open(&path).map_err(io(&path))?;
        let mut r = ParquetReader::new(f);
        let metadata = r.get_metadata().map_err(|e| fmt_err(&path, e))?.clone();
        let group_rows = metadata.row_groups.iter().map(|g| g.num_rows()).collect();
        Ok(Self { path, metadata, group_rows, next_group: 0, offset: 0, buffered: Default::default() })
    }

    fn read_group(&mut self) -> Result<(), TablesError> {
        let rows = self.group_rows[self.next_group];
        let f = std::fs::File::open(&self.path).map_err(io(&self.path))?;
        let mut r = ParquetReader::new(f).with_slice(Some((self.offset, rows)));
        r.set_metadata(self.metadata.clone());
        let df = r.finish().map_err(|e| fmt_err(&self.path, e))?;
        self.next_group += 1;
        self.offset += rows;
        let mut v: Vec<EventSeries> = self.buffered.drain(..).collect();
        append_series_rows(&df, &self.path, &mut v)?;
        self.buffered = v.into();
        Ok(())
    }

    /// The next series, or `None` at the end of the file.
    pub fn next_series(&mut self) -> Result<Option<EventSeries>, TablesError> {
        // The last buffered series may continue in the next row group: hand it out only when a later one (or the
        // end of the file) shows it is complete.
        while self.buffered.len() < 2 && self.next_group < self.group_rows.len() {
            self.read_group()?;
        }
        Ok(self.buffered.pop_front())
    }
}

fn read_onsets(path: &Path) -> Result<Vec<Onset>, TablesError> {
    let mut rdr = csv::Reader::from_path(path).map_err(|e| fmt_err(path, e))?;
    let mut out = Vec::new();
    for (row, rec) in rdr.deserialize::<Onset>().enumerate() {
        out.push(rec.map_err(|e| fmt_err(path, format!("row {}: {e}", row + 1)))?);
    }
    Ok(out)
}

/// Read the event and onset rows `write_tables` wrote (`series` stays empty; see [`SeriesReader`]).
pub fn read_event_rows(dir: &Path) -> Result<EventTables, TablesError> {
    Ok(EventTables {
        events: read_events(&dir.join(EVENTS_PARQUET))?,
        onsets: read_onsets(&dir.join(ONSETS_CSV))?,
        series: Vec::new(),
    })
}

/// Read the tables `write_tables` wrote (events and series from parquet, onsets from CSV).
pub fn read_tables(dir: &Path) -> Result<EventTables, TablesError> {
    Ok(EventTables {
        events: read_events(&dir.join(EVENTS_PARQUET))?,
        onsets: read_onsets(&dir.join(ONSETS_CSV))?,
        series: read_series(&dir.join(SERIES_PARQUET))?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn sample_tables() -> EventTables {
        let ev = |trip: &str, id: u32, kind, label, crossing: Option<f64>| Event {
            trip: trip.into(),
            event_id: id,
            kind,
            label,
            t_start: 1.5,
            t_end: 9.25,
            lead_id: 7,
            onset_t: if id == 1 { Some(4.125) } else { None },
            peak_decel: 4.5,
            min_ttc: f64::INFINITY,
            min_tm: -0.25,
            min_thw: 0.8,
            crossing_t: crossing,
            section_at_onset: crossing.map(|_| "y3".to_string()),
        };
        EventTables {
            events: vec![
                ev("a/1-2", 1, EventKind::CarFollowing, Label::Dangerous, None),
                ev("a/1-2", 2, EventKind::CutIn, Label::Normal, Some(3.0)),
            ],
            onsets: vec![Onset {
                trip: "a/1-2".into(),
                event_id: 1,
                label: Label::Dangerous,
                onset_t: 4.125,
                v_host: 15.0,
                v_target: 10.0,
                gap: 20.0,
                ittc: 0.25,
                tm: f64::INFINITY,
                thw: 1.25,
            }],
            series: vec![
                EventSeries {
                    trip: "a/1-2".into(),
                    event_id: 1,
                    t: vec![0.0, 0.1],
                    v_host: vec![1.0, 2.0],
                    a_host: vec![0.0, -1.0],
                    v_target: vec![f64::NAN, 3.0],
                    gap: vec![f64::NAN, 10.0],
                    ittc: vec![f64::NAN, -0.1],
                    tm: vec![f64::NAN, f64::INFINITY],
                    thw: vec![f64::NAN, 5.0],
                    dy: vec![f64::NAN, 0.2],
                },
                EventSeries {
                    trip: "a/1-2".into(),
                    event_id: 2,
                    t: vec![5.0],
                    v_host: vec![1.0],
                    a_host: vec![0.0],
                    v_target: vec![1.0],
                    gap: vec![1.0],
                    ittc: vec![0.0],
                    tm: vec![1.0],
                    thw: vec![1.0],
                    dy: vec![0.0],
                },
            ],
        }
    }

    /// NaN-aware equality of series.
    fn same(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x == y || (x.is_nan() && y.is_nan()))
    }

    #[test]
    fn round_trip_and_deterministic_bytes() {
        let dir = tempfile::tempdir();
        let Ok(dir) = dir else { panic!("no temp dir") };
        let t = sample_tables();
        assert!(write_tables(dir.path(), &t).is_ok());
        let back = read_tables(dir.path());
        let back = match back {
            Ok(b) => b,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(back.events, t.events);
        assert_eq!(back.onsets, t.onsets);
        assert_eq!(back.series.len(), 2);
        assert!(same(&back.series[0].gap, &t.series[0].gap) && same(&back.series[0].tm, &t.series[0].tm));
        assert_eq!(back.series[1].t, vec![5.0]);
        let csv = std::fs::read_to_string(dir.path().join(EVENTS_CSV)).unwrap_or_default();
        assert!(csv.starts_with("trip,event_id,kind,label,t_start,t_end,lead_id,onset_t,"), "{csv}");
        assert!(csv.contains("a/1-2,2,cut_in,normal,1.5,9.25,7,,4.5,inf,-0.25,0.8,3.0,y3"), "{csv}");
        // Same tables again → identical bytes.
        let bytes = |n: &str| std::fs::read(dir.path().join(n)).unwrap_or_default();
        let first: Vec<Vec<u8>> =
            [EVENTS_PARQUET, EVENTS_CSV, ONSETS_CSV, SERIES_PARQUET].iter().map(|n| bytes(n)).collect();
        assert!(write_tables(dir.path(), &t).is_ok());
        let second: Vec<Vec<u8>> =
            [EVENTS_PARQUET, EVENTS_CSV, ONSETS_CSV, SERIES_PARQUET].iter().map(|n| bytes(n)).collect();
        assert_eq!(first, second);
        // Only the four files, no temporaries left behind.
        assert_eq!(std::fs::read_dir(dir.path()).map(|d| d.count()).unwrap_or(0), 4);
    }

    #[test]
    fn batched_series_are_identical_for_any_thread_count_and_read_back() {
        // 40 events × 37 rows in row groups of 100 rows: 15 batches, encoded 1, 2 or 3 at a time.
        let series: Vec<EventSeries> = (0..40u32)
            .map(|id| {
                let v = |k: f64| (0..37).map(|i| f64::from(id) * k + f64::from(i) * 0.1).collect::<Vec<_>>();
                EventSeries {
                    trip: format!("trip_{:02}", id / 7),
                    event_id: id,
                    t: v(1.0),
                    v_host: v(0.5),
                    a_host: vec![f64::NAN; 37],
                    v_target: v(-0.25),
                    gap: v(2.0),
                    ittc: v(0.01),
                    tm: v(-0.3),
                    thw: vec![f64::INFINITY; 37],
                    dy: v(0.0),
                }
            })
            .collect();
        let write = |threads: usize| {
            let dir = tempfile::tempdir().unwrap();
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut w = SeriesWriter::with_batch_rows(dir.path(), 100).unwrap();
                for s in &series {
                    w.push(s.clone()).unwrap();
                }
                w.finish().unwrap();
            });
            let bytes = std::fs::read(dir.path().join(SERIES_PARQUET)).unwrap();
            (dir, bytes)
        };
        let (dir, one) = write(1);
        for threads in [2, 3] {
            assert!(write(threads).1 == one, "series.parquet differs with {threads} threads");
        }
        let back = read_series(&dir.path().join(SERIES_PARQUET)).unwrap();
        assert_eq!(back.len(), series.len());
        for (a, b) in back.iter().zip(&series) {
            assert_eq!((&a.trip, a.event_id), (&b.trip, b.event_id));
            assert!(same(&a.t, &b.t) && same(&a.a_host, &b.a_host) && same(&a.thw, &b.thw) && same(&a.tm, &b.tm));
        }
        let rows = polars::io::parquet::read::ParquetReader::new(
            std::fs::File::open(dir.path().join(SERIES_PARQUET)).unwrap(),
        )
        .num_rows()
        .unwrap();
        assert_eq!(rows, 40 * 37);
    }

    #[test]
    fn empty_tables_have_headers() {
        let Ok(dir) = tempfile::tempdir() else { panic!("no temp dir") };
        assert!(write_tables(dir.path(), &EventTables::default()).is_ok());
        let on = std::fs::read_to_string(dir.path().join(ONSETS_CSV)).unwrap_or_default();
        assert_eq!(on.trim(), ONSET_COLUMNS.join(","));
        let back = read_tables(dir.path());
        assert!(back.is_ok_and(|b| b.events.is_empty() && b.series.is_empty()));
    }

    #[test]
    fn series_reader_streams_across_row_groups() {
        let Ok(dir) = tempfile::tempdir() else { panic!("no temp dir") };
        let series: Vec<EventSeries> = (0..9u32)
            .map(|i| {
                let n = 1 + (i as usize * 5) % 7;
                let v = |k: f64| (0..n).map(|j| j as f64 * k + f64::from(i)).collect::<Vec<_>>();
                EventSeries {
                    trip: format!("t{}", i / 4),
                    event_id: i,
                    t: v(0.1),
                    v_host: v(1.0),
                    a_host: v(-0.5),
                    v_target: vec![f64::NAN; n],
                    gap: v(2.0),
                    ittc: v(0.01),
                    tm: vec![f64::INFINITY; n],
                    thw: v(0.3),
                    dy: v(-0.2),
                }
            })
            .collect();
        // Row groups of ~4 rows: most series end in a group of their own, some groups hold several.
        let Ok(mut w) = SeriesWriter::with_batch_rows(dir.path(), 4) else { panic!("writer") };
        for s in &series {
            assert!(w.push(s.clone()).is_ok());
        }
        assert!(w.finish().is_ok());
        let Ok(mut r) = SeriesReader::open(dir.path()) else { panic!("reader") };
        let mut back = Vec::new();
        while let Ok(Some(s)) = r.next_series() {
            back.push(s);
        }
        let bits = |v: &[EventSeries]| {
            v.iter().map(|s| (s.trip.clone(), s.event_id, s.t.clone(), s.v_target.len())).collect::<Vec<_>>()
        };
        assert_eq!(bits(&back), bits(&series));
        assert!(r.group_rows.len() > 2, "{:?}", r.group_rows);
    }
}
