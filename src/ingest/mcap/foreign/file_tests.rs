//! MCAP files written with the `mcap` crate: decoder choice by encoding, strict JSON, CDR through the mapping,
//! fields from other topics.

#![allow(clippy::unwrap_used)]

use crate::ingest::mapping::Mapping;
use crate::ingest::mcap::read_trip;
use crate::ingest::{IngestError, TargetClass};
use std::collections::BTreeMap;
use std::path::Path;

/// One channel to write: topic, message encoding, schema (name, encoding, text; `None` = schema id 0) and
/// messages `(log_time ns, bytes)`.
struct Chan<'a> {
    topic: &'a str,
    encoding: &'a str,
    schema: Option<(&'a str, &'a str, &'a str)>,
    messages: Vec<(u64, Vec<u8>)>,
}

fn write(path: &Path, chans: &[Chan<'_>]) {
    let f = std::fs::File::create(path).unwrap();
    let mut w = mcap::Writer::new(std::io::BufWriter::new(f)).unwrap();
    for c in chans {
        let sid = c.schema.map_or(0, |(n, e, d)| w.add_schema(n, e, d.as_bytes()).unwrap());
        let id = w.add_channel(sid, c.topic, c.encoding, &BTreeMap::new()).unwrap();
        for (i, (lt, data)) in c.messages.iter().enumerate() {
            let header =
                mcap::records::MessageHeader { channel_id: id, sequence: i as u32, log_time: *lt, publish_time: *lt };
            w.write_to_known_channel(&header, data).unwrap();
        }
    }
    w.finish().unwrap();
}

fn json_ego(msgs: &[&str]) -> Chan<'static> {
    let messages = msgs.iter().enumerate().map(|(i, m)| (i as u64 * 100_000_000, m.as_bytes().to_vec())).collect();
    Chan { topic: "/ego", encoding: "json", schema: Some(("ndrisk.Ego", "jsonschema", "{}")), messages }
}

