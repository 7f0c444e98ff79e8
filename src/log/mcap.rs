//! One trip as one MCAP file: topics `/ego`, `/targets`, `/lanes`, JSON messages (`message_encoding = "json"`)
//! with JSON Schemas (`schema.encoding = "jsonschema"`, the files of `data-schema/`, embedded).
//!
//! Layout written:
//! - a metadata record `trip` with the keys of `trip.toml` (id, vehicle, source, notes);
//! - `/ego` and `/lanes`: one message per sample, fields = the CSV columns;
//! - `/targets`: one message per sensor frame `{"t": .., "targets": [{"id": .., "class": .., "dx": ..}, ..]}`
//!   (consecutive target rows with the same `t` form one frame);
//! - `log_time` = `publish_time` = round(t · 10⁹) ns (clamped at 0); messages of all channels interleaved in
//!   log-time order; each channel's metadata `columns` lists its columns (so even an empty channel keeps them).
//!
//! `t` inside the message is authoritative (bit-exact); a message without `t` takes `log_time`. Floats are
//! written in shortest round-trip form, NaN/±inf as `null` (read back as NaN).
//!
//! Reading streams the file (memory = the trip plus one chunk), validates chunk CRCs, and turns every
//! container error (truncation, bad magic, CRC mismatch, undecodable chunk) into a [`LogError::Mcap`].

use super::columns::{Builder, Cell, push_f64};
use super::csv::ego_columns;
use super::decode::{Decoder, SchemaInfo, Value};
use super::error::LogError;
use super::foreign::{AuxSeries, Plan, Role};
use super::limits::IngestLimits;
use super::mapping::Mapping;
use super::schema::Channel;
use super::trip::{LaneChannel, TargetChannel, Trip, TripMeta};
use serde::de::{self, DeserializeSeed, IgnoredAny, MapAccess, SeqAccess, Visitor};
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::Path;

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// Uncompressed chunks.
    None,
    /// zstd (default).
    #[default]
    Zstd,
    /// LZ4 frame.
    Lz4,
}

/// How to write an MCAP file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct McapWriteOptions {
    /// Chunk compression.
    pub compression: Compression,
    /// Target uncompressed chunk size, bytes.
    pub chunk_size: u64,
    /// Write the summary section (statistics, chunk indexes, repeated schemas/channels, summary offsets).
    pub with_summary: bool,
}

impl Default for McapWriteOptions {
    fn default() -> Self {
        Self { compression: Compression::Zstd, chunk_size: 1 << 20, with_summary: true }
    }
}

fn log_time(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 { (t * 1e9).round().min(u64::MAX as f64) as u64 } else { 0 }
}

fn mcap_err(file: &str, record: Option<usize>, e: impl std::fmt::Display) -> LogError {
    LogError::Mcap { file: file.into(), record, message: e.to_string() }
}

/// JSON for column values.
fn push_json_value(out: &mut Vec<u8>, c: &super::csv::Out<'_>, i: usize) {
    use super::csv::Out;
    match c {
        Out::F(v) => push_f64(out, v[i], true),
        Out::B(v) => out.push(if v[i] { b'1' } else { b'0' }),
        Out::I(v) => out.extend_from_slice(v[i].to_string().as_bytes()),
        Out::C(v) => {
            out.push(b'"');
            out.extend_from_slice(v[i].as_str().as_bytes());
            out.push(b'"');
        }
    }
}

fn push_object(out: &mut Vec<u8>, cols: &[(&'static str, super::csv::Out<'_>)], i: usize, skip_t: bool) {
    out.push(b'{');
    let mut first = true;
    for (name, c) in cols {
        if skip_t && *name == "t" {
            continue;
        }
        if !first {
            out.push(b',');
        }
        first = false;
        out.push(b'"');
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(b"\":");
        push_json_value(out, c, i);
    }
    out.push(b'}');
}

