//! CSV trip folders: `ego.csv`, `targets.csv`, optional `lanes.csv`, optional `trip.toml`.
//!
//! Columns are found by header name (any order, unknown columns ignored, a [`Mapping`] may rename them).
//! Floats are written in their shortest round-trip form, so write → read gives the same bits. Every file is
//! written atomically (temp file in the same folder, then rename).

mod lines;
mod row;

use super::channels::Channel;
use super::columns::{Builder, push_f64};
use super::error::{IngestError, Problem};
use super::limits::{IngestLimits, LineLimit, LineTooLong};
use super::mapping::{ChannelMapping, Mapping};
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
pub(crate) fn check_lengths(file: &str, ch: Channel, cols: &[(&'static str, Out<'_>)]) -> Result<usize, IngestError> {
    let n = cols.first().map_or(0, |c| c.1.len());
    for (name, c) in cols {
        if c.len() != n {
            return Err(IngestError::Write {
                file: file.into(),
                channel: ch.name().into(),
                message: format!("column `{name}` has {} rows but `t` has {n}", c.len()),
            });
        }
    }
    Ok(n)
}

/// Writes `path` atomically with `write` ([`crate::atomic::AtomicFile`]: buffered, synced, renamed, folder synced).
pub(crate) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), IngestError> {
    let err = |e: std::io::Error| IngestError::io(path.display(), e);
    let mut f = crate::atomic::AtomicFile::create(path).map_err(err)?;
    {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, f.file());
        write(&mut w).map_err(err)?;
        w.flush().map_err(err)?;
    }
    f.commit().map_err(err)
}

fn write_channel(dir: &Path, ch: Channel, cols: &[(&'static str, Out<'_>)]) -> Result<(), IngestError> {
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
pub fn write_trip(dir: &Path, trip: &Trip) -> Result<(), IngestError> {
    std::fs::create_dir_all(dir).map_err(|e| IngestError::io(dir.display(), e))?;
    write_channel(dir, Channel::Ego, &ego_columns(&trip.ego))?;
    write_channel(dir, Channel::Targets, &target_columns(&trip.targets))?;
    match &trip.lanes {
        Some(l) => write_channel(dir, Channel::Lanes, &lane_columns(l))?,
        None => {
            let p = dir.join(Channel::Lanes.csv_file());
            if p.exists() {
                std::fs::remove_file(&p).map_err(|e| IngestError::io(p.display(), e))?;
            }
        }
    }
    let meta_path = dir.join("trip.toml");
    let text = toml::to_string(&trip.meta)
        .map_err(|e| IngestError::Meta { file: meta_path.display().to_string(), message: e.to_string() })?;
    write_atomic(&meta_path, |w| w.write_all(text.as_bytes()))
}

/// Reads one channel's CSV file into a builder; `samples` is what is left of the trip's sample budget. Plain
/// files go through the fast line splitter ([`self::lines`]); a file with quotes or lone `\r` is read again
/// by the general `csv` reader, with the same result and the same messages. What is read but not an error goes
/// to `notes` (a header field that is an optional column but for case, a partial last row that was dropped).
fn read_channel<'m>(
    path: &Path,
    ch: Channel,
    map: Option<&'m ChannelMapping>,
    mapping: Option<&'m Mapping>,
    limits: &IngestLimits,
    samples: &mut usize,
    notes: &mut Vec<Problem>,
) -> Result<Builder<'m>, IngestError> {
    let file = path.display().to_string();
    // Only a regular file is opened here (a FIFO would block); `open_regular` in the readers says what is wrong
    // with anything else.
    let regular = std::fs::metadata(path).is_ok_and(|m| m.is_file());
    let (len, cut) = match regular.then(|| std::fs::File::open(path)) {
        Some(Ok(f)) => whole_rows(&f, limits.max_csv_line_bytes).map_err(|e| IngestError::io(&file, e))?,
        _ => (u64::MAX, false),
    };
    let src = Source { file, ch, map, mapping, limits, len, cut };
    let mut found = Vec::new();
    if let Some(b) = read_fast(path, &src, samples, &mut found)? {
        notes.append(&mut found);
        return Ok(b);
    }
    found.clear();
    let b = read_general(path, &src, samples, &mut found)?;
    notes.append(&mut found);
    Ok(b)
}

