//! MCAP files written by the official writers, committed in `fixtures/foreign/`: a ROS 2 bag (CDR,
//! `mcap-ros2-support`, `scripts/make_foreign_mcap.py`) and a protobuf file (`mcap-protobuf-support`,
//! `scripts/make_foreign_protobuf.py`). `validate` and `extract` through their mappings give the same events as
//! the canonical CSV window both were written from (`fixtures/foreign/csv/trip`, rows 40 ≤ t ≤ 72 s of
//! `fixtures/synth/csv/trip_0001`). Stamps are EPOCH + t (the scripts' EPOCH), speeds are float32 (km/h in the
//! bag), so onsets agree to ±0.05 s after subtracting EPOCH and values to float32 precision.

use crate::{exit, ndrisk, repo, s};
use std::collections::BTreeMap;
use std::path::Path;

/// `EPOCH` of scripts/make_foreign_mcap.py.
const EPOCH: f64 = 1_765_800_000.0;

fn read_csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let h = r.headers().unwrap().clone();
    r.records().map(|rec| h.iter().zip(rec.unwrap().iter()).map(|(k, v)| (k.into(), v.into())).collect()).collect()
}

fn f(row: &BTreeMap<String, String>, col: &str) -> f64 {
    row[col].parse().unwrap_or_else(|_| panic!("{col} = {:?}", row[col]))
}

#[test]
fn ros2_bag_validates_and_extracts_like_its_csv() {
    let fx = repo().join("fixtures/foreign");
    same_events_as_csv(&fx.join("ros2.mcap"), &s(&fx.join("mapping.toml")), &fx.join("csv"), Ids::Same);
}

#[test]
fn protobuf_file_validates_and_extracts_like_its_csv() {
    let fx = repo().join("fixtures/foreign");
    same_events_as_csv(&fx.join("protobuf.mcap"), &s(&fx.join("mapping-protobuf.toml")), &fx.join("csv"), Ids::Same);
}

/// `preset:autoware` on fixtures/presets/autoware.mcap (scripts/make_preset_autoware.py): the radar's UUIDs
/// become other integers than the CSV ids, so lead ids must correspond one to one.
#[test]
fn autoware_preset_validates_and_extracts_like_its_csv() {
    let bag = repo().join("fixtures/presets/autoware.mcap");
    same_events_as_csv(&bag, "preset:autoware", &repo().join("fixtures/foreign/csv"), Ids::OneToOne);
}

/// `preset:osi` on fixtures/presets/osi.mcap (scripts/make_preset_osi.py). OSI has no longitudinal acceleration
/// in the vehicle frame, so the preset leaves `accel` to be derived from speed: compared with the CSV window
/// without its accel column (derived the same way).
#[test]
fn osi_preset_validates_and_extracts_like_its_csv() {
    let tmp = tempfile::tempdir().unwrap();
    let src = repo().join("fixtures/foreign/csv/trip");
    let dst = tmp.path().join("csv/trip");
    std::fs::create_dir_all(&dst).unwrap();
    for f in ["targets.csv", "trip.toml"] {
        std::fs::copy(src.join(f), dst.join(f)).unwrap();
    }
    let rows = read_csv(&src.join("ego.csv"));
    let mut w = csv::Writer::from_path(dst.join("ego.csv")).unwrap();
    let cols = ["t", "speed", "brake", "yaw_rate"];
    w.write_record(cols).unwrap();
    for r in &rows {
        w.write_record(cols.iter().map(|c| r[*c].as_str())).unwrap();
    }
    w.flush().unwrap();
    let file = repo().join("fixtures/presets/osi.mcap");
    same_events_as_csv(&file, "preset:osi", &tmp.path().join("csv"), Ids::Same);
}

#[test]
fn unknown_preset_is_an_error_listing_the_presets() {
    let bag = s(&repo().join("fixtures/presets/autoware.mcap"));
    let out = ndrisk(&["validate", &bag, "--mapping", "preset:unknown"]);
    let text = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{text}");
    assert!(text.contains("preset:unknown") && text.contains("no such preset"), "{text}");
    assert!(text.contains("preset:autoware") && text.contains("preset:osi"), "{text}");
}