fn check_len(file: &str, ch: Channel, cols: &[(&'static str, super::csv::Out<'_>)]) -> Result<usize, LogError> {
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

/// Start index of each target frame (consecutive rows with the same `t` bits), plus the end.
fn frames(t: &[f64]) -> Vec<usize> {
    let mut s = Vec::new();
    for i in 0..t.len() {
        if i == 0 || t[i].to_bits() != t[i - 1].to_bits() {
            s.push(i);
        }
    }
    s.push(t.len());
    s
}

/// Writes a trip as one MCAP file, atomically (temp file in the same folder, then rename).
pub fn write_trip(path: &Path, trip: &Trip, opts: &McapWriteOptions) -> Result<(), LogError> {
    let file = path.display().to_string();
    let ego_cols = ego_columns(&trip.ego);
    let tg_cols = super::csv::target_columns(&trip.targets);
    let lane_cols = trip.lanes.as_ref().map(super::csv::lane_columns);
    let n_ego = check_len(&file, Channel::Ego, &ego_cols)?;
    let n_tg = check_len(&file, Channel::Targets, &tg_cols)?;
    let n_lane = match &lane_cols {
        Some(c) => check_len(&file, Channel::Lanes, c)?,
        None => 0,
    };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut tmp = crate::atomic::temp_file_in(dir).map_err(|e| LogError::io(&file, e))?;
    let compression = match opts.compression {
        Compression::None => None,
        Compression::Zstd => Some(mcap::Compression::Zstd),
        Compression::Lz4 => Some(mcap::Compression::Lz4),
    };
    let mut wo = mcap::WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(opts.chunk_size.max(1)))
        .library(format!("ndrisk {}", env!("CARGO_PKG_VERSION")))
        .compression_threads(0);
    if !opts.with_summary {
        wo = wo.emit_summary_records(false).emit_summary_offsets(false);
    }
    let werr = |e: mcap::McapError| mcap_err(&file, None, e);
    {
        let buf = std::io::BufWriter::with_capacity(1 << 20, tmp.as_file_mut());
        let mut w = wo.create(buf).map_err(werr)?;
        let meta = [
            ("id", &trip.meta.id),
            ("vehicle", &trip.meta.vehicle),
            ("source", &trip.meta.source),
            ("notes", &trip.meta.notes),
        ];
        w.write_metadata(&mcap::records::Metadata {
            name: "trip".into(),
            metadata: meta.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(),
        })
        .map_err(werr)?;
        let mut add = |ch: Channel, names: Vec<&str>| -> Result<u16, LogError> {
            let sid = w.add_schema(ch.schema_name(), "jsonschema", ch.json_schema().as_bytes()).map_err(werr)?;
            let md = BTreeMap::from([("columns".to_string(), names.join(","))]);
            w.add_channel(sid, ch.topic(), "json", &md).map_err(werr)
        };
        let ego_id = add(Channel::Ego, ego_cols.iter().map(|c| c.0).collect())?;
        let tg_id = add(Channel::Targets, tg_cols.iter().map(|c| c.0).collect())?;
        let lane_id = match &lane_cols {
            Some(c) => Some(add(Channel::Lanes, c.iter().map(|c| c.0).collect())?),
            None => None,
        };
        let fr = frames(&trip.targets.t);
        let (mut i, mut j, mut k) = (0usize, 0usize, 0usize);
        let (mut seq_e, mut seq_t, mut seq_l) = (0u32, 0u32, 0u32);
        let mut msg = Vec::with_capacity(4096);
        loop {
            let te = (i < n_ego).then(|| log_time(trip.ego.t[i]));
            let tt = (j + 1 < fr.len() && fr[j] < n_tg).then(|| log_time(trip.targets.t[fr[j]]));
            let tl = match &trip.lanes {
                Some(l) if k < n_lane => Some(log_time(l.t[k])),
                _ => None,
            };
            let pick = [te, tt, tl].iter().enumerate().filter_map(|(c, x)| x.map(|x| (x, c))).min();
            let Some((lt, c)) = pick else { break };
            msg.clear();
            let (channel_id, sequence) = match c {
                0 => {
                    push_object(&mut msg, &ego_cols, i, false);
                    i += 1;
                    seq_e += 1;
                    (ego_id, seq_e)
                }
                1 => {
                    let (a, b) = (fr[j], fr[j + 1]);
                    msg.extend_from_slice(b"{\"t\":");
                    push_f64(&mut msg, trip.targets.t[a], true);
                    msg.extend_from_slice(b",\"targets\":[");
                    for r in a..b {
                        if r > a {
                            msg.push(b',');
                        }
                        push_object(&mut msg, &tg_cols, r, true);
                    }
                    msg.extend_from_slice(b"]}");
                    j += 1;
                    seq_t += 1;
                    (tg_id, seq_t)
                }
                _ => {
                    if let Some(lc) = &lane_cols {
                        push_object(&mut msg, lc, k, false);
                    }
                    k += 1;
                    seq_l += 1;
                    (lane_id.unwrap_or(0), seq_l)
                }
            };
            let header = mcap::records::MessageHeader { channel_id, sequence, log_time: lt, publish_time: lt };
            w.write_to_known_channel(&header, &msg).map_err(werr)?;
        }
        w.finish().map_err(werr)?;
        let mut buf = w.into_inner();
        buf.flush().map_err(|e| LogError::io(&file, e))?;
    }
    super::csv::publish(tmp, path)
}