#[test]
fn unsupported_or_schemaless_channels_are_errors_naming_file_topic_encoding() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.mcap");
    for (enc, schema, needle) in [
        ("cbor", Some(("ndrisk.Ego", "jsonschema", "{}")), "topic /ego (cbor/jsonschema)"),
        ("protobuf", Some(("a.B", "protobuf", "")), "topic /ego (protobuf/protobuf)"),
        ("json", None, "topic /ego (json/no schema)"),
        ("cdr", Some(("p/msg/A", "ros2msg", "Foo bar\n")), "does not parse"),
    ] {
        let mut c = json_ego(&[r#"{"t":0,"speed":1}"#]);
        c.encoding = enc;
        c.schema = schema;
        write(&p, &[c]);
        let e = read_trip(&p, None).unwrap_err();
        assert!(matches!(e, IngestError::Decode { .. }), "{e}");
        let s = e.to_string();
        assert!(s.starts_with(&format!("{}: ego: ", p.display())) && s.contains(needle), "{s}");
    }
    // A topic the mapping does not read may have any encoding.
    let other = Chan { topic: "/cam", encoding: "cbor", schema: None, messages: vec![(0, vec![1, 2])] };
    write(&p, &[json_ego(&[r#"{"t":0,"speed":1}"#]), other]);
    assert_eq!(read_trip(&p, None).unwrap().ego.speed, vec![1.0]);
}

#[test]
fn invalid_json_numbers_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.mcap");
    write(&p, &[json_ego(&[r#"{"t":0,"speed":1}"#, r#"{"t":0.1,"speed":01}"#])]);
    let e = read_trip(&p, None).unwrap_err().to_string();
    assert!(e.contains("ego row 2") && e.contains("not a valid JSON"), "{e}");
}

#[test]
fn protobuf_messages_not_matching_their_descriptor_are_errors_naming_the_row() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("pb.mcap");
    let set = crate::ingest::mcap::decode::protobuf::tests::set();
    let good = |speed: f64| {
        let mut m = vec![0x09];
        m.extend_from_slice(&speed.to_le_bytes());
        m
    };
    let write_pb = |messages: Vec<(u64, Vec<u8>)>| {
        let f = std::fs::File::create(&p).unwrap();
        let mut w = mcap::Writer::new(std::io::BufWriter::new(f)).unwrap();
        let sid = w.add_schema("t.Frame", "protobuf", &set).unwrap();
        let id = w.add_channel(sid, "/state", "protobuf", &BTreeMap::new()).unwrap();
        for (i, (lt, data)) in messages.iter().enumerate() {
            let header =
                mcap::records::MessageHeader { channel_id: id, sequence: i as u32, log_time: *lt, publish_time: *lt };
            w.write_to_known_channel(&header, data).unwrap();
        }
        w.finish().unwrap();
    };
    let m = Mapping::from_toml_str("[ego]\ntopic = \"/state\"\n", "m.toml").unwrap();
    write_pb(vec![(0, good(1.0)), (100_000_000, good(2.0))]);
    assert_eq!(read_trip(&p, Some(&m)).unwrap().ego.speed, vec![1.0, 2.0]);
    write_pb(vec![(0, good(1.0)), (100_000_000, vec![0x12, 9, 1])]);
    let e = read_trip(&p, Some(&m)).unwrap_err().to_string();
    assert!(e.contains("pb.mcap: ego row 2: topic /state (protobuf/protobuf): message does not match"), "{e}");
}

/// CDR little-endian bytes of `{header: {stamp: {sec, nanosec}, frame_id: ""}, v: f64, brake: bool}`.
fn cdr_status(sec: i32, nanosec: u32, v: f64, brake: bool) -> Vec<u8> {
    let mut b = vec![0, 1, 0, 0];
    b.extend_from_slice(&sec.to_le_bytes());
    b.extend_from_slice(&nanosec.to_le_bytes());
    b.extend_from_slice(&1u32.to_le_bytes());
    b.push(0); // frame_id "" (length 1: the NUL)
    b.extend_from_slice(&[0; 3]); // offset 13 → 16 for the f64
    b.extend_from_slice(&v.to_le_bytes());
    b.push(u8::from(brake));
    b
}

const STATUS: &str = "std_msgs/Header header\nfloat64 v\nbool brake\n\
    ================================================================================\n\
    MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";

const OBJECTS: &str =
    "Obj[] objects\nint32 n\n====\nMSG: p/Obj\nuint16 id\nuint8 kind\nfloat32 dx\nfloat32 dy\nfloat32 vx\n";

fn cdr_objects(objs: &[(u16, u8, f32)]) -> Vec<u8> {
    let mut b = vec![0, 1, 0, 0];
    b.extend_from_slice(&(objs.len() as u32).to_le_bytes());
    for &(id, kind, dx) in objs {
        while (b.len() - 4) % 2 != 0 {
            b.push(0);
        }
        b.extend_from_slice(&id.to_le_bytes());
        b.push(kind);
        b.push(0); // align 4
        for x in [dx, 0.5, -1.0] {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    while (b.len() - 4) % 4 != 0 {
        b.push(0);
    }
    b.extend_from_slice(&(objs.len() as i32).to_le_bytes());
    b
}

#[test]
fn cdr_channels_with_stamps_other_topics_and_object_arrays() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ros.mcap");
    let status = (0..5).map(|i| (i * 7, cdr_status(100, i as u32 * 100_000_000, 36.0 + i as f64, i >= 3))).collect();
    let imu = (0..10)
        .map(|i| {
            let mut b = vec![0, 1, 0, 0];
            b.extend_from_slice(&(i as f64 * 0.05 + 100.0).to_le_bytes());
            b.extend_from_slice(&(-(i as f64)).to_le_bytes());
            (0, b)
        })
        .collect();
    let objects =
        vec![(100_000_000_000, cdr_objects(&[(4, 1, 20.0), (5, 2, 30.0)])), (100_200_000_000, cdr_objects(&[]))];
    write(
        &p,
        &[
            Chan {
                topic: "/status",
                encoding: "cdr",
                schema: Some(("v/msg/Status", "ros2msg", STATUS)),
                messages: status,
            },
            Chan {
                topic: "/imu",
                encoding: "cdr",
                schema: Some(("v/msg/Imu", "ros2msg", "float64 t\nfloat64 ax\n")),
                messages: imu,
            },
            Chan {
                topic: "/objects",
                encoding: "cdr",
                schema: Some(("p/msg/Objs", "ros2msg", OBJECTS)),
                messages: objects,
            },
        ],
    );
    let m = Mapping::from_toml_str(
        r#"
[ego]
topic = "/status"
time = "header.stamp"
[ego.fields]
speed = "v"
brake = "brake"
accel = { topic = "/imu", field = "ax", time = "t" }
[ego.units]
speed = "km/h"
[targets]
topic = "/objects"
array = "objects"
[targets.fields]
id = "id"
class = "kind"
dx = "dx"
dy = "dy"
vx_rel = "vx"
[classes]
"1" = "car"
"2" = "truck"
"#,
        "m.toml",
    )
    .unwrap();
    let trip = read_trip(&p, Some(&m)).unwrap();
    assert_eq!(trip.ego.t, vec![100.0, 100.1, 100.2, 100.3, 100.4]);
    assert!((trip.ego.speed[1] - 37.0 / 3.6).abs() < 1e-12);
    assert_eq!(trip.ego.brake, Some(vec![false, false, false, true, true]));
    // IMU at 100.00, 100.05, ...: ego time 100.1 is exactly IMU sample 2 (ax = -2).
    let accel = trip.ego.accel.unwrap();
    assert_eq!(&accel[..3], &[0.0, -2.0, -4.0]);
    assert_eq!(trip.targets.id, vec![4, 5]);
    assert_eq!(trip.targets.class, vec![TargetClass::Car, TargetClass::Truck]);
    assert_eq!(trip.targets.t, vec![100.0, 100.0]);
    assert_eq!((trip.targets.dx[1], trip.targets.dy[0], trip.targets.vx_rel[0]), (30.0, 0.5, -1.0));
    // A message shorter than its type: an error naming file, channel, topic, encoding and row.
    let mut short = cdr_status(1, 0, 1.0, false);
    short.truncate(20);
    write(
        &p,
        &[Chan {
            topic: "/status",
            encoding: "cdr",
            schema: Some(("v/msg/Status", "ros2msg", STATUS)),
            messages: vec![(0, cdr_status(1, 0, 1.0, false)), (1, short)],
        }],
    );
    let e = read_trip(&p, Some(&m)).unwrap_err().to_string();
    assert!(e.contains("ros.mcap: ego row 2: topic /status (cdr/ros2msg): message too short"), "{e}");
}

/// A random JSON value of a few shapes: numbers, bools, null, strings, byte arrays, long arrays, stamps, objects.
fn random_value(next: &mut impl FnMut() -> u64, depth: u32) -> String {
    match next() % if depth == 0 { 7 } else { 9 } {
        0 => format!("{}", (next() % 2000) as f64 / 8.0 - 100.0),
        1 => format!("{}", next() % 300),
        2 => ["true", "false", "null"][(next() % 3) as usize].to_string(),
        3 => format!("\"{}\"", ["car", "7", "x", "", "truck"][(next() % 5) as usize]),
        4 => format!("[{}]", (0..next() % 5).map(|_| (next() % 300).to_string()).collect::<Vec<_>>().join(",")),
        5 => format!("{{\"sec\":{},\"nanosec\":{}}}", next() % 5, next() % 1_000_000_000),
        6 => {
            if next() % 4 == 0 {
                format!("[{}]", vec!["1"; 65_540].join(","))
            } else {
                "-0.5".into()
            }
        }
        _ => format!("{{\"x\":{},\"y\":{}}}", random_value(next, depth - 1), random_value(next, depth - 1)),
    }
}

/// A whole number below `max`, or one time in `one_in` any shape.
fn some(next: &mut impl FnMut() -> u64, one_in: u64, max: u64, depth: u32) -> String {
    if next() % one_in == 0 { random_value(next, depth) } else { format!("{}", next() % max) }
}

/// The product reads a tree-decoded message (here nested JSON, which has no plan) into slots and through the
/// slot reader; that equals the tree reader of `foreign/tree_reader.rs`, trip for trip or error for error, on random
/// messages under a mapping with stamps, sums, norms, offsets, thresholds, ids, numeric path parts and an
/// object array.
#[test]
fn the_slot_reader_equals_the_tree_reader_on_random_nested_json() {
    use crate::ingest::mcap::{DecodePath, read_trip_by};
    let mapping = Mapping::from_toml_str(
        r#"
[ego]
topic = "/ego"
time = "h.stamp"
[ego.fields]
speed = "v.x"
accel = { sum = { "a.x" = 1.0, "a.y" = -2.0 } }
yaw_rate = { norm = ["v.x", "v.y"] }
steer = { field = "arr.1", offset = 0.5 }
brake = { field = "v.y", above = 1.0 }
adas = "long"
[targets]
topic = "/obj"
array = "objs"
[targets.fields]
id = "uuid"
class = "c"
dx = "p.x"
dy = "p.y"
vx_rel = "arr.0"
[classes]
"1" = "car"
"#,
        "m.toml",
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.mcap");
    let mut next = crate::ingest::test_util::xorshift(0x5107_2026);
    let (mut ok, mut failed) = (0, 0);
    for _ in 0..200 {
        let mut ego = Vec::new();
        let mut obj = Vec::new();
        for i in 0..4u64 {
            // Mostly numbers (a file fails at its first unreadable cell), sometimes any shape.
            let n = &mut next;
            let stamp =
                if i == 3 && n() % 5 == 0 { random_value(n, 2) } else { format!("{{\"sec\":{i},\"nanosec\":5}}") };
            let (vx, vy, ax, ay, arr) =
                (some(n, 80, 400, 2), some(n, 80, 2, 2), some(n, 80, 9, 2), some(n, 80, 9, 2), random_value(n, 1));
            let m = format!(
                r#"{{"h":{{"stamp":{stamp}}},"v":{{"x":{vx},"y":{vy}}},"a":{{"x":{ax},"y":{ay}}},"arr":{arr}}}"#
            );
            ego.push((i * 100_000_000, m.into_bytes()));
            let mut objs = Vec::new();
            for _ in 0..n() % 4 {
                let uuid = match n() % 40 {
                    0 => random_value(n, 1),
                    // A byte array longer than the tree decoders keep: the tree reader hashes it whole.
                    20 => format!("[{}]", vec!["7"; 65_540].join(",")),
                    1..20 => format!("[{},{},{}]", n() % 256, n() % 256, n() % 256),
                    _ => format!("{}", n() % 1000),
                };
                let c = ["\"car\"", "\"truck\"", "1", "\"1\""][(n() % 4) as usize];
                let (x, y, arr) = (some(n, 60, 50, 1), some(n, 60, 5, 1), random_value(n, 1));
                objs.push(format!(r#"{{"uuid":{uuid},"c":{c},"p":{{"x":{x},"y":{y}}},"arr":{arr}}}"#));
            }
            let objs = if n() % 6 == 0 { random_value(n, 1) } else { format!("[{}]", objs.join(",")) };
            obj.push((i * 100_000_000, format!(r#"{{"objs":{objs}}}"#).into_bytes()));
        }
        let schema = Some(("s", "jsonschema", "{}"));
        let chans = [
            Chan { topic: "/ego", encoding: "json", schema, messages: ego },
            Chan { topic: "/obj", encoding: "json", schema, messages: obj },
        ];
        write(&p, &chans);
        let (slots, _) = read_trip_by(&p, Some(&mapping), DecodePath::Plans);
        let (tree, _) = read_trip_by(&p, Some(&mapping), DecodePath::TreeReference);
        match (&slots, &tree) {
            (Ok(a), Ok(b)) => assert_eq!(format!("{a:?}"), format!("{b:?}")),
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
            _ => panic!("slots {slots:?} vs tree {tree:?}"),
        }
        if slots.is_ok() { ok += 1 } else { failed += 1 }
    }
    // Both outcomes occur, so both paths were compared.
    assert!(ok > 5 && failed > 5, "{ok} read, {failed} failed");
}