/// How many bytes of the file to read — up to and including its last line break (`\n`, or a lone `\r`) — and
/// whether a partial last row follows it: a file that ends inside a row, as an interrupted copy leaves it, may have
/// lost the end of that row's last number (`13.56` read as `1`), which no parser can tell from a value, so the
/// row is dropped with a warning ([`TRUNCATED_ROW`]), as the importers do. A file without any line break (a
/// header at most) is read whole; so is one whose last line break is followed by blanks only, or whose last
/// line is longer than `max_line` (the reader reports that).
fn whole_rows(f: &std::fs::File, max_line: usize) -> std::io::Result<(u64, bool)> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = f;
    let len = f.metadata()?.len();
    let window = u64::try_from(max_line).unwrap_or(u64::MAX).saturating_add(2).min(len);
    if len == 0 {
        return Ok((0, false));
    }
    let mut tail = Vec::with_capacity(usize::try_from(window.min(1 << 16)).unwrap_or(1 << 16));
    let mut end = len;
    let mut blank = true;
    while len - end < window {
        let start = end.saturating_sub(1 << 16).max(len - window);
        tail.resize(usize::try_from(end - start).unwrap_or(0), 0);
        f.seek(SeekFrom::Start(start))?;
        f.read_exact(&mut tail)?;
        if let Some(i) = tail.iter().rposition(|&c| c == b'\n' || c == b'\r') {
            let at = start + i as u64 + 1;
            blank = blank && tail[i + 1..].iter().all(u8::is_ascii_whitespace);
            f.seek(SeekFrom::Start(0))?;
            return Ok(if blank { (len, false) } else { (at, true) });
        }
        blank = blank && tail.iter().all(u8::is_ascii_whitespace);
        end = start;
        if start == 0 {
            break;
        }
    }
    f.seek(SeekFrom::Start(0))?;
    Ok((len, false))
}

/// The warning for a data row cut off at the end of a file ([`whole_rows`]; the importers' text).
pub const TRUNCATED_ROW: &str = "the file ends inside this row (truncated?): the row is dropped";

/// What both readers of a channel need.
struct Source<'a, 'm> {
    file: String,
    ch: Channel,
    map: Option<&'m ChannelMapping>,
    mapping: Option<&'m Mapping>,
    limits: &'a IngestLimits,
    /// Bytes to read ([`whole_rows`]).
    len: u64,
    /// A partial last row follows them.
    cut: bool,
}

