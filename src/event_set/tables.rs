//! Writing and reading the event tables (docs/events.md §8):
//!
//! - `events.parquet` and `events.csv` — one row per event;
//! - `onsets.csv` — one row per event with a braking onset (values at the onset sample);
//! - `series.parquet` — the aligned per-sample series of every event.
//!
//! Column names and types are those of docs/events.md §8. Every file is written to a temporary file in the same
//! folder and renamed into place (atomic). Rows are written in the order of [`EventTables`] (sorted by trip,
//! event_id by [`crate::events::merge`]), so equal tables give byte-identical files ([`super::parquet_io`] for the Parquet
//! side, [`super::series_file`] for `series.parquet`).

use super::error::{TablesError, fmt_err, io};
pub use super::files::{EVENTS_CSV, EVENTS_PARQUET, ONSETS_CSV};
use super::parquet_io::{self as pq, Column, Table, Values};
use super::series_file::{SERIES_PARQUET, SeriesWriter, read_series};
use crate::events::model::{Event, EventKind, EventTables, Label, Onset};
use std::io::Write;
use std::path::Path;

/// Write `bytes` (produced by `fill`) to `dir/name` atomically ([`crate::atomic::AtomicFile`]).
fn write_atomic(
    dir: &Path,
    name: &str,
    fill: impl FnOnce(&mut std::fs::File) -> Result<(), String>,
) -> Result<(), TablesError> {
    let path = dir.join(name);
    let mut f = crate::atomic::AtomicFile::create(&path).map_err(io(&path))?;
    fill(f.file()).map_err(|m| fmt_err(&path, m))?;
    f.file().flush().map_err(io(&path))?;
    f.commit().map_err(io(&path))
}

/// The columns of `events.parquet`.
pub const EVENTS_SCHEMA: &str = "message events {
  REQUIRED BYTE_ARRAY trip (STRING);
  REQUIRED INT32 event_id (INTEGER(32,false));
  REQUIRED BYTE_ARRAY kind (STRING);
  REQUIRED BYTE_ARRAY label (STRING);
  REQUIRED DOUBLE t_start;
  REQUIRED DOUBLE t_end;
  REQUIRED INT64 lead_id;
  OPTIONAL DOUBLE onset_t;
  REQUIRED DOUBLE peak_decel;
  REQUIRED DOUBLE min_ttc;
  REQUIRED DOUBLE min_tm;
  REQUIRED DOUBLE min_thw;
  OPTIONAL DOUBLE crossing_t;
  OPTIONAL DOUBLE entry_t;
  OPTIONAL BYTE_ARRAY truncated (STRING);
  OPTIONAL BYTE_ARRAY section_at_onset (STRING);
  REQUIRED DOUBLE alarm_start_t;
  REQUIRED DOUBLE exposure_s;
  OPTIONAL BYTE_ARRAY driver (STRING);
}";

fn events_parquet(events: &[Event]) -> pq::PqResult<Vec<u8>> {
    let f = |g: &dyn Fn(&Event) -> f64| Values::F64(events.iter().map(g).collect());
    let o = |g: &dyn Fn(&Event) -> Option<f64>| Values::OptF64(events.iter().map(g).collect());
    let cols = vec![
        ("trip", Values::Str(events.iter().map(|e| e.trip.as_str()).collect())),
        ("event_id", Values::U32(events.iter().map(|e| e.event_id).collect())),
        ("kind", Values::Str(events.iter().map(|e| e.kind.as_str()).collect())),
        ("label", Values::Str(events.iter().map(|e| e.label.as_str()).collect())),
        ("t_start", f(&|e| e.t_start)),
        ("t_end", f(&|e| e.t_end)),
        ("lead_id", Values::I64(events.iter().map(|e| e.lead_id).collect())),
        ("onset_t", o(&|e| e.onset_t)),
        ("peak_decel", f(&|e| e.peak_decel)),
        ("min_ttc", f(&|e| e.min_ttc)),
        ("min_tm", f(&|e| e.min_tm)),
        ("min_thw", f(&|e| e.min_thw)),
        ("crossing_t", o(&|e| e.crossing_t)),
        ("entry_t", o(&|e| e.entry_t)),
        ("truncated", Values::OptStr(events.iter().map(|e| e.truncated.as_deref()).collect())),
        ("section_at_onset", Values::OptStr(events.iter().map(|e| e.section_at_onset.as_deref()).collect())),
        ("alarm_start_t", f(&|e| e.alarm_start_t)),
        ("exposure_s", f(&|e| e.exposure_s)),
        ("driver", Values::OptStr(events.iter().map(|e| e.driver.as_deref()).collect())),
    ];
    pq::encode_file(&pq::schema(EVENTS_SCHEMA)?, &[cols])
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
pub const EVENT_COLUMNS: [&str; 19] = [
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
    "entry_t",
    "truncated",
    "section_at_onset",
    "alarm_start_t",
    "exposure_s",
    "driver",
];
/// Column names of `onsets.csv` (a file without the last, `driver`, reads with the driver unknown).
pub const ONSET_COLUMNS: [&str; 11] =
    ["trip", "event_id", "label", "onset_t", "v_host", "v_target", "gap", "ittc", "tm", "thw", "driver"];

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
    let bytes = events_parquet(&tables.events).map_err(|e| fmt_err(&dir.join(EVENTS_PARQUET), e))?;
    write_atomic(dir, EVENTS_PARQUET, |f| f.write_all(&bytes).map_err(|e| e.to_string()))?;
    write_csv(dir, EVENTS_CSV, &tables.events, &EVENT_COLUMNS)?;
    write_csv(dir, ONSETS_CSV, &tables.onsets, &ONSET_COLUMNS)?;
    Ok(())
}

