//! CSV trip folders: `ego.csv`, `targets.csv`, optional `lanes.csv`, optional `trip.toml`.
//!
//! Columns are found by header name (any order, unknown columns ignored, a [`Mapping`] may rename them).
//! Floats are written in their shortest round-trip form, so write → read gives the same bits. Every file is
//! written atomically (temp file in the same folder, then rename).

use super::columns::{Builder, push_f64};
use super::error::LogError;
use super::limits::{IngestLimits, LineLimit, LineTooLong};
use super::mapping::{ChannelMapping, Mapping};
use super::schema::Channel;
use super::trip::{EgoChannel, LaneChannel, TargetChannel, Trip, TripMeta};
use std::io::Write;
use std::path::Path;

/// One column to write: name and a formatter for row `i`.
pub(crate) enum Out<'a> {
    F(&'a [f64]),
    B(&'a [bool]),
    I(&'a [i64]),
    C(&'a [super::trip::TargetClass]),
}

impl Out<'_> {
    pub(crate) fn len(&self) -> usize {
        match self {
            Out::F(v) => v.len(),
            Out::B(v) => v.len(),
            Out::I(v) => v.len(),
            Out::C(v) => v.len(),
        }
    }
    fn push(&self, i: usize, out: &mut Vec<u8>) {
        match self {
            Out::F(v) => push_f64(out, v[i], false),
            Out::B(v) => out.push(if v[i] { b'1' } else { b'0' }),
            Out::I(v) => out.extend_from_slice(v[i].to_string().as_bytes()),
            Out::C(v) => out.extend_from_slice(v[i].as_str().as_bytes()),
        }
    }
}

/// The present columns of each channel, in canonical order.
pub(crate) fn ego_columns(e: &EgoChannel) -> Vec<(&'static str, Out<'_>)> {
    let mut c = vec![("t", Out::F(&e.t)), ("speed", Out::F(&e.speed))];
    if let Some(v) = &e.accel {
        c.push(("accel", Out::F(v)));
    }
    if let Some(v) = &e.brake {
        c.push(("brake", Out::B(v)));
    }
    if let Some(v) = &e.brake_pressure {
        c.push(("brake_pressure", Out::F(v)));
    }
    if let Some(v) = &e.yaw_rate {
        c.push(("yaw_rate", Out::F(v)));
    }
    if let Some(v) = &e.steer {
        c.push(("steer", Out::F(v)));
    }
    if let Some(v) = &e.adas {
        c.push(("adas", Out::B(v)));
    }
    c
}

pub(crate) fn target_columns(tg: &TargetChannel) -> Vec<(&'static str, Out<'_>)> {
    let mut c = vec![
        ("t", Out::F(&tg.t)),
        ("id", Out::I(&tg.id)),
        ("class", Out::C(&tg.class)),
        ("dx", Out::F(&tg.dx)),
        ("dy", Out::F(&tg.dy)),
        ("vx_rel", Out::F(&tg.vx_rel)),
    ];
    if let Some(v) = &tg.ax_rel {
        c.push(("ax_rel", Out::F(v)));
    }
    if let Some(v) = &tg.width {
        c.push(("width", Out::F(v)));
    }
    if let Some(v) = &tg.length {
        c.push(("length", Out::F(v)));
    }
    c
}

pub(crate) fn lane_columns(l: &LaneChannel) -> Vec<(&'static str, Out<'_>)> {
    let mut c = vec![("t", Out::F(&l.t)), ("left", Out::F(&l.left)), ("right", Out::F(&l.right))];
    if let Some(v) = &l.quality {
        c.push(("quality", Out::F(v)));
    }
    c
}

/// Checks that every column has as many rows as `t`.
pub(crate) fn check_lengths(file: &str, ch: Channel, cols: &[(&'static str, Out<'_>)]) -> Result<usize, LogError> {
    let n = cols.first().map_or(0, |c| c.1.len());
    for (name, c) in cols {
        if c.len() != n {
            return Err(LogError::Write {
                file: file.into(),
                channel: ch.name().into(),
                message: format!("column `{name}` has {} rows but `t` has {n}", c.len()),
            });
        }
    }
    Ok(n)
}

/// Writes `bytes` to `path` atomically (temp file in the same folder, then rename).
pub(crate) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), LogError> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let err = |e: std::io::Error| LogError::io(path.display(), e);
    let mut tmp = crate::atomic::temp_file_in(dir).map_err(err)?;
    {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, tmp.as_file_mut());
        write(&mut w).map_err(err)?;
        w.flush().map_err(err)?;
    }
    publish(tmp, path)
}