impl<'m> Source<'_, 'm> {
    fn builder(&self) -> Builder<'m> {
        Builder::new(self.ch, self.file.clone(), self.map, self.mapping.map(|m| &m.classes))
    }

    fn too_long(&self, row: usize) -> IngestError {
        self.limits.exceeded("max_csv_line_bytes", &self.file, self.ch.name(), Some(row))
    }

    /// The warning for the partial last row, data row `row`, when there was one.
    fn cut_row(&self, row: usize, notes: &mut Vec<Problem>) {
        if self.cut {
            notes.push(Problem {
                file: self.file.clone(),
                channel: self.ch.name().into(),
                row: Some(row),
                message: TRUNCATED_ROW.into(),
            });
        }
    }

    fn ragged(&self, row: usize, len: usize, expected: usize) -> IngestError {
        IngestError::BadRow {
            file: self.file.clone(),
            channel: self.ch.name().into(),
            row,
            message: format!("row has {len} fields but the header has {expected}"),
        }
    }

    /// Header fields → (position in the record, canonical column) for the columns present; declares them in `b`
    /// with `cap` rows reserved.
    /// A header field equal to an optional column's name but for case (`ADAS`, `Brake`) is not that column: a
    /// note in `notes` names both.
    fn map_header(
        &self,
        b: &mut Builder<'_>,
        headers: &[&[u8]],
        cap: usize,
        notes: &mut Vec<Problem>,
    ) -> Result<Vec<(usize, usize)>, IngestError> {
        let (file, ch) = (&self.file, self.ch);
        if headers.is_empty() || (headers.len() == 1 && headers[0].trim_ascii().is_empty()) {
            return Err(IngestError::Empty {
                file: file.clone(),
                channel: ch.name().into(),
                message: "file is empty (no header line)".into(),
            });
        }
        let mut slots: Vec<(usize, usize)> = Vec::new();
        for (ci, _) in ch.columns().iter().enumerate() {
            let want = b.source_name(ci).to_string();
            let found: Vec<usize> =
                headers.iter().enumerate().filter(|(_, h)| clean_name(h) == want.as_bytes()).map(|(p, _)| p).collect();
            if found.len() > 1 {
                let fields: Vec<String> = found.iter().map(|p| (p + 1).to_string()).collect();
                return Err(IngestError::Format {
                    file: file.clone(),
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
            } else if !ch.columns()[ci].required
                && let Some(h) = headers.iter().map(|h| clean_name(h)).find(|h| h.eq_ignore_ascii_case(want.as_bytes()))
            {
                let h = String::from_utf8_lossy(h);
                notes.push(Problem {
                    file: file.clone(),
                    channel: ch.name().into(),
                    row: None,
                    message: format!(
                        "header field `{h}` is not read: the optional column is `{want}` (column names are \
                         case-sensitive); rename it to read it"
                    ),
                });
            }
        }
        if let Err(e) = b.check_required() {
            // One field holding `;` (or a tab): the file is not comma-separated; say so instead of "missing column".
            let one = headers.first().filter(|_| headers.len() == 1).map(|h| String::from_utf8_lossy(h).into_owned());
            if let Some(sep) = one.as_deref().and_then(|h| [';', '\t'].into_iter().find(|c| h.contains(*c))) {
                let shown = if sep == ';' { "`;`" } else { "a tab" };
                return Err(IngestError::Format {
                    file: file.clone(),
                    channel: ch.name().into(),
                    message: format!(
                        "missing column `{}`: the header is one field holding {shown} (`{}`): the file is separated \
                         by {shown}, not by commas; ndrisk reads comma-separated CSV (docs/data-format.md \"CSV \
                         folders\")",
                        match &e {
                            IngestError::MissingColumn { column, .. } => column.as_str(),
                            _ => "",
                        },
                        crate::ingest::error::snippet(one.as_deref().unwrap_or(""))
                    ),
                });
            }
            return Err(e);
        }
        Ok(slots)
    }
}

/// A header field without blanks around it and without a UTF-8 byte-order mark.
fn clean_name(h: &[u8]) -> &[u8] {
    let h = h.trim_ascii();
    h.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(h)
}

/// Rows as they are pushed into a builder, with the sample budget and the per-frame target count.
struct Rows {
    slots: Vec<(usize, usize)>,
    /// Position of `t` when frames (rows with the same `t`) are counted (the targets channel).
    t_pos: Option<usize>,
    last_t: Vec<u8>,
    frame: usize,
    row: usize,
}

impl Rows {
    fn new(ch: Channel, slots: Vec<(usize, usize)>) -> Self {
        let t_pos = (ch == Channel::Targets).then(|| slots.iter().find(|s| s.1 == 0).map(|s| s.0)).flatten();
        Self { slots, t_pos, last_t: Vec::new(), frame: 0, row: 0 }
    }

    /// Counts one record against the sample budget and, for the targets channel, its frame (`t` = the record's
    /// time text) against the per-frame limit.
    fn count(&mut self, src: &Source<'_, '_>, budget: usize, t: Option<&[u8]>) -> Result<usize, IngestError> {
        self.row += 1;
        let row = self.row;
        if row > budget {
            return Err(src.limits.exceeded("max_samples_per_trip", &src.file, src.ch.name(), Some(row)));
        }
        if let Some(t) = t {
            if t == self.last_t.as_slice() {
                self.frame += 1;
                if self.frame > src.limits.max_targets_per_frame {
                    return Err(src.limits.exceeded("max_targets_per_frame", &src.file, src.ch.name(), Some(row)));
                }
            } else {
                self.last_t.clear();
                self.last_t.extend_from_slice(t);
                self.frame = 1;
            }
        }
        Ok(row)
    }

    /// Pushes one record (`field(p)` = field at position `p`).
    fn push<'a>(
        &mut self,
        b: &mut Builder<'_>,
        src: &Source<'_, '_>,
        budget: usize,
        field: impl Fn(usize) -> &'a [u8],
    ) -> Result<(), IngestError> {
        let row = self.count(src, budget, self.t_pos.map(&field))?;
        for &(p, ci) in &self.slots {
            b.push_text(ci, field(p), row)?;
        }
        Ok(())
    }
}