fn need<T>(v: Option<T>, path: &Path, col: &str, row: usize) -> Result<T, TablesError> {
    v.ok_or_else(|| fmt_err(path, format!("column `{col}`, row {row}: missing value")))
}

/// Opens a table file after checking that it is a regular file (a FIFO is never opened: it would block; a
/// directory, device or dangling link is refused with a message naming it).
pub(crate) fn open_table(path: &Path) -> Result<std::fs::File, TablesError> {
    crate::ingest::open_regular(path, "file").map_err(|e| match e {
        crate::ingest::IngestError::Format { message, .. } => fmt_err(path, message),
        other => fmt_err(path, other.to_string().trim_start_matches(&format!("{}: ", path.display()))),
    })
}

/// Longest line of `onsets.csv` accepted, bytes (a row is about 150 bytes; a file without line breaks must not
/// grow the record buffer without bound).
pub const MAX_ONSETS_LINE_BYTES: usize = 1 << 20;

fn read_events(path: &Path) -> Result<Vec<Event>, TablesError> {
    let file = open_table(path)?;
    let schema = pq::schema(EVENTS_SCHEMA).map_err(|e| fmt_err(path, e))?;
    let table = Table::open(file, &schema).map_err(|e| fmt_err(path, e))?;
    let mut out = Vec::new();
    for g in 0..table.row_groups() {
        let cols = table.read_group(g).map_err(|e| fmt_err(path, format!("row group {g}: {e}")))?;
        read_event_group(&cols, path, &mut out)?;
    }
    Ok(out)
}

fn read_event_group(cols: &[Column], path: &Path, out: &mut Vec<Event>) -> Result<(), TablesError> {
    let bad = || fmt_err(path, "unexpected column types");
    let [
        Column::Utf8(trip),
        Column::Int(id),
        Column::Utf8(kind),
        Column::Utf8(label),
        Column::Dense(t0),
        Column::Dense(t1),
        Column::Int(lead),
        Column::F64(onset),
        Column::Dense(peak),
        Column::Dense(ttc),
        Column::Dense(tm),
        Column::Dense(thw),
        Column::F64(cross),
        Column::F64(entry),
        Column::Str(truncated),
        Column::Str(section),
        Column::Dense(alarm0),
        Column::Dense(exposure),
        Column::Str(driver),
    ] = cols
    else {
        return Err(bad());
    };
    let row0 = out.len();
    type Bytes = parquet::data_type::ByteArray;
    fn cell<'a>(c: &'a [Bytes], name: &str, r: usize, row0: usize, path: &Path) -> Result<&'a str, TablesError> {
        pq::utf8(&c[r], name).map_err(|e| fmt_err(path, format!("row {}: {e}", row0 + r)))
    }
    let text = |c, name, r: usize| cell(c, name, r, row0, path);
    for r in 0..trip.len() {
        let row = row0 + r;
        let k = text(kind, "kind", r)?;
        let l = text(label, "label", r)?;
        out.push(Event {
            trip: text(trip, "trip", r)?.to_string(),
            event_id: u32::try_from(need(id[r], path, "event_id", row)?)
                .map_err(|_| fmt_err(path, format!("column `event_id`, row {row}: out of range")))?,
            kind: EventKind::parse(k).ok_or_else(|| fmt_err(path, format!("column `kind`, row {row}: `{k}`")))?,
            label: Label::parse(l).ok_or_else(|| fmt_err(path, format!("column `label`, row {row}: `{l}`")))?,
            t_start: t0[r],
            t_end: t1[r],
            lead_id: need(lead[r], path, "lead_id", row)?,
            onset_t: onset[r],
            peak_decel: peak[r],
            min_ttc: ttc[r],
            min_tm: tm[r],
            min_thw: thw[r],
            crossing_t: cross[r],
            entry_t: entry[r],
            truncated: truncated[r].clone().filter(|x| !x.is_empty()),
            section_at_onset: section[r].clone(),
            alarm_start_t: alarm0[r],
            exposure_s: exposure[r],
            driver: driver[r].clone().filter(|d| !d.is_empty()),
        });
    }
    Ok(())
}

