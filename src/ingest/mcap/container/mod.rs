//! Reading an MCAP trip: the container (streamed, chunk CRCs checked, limits), schemas and channels (the
//! decoder of each channel the mapping reads), messages to the channels, then the columns from other topics.

mod chunk;
mod guard;
#[cfg(test)]
mod reference;

#[cfg(test)]
pub(crate) use reference::{DecodePath, read_trip_by};

use super::channel::{ChanState, Topic};
use super::planned::RoleSlots;
use crate::ingest::channels::Channel;
use crate::ingest::error::IngestError;
use crate::ingest::limits::IngestLimits;
use crate::ingest::mapping::Mapping;
use crate::ingest::mcap::decode::{Decoder, Need, SchemaInfo};
use crate::ingest::mcap::foreign::{AuxSeries, Role};
use crate::ingest::trip::{LaneChannel, TargetChannel, Trip, TripMeta};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

/// Bytes asked of the file per read: the reader's buffer grows only by what the file really delivers, so a
/// length field claiming more than the file holds costs at most the file's size (plus this), never the claim.
const READ_STEP: usize = 1 << 20;
/// The least asked of the file per read.
const READ_MIN: usize = 64 << 10;

fn meta_from(md: &BTreeMap<String, String>) -> TripMeta {
    let g = |k: &str| md.get(k).cloned().unwrap_or_default();
    let driver = md.get("driver").map(|d| d.trim().to_string()).filter(|d| !d.is_empty());
    TripMeta { id: g("id"), vehicle: g("vehicle"), source: g("source"), notes: g("notes"), driver }
}

/// Reads a trip from one MCAP file with the default [`IngestLimits`].
pub fn read_trip(path: &Path, mapping: Option<&Mapping>) -> Result<Trip, IngestError> {
    read_trip_with(path, mapping, &IngestLimits::default())
}

/// A channel (MCAP channel id) the mapping reads, with its decoder.
pub(crate) struct Sub {
    /// Topic, encodings and the messages read so far (the 1-based row of the current one).
    topic: Topic,
    decoder: Decoder,
    /// Protobuf: how the fields of `need` are read (compiled once per channel).
    proto: Option<crate::ingest::mcap::decode::protobuf::Reading>,
    /// CDR: the fields of `need` by index (compiled once per channel).
    cdr: Option<crate::ingest::mcap::decode::cdr::Plan>,
    roles: Vec<Role>,
    /// What the mapping reads from this channel, as slots (every message is read from them).
    reads: super::planned::Reads,
    /// The decode plan (CDR, protobuf), when the mapping's fields allow one.
    planned: Option<super::planned::Planned>,
    /// JSON read by the flat reader (every role a channel's own flat fields), decided once per channel.
    flat: bool,
}