/// The error of the first bad cell of a plain line of the right width, in canonical column order (the order
/// the general reader checks cells in). The builder is abandoned after it.
fn first_bad_cell(b: &mut Builder<'_>, line: &[u8], slots: &[(usize, usize)], row: usize) -> IngestError {
    use self::lines::split_fields;
    let mut fields = Vec::new();
    split_fields(line, &mut fields);
    // The fast path took the number and flag columns out of the builder: put empty ones in to parse into.
    for &(p, ci) in slots {
        if b.cols[ci].is_none() {
            b.declare(ci, 0);
        }
        if let Err(e) = b.push_text(ci, &line[fields[p].clone()], row) {
            return e;
        }
    }
    IngestError::BadRow {
        file: b.file.clone(),
        channel: b.ch.name().into(),
        row,
        message: "a cell could not be read (no cell parser says which)".into(),
    }
}

/// Field `p` of a plain line, `None` when a quote or `\r` comes before its end (the line needs the general
/// reader).
fn nth_field(line: &[u8], p: usize) -> Option<&[u8]> {
    let mut start = 0;
    let mut k = 0;
    for (i, &c) in line.iter().enumerate() {
        match c {
            b',' => {
                if k == p {
                    return Some(&line[start..i]);
                }
                k += 1;
                start = i + 1;
            }
            b'"' | b'\r' => return None,
            _ => {}
        }
    }
    (k == p).then(|| &line[start..])
}

/// Rows reserved per column: one per 40 bytes of file (a typical row), at most 2²⁴.
fn reserve(size: u64) -> usize {
    usize::try_from((size / 40).min(1 << 24)).unwrap_or(1 << 24)
}

/// The fast path; `Ok(None)` when the file needs the general reader.
fn read_fast<'m>(
    path: &Path,
    src: &Source<'_, 'm>,
    samples: &mut usize,
    notes: &mut Vec<Problem>,
) -> Result<Option<Builder<'m>>, IngestError> {
    use self::lines::{LineError, Lines, Split, split_fields};
    use self::row::{Fail, RowParser};
    use std::io::Read;
    let f = super::open_regular(path, src.ch.name())?;
    let size = f.metadata().map(|m| m.len()).unwrap_or(0).min(src.len);
    let mut lines = Lines::new(f.take(src.len), src.limits.max_csv_line_bytes, Some(size));
    let head = lines.head().map_err(|e| IngestError::io(&src.file, e))?;
    check_encoding(&src.file, src.ch, head)?;
    let fail = |e: LineError, row: usize| match e {
        LineError::Io(e) => IngestError::io(&src.file, e),
        LineError::TooLong(_) => src.too_long(row),
    };
    let mut b = src.builder();
    let mut fields = Vec::new();
    let header = loop {
        match lines.next_line().map_err(|e| fail(e, 0))? {
            Some([]) => {}
            Some(l) => break l,
            None => break &[][..],
        }
    };
    if header.is_empty() {
        fields.clear();
    } else if split_fields(header, &mut fields) == Split::General {
        return Ok(None);
    }
    let names: Vec<&[u8]> = fields.iter().map(|r| &header[r.clone()]).collect();
    let width = names.len();
    let slots = src.map_header(&mut b, &names, reserve(size), notes)?;
    let mut parser = RowParser::new(&mut b, width, &slots);
    let mut rows = Rows::new(src.ch, slots);
    while let Some(line) = lines.next_line().map_err(|e| fail(e, rows.row + 1))? {
        if line.is_empty() {
            continue;
        }
        let t = match rows.t_pos {
            Some(p) => match nth_field(line, p) {
                Some(t) => Some(t),
                None => return Ok(None),
            },
            None => None,
        };
        let (counted, pushed) = match rows.count(src, *samples, t) {
            Ok(row) => (true, parser.push(&mut b, line, row)),
            Err(e) => (false, Err(Fail::Log(e))),
        };
        if let Err(f) = pushed {
            // The order of the general reader: a quote, the field count, the sample and frame limits, then the
            // cells in canonical column order.
            return match row::shape(line, width) {
                Some(Fail::General) => Ok(None),
                Some(Fail::Ragged(n)) => Err(src.ragged(rows.row, n, width)),
                _ if !counted => match f {
                    Fail::Log(e) => Err(e),
                    _ => Ok(None),
                },
                _ => Err(first_bad_cell(&mut b, line, &rows.slots, rows.row)),
            };
        }
    }
    parser.finish(&mut b);
    *samples -= rows.row;
    b.rows = rows.row;
    src.cut_row(rows.row + 1, notes);
    Ok(Some(b))
}