// ---------------------------------------------------------------- reading

/// Deserializes one JSON value into a [`Cell`].
struct CellSeed;

impl<'de> DeserializeSeed<'de> for CellSeed {
    type Value = Cell;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Cell, D::Error> {
        d.deserialize_any(CellVisitor)
    }
}

struct CellVisitor;

impl<'de> Visitor<'de> for CellVisitor {
    type Value = Cell;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a number, string, boolean or null")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Cell, E> {
        Ok(Cell::F(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Cell, E> {
        Ok(Cell::I(v))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Cell, E> {
        Ok(Cell::U(v))
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Cell, E> {
        Ok(Cell::B(v))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Cell, E> {
        Ok(super::columns::class_fast(v).map_or_else(|| Cell::S(v.to_string()), Cell::Class))
    }
    fn visit_unit<E: de::Error>(self) -> Result<Cell, E> {
        Ok(Cell::Null)
    }
    fn visit_none<E: de::Error>(self) -> Result<Cell, E> {
        Ok(Cell::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Cell, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(Cell::S("<array>".into()))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Cell, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(Cell::S("<object>".into()))
    }
}

/// Where a key goes: a column slot, the frame's target array, or nowhere.
enum Slot {
    Col(usize),
    Array,
    Skip,
}

struct KeySeed<'a> {
    names: &'a [(String, usize)],
    array: Option<&'a str>,
}

impl<'de> DeserializeSeed<'de> for KeySeed<'_> {
    type Value = Slot;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Slot, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for KeySeed<'_> {
    type Value = Slot;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a field name")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Slot, E> {
        if self.array == Some(v) {
            return Ok(Slot::Array);
        }
        Ok(self.names.iter().find(|(n, _)| n == v).map_or(Slot::Skip, |(_, i)| Slot::Col(*i)))
    }
}

/// One JSON object → cells; with `array`, the nested target objects go to `rows`.
struct ObjSeed<'a> {
    names: &'a [(String, usize)],
    cells: &'a mut [Cell],
    array: Option<&'a str>,
    /// Target rows of a frame, flat (`width` cells per row).
    rows: Option<&'a mut Vec<Cell>>,
    width: usize,
    /// Most target rows in one frame (`max_targets_per_frame`).
    max_rows: usize,
}

impl<'de> DeserializeSeed<'de> for ObjSeed<'_> {
    type Value = bool;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<bool, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for ObjSeed<'_> {
    type Value = bool;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a JSON object")
    }
    fn visit_map<A: MapAccess<'de>>(mut self, mut map: A) -> Result<bool, A::Error> {
        let mut had_array = false;
        while let Some(slot) = map.next_key_seed(KeySeed { names: self.names, array: self.array })? {
            match slot {
                Slot::Col(i) => self.cells[i] = map.next_value_seed(CellSeed)?,
                Slot::Skip => {
                    map.next_value::<IgnoredAny>()?;
                }
                Slot::Array => match self.rows.as_deref_mut() {
                    Some(rows) => {
                        had_array = true;
                        let max = self.max_rows;
                        map.next_value_seed(ArraySeed { names: self.names, rows, width: self.width, max })?;
                    }
                    None => {
                        map.next_value::<IgnoredAny>()?;
                    }
                },
            }
        }
        Ok(had_array)
    }
}