/// Gives a finished temp file the usual permissions (temp files are created 0600) and renames it to `path`.
pub(crate) fn publish(tmp: tempfile::NamedTempFile, path: &Path) -> Result<(), LogError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(|e| LogError::io(path.display(), e))?;
    }
    tmp.persist(path).map_err(|e| LogError::io(path.display(), e.error))?;
    Ok(())
}

fn write_channel(dir: &Path, ch: Channel, cols: &[(&'static str, Out<'_>)]) -> Result<(), LogError> {
    let path = dir.join(ch.csv_file());
    let n = check_lengths(&path.display().to_string(), ch, cols)?;
    write_atomic(&path, |w| {
        let header: Vec<&str> = cols.iter().map(|c| c.0).collect();
        w.write_all(header.join(",").as_bytes())?;
        w.write_all(b"\n")?;
        let mut line = Vec::with_capacity(256);
        for i in 0..n {
            line.clear();
            for (k, (_, c)) in cols.iter().enumerate() {
                if k > 0 {
                    line.push(b',');
                }
                c.push(i, &mut line);
            }
            line.push(b'\n');
            w.write_all(&line)?;
        }
        Ok(())
    })
}

/// Writes a trip folder: `ego.csv`, `targets.csv`, `lanes.csv` (when the trip has lanes) and `trip.toml`.
/// Creates `dir` if needed. A stale `lanes.csv` is removed when the trip has no lanes.
pub fn write_trip(dir: &Path, trip: &Trip) -> Result<(), LogError> {
    std::fs::create_dir_all(dir).map_err(|e| LogError::io(dir.display(), e))?;
    write_channel(dir, Channel::Ego, &ego_columns(&trip.ego))?;
    write_channel(dir, Channel::Targets, &target_columns(&trip.targets))?;
    match &trip.lanes {
        Some(l) => write_channel(dir, Channel::Lanes, &lane_columns(l))?,
        None => {
            let p = dir.join(Channel::Lanes.csv_file());
            if p.exists() {
                std::fs::remove_file(&p).map_err(|e| LogError::io(p.display(), e))?;
            }
        }
    }
    let meta_path = dir.join("trip.toml");
    let text = toml::to_string(&trip.meta)
        .map_err(|e| LogError::Meta { file: meta_path.display().to_string(), message: e.to_string() })?;
    write_atomic(&meta_path, |w| w.write_all(text.as_bytes()))
}

/// Reads one channel's CSV file into a builder; `samples` is what is left of the trip's sample budget.
fn read_channel<'m>(
    path: &Path,
    ch: Channel,
    map: Option<&'m ChannelMapping>,
    mapping: Option<&'m Mapping>,
    limits: &IngestLimits,
    samples: &mut usize,
) -> Result<Builder<'m>, LogError> {
    let file = path.display().to_string();
    let f = super::open_regular(path, ch.name())?;
    let size = f.metadata().map(|m| m.len()).unwrap_or(0);
    let mut input = std::io::BufReader::with_capacity(1 << 18, LineLimit::new(f, limits.max_csv_line_bytes));
    check_encoding(&file, ch, &mut input)?;
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).buffer_capacity(1 << 18).from_reader(input);
    let mut b = Builder::new(ch, file.clone(), map, mapping.map(|m| &m.classes));
    let headers = match rdr.byte_headers() {
        Ok(h) => h.clone(),
        Err(e) => return Err(csv_error(&file, ch, 0, e, limits)),
    };
    if headers.is_empty() || (headers.len() == 1 && headers[0].trim_ascii().is_empty()) {
        return Err(LogError::Empty {
            file,
            channel: ch.name().into(),
            message: "file is empty (no header line)".into(),
        });
    }
    // Map header positions to canonical columns.
    let cap = (size / 40).min(1 << 24) as usize;
    let mut slots: Vec<(usize, usize)> = Vec::new(); // (position in record, canonical index)
    for (ci, _) in ch.columns().iter().enumerate() {
        let want = b.source_name(ci).to_string();
        let found: Vec<usize> = headers
            .iter()
            .enumerate()
            .filter(|(_, h)| {
                let h = h.trim_ascii();
                h.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(h) == want.as_bytes()
            })
            .map(|(p, _)| p)
            .collect();
        if found.len() > 1 {
            let fields: Vec<String> = found.iter().map(|p| (p + 1).to_string()).collect();
            return Err(LogError::Format {
                file,
                channel: ch.name().into(),
                message: format!(
                    "header names column `{want}` {} times (fields {}); which one is meant is ambiguous",
                    found.len(),
                    fields.join(", ")
                ),
            });
        }
        if let Some(&p) = found.first() {
            b.declare(ci, cap);
            slots.push((p, ci));
        }
    }
    b.check_required()?;
    // Frames (rows with the same `t`) are counted on the targets channel.
    let t_pos = (ch == Channel::Targets).then(|| slots.iter().find(|s| s.1 == 0).map(|s| s.0)).flatten();
    let (mut last_t, mut frame) = (Vec::new(), 0usize);
    let mut rec = csv::ByteRecord::new();
    let mut row = 0usize;
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(csv_error(&file, ch, row + 1, e, limits)),
        }
        row += 1;
        if row > *samples {
            return Err(limits.exceeded("max_samples_per_trip", &file, ch.name(), Some(row)));
        }
        if let Some(p) = t_pos {
            let t = rec.get(p).unwrap_or(b"");
            if t == last_t.as_slice() {
                frame += 1;
                if frame > limits.max_targets_per_frame {
                    return Err(limits.exceeded("max_targets_per_frame", &file, ch.name(), Some(row)));
                }
            } else {
                last_t.clear();
                last_t.extend_from_slice(t);
                frame = 1;
            }
        }
        for &(p, ci) in &slots {
            let cell = rec.get(p).unwrap_or(b"");
            b.push_text(ci, cell, row)?;
        }
    }
    *samples -= row;
    b.rows = row;
    Ok(b)
}