/// The rows of `onsets.csv` and one message per row that could not be parsed (`row N: why`, row 1 = the first
/// data row). A header that is not `onsets.csv`'s, an I/O error or a line longer than
/// [`MAX_ONSETS_LINE_BYTES`] is an error for the whole file.
fn read_onsets(path: &Path) -> Result<(Vec<Onset>, Vec<String>), TablesError> {
    // (`Vec<String>`: the reasons, without the file name; see `skipped_rows`.)
    let file = open_table(path)?;
    let lines = crate::ingest::limits::LineLimit::new(std::io::BufReader::new(file), MAX_ONSETS_LINE_BYTES);
    let mut rdr = csv::Reader::from_reader(lines);
    let header: Vec<String> = rdr.headers().map_err(|e| fmt_err(path, e))?.iter().map(str::to_string).collect();
    let required = &ONSET_COLUMNS[..ONSET_COLUMNS.len() - 1];
    if let Some(missing) = required.iter().find(|c| !header.iter().any(|h| h == *c)) {
        return Err(fmt_err(path, format!("header has no column `{missing}` (columns: {})", ONSET_COLUMNS.join(","))));
    }
    let (mut out, mut skipped) = (Vec::new(), Vec::new());
    for (row, rec) in rdr.deserialize::<Onset>().enumerate() {
        match rec {
            Ok(o) => out.push(o),
            // A row the CSV layer cannot deliver (I/O, an over-long line) ends the file: an error.
            Err(e) if matches!(e.kind(), csv::ErrorKind::Io(_)) => {
                let why = match e.into_kind() {
                    csv::ErrorKind::Io(io)
                        if io.get_ref().is_some_and(|i| i.is::<crate::ingest::limits::LineTooLong>()) =>
                    {
                        format!("row {}: line longer than {MAX_ONSETS_LINE_BYTES} bytes", row + 1)
                    }
                    k => format!("row {}: {k:?}", row + 1),
                };
                return Err(fmt_err(path, why));
            }
            Err(e) => skipped.push(format!("row {}: {e}", row + 1)),
        }
    }
    Ok((out, skipped))
}

/// The event and onset rows `write_tables` wrote (`series` stays empty; see [`SeriesFile`]), and one message per
/// `onsets.csv` row skipped because it could not be parsed (`FILE: row N: why; row skipped …`).
pub fn read_event_rows_skipping(dir: &Path) -> Result<(EventTables, Vec<String>), TablesError> {
    let path = dir.join(ONSETS_CSV);
    let (onsets, bad) = read_onsets(&path)?;
    let events = read_events(&dir.join(EVENTS_PARQUET))?;
    Ok((EventTables { events, onsets, series: Vec::new() }, skipped_rows(&path, bad)))
}

/// The tables `write_tables` wrote (events and series from parquet, onsets from CSV), and one message per
/// `onsets.csv` row skipped because it could not be parsed.
pub fn read_tables_skipping(dir: &Path) -> Result<(EventTables, Vec<String>), TablesError> {
    let (mut t, skipped) = read_event_rows_skipping(dir)?;
    t.series = read_series(&dir.join(SERIES_PARQUET))?;
    Ok((t, skipped))
}

fn skipped_rows(path: &Path, bad: Vec<String>) -> Vec<String> {
    bad.into_iter()
        .map(|why| format!("{}: {why}; row skipped (that event's braking onset is not used)", path.display()))
        .collect()
}

/// [`read_event_rows_skipping`], with an unparseable `onsets.csv` row an error.
pub fn read_event_rows(dir: &Path) -> Result<EventTables, TablesError> {
    let path = dir.join(ONSETS_CSV);
    let (onsets, bad) = read_onsets(&path)?;
    if let Some(first) = bad.into_iter().next() {
        return Err(fmt_err(&path, first));
    }
    Ok(EventTables { events: read_events(&dir.join(EVENTS_PARQUET))?, onsets, series: Vec::new() })
}