/// The general path: the `csv` crate (quotes, any record terminator).
fn read_general<'m>(
    path: &Path,
    src: &Source<'_, 'm>,
    samples: &mut usize,
    notes: &mut Vec<Problem>,
) -> Result<Builder<'m>, IngestError> {
    use std::io::Read;
    let (file, ch, limits) = (&src.file, src.ch, src.limits);
    let f = super::open_regular(path, ch.name())?;
    let size = f.metadata().map(|m| m.len()).unwrap_or(0).min(src.len);
    let mut input =
        std::io::BufReader::with_capacity(1 << 18, LineLimit::new(f.take(src.len), limits.max_csv_line_bytes));
    let head = std::io::BufRead::fill_buf(&mut input).map_err(|e| {
        if e.get_ref().is_some_and(|i| i.is::<LineTooLong>()) {
            limits.exceeded("max_csv_line_bytes", file, ch.name(), None)
        } else {
            IngestError::io(file, e)
        }
    })?;
    check_encoding(file, ch, head)?;
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).buffer_capacity(1 << 18).from_reader(input);
    let mut b = src.builder();
    let headers = match rdr.byte_headers() {
        Ok(h) => h.clone(),
        Err(e) => return Err(csv_error(file, ch, 0, e, limits)),
    };
    let names: Vec<&[u8]> = headers.iter().collect();
    let slots = src.map_header(&mut b, &names, reserve(size), notes)?;
    let mut rows = Rows::new(ch, slots);
    let mut rec = csv::ByteRecord::new();
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(csv_error(file, ch, rows.row + 1, e, limits)),
        }
        rows.push(&mut b, src, *samples, |p| rec.get(p).unwrap_or(b""))?;
    }
    *samples -= rows.row;
    b.rows = rows.row;
    src.cut_row(rows.row + 1, notes);
    Ok(b)
}

/// Refuses UTF-16 (byte-order mark, or NUL bytes in the first block) before the CSV parser sees it, so the
/// message says what the file is instead of "missing column `t`".
fn check_encoding(file: &str, ch: Channel, head: &[u8]) -> Result<(), IngestError> {
    let what = if head.starts_with(&[0xFF, 0xFE]) {
        Some("is UTF-16 little-endian (byte-order mark FF FE); save it as UTF-8")
    } else if head.starts_with(&[0xFE, 0xFF]) {
        Some("is UTF-16 big-endian (byte-order mark FE FF); save it as UTF-8")
    } else if head[..head.len().min(4096)].contains(&0) {
        Some("contains NUL bytes: UTF-16 without a byte-order mark, or not a text file; save it as UTF-8 CSV")
    } else {
        None
    };
    match what {
        Some(m) => Err(IngestError::Format { file: file.into(), channel: ch.name().into(), message: m.into() }),
        None => Ok(()),
    }
}

fn csv_error(file: &str, ch: Channel, row: usize, e: csv::Error, limits: &IngestLimits) -> IngestError {
    if let csv::ErrorKind::Io(io) = e.kind()
        && io.get_ref().is_some_and(|i| i.is::<LineTooLong>())
    {
        return limits.exceeded("max_csv_line_bytes", file, ch.name(), Some(row));
    }
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            return IngestError::BadRow {
                file: file.into(),
                channel: ch.name().into(),
                row,
                message: format!("row has {len} fields but the header has {expected_len}"),
            };
        }
        csv::ErrorKind::Utf8 { .. } => "is not valid UTF-8".to_string(),
        _ => e.to_string(),
    };
    if row == 0 {
        return IngestError::BadRow {
            file: file.into(),
            channel: ch.name().into(),
            row: 0,
            message: format!("header {message}"),
        };
    }
    IngestError::BadRow { file: file.into(), channel: ch.name().into(), row, message: format!("row {message}") }
}