/// Refuses UTF-16 (byte-order mark, or NUL bytes in the first block) before the CSV parser sees it, so the
/// message says what the file is instead of "missing column `t`".
fn check_encoding(file: &str, ch: Channel, input: &mut impl std::io::BufRead) -> Result<(), LogError> {
    let head = input.fill_buf().map_err(|e| LogError::io(file, e))?;
    let what = if head.starts_with(&[0xFF, 0xFE]) {
        Some("is UTF-16 little-endian (byte-order mark FF FE); save it as UTF-8")
    } else if head.starts_with(&[0xFE, 0xFF]) {
        Some("is UTF-16 big-endian (byte-order mark FE FF); save it as UTF-8")
    } else if head.contains(&0) {
        Some("contains NUL bytes: UTF-16 without a byte-order mark, or not a text file; save it as UTF-8 CSV")
    } else {
        None
    };
    match what {
        Some(m) => Err(LogError::Format { file: file.into(), channel: ch.name().into(), message: m.into() }),
        None => Ok(()),
    }
}

fn csv_error(file: &str, ch: Channel, row: usize, e: csv::Error, limits: &IngestLimits) -> LogError {
    if let csv::ErrorKind::Io(io) = e.kind()
        && io.get_ref().is_some_and(|i| i.is::<LineTooLong>())
    {
        return limits.exceeded("max_csv_line_bytes", file, ch.name(), Some(row));
    }
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("has {len} fields but the header has {expected_len}")
        }
        csv::ErrorKind::Utf8 { .. } => "is not valid UTF-8".to_string(),
        _ => e.to_string(),
    };
    if row == 0 {
        return LogError::BadRow {
            file: file.into(),
            channel: ch.name().into(),
            row: 0,
            message: format!("header {message}"),
        };
    }
    LogError::BadRow { file: file.into(), channel: ch.name().into(), row, message: format!("row {message}") }
}

/// Whether anything (file, folder, link, even a dangling one) is at `p`.
fn present(p: &Path) -> bool {
    std::fs::symlink_metadata(p).is_ok()
}

/// Reads `trip.toml` if present; the id defaults to the folder name.
fn read_meta(dir: &Path) -> Result<TripMeta, LogError> {
    let path = dir.join("trip.toml");
    let default_id = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if !present(&path) {
        return Ok(TripMeta { id: default_id, ..TripMeta::default() });
    }
    let file = path.display().to_string();
    let mut text = String::new();
    std::io::Read::read_to_string(&mut super::open_regular(&path, "trip")?, &mut text)
        .map_err(|e| LogError::io(&file, e))?;
    toml::from_str(&text).map_err(|e| LogError::Meta { file, message: e.to_string() })
}

