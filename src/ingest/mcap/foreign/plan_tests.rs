//! Decode plans against the tree decoders they replace: on the committed foreign and preset fixtures, on
//! ndrisk's own CDR layout, and on those files with one message mutated at random (a byte changed, cut, or
//! extended), every read gives the same trip, bit for bit, or the same error, with and without plans.

#![allow(clippy::unwrap_used)]

use crate::ingest::mapping::Mapping;
use crate::ingest::mcap::{DecodePath, Encoding, McapWriteOptions, read_trip, read_trip_by, write_trip};
use std::collections::BTreeMap;
use std::path::Path;

/// The four readers on one file — plans writing straight into the columns, plans through a row of cells
/// (`DecodePath::PlansThroughCells`), the tree decoders read into slots (`Tree`, what the product does for a
/// message without a plan) and the tree decoders read by the tree reader of `foreign/tree_reader.rs` (`TreeReference`):
/// the same trip (floats compared by their shortest text, so bit for bit up to NaN payloads) or the same error
/// text. Returns the messages decoded by a plan and whether the read failed.
fn same(path: &Path, m: Option<&Mapping>) -> (usize, bool) {
    let (planned, used) = read_trip_by(path, m, DecodePath::Plans);
    let direct = read_trip(path, m);
    assert_eq!(format!("{planned:?}"), format!("{direct:?}"), "{}: read_trip reads by plans", path.display());
    let by_cells = read_trip_by(path, m, DecodePath::PlansThroughCells).0;
    let tree = read_trip_by(path, m, DecodePath::Tree).0;
    let reference = read_trip_by(path, m, DecodePath::TreeReference).0;
    for (name, other) in [("cells", &by_cells), ("tree", &tree), ("tree reader", &reference)] {
        match (&planned, other) {
            (Ok(a), Ok(b)) => assert_eq!(format!("{a:?}"), format!("{b:?}"), "{} ({name})", path.display()),
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{} ({name})", path.display()),
            _ => panic!("{}: plan {planned:?} vs {name} {other:?}", path.display()),
        }
    }
    (used, planned.is_err())
}

fn fixtures() -> Vec<(&'static str, Mapping)> {
    let file = |p: &str| Mapping::load(Path::new(p)).unwrap();
    vec![
        ("fixtures/foreign/ros2.mcap", file("fixtures/foreign/mapping.toml")),
        ("fixtures/foreign/protobuf.mcap", file("fixtures/foreign/mapping-protobuf.toml")),
        ("fixtures/presets/autoware.mcap", file("preset:autoware")),
        ("fixtures/presets/osi.mcap", file("preset:osi")),
    ]
}

#[test]
fn plans_equal_the_tree_on_the_fixtures() {
    for (path, m) in fixtures() {
        let (used, _) = same(Path::new(path), Some(&m));
        assert!(used > 10, "{path}: only {used} messages by a plan");
        let trip = read_trip(Path::new(path), Some(&m)).unwrap();
        assert!(!trip.ego.t.is_empty() && !trip.targets.t.is_empty(), "{path}");
    }
}

#[test]
fn plans_equal_the_tree_on_ndrisk_cdr() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.mcap");
    let trip = crate::ingest::test_util::sample_trip();
    write_trip(&p, &trip, &McapWriteOptions { encoding: Encoding::Cdr, ..Default::default() }).unwrap();
    assert!(same(&p, None).0 >= 20);
    assert_eq!(read_trip(&p, None).unwrap(), trip);
}

/// The messages of an MCAP file: `(channel id, topic, encoding, schema, log time, data)`.
type Msg = (u16, String, String, Option<(String, String, Vec<u8>)>, u64, Vec<u8>);

fn messages(path: &str) -> Vec<Msg> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let c = &m.channel;
            let s = c.schema.as_ref().map(|s| (s.name.clone(), s.encoding.clone(), s.data.to_vec()));
            (c.id, c.topic.clone(), c.message_encoding.clone(), s, m.log_time, m.data.to_vec())
        })
        .collect()
}

fn write(path: &Path, msgs: &[Msg]) {
    let f = std::fs::File::create(path).unwrap();
    let mut w = mcap::Writer::new(std::io::BufWriter::new(f)).unwrap();
    let mut ids = BTreeMap::new();
    for (cid, topic, enc, schema, lt, data) in msgs {
        if !ids.contains_key(cid) {
            let sid = schema.as_ref().map_or(0, |(n, e, d)| w.add_schema(n, e, d).unwrap());
            ids.insert(*cid, w.add_channel(sid, topic, enc, &BTreeMap::new()).unwrap());
        }
        let header =
            mcap::records::MessageHeader { channel_id: ids[cid], sequence: 0, log_time: *lt, publish_time: *lt };
        w.write_to_known_channel(&header, data).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn plans_equal_the_tree_on_mutated_messages() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.mcap");
    let mut rng = crate::ingest::test_util::xorshift(0x2545_f491_4f6c_dd1d);
    let mut next = |n: usize| (rng() % n.max(1) as u64) as usize;
    for (path, m) in fixtures() {
        let msgs = messages(path);
        let mut failed = 0;
        for _ in 0..48 {
            let mut msgs = msgs.clone();
            let k = next(msgs.len());
            let data = &mut msgs[k].5;
            match next(4) {
                0 | 1 if !data.is_empty() => {
                    let i = next(data.len());
                    data[i] = next(256) as u8;
                }
                2 => data.truncate(next(data.len() + 1)),
                _ => data.push(next(256) as u8),
            }
            write(&p, &msgs);
            failed += usize::from(same(&p, Some(&m)).1);
        }
        // Both outcomes are exercised: mutations the decoders reject and mutations they read.
        assert!(failed > 0 && failed < 48, "{path}: {failed} of 48 mutated files failed");
    }
}

/// Mappings whose columns the values do not fit (a flag from a speed, an id from a distance, unmapped integer
/// class codes, integers and structures into number columns, a path no message has): the direct column
/// writing gives the same columns or the same error (column, row, value) as the row of cells and the tree.
#[test]
fn direct_columns_equal_the_cells_on_ill_fitting_mappings() {
    let base = std::fs::read_to_string("fixtures/foreign/mapping.toml").unwrap();
    let variants = [
        ("[ego.fields]\n", "[ego.fields]\nadas = \"longitudinal_velocity\"\n"),
        ("[ego.fields]\n", "[ego.fields]\nsteer = \"header.stamp.sec\"\nbrake_pressure = \"header\"\n"),
        ("[ego.fields]\n", "[ego.fields]\nsteer = \"no.such.field\"\n"),
        ("[ego.fields]\n", "[ego.fields]\nsteer = \"header.frame_id\"\n"),
        ("[ego.fields]\n", "[ego.fields]\nadas = { field = \"longitudinal_velocity\", above = 1.0 }\n"),
        ("id = \"id\"", "id = \"dx\""),
        ("class = \"classification\"", "class = \"id\""),
        ("\"7\" = \"pedestrian\"\n", ""),
        ("dx = \"dx\"", "dx = \"classification\""),
    ];
    let mut failed = 0;
    for (from, to) in variants {
        assert!(base.contains(from), "{from}");
        let m = Mapping::from_toml_str(&base.replacen(from, to, 1), "m.toml").unwrap();
        let (used, err) = same(Path::new("fixtures/foreign/ros2.mcap"), Some(&m));
        assert!(used > 0, "{to}");
        failed += usize::from(err);
    }
    assert!(failed > 0 && failed < variants.len(), "{failed} of {} failed", variants.len());
}