/// How target ids of the MCAP relate to the CSV's.
#[derive(Clone, Copy, PartialEq)]
enum Ids {
    /// The same integers.
    Same,
    /// Other integers (hashed UUIDs), one per CSV id.
    OneToOne,
}

fn same_events_as_csv(file: &Path, mapping: &str, csv_root: &Path, ids: Ids) {
    let bag = s(file);
    let v = ndrisk(&["validate", &bag, "--mapping", mapping]);
    assert_eq!(v.status.code(), Some(0), "{}", String::from_utf8_lossy(&v.stdout));
    let tmp = tempfile::tempdir().unwrap();
    let (m, c) = (tmp.path().join("mcap"), tmp.path().join("csv"));
    exit(&ndrisk(&["extract", &bag, "--mapping", mapping, "--out", &s(&m)]), 0, "extract mcap");
    exit(&ndrisk(&["extract", &s(csv_root), "--out", &s(&c)]), 0, "extract csv");
    let (em, ec) = (read_csv(&m.join("events.csv")), read_csv(&c.join("events.csv")));
    assert!(!ec.is_empty());
    assert_eq!(em.len(), ec.len());
    let mut lead_ids: BTreeMap<String, String> = BTreeMap::new();
    for (a, b) in em.iter().zip(&ec) {
        for k in ["event_id", "kind", "label"] {
            assert_eq!(a[k], b[k], "{k}");
        }
        match ids {
            Ids::Same => assert_eq!(a["lead_id"], b["lead_id"]),
            Ids::OneToOne => {
                let seen = lead_ids.entry(b["lead_id"].clone()).or_insert_with(|| a["lead_id"].clone());
                assert_eq!(*seen, a["lead_id"], "CSV lead {} maps to two ids", b["lead_id"]);
            }
        }
        for k in ["t_start", "t_end", "onset_t"] {
            assert!((f(a, k) - EPOCH - f(b, k)).abs() <= 0.05, "{k}: {} vs {}", a[k], b[k]);
        }
        assert!((f(a, "peak_decel") - f(b, "peak_decel")).abs() <= 1e-5 * f(b, "peak_decel").abs().max(1.0));
    }
    let distinct: std::collections::BTreeSet<&String> = lead_ids.values().collect();
    assert_eq!(distinct.len(), lead_ids.len(), "two CSV leads share one id");
    let (om, oc) = (read_csv(&m.join("onsets.csv")), read_csv(&c.join("onsets.csv")));
    assert_eq!(om.len(), oc.len());
    assert!(!oc.is_empty());
    for (a, b) in om.iter().zip(&oc) {
        assert!((f(a, "onset_t") - EPOCH - f(b, "onset_t")).abs() <= 0.05);
        for k in ["v_host", "v_target", "gap", "ittc", "tm", "thw"] {
            let (x, y) = (f(a, k), f(b, k));
            assert!((x - y).abs() <= 1e-5 * y.abs().max(1.0), "{k}: {x} vs {y}");
        }
    }
}

/// A folder with the bag and a copy whose ego topic has an unknown encoding: the copy is an error naming file,
/// topic and encoding, the bag is still processed.
#[test]
fn undecodable_channel_is_reported_and_other_trips_are_read() {
    let fx = repo().join("fixtures/foreign");
    let tmp = tempfile::tempdir().unwrap();
    let logs = tmp.path().join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    std::fs::copy(fx.join("ros2.mcap"), logs.join("a.mcap")).unwrap();
    {
        let file = std::fs::File::create(logs.join("b.mcap")).unwrap();
        let mut w = mcap::Writer::new(std::io::BufWriter::new(file)).unwrap();
        let sid = w.add_schema("x.Velocity", "jsonschema", b"{}").unwrap();
        let id = w.add_channel(sid, "/vehicle/status/velocity", "cbor", &BTreeMap::new()).unwrap();
        let h = mcap::records::MessageHeader { channel_id: id, sequence: 0, log_time: 0, publish_time: 0 };
        w.write_to_known_channel(&h, b"\x08\x01").unwrap();
        w.finish().unwrap();
    }
    let mapping = s(&fx.join("mapping.toml"));
    let out = ndrisk(&["validate", &s(&logs), "--mapping", &mapping]);
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{text}");
    assert!(text.contains("b.mcap: ego: topic /vehicle/status/velocity (cbor/jsonschema)"), "{text}");
    assert!(text.contains("a.mcap: ok"), "{text}");
}