struct ArraySeed<'a> {
    names: &'a [(String, usize)],
    rows: &'a mut Vec<Cell>,
    width: usize,
    max: usize,
}

/// Marker text of the error raised when a frame has too many targets.
const TOO_MANY_TARGETS: &str = "ndrisk: too many targets in one frame";

impl<'de> DeserializeSeed<'de> for ArraySeed<'_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for ArraySeed<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("an array of target objects")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        loop {
            let start = self.rows.len();
            if start >= self.max.saturating_mul(self.width) {
                return Err(de::Error::custom(TOO_MANY_TARGETS));
            }
            self.rows.resize(start + self.width, Cell::Absent);
            let cells = &mut self.rows[start..];
            let seed = ObjSeed { names: self.names, cells, array: None, rows: None, width: self.width, max_rows: 0 };
            if seq.next_element_seed(seed)?.is_none() {
                self.rows.truncate(start);
                return Ok(());
            }
        }
    }
}

/// Per-channel reading state.
struct ChanState<'m> {
    b: Builder<'m>,
    names: Vec<(String, usize)>,
    array: Option<String>,
    seen: bool,
    /// Reused buffers: the message's own fields, and its target rows (flat).
    cells: Vec<Cell>,
    rows: Vec<Cell>,
    limits: IngestLimits,
    /// Field paths for decoded (CDR, nested JSON) messages.
    plan: Plan,
}

impl<'m> ChanState<'m> {
    fn new(ch: Channel, file: &str, mapping: Option<&'m Mapping>, limits: &IngestLimits) -> Self {
        let cm = mapping.map(|m| m.channel(ch));
        let b = Builder::new(ch, file.to_string(), cm, mapping.map(|m| &m.classes));
        let plan = Plan::new(ch, cm);
        let names = (0..ch.columns().len())
            .filter(|&i| i == 0 || plan.paths[i].is_some())
            .map(|i| (b.source_name(i).to_string(), i))
            .collect();
        let array = plan.array.clone();
        let width = ch.columns().len();
        let cells = vec![Cell::Absent; width];
        Self { b, names, array, seen: false, cells, rows: Vec::new(), limits: *limits, plan }
    }

    /// One decoded message (CDR, or JSON read through field paths); `row` is its 1-based index on its topic.
    fn tree_message(&mut self, v: &Value, log_time: u64, sub: &Sub) -> Result<(), LogError> {
        self.cells.iter_mut().for_each(|c| *c = Cell::Absent);
        self.rows.clear();
        let max = self.limits.max_targets_per_frame;
        match self.plan.extract(v, log_time, &mut self.cells, &mut self.rows, max) {
            Ok(had_array) => self.push_parsed(had_array),
            Err(None) => {
                let row = Some(self.b.rows + 1);
                Err(self.limits.exceeded("max_targets_per_frame", &self.b.file, self.b.ch.name(), row))
            }
            Err(Some(message)) => Err(sub.error(&self.b.file, self.b.ch.name(), Some(sub.n), message)),
        }
    }

    /// Declares the columns a channel's `columns` metadata lists (canonical names).
    fn declare(&mut self, columns: Option<&String>) {
        self.seen = true;
        for name in columns.map(|s| s.split(',')).into_iter().flatten() {
            if let Some(i) = self.b.ch.column_index(name.trim())
                && self.b.cols[i].is_none()
                && self.b.rows == 0
            {
                self.b.declare(i, 0);
            }
        }
    }