/// Whether anything (file, folder, link, even a dangling one) is at `p`.
fn present(p: &Path) -> bool {
    std::fs::symlink_metadata(p).is_ok()
}

/// Reads `trip.toml` if present; the id defaults to the folder name.
fn read_meta(dir: &Path) -> Result<TripMeta, IngestError> {
    let path = dir.join("trip.toml");
    let default_id = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if !present(&path) {
        return Ok(TripMeta { id: default_id, ..TripMeta::default() });
    }
    let file = path.display().to_string();
    let mut text = String::new();
    std::io::Read::read_to_string(&mut super::open_regular(&path, "trip")?, &mut text)
        .map_err(|e| IngestError::io(&file, e))?;
    toml::from_str(&text).map_err(|e| IngestError::Meta { file, message: e.to_string() })
}

/// Reads a trip folder with the default [`IngestLimits`]. With a mapping, file names, column names and units
/// are translated first.
pub fn read_trip(dir: &Path, mapping: Option<&Mapping>) -> Result<Trip, IngestError> {
    read_trip_with(dir, mapping, &IngestLimits::default())
}

/// Reads a trip folder within `limits`. Every file must be a regular file (links to one are followed). The
/// notes of [`read_trip_noted`] are dropped.
pub fn read_trip_with(dir: &Path, mapping: Option<&Mapping>, limits: &IngestLimits) -> Result<Trip, IngestError> {
    read_trip_noted(dir, mapping, limits).map(|(trip, _)| trip)
}

