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
//! container error (truncation, bad magic, CRC mismatch, undecodable chunk) into a [`IngestError::Mcap`].
//! Foreign files (ROS 2 CDR, protobuf, other JSON) are read through a mapping: each channel it reads is
//! decoded by its encodings (`crate::ingest::mcap::decode`), an encoding it cannot decode is a [`IngestError::Decode`].

mod channel;
mod container;
pub(crate) mod decode;
mod foreign;
mod planned;
mod write_cdr;

#[cfg(test)]
pub(crate) use container::{DecodePath, read_trip_by};
pub use container::{read_trip, read_trip_with};

use super::channels::Channel;
use super::columns::push_f64;
use super::error::IngestError;
use super::trip::Trip;
use crate::ingest::csv::ego_columns;
use std::collections::BTreeMap;
use std::io::Write;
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

/// Message encoding of ndrisk's own layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Encoding {
    /// JSON objects with JSON Schemas (`json` + `jsonschema`).
    #[default]
    Json,
    /// CDR with ROS 2 message definitions (`cdr` + `ros2msg`, schemas `ndrisk/msg/*`).
    Cdr,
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
    /// Message encoding.
    pub encoding: Encoding,
}

impl Default for McapWriteOptions {
    fn default() -> Self {
        Self { compression: Compression::Zstd, chunk_size: 1 << 20, with_summary: true, encoding: Encoding::default() }
    }
}

fn log_time(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 { (t * 1e9).round().min(u64::MAX as f64) as u64 } else { 0 }
}

/// JSON for column values.
fn push_json_value(out: &mut Vec<u8>, c: &crate::ingest::csv::Out<'_>, i: usize) {
    use crate::ingest::csv::Out;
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

fn push_object(out: &mut Vec<u8>, cols: &[(&'static str, crate::ingest::csv::Out<'_>)], i: usize, skip_t: bool) {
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

/// One ego or lanes sample as a message.
fn sample(msg: &mut Vec<u8>, cols: &[(&'static str, crate::ingest::csv::Out<'_>)], i: usize, cdr: bool) {
    if cdr {
        write_cdr::sample(msg, cols, i);
    } else {
        push_object(msg, cols, i, false);
    }
}

/// One target frame (rows `a..b` at time `t`) as a message.
fn frame(
    msg: &mut Vec<u8>,
    cols: &[(&'static str, crate::ingest::csv::Out<'_>)],
    t: f64,
    a: usize,
    b: usize,
    cdr: bool,
) {
    if cdr {
        write_cdr::frame(msg, cols, t, a, b);
        return;
    }
    msg.extend_from_slice(b"{\"t\":");
    push_f64(msg, t, true);
    msg.extend_from_slice(b",\"targets\":[");
    for r in a..b {
        if r > a {
            msg.push(b',');
        }
        push_object(msg, cols, r, true);
    }
    msg.extend_from_slice(b"]}");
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
pub fn write_trip(path: &Path, trip: &Trip, opts: &McapWriteOptions) -> Result<(), IngestError> {
    let file = path.display().to_string();
    let ego_cols = ego_columns(&trip.ego);
    let tg_cols = crate::ingest::csv::target_columns(&trip.targets);
    let lane_cols = trip.lanes.as_ref().map(crate::ingest::csv::lane_columns);
    let n_ego = crate::ingest::csv::check_lengths(&file, Channel::Ego, &ego_cols)?;
    let n_tg = crate::ingest::csv::check_lengths(&file, Channel::Targets, &tg_cols)?;
    let n_lane = match &lane_cols {
        Some(c) => crate::ingest::csv::check_lengths(&file, Channel::Lanes, c)?,
        None => 0,
    };
    let mut tmp = crate::atomic::AtomicFile::create(path).map_err(|e| IngestError::io(&file, e))?;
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
    let werr = |e: mcap::McapError| IngestError::mcap(&file, None, e);
    {
        let buf = std::io::BufWriter::with_capacity(1 << 20, tmp.file());
        let mut w = wo.create(buf).map_err(werr)?;
        let mut meta = vec![
            ("id", trip.meta.id.as_str()),
            ("vehicle", trip.meta.vehicle.as_str()),
            ("source", trip.meta.source.as_str()),
            ("notes", trip.meta.notes.as_str()),
        ];
        if let Some(d) = &trip.meta.driver {
            meta.push(("driver", d.as_str()));
        }
        w.write_metadata(&mcap::records::Metadata {
            name: "trip".into(),
            metadata: meta.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(),
        })
        .map_err(werr)?;
        let cdr = opts.encoding == Encoding::Cdr;
        let mut add = |ch: Channel, cols: &[(&'static str, crate::ingest::csv::Out<'_>)]| -> Result<u16, IngestError> {
            let sid = if cdr {
                let text = write_cdr::schema(ch, cols);
                w.add_schema(write_cdr::schema_name(ch), "ros2msg", text.as_bytes())
            } else {
                w.add_schema(ch.schema_name(), "jsonschema", ch.json_schema().as_bytes())
            };
            let names: Vec<&str> = cols.iter().map(|c| c.0).collect();
            let md = BTreeMap::from([("columns".to_string(), names.join(","))]);
            w.add_channel(sid.map_err(werr)?, ch.topic(), if cdr { "cdr" } else { "json" }, &md).map_err(werr)
        };
        let ego_id = add(Channel::Ego, &ego_cols)?;
        let tg_id = add(Channel::Targets, &tg_cols)?;
        let lane_id = match &lane_cols {
            Some(c) => Some(add(Channel::Lanes, c)?),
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
                    sample(&mut msg, &ego_cols, i, cdr);
                    i += 1;
                    seq_e += 1;
                    (ego_id, seq_e)
                }
                1 => {
                    frame(&mut msg, &tg_cols, trip.targets.t[fr[j]], fr[j], fr[j + 1], cdr);
                    j += 1;
                    seq_t += 1;
                    (tg_id, seq_t)
                }
                _ => {
                    if let Some(lc) = &lane_cols {
                        sample(&mut msg, lc, k, cdr);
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
        buf.flush().map_err(|e| IngestError::io(&file, e))?;
    }
    tmp.commit().map_err(|e| IngestError::io(path.display(), e))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::ingest::mapping::Mapping;
    use crate::ingest::test_util::sample_trip;

    fn all_options() -> Vec<McapWriteOptions> {
        let mut v = Vec::new();
        for compression in [Compression::None, Compression::Zstd, Compression::Lz4] {
            for with_summary in [true, false] {
                for chunk_size in [64, 1 << 20] {
                    for encoding in [Encoding::Json, Encoding::Cdr] {
                        v.push(McapWriteOptions { compression, chunk_size, with_summary, encoding });
                    }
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
            assert!(matches!(e, IngestError::Mcap { .. }), "cut {cut}: {e}");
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
        assert_eq!(trip.targets.class, vec![crate::ingest::TargetClass::Car]);
        assert_eq!(trip.meta.id, "f");
    }
}