/// Reads a trip folder with the default [`IngestLimits`]. With a mapping, file names, column names and units
/// are translated first.
pub fn read_trip(dir: &Path, mapping: Option<&Mapping>) -> Result<Trip, LogError> {
    read_trip_with(dir, mapping, &IngestLimits::default())
}

/// Reads a trip folder within `limits`. Every file must be a regular file (links to one are followed).
pub fn read_trip_with(dir: &Path, mapping: Option<&Mapping>, limits: &IngestLimits) -> Result<Trip, LogError> {
    let name = |ch: Channel| -> String {
        mapping.and_then(|m| m.channel(ch).file.clone()).unwrap_or_else(|| ch.csv_file().to_string())
    };
    let cm = |ch: Channel| mapping.map(|m| m.channel(ch));
    let mut budget = limits.max_samples_per_trip;
    let meta = read_meta(dir)?;
    let mut read = |ch: Channel| read_channel(&dir.join(name(ch)), ch, cm(ch), mapping, limits, &mut budget);
    let ego = read(Channel::Ego)?.into_ego()?;
    let targets = read(Channel::Targets)?.into_targets()?;
    let lanes = if present(&dir.join(name(Channel::Lanes))) { Some(read(Channel::Lanes)?.into_lanes()?) } else { None };
    Ok(Trip { meta, ego, targets, lanes })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::log::test_util::sample_trip;

    #[test]
    fn write_read_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let trip = sample_trip();
        write_trip(dir.path(), &trip).unwrap();
        let back = read_trip(dir.path(), None).unwrap();
        assert_eq!(back, trip);
    }

    #[test]
    fn missing_column_names_file_and_column() {
        let dir = tempfile::tempdir().unwrap();
        write_trip(dir.path(), &sample_trip()).unwrap();
        std::fs::write(dir.path().join("ego.csv"), "t,accel\n0,1\n").unwrap();
        let e = read_trip(dir.path(), None).unwrap_err().to_string();
        assert!(e.contains("ego.csv") && e.contains("ego") && e.contains("`speed`"), "{e}");
    }

    #[test]
    fn wrong_type_names_row_and_value() {
        let dir = tempfile::tempdir().unwrap();
        write_trip(dir.path(), &sample_trip()).unwrap();
        std::fs::write(dir.path().join("ego.csv"), "t,speed\n0,1\n0.1,fast\n").unwrap();
        let e = read_trip(dir.path(), None).unwrap_err().to_string();
        assert!(e.contains("ego row 2") && e.contains("\"fast\""), "{e}");
    }

    #[test]
    fn empty_file_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        write_trip(dir.path(), &sample_trip()).unwrap();
        std::fs::write(dir.path().join("targets.csv"), "").unwrap();
        let e = read_trip(dir.path(), None).unwrap_err().to_string();
        assert!(e.contains("targets.csv") && e.contains("empty"), "{e}");
    }

    #[test]
    fn ragged_row_is_reported() {
        let dir = tempfile::tempdir().unwrap();
        write_trip(dir.path(), &sample_trip()).unwrap();
        std::fs::write(dir.path().join("ego.csv"), "t,speed\n0,1\n0.1\n").unwrap();
        let e = read_trip(dir.path(), None).unwrap_err().to_string();
        assert!(e.contains("ego row 2"), "{e}");
    }

    #[test]
    fn mapping_renames_and_scales() {
        let dir = tempfile::tempdir().unwrap();
        write_trip(dir.path(), &sample_trip()).unwrap();
        std::fs::write(dir.path().join("can.csv"), "time_ms,VehSpd\n0,36\n100,72\n").unwrap();
        let m = Mapping::from_toml_str(
            "[ego]\nfile = \"can.csv\"\n[ego.fields]\nt = \"time_ms\"\nspeed = \"VehSpd\"\n[ego.units]\nt = \"ms\"\nspeed = \"km/h\"\n",
            "m.toml",
        )
        .unwrap();
        let trip = read_trip(dir.path(), Some(&m)).unwrap();
        assert_eq!(trip.ego.t, vec![0.0, 0.1]);
        assert!((trip.ego.speed[0] - 10.0).abs() < 1e-12 && (trip.ego.speed[1] - 20.0).abs() < 1e-12);
        let e = read_trip(dir.path(), Some(&Mapping::from_toml_str("[ego.fields]\nspeed = \"v\"\n", "m").unwrap()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("mapped from `v`"), "{e}");
    }
}
