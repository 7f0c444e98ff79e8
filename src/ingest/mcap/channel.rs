//! Per-channel reading state of an MCAP trip: the flat JSON messages of ndrisk's own layout (the fast path of
//! `fastjson`, else serde_json through the seeds below) and decoded message trees (CDR, protobuf, nested JSON)
//! through the mapping's field paths.

use crate::ingest::channels::Channel;
use crate::ingest::columns::{Builder, Cell};
use crate::ingest::error::IngestError;
use crate::ingest::limits::IngestLimits;
use crate::ingest::mapping::Mapping;
#[cfg(test)]
use crate::ingest::mcap::decode::Value;
use crate::ingest::mcap::decode::slots::Rows;
use crate::ingest::mcap::foreign::Plan;
use crate::ingest::mcap::foreign::slots::{PlanSlots, PushError};
use serde::de::{self, DeserializeSeed, IgnoredAny, MapAccess, SeqAccess, Visitor};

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
        Ok(Cell::of_text(v))
    }
    fn visit_unit<E: de::Error>(self) -> Result<Cell, E> {
        Ok(Cell::Null)
    }
    fn visit_none<E: de::Error>(self) -> Result<Cell, E> {
        Ok(Cell::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Cell, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(Cell::S(Box::new("<array>".into())))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Cell, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(Cell::S(Box::new("<object>".into())))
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

/// The MCAP channel a mapped message comes from: its topic and encodings, and the messages read on it so far.
pub(crate) struct Topic {
    pub(crate) name: String,
    /// `message_encoding/schema encoding`, for messages.
    pub(crate) encoding: String,
    /// Messages read so far (the 1-based row of the current one).
    pub(crate) n: usize,
}

impl Topic {
    /// The error of the current message (row [`Self::n`]) of this topic, read for canonical channel `channel`.
    pub(crate) fn error(&self, file: &str, channel: &str, message: String) -> IngestError {
        let topic = format!("{} ({})", self.name, self.encoding);
        IngestError::Decode { file: file.into(), channel: channel.into(), topic, row: Some(self.n), message }
    }
}

/// Per-channel reading state.
pub(crate) struct ChanState<'m> {
    pub(crate) b: Builder<'m>,
    names: Vec<(String, usize)>,
    /// [`crate::ingest::mcap::decode::json::key_words`] of `names`.
    words: Option<Vec<crate::ingest::mcap::decode::json::KeyWord>>,
    array: Option<String>,
    /// A channel record on this channel's topic was seen.
    pub(crate) seen: bool,
    /// Reused buffers: the message's own fields, and its target rows (flat).
    cells: Vec<Cell>,
    rows: Vec<Cell>,
    limits: IngestLimits,
    /// Field paths for decoded (CDR, nested JSON) messages.
    pub(crate) plan: Plan,
}

impl<'m> ChanState<'m> {
    pub(crate) fn new(ch: Channel, file: &str, mapping: Option<&'m Mapping>, limits: &IngestLimits) -> Self {
        let cm = mapping.map(|m| m.channel(ch));
        let b = Builder::new(ch, file.to_string(), cm, mapping.map(|m| &m.classes));
        let plan = Plan::new(ch, cm);
        // A name two columns read goes to the first (as a search of the list finds it): listed once.
        let mut names: Vec<(String, usize)> = Vec::new();
        for i in (0..ch.columns().len()).filter(|&i| i == 0 || plan.paths[i].is_some()) {
            let name = b.source_name(i);
            if !names.iter().any(|(n, _)| *n == name) {
                names.push((name.to_string(), i));
            }
        }
        let array = plan.array.clone();
        let width = ch.columns().len();
        let cells = vec![Cell::Absent; width];
        let words = crate::ingest::mcap::decode::json::key_words(&names);
        Self { b, names, words, array, seen: false, cells, rows: Vec::new(), limits: *limits, plan }
    }

    /// One message decoded by a plan into slots, or a tree read into them (`slots` is this channel's reading of
    /// them), straight into the columns.
    pub(crate) fn slot_message(
        &mut self,
        slots: &PlanSlots,
        m: &Rows,
        log_time: u64,
        topic: &Topic,
    ) -> Result<(), IngestError> {
        let max = self.limits.max_targets_per_frame;
        match slots.push(m, log_time, &mut self.b, max) {
            Ok(()) => Ok(()),
            Err(PushError::Column(e)) => Err(e),
            Err(PushError::TooManyObjects) => {
                let row = Some(self.b.rows + 1);
                Err(self.limits.exceeded("max_targets_per_frame", &self.b.file, self.b.ch.name(), row))
            }
            Err(PushError::Message(message)) => Err(topic.error(&self.b.file, self.b.ch.name(), message)),
        }
    }

    /// The reference of [`Self::slot_message`] (tests, `container/reference.rs`): the slots through a row of
    /// cells and [`Builder::push_cells`].
    #[cfg(test)]
    pub(crate) fn slot_message_by_cells(
        &mut self,
        slots: &PlanSlots,
        m: &Rows,
        log_time: u64,
        topic: &Topic,
    ) -> Result<(), IngestError> {
        self.cells.iter_mut().for_each(|c| *c = Cell::Absent);
        self.rows.clear();
        let max = self.limits.max_targets_per_frame;
        let extracted = slots.extract(m, log_time, &mut self.cells, &mut self.rows, max);
        self.push_extracted(extracted, topic)
    }

    /// The reference of the slot reader (tests, `container/reference.rs`): a decoded tree (CDR, protobuf, JSON)
    /// read through the mapping's field paths by the tree reader of `foreign/tree_reader.rs`.
    #[cfg(test)]
    pub(crate) fn tree_message(&mut self, v: &Value, log_time: u64, topic: &Topic) -> Result<(), IngestError> {
        self.cells.iter_mut().for_each(|c| *c = Cell::Absent);
        self.rows.clear();
        let max = self.limits.max_targets_per_frame;
        let extracted = self.plan.extract(v, log_time, &mut self.cells, &mut self.rows, max);
        self.push_extracted(extracted, topic)
    }

    /// The cells an `extract` filled (whether the message had the object array; `Err(None)`: too many objects).
    #[cfg(test)]
    fn push_extracted(&mut self, extracted: Result<bool, Option<String>>, topic: &Topic) -> Result<(), IngestError> {
        match extracted {
            Ok(had_array) => self.push_parsed(had_array),
            Err(None) => {
                let row = Some(self.b.rows + 1);
                Err(self.limits.exceeded("max_targets_per_frame", &self.b.file, self.b.ch.name(), row))
            }
            Err(Some(message)) => Err(topic.error(&self.b.file, self.b.ch.name(), message)),
        }
    }

    /// Declares the columns a channel's `columns` metadata lists (canonical names).
    pub(crate) fn declare(&mut self, columns: Option<&String>) {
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

    pub(crate) fn message(&mut self, data: &[u8], log_time: u64) -> Result<(), IngestError> {
        let width = self.b.ch.columns().len();
        self.cells.iter_mut().for_each(|c| *c = Cell::Absent);
        self.rows.clear();
        let is_targets = self.array.is_some();
        let fast = crate::ingest::mcap::decode::json::decode(
            data,
            &self.names,
            self.words.as_deref(),
            &mut self.cells,
            self.array.as_deref().map(|a| (a, &mut self.rows)),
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
                return Err(IngestError::BadRow {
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
    fn push_parsed(&mut self, had_array: bool) -> Result<(), IngestError> {
        let width = self.b.ch.columns().len();
        if !had_array {
            let row = self.b.rows + 1;
            return self.b.push_cells(&mut self.cells, row);
        }
        // One pass per row: each cell, or the frame's where the object lacks the field, into its column.
        for r in self.rows.chunks_mut(width) {
            let row = self.b.rows + 1;
            for (i, (c, frame)) in r.iter_mut().zip(&self.cells).enumerate() {
                let cell = if matches!(c, Cell::Absent) { frame.clone() } else { std::mem::take(c) };
                self.b.push_one(i, cell, row)?;
            }
            self.b.end_row();
        }
        Ok(())
    }
}