/// [`read_trip_with`], and the warnings of reading it: a partial last row dropped ([`TRUNCATED_ROW`]), a header
/// field equal to an optional column but for case. Each names its file, channel and (for the row) data row.
pub fn read_trip_noted(
    dir: &Path,
    mapping: Option<&Mapping>,
    limits: &IngestLimits,
) -> Result<(Trip, Vec<Problem>), IngestError> {
    let name = |ch: Channel| -> String {
        mapping.and_then(|m| m.channel(ch).file.clone()).unwrap_or_else(|| ch.csv_file().to_string())
    };
    let cm = |ch: Channel| mapping.map(|m| m.channel(ch));
    let mut budget = limits.max_samples_per_trip;
    let meta = read_meta(dir)?;
    let mut notes = Vec::new();
    let mut read =
        |ch: Channel| read_channel(&dir.join(name(ch)), ch, cm(ch), mapping, limits, &mut budget, &mut notes);
    let ego = read(Channel::Ego)?.into_ego()?;
    let targets = read(Channel::Targets)?.into_targets()?;
    let lanes = if present(&dir.join(name(Channel::Lanes))) { Some(read(Channel::Lanes)?.into_lanes()?) } else { None };
    Ok((Trip { meta, ego, targets, lanes }, notes))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::ingest::test_util::sample_trip;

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

    /// Both readers on the same file: equal channels or equal messages.
    fn both(text: &[u8]) -> (Result<Option<String>, String>, Result<String, String>) {
        both_in(Channel::Ego, text)
    }

    fn both_in(ch: Channel, text: &[u8]) -> (Result<Option<String>, String>, Result<String, String>) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(format!("{}.csv", ch.name()));
        std::fs::write(&p, text).unwrap();
        let limits = IngestLimits { max_csv_line_bytes: 64, max_targets_per_frame: 3, ..IngestLimits::default() };
        let src = Source {
            file: p.display().to_string(),
            ch,
            map: None,
            mapping: None,
            limits: &limits,
            len: u64::MAX,
            cut: false,
        };
        let show = |b: Builder<'_>| {
            match ch {
                Channel::Ego => b.into_ego().map(|e| format!("{e:?}")),
                Channel::Targets => b.into_targets().map(|e| format!("{e:?}")),
                Channel::Lanes => b.into_lanes().map(|e| format!("{e:?}")),
            }
            .map_err(|e| e.to_string())
        };
        let fast = match read_fast(&p, &src, &mut 1000, &mut Vec::new()) {
            Ok(Some(b)) => show(b).map(Some),
            Ok(None) => Ok(None),
            Err(e) => Err(e.to_string()),
        };
        let general = read_general(&p, &src, &mut 1000, &mut Vec::new()).map_err(|e| e.to_string()).and_then(show);
        (fast, general)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(600))]
        /// Random lines of digits, points, signs, commas, spaces, quotes, CRs and words: the fast path gives
        /// what the `csv` crate reader gives (values bit for bit, or the same message), or declines the file.
        #[test]
        fn fast_path_equals_the_general_reader(
            targets in proptest::bool::ANY,
            lines in proptest::collection::vec("[0-9.,-]{0,12}|[0-9]{1,3},[0-9]{1,2}\\.[0-9]|1,car,2|[0-9e .,\"\r-]{0,10}|x,truck|NaN,1|,,,,", 0..12),
        ) {
            let (ch, header) = if targets {
                (Channel::Targets, "t,id,class,dx,dy,vx_rel,brake")
            } else {
                (Channel::Ego, "t,speed,brake,accel")
            };
            let text = format!("{header}\n{}", lines.join("\n"));
            let (fast, general) = both_in(ch, text.as_bytes());
            match fast {
                Ok(Some(f)) => proptest::prop_assert_eq!(Ok(f), general, "{:?}", text),
                Ok(None) => {}
                Err(f) => proptest::prop_assert_eq!(Err(f), general, "{:?}", text),
            }
        }
    }

    #[test]
    fn fast_and_general_readers_agree() {
        let long = format!("t,speed\n0,{}\n", "1".repeat(80));
        let cases: Vec<&[u8]> = vec![
            b"t,speed\n0,1\n0.1,2\n",
            b"t,speed\r\n0,1\r\n\r\n0.1,2",
            b"\xEF\xBB\xBFt,speed\n0,1\n",
            b"t, speed ,extra\n0,1,x\n0.5, 2 ,y\n",
            b"t,speed\n0,1\n0.1\n",
            b"t,speed\n0,1,3\n",
            b"t,speed\n0,fast\n",
            b"\n\nt,speed\n0,1\n",
            b"t,speed,speed\n0,1,2\n",
            b"",
            b"\n\n",
            b"t\n0\n",
            b"t,speed\n\n\n",
            b"t,speed\n0,1\n1,2\n2,3\n3,4\n",
            b"t,speed,brake,adas\n0,1,1,0\n0.1,2,true,false\n",
        ];
        for text in cases {
            let (fast, general) = both(text);
            match fast {
                Ok(Some(f)) => assert_eq!(Ok(f), general, "{}", String::from_utf8_lossy(text)),
                Ok(None) => panic!("fast path declined {}", String::from_utf8_lossy(text)),
                Err(f) => assert_eq!(Err(f), general, "{}", String::from_utf8_lossy(text)),
            }
        }
        // A line over the limit: both stop at the limit (the fast path also knows the row).
        let (fast, general) = both(long.as_bytes());
        assert!(fast.is_err_and(|e| e.contains("ego row 1") && e.contains("max_csv_line_bytes = 64")));
        assert!(general.is_err_and(|e| e.contains("max_csv_line_bytes = 64")));
        // Quotes and lone CRs go to the general reader, whose reading `read_trip` returns.
        for text in [&b"t,speed\n\"0\",1\n"[..], b"t,speed\n0,1\r1,2\n"] {
            let (fast, general) = both(text);
            assert_eq!(fast, Ok(None));
            assert!(general.is_ok(), "{general:?}");
        }
        let dir = tempfile::tempdir().unwrap();
        write_trip(dir.path(), &sample_trip()).unwrap();
        std::fs::write(dir.path().join("ego.csv"), "t,speed\n\"0\",1\n0.1,\"2\"\n").unwrap();
        assert_eq!(read_trip(dir.path(), None).unwrap().ego.speed, vec![1.0, 2.0]);
    }
}