/// How the messages of a mapped channel that the flat JSON reader does not take are read into the channels. The
/// product has one way, [`Plans`]; the references it is tested against are other implementations
/// (`reference.rs`, tests only). A type parameter of the read, so the product's loop has no branch for them.
pub(crate) trait Decoding {
    /// Message `data` of `sub`, logged at `lt` (ns), into `out`.
    fn message(&self, out: &mut Channels<'_>, sub: &mut Sub, lt: u64, data: &[u8]) -> Result<(), IngestError>;
}

/// The product's decoding: a message by its channel's plan into the slots, or (no plan, or the plan could not
/// decode it) by the tree decoders into a tree whose needed paths are looked up into the same slots; then the
/// slots through the mapping's one reader into the columns.
pub(crate) struct Plans;

impl Decoding for Plans {
    fn message(&self, out: &mut Channels<'_>, sub: &mut Sub, lt: u64, data: &[u8]) -> Result<(), IngestError> {
        out.decode_into_slots(sub, data)?;
        out.push_slots(sub, lt)
    }
}

/// A message of `sub` decoded into its tree (the tree decoders; a message without a plan, or one its plan
/// could not decode).
fn tree(sub: &Sub, data: &[u8]) -> Result<crate::ingest::mcap::decode::Value, String> {
    match &sub.decoder {
        Decoder::Json => serde_json::from_slice::<serde_json::Value>(data)
            .map(crate::ingest::mcap::decode::from_json)
            .map_err(|e| format!("message is not valid JSON: {e}")),
        Decoder::Cdr(set) => match &sub.cdr {
            Some(plan) => crate::ingest::mcap::decode::cdr::decode(set, data, plan),
            None => Err("no CDR plan".into()),
        },
        Decoder::Protobuf(_) => match &sub.proto {
            Some(r) => r.decode(data),
            None => Err("no protobuf reading".into()),
        },
    }
}

/// The canonical channels one read fills: their states and the columns from other topics.
pub(crate) struct Channels<'m> {
    file: String,
    states: [ChanState<'m>; 3],
    aux: Vec<AuxSeries>,
}

impl Channels<'_> {
    /// The canonical channel a role fills.
    fn role_channel(&self, r: &Role) -> &'static str {
        match r {
            Role::Primary(k) => Channel::ALL[*k].name(),
            Role::Aux(a) => Channel::ALL[self.aux[*a].k].name(),
        }
    }

    /// [`tree`], its error naming the file, the channel, topic and row.
    fn tree(&self, sub: &Sub, data: &[u8]) -> Result<crate::ingest::mcap::decode::Value, IngestError> {
        tree(sub, data).map_err(|m| sub.topic.error(&self.file, self.role_channel(&sub.roles[0]), m))
    }

    /// Message `data` of `sub` into its slots: by its plan, else through its tree. Returns whether the plan
    /// decoded it.
    fn decode_into_slots(&self, sub: &mut Sub, data: &[u8]) -> Result<bool, IngestError> {
        let planned = match &sub.planned {
            Some(p) => p.decode(&sub.decoder, data, &mut sub.reads.rows).is_ok(),
            None => false,
        };
        if !planned {
            let value = self.tree(sub, data)?;
            sub.reads.rows.fill_from_tree(&sub.reads.want, &value);
        }
        Ok(planned)
    }

    /// The slots of `sub`'s message, logged at `lt`, through each role's reader into its channel.
    fn push_slots(&mut self, sub: &Sub, lt: u64) -> Result<(), IngestError> {
        for (r, slots) in sub.roles.iter().zip(&sub.reads.roles) {
            match (r, slots) {
                (Role::Primary(k), RoleSlots::Primary(s)) => {
                    self.states[*k].slot_message(s, &sub.reads.rows, lt, &sub.topic)?;
                }
                (Role::Aux(a), RoleSlots::Aux(s)) => {
                    let ch = Channel::ALL[self.aux[*a].k].name();
                    let pushed = self.aux[*a].push_slots(s, &sub.reads.rows, lt);
                    pushed.map_err(|m| sub.topic.error(&self.file, ch, m))?;
                }
                _ => {}
            }
        }
        Ok(())
    }
}

/// `max_samples_per_trip` after a message of a channel with these roles.
fn check_samples(
    states: &[ChanState<'_>; 3],
    limits: &IngestLimits,
    file: &str,
    roles: &[Role],
) -> Result<(), IngestError> {
    if states.iter().map(|s| s.b.rows).sum::<usize>() > limits.max_samples_per_trip {
        let row = roles.iter().find_map(|r| match r {
            Role::Primary(k) => Some((*k, states[*k].b.rows)),
            Role::Aux(_) => None,
        });
        let (k, row) = row.unwrap_or((0, 0));
        return Err(limits.exceeded("max_samples_per_trip", file, Channel::ALL[k].name(), Some(row)));
    }
    Ok(())
}

/// Everything one read of an MCAP trip keeps.
struct ReadState<'m> {
    limits: IngestLimits,
    tolerance: f64,
    out: Channels<'m>,
    roles: Vec<(String, Role)>,
    schemas: BTreeMap<u16, SchemaInfo>,
    subs: BTreeMap<u16, Sub>,
    n_messages: usize,
    meta: Option<TripMeta>,
}