    fn message(&mut self, data: &[u8], log_time: u64) -> Result<(), LogError> {
        let width = self.b.ch.columns().len();
        self.cells.iter_mut().for_each(|c| *c = Cell::Absent);
        self.rows.clear();
        let is_targets = self.array.is_some();
        let fast = super::fastjson::decode(
            data,
            &self.names,
            &mut self.cells,
            self.array.as_deref(),
            is_targets.then_some(&mut self.rows),
            width,
            self.limits.max_targets_per_frame,
        );
        let parsed = if let Some(had) = fast {
            Ok(had)
        } else {
            self.cells.iter_mut().for_each(|c| *c = Cell::Absent);
            self.rows.clear();
            let mut de = serde_json::Deserializer::from_slice(data);
            let seed = ObjSeed {
                names: &self.names,
                cells: &mut self.cells,
                array: self.array.as_deref(),
                rows: is_targets.then_some(&mut self.rows),
                width,
                max_rows: self.limits.max_targets_per_frame,
            };
            seed.deserialize(&mut de).and_then(|had| de.end().map(|()| had))
        };
        let had_array = match parsed {
            Ok(h) => h,
            Err(e) if e.to_string().starts_with(TOO_MANY_TARGETS) => {
                let row = Some(self.b.rows + 1);
                return Err(self.limits.exceeded("max_targets_per_frame", &self.b.file, self.b.ch.name(), row));
            }
            Err(e) => {
                return Err(LogError::BadRow {
                    file: self.b.file.clone(),
                    channel: self.b.ch.name().into(),
                    row: self.b.rows + 1,
                    message: format!("message is not a valid JSON object: {e}"),
                });
            }
        };
        if matches!(self.cells[0], Cell::Absent) {
            self.cells[0] = Cell::F(log_time as f64 / 1e9);
        }
        self.push_parsed(had_array)
    }

    /// Pushes the parsed message: one row, or one row per object of the frame (frame fields filling in).
    fn push_parsed(&mut self, had_array: bool) -> Result<(), LogError> {
        let width = self.b.ch.columns().len();
        if !had_array {
            let row = self.b.rows + 1;
            return self.b.push_cells(&mut self.cells, row);
        }
        for r in self.rows.chunks_mut(width) {
            for (c, frame) in r.iter_mut().zip(self.cells.iter()) {
                if matches!(c, Cell::Absent) {
                    *c = frame.clone();
                }
            }
            let row = self.b.rows + 1;
            self.b.push_cells(r, row)?;
        }
        Ok(())
    }
}

/// Bytes asked of the file per read: the reader's buffer grows only by what the file really delivers, so a
/// length field claiming more than the file holds costs at most the file's size (plus this), never the claim.
const READ_STEP: usize = 1 << 20;

fn meta_from(md: &BTreeMap<String, String>) -> TripMeta {
    let g = |k: &str| md.get(k).cloned().unwrap_or_default();
    TripMeta { id: g("id"), vehicle: g("vehicle"), source: g("source"), notes: g("notes") }
}

/// Reads a trip from one MCAP file with the default [`IngestLimits`].
pub fn read_trip(path: &Path, mapping: Option<&Mapping>) -> Result<Trip, LogError> {
    read_trip_with(path, mapping, &IngestLimits::default())
}

/// A channel (MCAP channel id) the mapping reads, with its decoder.
struct Sub {
    topic: String,
    /// `message_encoding/schema encoding`, for messages.
    encoding: String,
    decoder: Decoder,
    roles: Vec<Role>,
    /// Messages read so far (the 1-based row of the current one).
    n: usize,
}

impl Sub {
    fn error(&self, file: &str, channel: &str, row: Option<usize>, message: String) -> LogError {
        let topic = format!("{} ({})", self.topic, self.encoding);
        LogError::Decode { file: file.into(), channel: channel.into(), topic, row, message }
    }
}

/// Everything one read of an MCAP trip keeps.
struct ReadState<'m> {
    file: String,
    limits: IngestLimits,
    tolerance: f64,
    states: [ChanState<'m>; 3],
    roles: Vec<(String, Role)>,
    aux: Vec<AuxSeries>,
    schemas: BTreeMap<u16, SchemaInfo>,
    subs: BTreeMap<u16, Sub>,
    n_messages: usize,
    meta: Option<TripMeta>,
}

impl<'m> ReadState<'m> {
    fn new(file: &str, mapping: Option<&'m Mapping>, limits: &IngestLimits) -> Self {
        let (roles, aux) = super::foreign::roles(mapping);
        Self {
            file: file.into(),
            limits: *limits,
            tolerance: mapping.map_or(super::mapping::DEFAULT_ALIGN_TOLERANCE_S, Mapping::align_tolerance),
            states: Channel::ALL.map(|ch| ChanState::new(ch, file, mapping, limits)),
            roles,
            aux,
            schemas: BTreeMap::new(),
            subs: BTreeMap::new(),
            n_messages: 0,
            meta: None,
        }
    }