/// [`read_tables_skipping`], with an unparseable `onsets.csv` row an error.
pub fn read_tables(dir: &Path) -> Result<EventTables, TablesError> {
    let mut t = read_event_rows(dir)?;
    t.series = read_series(&dir.join(SERIES_PARQUET))?;
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event_set::series_file::SeriesFile;
    use crate::events::EventSeries;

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
            entry_t: crossing.map(|c| c + 0.75),
            truncated: crossing.filter(|_| id == 2).map(|_| "entry_near_record_end".to_string()),
            section_at_onset: crossing.map(|_| "y3".to_string()),
            alarm_start_t: 0.0,
            exposure_s: 15.0,
            driver: None,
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
                driver: None,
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
        assert!(
            csv.contains("a/1-2,2,cut_in,normal,1.5,9.25,7,,4.5,inf,-0.25,0.8,3.0,3.75,entry_near_record_end,y3"),
            "{csv}"
        );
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

    fn many_series() -> Vec<EventSeries> {
        (0..40u32)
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
            .collect()
    }

    #[test]
    fn series_bytes_do_not_depend_on_threads_fragments_or_splicing() {
        use rayon::prelude::*;
        let series = many_series();
        let bytes_of = |dir: &tempfile::TempDir| std::fs::read(dir.path().join(SERIES_PARQUET)).unwrap();
        // 1. Pushed one series at a time.
        let pushed = tempfile::tempdir().unwrap();
        let mut w = SeriesWriter::create(pushed.path()).unwrap();
        for s in &series {
            w.push(s.clone()).unwrap();
        }
        w.finish().unwrap();
        // 2. Fragments encoded per trip on a 3-thread pool, events shuffled within the trip, then spliced.
        let trips: Vec<String> = (0..6).map(|i| format!("trip_{i:02}")).collect();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let fragments: Vec<Vec<u8>> = pool.install(|| {
            trips
                .par_iter()
                .map(|t| {
                    let mut mine: Vec<EventSeries> = series.iter().filter(|s| &s.trip == t).rev().cloned().collect();
                    crate::event_set::series_file::encode_trip(&mut mine).unwrap().unwrap()
                })
                .collect()
        });
        let spliced = tempfile::tempdir().unwrap();
        let mut w = SeriesWriter::create(spliced.path()).unwrap();
        for (t, f) in trips.iter().zip(fragments) {
            w.push_fragment(t, f).unwrap();
        }
        w.finish().unwrap();
        assert!(bytes_of(&pushed) == bytes_of(&spliced), "fragments spliced differ from series pushed");
        // 3. Row groups copied out of that file, as `merge` does.
        let src = SeriesFile::open(spliced.path()).unwrap();
        assert_eq!(src.trips, trips);
        let copied = tempfile::tempdir().unwrap();
        let mut w = SeriesWriter::create(copied.path()).unwrap();
        for t in &trips {
            assert!(w.copy_trip(&src, t).unwrap());
        }
        assert!(!w.copy_trip(&src, "not_there").unwrap());
        w.finish().unwrap();
        assert!(bytes_of(&copied) == bytes_of(&pushed), "copied row groups differ");
        // Read back: same series, same values.
        let back = read_series(&copied.path().join(SERIES_PARQUET)).unwrap();
        assert_eq!(back.len(), series.len());
        for (a, b) in back.iter().zip(&series) {
            assert_eq!((&a.trip, a.event_id), (&b.trip, b.event_id));
            assert!(same(&a.t, &b.t) && same(&a.a_host, &b.a_host) && same(&a.thw, &b.thw) && same(&a.tm, &b.tm));
        }
    }

    #[test]
    fn series_out_of_trip_order_are_refused() {
        let series = many_series();
        let dir = tempfile::tempdir().unwrap();
        let mut w = SeriesWriter::create(dir.path()).unwrap();
        w.push(series[10].clone()).unwrap();
        w.push(series[0].clone()).unwrap();
        let e = w.push(series[11].clone()).and_then(|()| w.finish()).unwrap_err().to_string();
        assert!(e.contains("not in order") && e.contains("series.parquet"), "{e}");
        assert!(!dir.path().join(SERIES_PARQUET).exists());
        let mut ragged = series[0].clone();
        ragged.gap.pop();
        let e = crate::event_set::series_file::encode_trip(&mut [ragged]).unwrap_err();
        assert!(e.contains("unequal length"), "{e}");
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
}