impl<'m> ReadState<'m> {
    fn new(file: &str, mapping: Option<&'m Mapping>, limits: &IngestLimits) -> Self {
        let (roles, aux) = crate::ingest::mcap::foreign::roles(mapping);
        let states = Channel::ALL.map(|ch| ChanState::new(ch, file, mapping, limits));
        Self {
            limits: *limits,
            tolerance: mapping.map_or(crate::ingest::mapping::DEFAULT_ALIGN_TOLERANCE_S, Mapping::align_tolerance),
            out: Channels { file: file.into(), states, aux },
            roles,
            schemas: BTreeMap::new(),
            subs: BTreeMap::new(),
            n_messages: 0,
            meta: None,
        }
    }

    /// A channel record: picks its decoder (an error for an encoding or schema it cannot decode).
    fn channel(&mut self, c: &mcap::records::Channel) -> Result<(), IngestError> {
        let roles: Vec<Role> = self.roles.iter().filter(|(t, _)| *t == c.topic).map(|(_, r)| r.clone()).collect();
        if roles.is_empty() || self.subs.contains_key(&c.id) {
            return Ok(());
        }
        let schema = (c.schema_id != 0).then(|| self.schemas.get(&c.schema_id)).flatten();
        let encoding = format!("{}/{}", c.message_encoding, schema.map_or("no schema", |s| s.encoding.as_str()));
        let decoder =
            crate::ingest::mcap::decode::select(&c.message_encoding, schema).map_err(|e| IngestError::Decode {
                file: self.out.file.clone(),
                channel: self.out.role_channel(&roles[0]).into(),
                topic: format!("{} ({encoding})", c.topic),
                row: None,
                message: e.0,
            })?;
        // The fields the roles read: CDR and protobuf decode only these.
        let mut need = Need::default();
        for r in &roles {
            match r {
                Role::Primary(k) => {
                    self.out.states[*k].declare(c.metadata.get("columns"));
                    self.out.states[*k].plan.need(&mut need);
                }
                Role::Aux(a) => self.out.aux[*a].need(&mut need),
            }
        }
        let proto = match &decoder {
            Decoder::Protobuf(t) => {
                Some(crate::ingest::mcap::decode::protobuf::Reading::new(t, &need).map_err(|m| {
                    IngestError::Decode {
                        file: self.out.file.clone(),
                        channel: self.out.role_channel(&roles[0]).into(),
                        topic: format!("{} ({encoding})", c.topic),
                        row: None,
                        message: m,
                    }
                })?)
            }
            _ => None,
        };
        let cdr = match &decoder {
            Decoder::Cdr(set) => Some(crate::ingest::mcap::decode::cdr::Plan::new(set, &need)),
            _ => None,
        };
        let plans = self.out.states.each_ref().map(|s| &s.plan);
        let reads = super::planned::Reads::new(&roles, &plans, &self.out.aux);
        let planned = super::planned::Planned::new(&decoder, cdr.as_ref(), proto.as_ref(), &reads.want);
        let flat = matches!(decoder, Decoder::Json)
            && roles.iter().all(|r| matches!(r, Role::Primary(k) if self.out.states[*k].plan.is_flat()));
        let topic = Topic { name: c.topic.clone(), encoding, n: 0 };
        let sub = Sub { topic, decoder, proto, cdr, roles, reads, planned, flat };
        self.subs.insert(c.id, sub);
        Ok(())
    }

    /// A message record of channel `channel_id` logged at `lt` (ns) with payload `data`.
    fn message<D: Decoding>(&mut self, d: &D, channel_id: u16, lt: u64, data: &[u8]) -> Result<(), IngestError> {
        self.n_messages += 1;
        if self.n_messages > self.limits.max_messages_per_trip {
            return Err(self.limits.exceeded("max_messages_per_trip", &self.out.file, "mcap", Some(self.n_messages)));
        }
        let Some(sub) = self.subs.get_mut(&channel_id) else { return Ok(()) };
        sub.topic.n += 1;
        if sub.flat {
            for r in &sub.roles {
                if let Role::Primary(k) = r {
                    self.out.states[*k].message(data, lt)?;
                }
            }
        } else {
            d.message(&mut self.out, sub, lt, data)?;
        }
        check_samples(&self.out.states, &self.limits, &self.out.file, &sub.roles)
    }