    fn role_channel(&self, r: &Role) -> &'static str {
        match r {
            Role::Primary(k) => Channel::ALL[*k].name(),
            Role::Aux(a) => Channel::ALL[self.aux[*a].k].name(),
        }
    }

    /// A channel record: picks its decoder (an error for an encoding or schema it cannot decode).
    fn channel(&mut self, c: &mcap::records::Channel) -> Result<(), LogError> {
        let roles: Vec<Role> = self.roles.iter().filter(|(t, _)| *t == c.topic).map(|(_, r)| r.clone()).collect();
        if roles.is_empty() || self.subs.contains_key(&c.id) {
            return Ok(());
        }
        let schema = (c.schema_id != 0).then(|| self.schemas.get(&c.schema_id)).flatten();
        let encoding = format!("{}/{}", c.message_encoding, schema.map_or("no schema", |s| s.encoding.as_str()));
        let decoder = super::decode::select(&c.message_encoding, schema).map_err(|e| LogError::Decode {
            file: self.file.clone(),
            channel: self.role_channel(&roles[0]).into(),
            topic: format!("{} ({encoding})", c.topic),
            row: None,
            message: e.0,
        })?;
        for r in &roles {
            if let Role::Primary(k) = r {
                self.states[*k].declare(c.metadata.get("columns"));
            }
        }
        self.subs.insert(c.id, Sub { topic: c.topic.clone(), encoding, decoder, roles, n: 0 });
        Ok(())
    }

    fn message(&mut self, header: &mcap::records::MessageHeader, data: &[u8]) -> Result<(), LogError> {
        self.n_messages += 1;
        if self.n_messages > self.limits.max_messages_per_trip {
            return Err(self.limits.exceeded("max_messages_per_trip", &self.file, "mcap", Some(self.n_messages)));
        }
        let Some(sub) = self.subs.get_mut(&header.channel_id) else { return Ok(()) };
        sub.n += 1;
        let lt = header.log_time;
        let flat = matches!(sub.decoder, Decoder::Json)
            && sub.roles.iter().all(|r| matches!(r, Role::Primary(k) if self.states[*k].plan.is_flat()));
        if flat {
            for r in &sub.roles {
                if let Role::Primary(k) = r {
                    self.states[*k].message(data, lt)?;
                }
            }
        } else {
            let value = match &sub.decoder {
                Decoder::Json => serde_json::from_slice::<serde_json::Value>(data)
                    .map(super::decode::from_json)
                    .map_err(|e| format!("message is not valid JSON: {e}")),
                Decoder::Cdr(set) => super::decode::cdr::decode(set, data),
                Decoder::Protobuf(t) => super::decode::protobuf::decode(t, data),
            };
            let value = value.map_err(|m| {
                let ch = match &sub.roles[0] {
                    Role::Primary(k) => Channel::ALL[*k].name(),
                    Role::Aux(a) => Channel::ALL[self.aux[*a].k].name(),
                };
                sub.error(&self.file, ch, Some(sub.n), m)
            })?;
            for r in &sub.roles {
                match r {
                    Role::Primary(k) => self.states[*k].tree_message(&value, lt, sub)?,
                    Role::Aux(a) => {
                        let ch = Channel::ALL[self.aux[*a].k].name();
                        self.aux[*a].push(&value, lt).map_err(|m| sub.error(&self.file, ch, Some(sub.n), m))?;
                    }
                }
            }
        }
        if self.states.iter().map(|s| s.b.rows).sum::<usize>() > self.limits.max_samples_per_trip {
            let row = sub.roles.iter().find_map(|r| match r {
                Role::Primary(k) => Some((*k, self.states[*k].b.rows)),
                Role::Aux(_) => None,
            });
            let (k, row) = row.unwrap_or((0, 0));
            return Err(self.limits.exceeded("max_samples_per_trip", &self.file, Channel::ALL[k].name(), Some(row)));
        }
        Ok(())
    }

    /// Aligns the columns from other topics and assembles the trip.
    fn finish(mut self, path: &Path) -> Result<Trip, LogError> {
        for a in &self.aux {
            if a.t.is_empty() {
                continue;
            }
            let b = &mut self.states[a.k].b;
            let at = b.raw_f64(0).map(<[f64]>::to_vec).unwrap_or_default();
            b.set_column(a.col, a.align(&at, self.tolerance))?;
        }
        let [ego, targets, lanes] = self.states;
        let mut meta = self.meta.unwrap_or_default();
        if meta.id.is_empty() {
            meta.id = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        }
        if !ego.seen {
            let topic = &self.roles[0].0;
            let message = format!("no channel on topic {topic}");
            return Err(LogError::Empty { file: self.file, channel: "ego".into(), message });
        }
        let ego = ego.b.into_ego()?;
        let targets = if !targets.seen || (targets.b.rows == 0 && targets.b.cols.iter().all(Option::is_none)) {
            TargetChannel::default()
        } else {
            targets.b.into_targets()?
        };
        let lanes: Option<LaneChannel> = if lanes.seen { Some(lanes.b.into_lanes()?) } else { None };
        Ok(Trip { meta, ego, targets, lanes })
    }
}