/// Writes one channel on `topic` (schema `(name, encoding, data)` or none) with one message.
fn one_message_file(path: &Path, topic: &str, encoding: &str, schema: Option<(&str, &str, &[u8])>, msg: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut w = mcap::Writer::new(std::io::BufWriter::new(file)).unwrap();
    let sid = schema.map_or(0, |(n, e, d)| w.add_schema(n, e, d).unwrap());
    let id = w.add_channel(sid, topic, encoding, &BTreeMap::new()).unwrap();
    let h = mcap::records::MessageHeader { channel_id: id, sequence: 1, log_time: 1, publish_time: 1 };
    w.write_to_known_channel(&h, msg).unwrap();
    w.finish().unwrap();
}

/// The schema record of `topic` in a fixture.
fn fixture_schema(file: &Path, topic: &str) -> (String, String, Vec<u8>) {
    let bytes = std::fs::read(file).unwrap();
    let m = mcap::MessageStream::new(&bytes).unwrap().map(Result::unwrap).find(|m| m.channel.topic == topic).unwrap();
    let s = m.channel.schema.as_ref().unwrap();
    (s.name.clone(), s.encoding.clone(), s.data.to_vec())
}

/// A folder with a good bag and one file per failure — missing schema, schema text that does not parse, a CDR
/// message shorter than its type, a protobuf message not matching its descriptor: each reported with file,
/// topic and (for messages) row; the good trip is still read; exit 3, no panic.
#[test]
fn each_undecodable_file_is_reported_and_the_good_trip_is_read() {
    let fx = repo().join("fixtures/foreign");
    let tmp = tempfile::tempdir().unwrap();
    let (cdr, pb) = (tmp.path().join("cdr"), tmp.path().join("pb"));
    std::fs::create_dir_all(&cdr).unwrap();
    std::fs::create_dir_all(&pb).unwrap();
    std::fs::copy(fx.join("ros2.mcap"), cdr.join("a.mcap")).unwrap();
    let topic = "/vehicle/status/velocity";
    one_message_file(&cdr.join("b.mcap"), topic, "cdr", None, &[0, 1, 0, 0]);
    let bad_text = ("x/msg/V", "ros2msg", &b"floot64 x y z\n"[..]);
    one_message_file(&cdr.join("c.mcap"), topic, "cdr", Some(bad_text), &[0, 1, 0, 0]);
    let (name, enc, data) = fixture_schema(&fx.join("ros2.mcap"), topic);
    one_message_file(&cdr.join("d.mcap"), topic, "cdr", Some((&name, &enc, &data)), &[0, 1, 0, 0, 7, 0]);
    let out = ndrisk(&["validate", &s(&cdr), "--mapping", &s(&fx.join("mapping.toml"))]);
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{text}");
    assert!(text.contains("a.mcap: ok"), "{text}");
    assert!(text.contains(&format!("b.mcap: ego: topic {topic} (cdr/no schema)")), "{text}");
    assert!(
        text.contains(&format!("c.mcap: ego: topic {topic} (cdr/ros2msg)")) && text.contains("does not parse"),
        "{text}"
    );
    assert!(text.contains(&format!("d.mcap: ego row 1: topic {topic} (cdr/ros2msg): message too short")), "{text}");
    std::fs::copy(fx.join("protobuf.mcap"), pb.join("a.mcap")).unwrap();
    let (name, enc, data) = fixture_schema(&fx.join("protobuf.mcap"), "/vehicle/state");
    one_message_file(&pb.join("e.mcap"), "/vehicle/state", "protobuf", Some((&name, &enc, &data)), &[0x0a, 0xff]);
    let out = ndrisk(&["validate", &s(&pb), "--mapping", &s(&fx.join("mapping-protobuf.toml"))]);
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{text}");
    assert!(text.contains("a.mcap: ok"), "{text}");
    let want = "e.mcap: ego row 1: topic /vehicle/state (protobuf/protobuf): message does not match its descriptor";
    assert!(text.contains(want), "{text}");
}