    /// One record outside or inside a chunk (`n_records`: the records so far, for messages).
    fn record<D: Decoding>(
        &mut self,
        d: &D,
        opcode: u8,
        data: &[u8],
        n_records: &mut usize,
    ) -> Result<(), IngestError> {
        if data.len() > self.limits.mcap_max_record_bytes {
            return Err(self.limits.exceeded("mcap_max_record_bytes", &self.out.file, "mcap", None));
        }
        if let Err(message) = self::guard::check(opcode, data) {
            let message = format!("record {} (opcode 0x{opcode:02x}): {message}", *n_records + 1);
            return Err(IngestError::Format { file: self.out.file.clone(), channel: "mcap".into(), message });
        }
        // A message (most records): its fixed header read here — channel id (u16), sequence (u32), log and
        // publish time (u64 each), then the payload; the same fields the library's parser reads.
        if let (0x05, Some((head, payload))) = (opcode, data.split_first_chunk::<22>()) {
            *n_records += 1;
            let lt = u64::from_le_bytes([head[6], head[7], head[8], head[9], head[10], head[11], head[12], head[13]]);
            return self.message(d, u16::from_le_bytes([head[0], head[1]]), lt, payload);
        }
        let rec =
            mcap::parse_record(opcode, data).map_err(|e| IngestError::mcap(&self.out.file, Some(*n_records), e))?;
        *n_records += 1;
        match rec {
            mcap::records::Record::Schema { header, data } => {
                let info = SchemaInfo { name: header.name, encoding: header.encoding, data: data.into_owned() };
                self.schemas.entry(header.id).or_insert(info);
            }
            mcap::records::Record::Channel(c) => self.channel(&c)?,
            mcap::records::Record::Message { header, data } => {
                self.message(d, header.channel_id, header.log_time, &data)?
            }
            mcap::records::Record::Metadata(m) if m.name == "trip" && self.meta.is_none() => {
                self.meta = Some(meta_from(&m.metadata));
            }
            // Summary records repeat schemas and channels; nothing new after the data end.
            _ => {}
        }
        Ok(())
    }