/// Reads a trip from one MCAP file (chunked or not, zstd / lz4 / uncompressed, with or without summary) within
/// `limits`: record and decompressed-chunk sizes, messages, samples and targets per frame. The channels the
/// mapping reads are decoded by their encoding (`json`, `cdr`, `protobuf`); another encoding or a missing schema is an
/// error naming the file, topic and encoding.
pub fn read_trip_with(path: &Path, mapping: Option<&Mapping>, limits: &IngestLimits) -> Result<Trip, LogError> {
    let file = path.display().to_string();
    let mut f = super::open_regular(path, "mcap")?;
    let size = f.metadata().map_err(|e| LogError::io(&file, e))?.len();
    if size == 0 {
        return Err(LogError::Empty { file, channel: "mcap".into(), message: "file is empty (0 bytes)".into() });
    }
    // The library has one limit for records and decompressed chunks; records are checked again below.
    let opts = mcap::sans_io::LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(limits.mcap_max_record_bytes.max(limits.mcap_max_chunk_bytes));
    let too_large = |e: &mcap::McapError| match e {
        mcap::McapError::RecordTooLarge { .. } => Some("mcap_max_record_bytes"),
        mcap::McapError::ChunkTooLarge(_) => Some("mcap_max_chunk_bytes"),
        _ => None,
    };
    let mut reader = mcap::sans_io::LinearReader::new_with_options(opts);
    let mut st = ReadState::new(&file, mapping, limits);
    let mut n_records = 0usize;
    let mut buf_reader = std::io::BufReader::with_capacity(1 << 20, &mut f);
    while let Some(event) = reader.next_event() {
        let event = match event {
            Ok(ev) => ev,
            Err(e) => match too_large(&e) {
                Some(key) => return Err(limits.exceeded(key, &file, "mcap", None)),
                None => return Err(mcap_err(&file, Some(n_records), e)),
            },
        };
        match event {
            mcap::sans_io::LinearReadEvent::ReadRequest(need) => {
                let n = buf_reader.read(reader.insert(need.min(READ_STEP))).map_err(|e| LogError::io(&file, e))?;
                reader.notify_read(n);
            }
            mcap::sans_io::LinearReadEvent::Record { opcode, data } => {
                if data.len() > limits.mcap_max_record_bytes {
                    return Err(limits.exceeded("mcap_max_record_bytes", &file, "mcap", None));
                }
                let rec = mcap::parse_record(opcode, data).map_err(|e| mcap_err(&file, Some(n_records), e))?;
                n_records += 1;
                match rec {
                    mcap::records::Record::Schema { header, data } => {
                        let info = SchemaInfo { name: header.name, encoding: header.encoding, data: data.into_owned() };
                        st.schemas.entry(header.id).or_insert(info);
                    }
                    mcap::records::Record::Channel(c) => st.channel(&c)?,
                    mcap::records::Record::Message { header, data } => st.message(&header, &data)?,
                    mcap::records::Record::Metadata(m) if m.name == "trip" && st.meta.is_none() => {
                        st.meta = Some(meta_from(&m.metadata));
                    }
                    // Summary records repeat schemas and channels; nothing new after the data end.
                    _ => {}
                }
            }
        }
    }
    st.finish(path)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::log::test_util::sample_trip;

    fn all_options() -> Vec<McapWriteOptions> {
        let mut v = Vec::new();
        for compression in [Compression::None, Compression::Zstd, Compression::Lz4] {
            for with_summary in [true, false] {
                for chunk_size in [64, 1 << 20] {
                    v.push(McapWriteOptions { compression, chunk_size, with_summary });
                }
            }
        }
        v
    }

    #[test]
    fn round_trip_every_layout() {
        let dir = tempfile::tempdir().unwrap();
        let trip = sample_trip();
        for o in all_options() {
            let p = dir.path().join("t.mcap");
            write_trip(&p, &trip, &o).unwrap();
            let back = read_trip(&p, None).unwrap();
            assert_eq!(back, trip, "{o:?}");
        }
    }

    #[test]
    fn truncated_file_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.mcap");
        write_trip(&p, &sample_trip(), &McapWriteOptions { chunk_size: 64, ..Default::default() }).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        for cut in [1, 9, bytes.len() / 3, bytes.len() / 2, bytes.len() - 9, bytes.len() - 1] {
            std::fs::write(&p, &bytes[..cut]).unwrap();
            let e = read_trip(&p, None).unwrap_err();
            assert!(matches!(e, LogError::Mcap { .. }), "cut {cut}: {e}");
            assert!(e.to_string().contains("t.mcap"), "{e}");
        }
    }

    #[test]
    fn corrupt_chunk_crc_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.mcap");
        let o = McapWriteOptions { compression: Compression::None, ..Default::default() };
        write_trip(&p, &sample_trip(), &o).unwrap();
        let mut bytes = std::fs::read(&p).unwrap();
        // Flip a byte inside the first message payload (uncompressed, so the record still parses).
        let pos = bytes.windows(9).position(|w| w == b"\"speed\":2").unwrap();
        bytes[pos + 8] = b'3';
        std::fs::write(&p, &bytes).unwrap();
        let e = read_trip(&p, None).unwrap_err().to_string();
        assert!(e.contains("t.mcap") && e.contains("CRC"), "{e}");
    }

    #[test]
    fn empty_file_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.mcap");
        std::fs::write(&p, b"").unwrap();
        let e = read_trip(&p, None).unwrap_err().to_string();
        assert!(e.contains("t.mcap") && e.contains("empty"), "{e}");
    }

    #[test]
    fn flat_foreign_targets_and_mapping() {
        // A foreign file: one message per target, renamed fields, speed in km/h, time from log_time.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.mcap");
        {
            let f = std::fs::File::create(&p).unwrap();
            let mut w = mcap::Writer::new(std::io::BufWriter::new(f)).unwrap();
            let s = w.add_schema("x", "jsonschema", b"{}").unwrap();
            let e = w.add_channel(s, "/can", "json", &BTreeMap::new()).unwrap();
            let t = w.add_channel(s, "/radar", "json", &BTreeMap::new()).unwrap();
            let hdr =
                |c, lt| mcap::records::MessageHeader { channel_id: c, sequence: 0, log_time: lt, publish_time: lt };
            w.write_to_known_channel(&hdr(e, 1_000_000_000), br#"{"v":36}"#).unwrap();
            w.write_to_known_channel(&hdr(t, 1_000_000_000), br#"{"oid":4,"class":"Auto","dx":10,"dy":0,"vx_rel":-1}"#)
                .unwrap();
            w.finish().unwrap();
        }
        let m = Mapping::from_toml_str(
            "[ego]\ntopic = \"/can\"\n[ego.fields]\nspeed = \"v\"\n[ego.units]\nspeed = \"km/h\"\n\
             [targets]\ntopic = \"/radar\"\n[targets.fields]\nid = \"oid\"\n[classes]\nAuto = \"car\"\n",
            "m.toml",
        )
        .unwrap();
        let trip = read_trip(&p, Some(&m)).unwrap();
        assert_eq!(trip.ego.t, vec![1.0]);
        assert!((trip.ego.speed[0] - 10.0).abs() < 1e-12);
        assert_eq!(trip.targets.id, vec![4]);
        assert_eq!(trip.targets.class, vec![crate::log::TargetClass::Car]);
        assert_eq!(trip.meta.id, "f");
    }
}