    /// Aligns the columns from other topics and assembles the trip.
    fn finish(mut self, path: &Path) -> Result<Trip, IngestError> {
        for a in &self.out.aux {
            if a.t.is_empty() {
                continue;
            }
            let b = &mut self.out.states[a.k].b;
            let at = b.raw_f64(0).map(<[f64]>::to_vec).unwrap_or_default();
            b.set_column(a.col, a.align(&at, self.tolerance))?;
        }
        let [ego, targets, lanes] = self.out.states;
        let mut meta = self.meta.unwrap_or_default();
        if meta.id.is_empty() {
            meta.id = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        }
        if !ego.seen {
            let topic = &self.roles[0].0;
            let message = format!("no channel on topic {topic}");
            return Err(IngestError::Empty { file: self.out.file, channel: "ego".into(), message });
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
pub fn read_trip_with(path: &Path, mapping: Option<&Mapping>, limits: &IngestLimits) -> Result<Trip, IngestError> {
    // The mcap crate (0.26) subtracts an inner record's length from an uncompressed chunk's remaining bytes without
    // a check: with overflow checks on that panics (found by fuzzing, fixtures/fuzz/README.md). Chunks are now
    // walked by chunk.rs (the crate yields them whole), so that code is not reached; still, a panic of the reading
    // is caught and the file reported as damaged, like any other parse error, and the other trips go on.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read(path, mapping, limits, &Plans))).unwrap_or_else(
        |_| {
            let message = "damaged MCAP: the reader stopped on an inconsistent record (a record inside a chunk longer \
                       than the chunk?)";
            Err(IngestError::mcap(&path.display().to_string(), None, message))
        },
    )
}

/// [`read_trip_with`] with the mapped channels decoded by `d` (the product: [`Plans`]).
fn read<D: Decoding>(
    path: &Path,
    mapping: Option<&Mapping>,
    limits: &IngestLimits,
    d: &D,
) -> Result<Trip, IngestError> {
    let file = path.display().to_string();
    let mut f = crate::ingest::open_regular(path, "mcap")?;
    let size = f.metadata().map_err(|e| IngestError::io(&file, e))?.len();
    if size == 0 {
        return Err(IngestError::Empty { file, channel: "mcap".into(), message: "file is empty (0 bytes)".into() });
    }
    // Uncompressed chunks' inner record lengths, which the library does not check (guard.rs), then back to the start.
    if let Err(m) = self::guard::check_uncompressed_chunks(&mut f, size) {
        return Err(IngestError::mcap(&file, None, m));
    }
    std::io::Seek::rewind(&mut f).map_err(|e| IngestError::io(&file, e))?;
    // The library yields each chunk whole (its length within the limits) and ndrisk decompresses it (below):
    // into one buffer reused for every chunk, without the streaming copies and zeroed buffers of the library's
    // chunk reader (a tenth of the JSON profile), and walks its records with every length checked.
    let opts = mcap::sans_io::LinearReaderOptions::default()
        .with_emit_chunks(true)
        .with_record_length_limit(limits.mcap_max_record_bytes.max(limits.mcap_max_chunk_bytes));
    let too_large = |e: &mcap::McapError| match e {
        mcap::McapError::RecordTooLarge { opcode: 0x06, .. } | mcap::McapError::ChunkTooLarge(_) => {
            Some("mcap_max_chunk_bytes")
        }
        mcap::McapError::RecordTooLarge { .. } => Some("mcap_max_record_bytes"),
        _ => None,
    };
    let mut reader = mcap::sans_io::LinearReader::new_with_options(opts);
    let mut st = ReadState::new(&file, mapping, limits);
    let mut n_records = 0usize;
    let mut chunks = self::chunk::Chunks::default();
    while let Some(event) = reader.next_event() {
        let event = match event {
            Ok(ev) => ev,
            Err(e) => match too_large(&e) {
                Some(key) => return Err(limits.exceeded(key, &file, "mcap", None)),
                None => return Err(IngestError::mcap(&file, Some(n_records), e)),
            },
        };
        match event {
            mcap::sans_io::LinearReadEvent::ReadRequest(need) => {
                // Straight from the file into the reader's buffer (no second buffer to copy through), at least
                // READ_MIN at a time so that small records do not cost a system call each.
                let n =
                    f.read(reader.insert(need.clamp(READ_MIN, READ_STEP))).map_err(|e| IngestError::io(&file, e))?;
                reader.notify_read(n);
            }
            mcap::sans_io::LinearReadEvent::Record { opcode: 0x06, data } => {
                if data.len() > limits.mcap_max_chunk_bytes {
                    return Err(limits.exceeded("mcap_max_chunk_bytes", &file, "mcap", None));
                }
                if let Err(message) = self::guard::check(0x06, data) {
                    let message = format!("record {} (opcode 0x06): {message}", n_records + 1);
                    return Err(IngestError::Format { file, channel: "mcap".into(), message });
                }
                let records = chunks.open(data, limits).map_err(|e| match e {
                    self::chunk::ChunkError::TooLarge => limits.exceeded("mcap_max_chunk_bytes", &file, "mcap", None),
                    self::chunk::ChunkError::Mcap(e) => IngestError::mcap(&file, Some(n_records), e),
                })?;
                for rec in self::chunk::records(records) {
                    let (opcode, data) = rec.map_err(|e| IngestError::mcap(&file, Some(n_records), e))?;
                    st.record(d, opcode, data, &mut n_records)?;
                }
            }
            mcap::sans_io::LinearReadEvent::Record { opcode, data } => st.record(d, opcode, data, &mut n_records)?,
        }
    }
    st.finish(path)
}
