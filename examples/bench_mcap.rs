//! MCAP ingest throughput by encoding (issue 11 "Speed"): writes the same generated drives as ndrisk's own MCAP
//! layout with JSON messages (`json`) and with CDR messages (`ndrisk-cdr`, `Encoding::Cdr`), as an Autoware ROS 2 bag (CDR, the types of `preset:autoware`) and as an ASAM OSI
//! trace (protobuf, the types of `preset:osi`), then reads every file back with `ndrisk::ingest::read_trip` through
//! the matching mapping, one file at a time on **one thread** (`--jobs N`: N threads, files dealt round-robin), and prints wall and CPU time, MB/s (bytes on
//! disk) and samples/s (rows of all channels) per CPU-second (the per-core figure, also on a shared machine),
//! and peak resident memory (VmHWM, reset before each read phase).
//!
//! ```text
//! cargo run --release --example bench_mcap -- [--trips 4] [--minutes 30] [--resolution R] [--dir DIR] [--reuse] [--only SET] [--jobs N] [--rounds R] [--probe]
//! cargo run --release --example bench_mcap -- --dir DIR --probe-only [--jobs N]
//! ```
//!
//! `--probe` runs a host-speed probe on each reading thread before each file: a fixed libzstd workload in
//! which no ndrisk code takes part (the first 16 MiB of message text of the JSON set, decompressed twice,
//! ≈ 30 ms); its MB of output per CPU-second, in its own column, tells a round the host ran slowly from a slow
//! read (this guest's speed changes by up to 2× within minutes). It is not counted in the CPU column,
//! but it is in the wall time. `--probe-only` runs only the probe (10 times per thread) and prints its figure.
//!
//! The foreign files reuse the schema and channel records of `fixtures/presets/{autoware,osi}.mcap` (written
//! by the official writers), so they are what those writers produce; only the messages are encoded here (CDR by
//! hand, protobuf with `prost-reflect`). Each drive: ego 50 Hz, 8 targets at 15 Hz, noisy full-precision values,
//! epoch stamps; with `--resolution R` (a power of ten) every signal is rounded to R and the times to 1 ms, as a
//! recorder at that resolution writes them (short decimals in JSON). With `--dir DIR` the files stay in `DIR/{json,ndrisk-cdr,cdr,protobuf}` (else a temporary folder) for `ndrisk validate`
//! (scripts/bench_mcap.sh runs it at `--jobs 1` and `2` under `/usr/bin/time -v`). Files are read right after
//! being written (page cache warm): parsing figures, not disk figures.

#![allow(clippy::print_stdout)]

use ndrisk::ingest::mcap::{Encoding, McapWriteOptions};
use ndrisk::ingest::{EgoChannel, Mapping, TargetChannel, TargetClass, Trip, TripMeta, TripSource};
use prost_reflect::prost::Message as _;
use prost_reflect::{DescriptorPool, DynamicMessage, MessageDescriptor, Value as Pv};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The allocator of the `ndrisk` binary (src/main.rs), so that the figures are those of `ndrisk validate`.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

const EPOCH: f64 = 1_765_800_000.0;

/// xorshift64* — a tiny deterministic generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn noise(&mut self, s: f64) -> f64 {
        (self.next() - 0.5) * 2.0 * s
    }
}

/// `x` at resolution `res` (a power of ten such as 0.01): the double nearest the short decimal, as a log
/// recorded at that resolution holds it; `res = 0`: unchanged.
fn at_resolution(x: f64, res: f64) -> f64 {
    let scale = (1.0 / res).round();
    if res > 0.0 { (x * scale).round() / scale } else { x }
}

/// Every signal of `trip` at resolution `res` (time at 1 ms).
fn quantize(trip: &mut Trip, res: f64) {
    let q = |v: &mut Vec<f64>, r: f64| v.iter_mut().for_each(|x| *x = at_resolution(*x, r));
    let e = &mut trip.ego;
    q(&mut e.t, 1e-3);
    q(&mut e.speed, res);
    for v in [&mut e.accel, &mut e.yaw_rate, &mut e.steer].into_iter().flatten() {
        q(v, res);
    }
    let g = &mut trip.targets;
    q(&mut g.t, 1e-3);
    for v in [&mut g.dx, &mut g.dy, &mut g.vx_rel] {
        q(v, res);
    }
    for v in [&mut g.ax_rel, &mut g.width, &mut g.length].into_iter().flatten() {
        q(v, res);
    }
}

fn make_trip(k: usize, minutes: f64) -> Trip {
    let mut r = Rng(0x9e37_79b9_7f4a_7c15 ^ (k as u64 + 1));
    let dur = minutes * 60.0;
    let n = (dur * 50.0) as usize;
    let t: Vec<f64> = (0..n).map(|i| EPOCH + i as f64 * 0.02).collect();
    let (mut v, mut speed, mut accel) = (20.0, Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        let a = r.noise(1.5);
        v = (v + a * 0.02).clamp(0.0, 40.0);
        speed.push(v + r.noise(0.05));
        accel.push(a);
    }
    let nf = (dur * 15.0) as usize;
    let (mut tt, mut id) = (Vec::new(), Vec::new());
    for f in 0..nf {
        for j in 0..8 {
            tt.push(EPOCH + f as f64 / 15.0 + 0.013);
            id.push((j + 10 * (f / 900)) as i64);
        }
    }
    let m = tt.len();
    let col = |r: &mut Rng, base: f64, s: f64| -> Vec<f64> { (0..m).map(|_| base + r.noise(s)).collect() };
    let targets = TargetChannel {
        dx: col(&mut r, 40.0, 35.0),
        dy: col(&mut r, 0.0, 5.0),
        vx_rel: col(&mut r, 0.0, 5.0),
        ax_rel: Some(col(&mut r, 0.0, 2.0)),
        width: Some(col(&mut r, 1.9, 0.3)),
        length: Some(col(&mut r, 4.6, 1.0)),
        class: (0..m).map(|i| if i % 5 == 0 { TargetClass::Truck } else { TargetClass::Car }).collect(),
        t: tt,
        id,
    };
    Trip {
        meta: TripMeta {
            id: format!("bench_{k:03}"),
            vehicle: "bench".into(),
            source: "bench_mcap".into(),
            ..Default::default()
        },
        ego: EgoChannel {
            brake: Some(accel.iter().map(|a| *a < -1.0).collect()),
            yaw_rate: Some((0..n).map(|_| r.noise(0.1)).collect()),
            steer: Some((0..n).map(|_| r.noise(0.05)).collect()),
            t,
            speed,
            accel: Some(accel),
            ..Default::default()
        },
        targets,
        lanes: None,
    }
}

/// Channel records (topic → channel with its schema) of a fixture written by an official writer.
fn fixture_channels(path: &Path) -> Res<BTreeMap<String, Arc<mcap::Channel<'static>>>> {
    let bytes = std::fs::read(path)?;
    let mut out = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        out.entry(m.channel.topic.clone()).or_insert_with(|| Arc::new(owned(&m.channel)));
    }
    Ok(out)
}

fn owned(c: &mcap::Channel<'_>) -> mcap::Channel<'static> {
    mcap::Channel {
        id: c.id,
        topic: c.topic.clone(),
        message_encoding: c.message_encoding.clone(),
        metadata: c.metadata.clone(),
        schema: c.schema.as_ref().map(|s| {
            Arc::new(mcap::Schema {
                id: s.id,
                name: s.name.clone(),
                encoding: s.encoding.clone(),
                data: std::borrow::Cow::Owned(s.data.to_vec()),
            })
        }),
    }
}

/// Writes `(log_time, topic, payload)` messages, sorted by time, with the fixture's channels (zstd chunks).
fn write_messages(
    path: &Path,
    chans: &BTreeMap<String, Arc<mcap::Channel<'static>>>,
    mut msgs: Vec<(u64, &'static str, Vec<u8>)>,
) -> Res<()> {
    msgs.sort_by_key(|m| m.0);
    let f = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut w = mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd)).create(f)?;
    let mut ids = BTreeMap::new();
    for (topic, c) in chans {
        let s = c.schema.as_ref().ok_or("fixture channel without schema")?;
        let sid = w.add_schema(&s.name, &s.encoding, &s.data)?;
        ids.insert(topic.clone(), w.add_channel(sid, topic, &c.message_encoding, &c.metadata)?);
    }
    for (seq, (lt, topic, data)) in msgs.into_iter().enumerate() {
        let channel_id = *ids.get(topic).ok_or("unknown topic")?;
        let h = mcap::records::MessageHeader { channel_id, sequence: seq as u32, log_time: lt, publish_time: lt };
        w.write_to_known_channel(&h, &data)?;
    }
    w.finish()?;
    Ok(())
}

fn ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

/// Little-endian CDR with the 4-byte encapsulation header; alignment counts from after the header.
struct Cdr(Vec<u8>);

impl Cdr {
    fn new() -> Self {
        Self(vec![0, 1, 0, 0])
    }
    fn align(&mut self, n: usize) {
        while (self.0.len() - 4) % n != 0 {
            self.0.push(0);
        }
    }
    fn u32(&mut self, x: u32) {
        self.align(4);
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn f32(&mut self, x: f64) {
        self.align(4);
        self.0.extend_from_slice(&(x as f32).to_le_bytes());
    }
    fn f64(&mut self, x: f64) {
        self.align(8);
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.0.extend_from_slice(s.as_bytes());
        self.0.push(0);
    }
    fn stamp(&mut self, t: f64) {
        let n = ns(t);
        self.u32((n / 1_000_000_000) as u32);
        self.u32((n % 1_000_000_000) as u32);
    }
    fn header(&mut self, t: f64, frame: &str) {
        self.stamp(t);
        self.string(frame);
    }
}

fn autoware_messages(trip: &Trip) -> Vec<(u64, &'static str, Vec<u8>)> {
    let e = &trip.ego;
    let mut out = Vec::new();
    for i in 0..e.t.len() {
        let t = e.t[i];
        let lt = ns(t) + 2_000_000;
        let mut c = Cdr::new();
        c.header(t, "base_link");
        c.f32(e.speed[i]);
        c.f32(0.0);
        c.f32(e.yaw_rate.as_ref().map_or(0.0, |v| v[i]));
        out.push((lt, "/vehicle/status/velocity_status", c.0));
        let mut c = Cdr::new();
        c.header(t, "imu_link");
        for x in [0.0, 0.0, 0.0, 1.0] {
            c.f64(x);
        }
        (0..9).for_each(|_| c.f64(0.0));
        (0..3).for_each(|_| c.f64(0.0));
        (0..9).for_each(|_| c.f64(0.0));
        for x in [e.accel.as_ref().map_or(0.0, |v| v[i]), 0.0, 9.81] {
            c.f64(x);
        }
        (0..9).for_each(|_| c.f64(0.0));
        out.push((lt, "/sensing/imu/imu_data", c.0));
        let mut c = Cdr::new();
        c.stamp(t);
        c.f32(e.steer.as_ref().map_or(0.0, |v| v[i]));
        out.push((lt, "/vehicle/status/steering_status", c.0));
        let mut c = Cdr::new();
        c.header(t, "base_link");
        let brake = e.brake.as_ref().is_some_and(|v| v[i]);
        for x in [0.0, if brake { 0.3 } else { 0.0 }, 0.0] {
            c.f64(x);
        }
        out.push((lt, "/vehicle/status/actuation_status", c.0));
    }
    for (a, b) in frames(&trip.targets.t) {
        let g = &trip.targets;
        let mut c = Cdr::new();
        c.header(g.t[a], "front_center/radar_link");
        c.u32((b - a) as u32);
        for r in a..b {
            c.0.extend_from_slice(&(g.id[r] as u128).to_be_bytes());
            let len = g.length.as_ref().map_or(4.5, |v| v[r]);
            for x in [g.dx[r] + len / 2.0, g.dy[r], 0.0, g.vx_rel[r], 0.0, 0.0] {
                c.f64(x);
            }
            for x in [g.ax_rel.as_ref().map_or(0.0, |v| v[r]), 0.0, 0.0, len] {
                c.f64(x);
            }
            for x in [g.width.as_ref().map_or(1.8, |v| v[r]), 1.5] {
                c.f64(x);
            }
            let code: u16 = if g.class[r] == TargetClass::Truck { 32002 } else { 32001 };
            c.align(2);
            c.0.extend_from_slice(&code.to_le_bytes());
            (0..24).for_each(|_| c.f32(0.0));
        }
        out.push((ns(g.t[a]) + 2_000_000, "/sensing/radar/front_center/objects_raw", c.0));
    }
    out
}

/// `(start, end)` of each target frame (consecutive rows with the same time).
fn frames(t: &[f64]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for i in 0..t.len() {
        match out.last_mut() {
            Some((a, b)) if t[*a].to_bits() == t[i].to_bits() => *b = i + 1,
            _ => out.push((i, i + 1)),
        }
    }
    out
}

/// Sets a dotted path of a protobuf message (creating the messages on the way).
fn set(m: &mut DynamicMessage, path: &str, v: Pv) {
    match path.split_once('.') {
        None => m.set_field_by_name(path, v),
        Some((head, rest)) => {
            if let Some(Pv::Message(inner)) = m.get_field_by_name_mut(head) {
                set(inner, rest, v);
            }
        }
    }
}

fn stamp(m: &mut DynamicMessage, t: f64) {
    let n = ns(t);
    set(m, "timestamp.seconds", Pv::I64((n / 1_000_000_000) as i64));
    set(m, "timestamp.nanos", Pv::U32((n % 1_000_000_000) as u32));
}

fn osi_messages(
    trip: &Trip,
    host: &MessageDescriptor,
    sensor: &MessageDescriptor,
) -> Res<Vec<(u64, &'static str, Vec<u8>)>> {
    let e = &trip.ego;
    let mut out = Vec::new();
    for i in 0..e.t.len() {
        let mut m = DynamicMessage::new(host.clone());
        stamp(&mut m, e.t[i]);
        set(&mut m, "vehicle_motion.velocity.x", Pv::F64(e.speed[i] * 0.3f64.cos()));
        set(&mut m, "vehicle_motion.velocity.y", Pv::F64(e.speed[i] * 0.3f64.sin()));
        set(&mut m, "vehicle_motion.orientation_rate.yaw", Pv::F64(e.yaw_rate.as_ref().map_or(0.0, |v| v[i])));
        let brake = e.brake.as_ref().is_some_and(|v| v[i]);
        set(&mut m, "vehicle_brake_system.pedal_position_brake", Pv::F64(if brake { 0.3 } else { 0.0 }));
        out.push((ns(e.t[i]), "HostVehicleData", m.encode_to_vec()));
    }
    let obj_desc = sensor.get_field_by_name("moving_object").and_then(|f| f.kind().as_message().cloned());
    let obj_desc = obj_desc.ok_or("SensorData.moving_object")?;
    let cand_desc = obj_desc.get_field_by_name("candidate").and_then(|f| f.kind().as_message().cloned());
    let cand_desc = cand_desc.ok_or("DetectedMovingObject.candidate")?;
    let g = &trip.targets;
    for (a, b) in frames(&g.t) {
        let mut m = DynamicMessage::new(sensor.clone());
        stamp(&mut m, g.t[a]);
        let mut objs = Vec::new();
        for r in a..b {
            let mut o = DynamicMessage::new(obj_desc.clone());
            let len = g.length.as_ref().map_or(4.5, |v| v[r]);
            set(&mut o, "header.tracking_id.value", Pv::U64(g.id[r] as u64));
            set(&mut o, "base.position.x", Pv::F64(g.dx[r] + len / 2.0));
            set(&mut o, "base.position.y", Pv::F64(g.dy[r]));
            set(&mut o, "base.velocity.x", Pv::F64(g.vx_rel[r]));
            set(&mut o, "base.acceleration.x", Pv::F64(g.ax_rel.as_ref().map_or(0.0, |v| v[r])));
            set(&mut o, "base.dimension.length", Pv::F64(len));
            set(&mut o, "base.dimension.width", Pv::F64(g.width.as_ref().map_or(1.8, |v| v[r])));
            let mut c = DynamicMessage::new(cand_desc.clone());
            set(&mut c, "probability", Pv::F64(1.0));
            set(&mut c, "type", Pv::EnumNumber(2));
            set(
                &mut c,
                "vehicle_classification.type",
                Pv::EnumNumber(if g.class[r] == TargetClass::Truck { 7 } else { 4 }),
            );
            o.set_field_by_name("candidate", Pv::List(vec![Pv::Message(c)]));
            objs.push(Pv::Message(o));
        }
        m.set_field_by_name("moving_object", Pv::List(objs));
        out.push((ns(g.t[a]), "SensorData", m.encode_to_vec()));
    }
    Ok(out)
}

fn message_descriptor(c: &mcap::Channel<'_>) -> Res<MessageDescriptor> {
    let s = c.schema.as_ref().ok_or("no schema")?;
    let pool = DescriptorPool::decode(s.data.as_ref())?;
    Ok(pool.get_message_by_name(&s.name).ok_or("schema name not in its descriptor set")?)
}

fn dir_bytes(p: &Path) -> u64 {
    std::fs::read_dir(p).map(|rd| rd.flatten().map(|e| e.metadata().map_or(0, |m| m.len())).sum()).unwrap_or(0)
}

fn peak_rss_mib() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// CPU time this thread has run, s (`/proc/thread-self/schedstat`, ns): on a shared machine the per-core figure.
fn cpu_s() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    s.split_whitespace().next().and_then(|x| x.parse::<f64>().ok()).map_or(f64::NAN, |ns| ns / 1e9)
}

fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1).cloned())
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let trips: usize = arg(&args, "--trips").map_or(Ok(4), |s| s.parse())?;
    let minutes: f64 = arg(&args, "--minutes").map_or(Ok(30.0), |s| s.parse())?;
    // `--resolution 0.01`: signals at a recorder's resolution (short decimals) instead of full precision.
    let resolution: f64 = arg(&args, "--resolution").map_or(Ok(0.0), |s| s.parse())?;
    let tmp;
    let root: PathBuf = match arg(&args, "--dir") {
        Some(d) => PathBuf::from(d),
        None => {
            tmp = tempfile::tempdir()?;
            tmp.path().to_path_buf()
        }
    };
    let fx = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/presets");
    let aw = fixture_channels(&fx.join("autoware.mcap"))?;
    let osi = fixture_channels(&fx.join("osi.mcap"))?;
    let host = message_descriptor(osi.get("HostVehicleData").ok_or("HostVehicleData channel")?)?;
    let sensor = message_descriptor(osi.get("SensorData").ok_or("SensorData channel")?)?;
    let sets = ["json", "ndrisk-cdr", "cdr", "protobuf"];
    for s in sets {
        std::fs::create_dir_all(root.join(s))?;
    }
    // `--reuse`: read the files already in `--dir` (profiling one read phase); `--only SET`: read one set.
    let reuse = args.iter().any(|a| a == "--reuse");
    let only = arg(&args, "--only");
    let jobs: usize = arg(&args, "--jobs").map_or(Ok(1), |s| s.parse())?.max(1);
    // `--rounds R`: each set read R times in this process; round 1 pays for the process's fresh memory (the
    // kernel zeroing the pages the columns first touch), the later rounds reuse it.
    let rounds: usize = arg(&args, "--rounds").map_or(Ok(1), |s| s.parse())?.max(1);
    // `--probe`: the host-speed probe before each file (column `probe`); `--probe-only`: only the probe, on
    // `--jobs` threads for ≈ 0.3 s each, its MB per CPU-second printed (scripts/bench_mcap.sh brackets each
    // `ndrisk validate` run with it).
    let probe_input = if args.iter().any(|a| a == "--probe" || a == "--probe-only") {
        probe_input(&root.join("json"))?
    } else {
        Vec::new()
    };
    if args.iter().any(|a| a == "--probe-only") {
        println!("probe {:.0}", probe_alone(&probe_input, jobs)?);
        return Ok(());
    }
    println!("bench_mcap: {trips} trips x {minutes} min in {}", root.display());
    for k in (0..trips).filter(|_| !reuse) {
        let mut trip = make_trip(k, minutes);
        quantize(&mut trip, resolution);
        let name = format!("trip_{k:03}.mcap");
        let json = McapWriteOptions { encoding: Encoding::Json, ..Default::default() };
        ndrisk::ingest::mcap::write_trip(&root.join("json").join(&name), &trip, &json)?;
        let cdr = McapWriteOptions { encoding: Encoding::Cdr, ..Default::default() };
        ndrisk::ingest::mcap::write_trip(&root.join("ndrisk-cdr").join(&name), &trip, &cdr)?;
        write_messages(&root.join("cdr").join(&name), &aw, autoware_messages(&trip))?;
        write_messages(&root.join("protobuf").join(&name), &osi, osi_messages(&trip, &host, &sensor)?)?;
    }
    let presets: [Option<Mapping>; 4] = [
        None,
        None,
        Some(ndrisk::ingest::mapping::presets::preset("autoware")?),
        Some(ndrisk::ingest::mapping::presets::preset("osi")?),
    ];
    println!("{jobs} reading thread(s)");
    println!();
    println!(
        "| encoding | round | trips | bytes on disk | wall (s) | CPU (s) | MB/s per CPU-s | samples/s per CPU-s | \
         MB/s wall | peak RSS (MiB) | probe MB/CPU-s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (s, mapping) in sets.iter().zip(&presets) {
        if only.as_deref().is_some_and(|o| o != *s) {
            continue;
        }
        let dir = root.join(s);
        let sources: Vec<TripSource> = ndrisk::ingest::find_trips(&dir)?;
        let bytes = dir_bytes(&dir);
        for round in 1..=rounds {
            reset_peak();
            let base = peak_rss_mib();
            let t = Instant::now();
            let (samples, cpu, probe) = read_all(&sources, mapping.as_ref(), jobs, &probe_input)?;
            let secs = t.elapsed().as_secs_f64();
            let peak = peak_rss_mib();
            if round == 1 {
                eprintln!("SET {s} trips={} bytes={bytes} samples={samples}", sources.len());
            }
            println!(
                "| {s} | {round} | {} | {:.1} MB | {secs:.2} | {cpu:.2} | {:.0} | {:.3e} | {:.0} | {peak:.0} (+{:.0}) | {} |",
                sources.len(),
                bytes as f64 / 1e6,
                bytes as f64 / 1e6 / cpu,
                samples as f64 / cpu,
                bytes as f64 / 1e6 / secs,
                peak - base,
                if probe.is_nan() { "–".to_string() } else { format!("{probe:.0}") }
            );
        }
    }
    Ok(())
}

/// The host-speed probe's input: the first 16 MiB of message text of the JSON set's first file, zstd-compressed
/// (level 3) in memory — the same for every set, so its figure compares across sets and runs.
fn probe_input(json_dir: &Path) -> Res<Vec<u8>> {
    let Some(TripSource::Mcap(path)) = ndrisk::ingest::find_trips(json_dir)?.into_iter().next() else {
        return Err(format!("the probe needs a JSON file in {}", json_dir.display()).into());
    };
    let file = std::fs::read(path)?;
    let mut text = Vec::new();
    for m in mcap::MessageStream::new(&file)? {
        text.extend_from_slice(&m?.data);
        if text.len() >= 16 << 20 {
            break;
        }
    }
    Ok(zstd::bulk::compress(&text, 3)?)
}

/// A fixed workload that no ndrisk code takes part in — libzstd decompressing [`probe_input`] twice, ≈ 30 ms —
/// run on each reading thread before each file: its MB of output per CPU-second says how fast the host ran
/// at the moments of the round, so that a slow round can be told from slow code.
struct Probe<'a> {
    input: &'a [u8],
    z: zstd::bulk::Decompressor<'static>,
    buf: Vec<u8>,
}

impl<'a> Probe<'a> {
    fn new(input: &'a [u8]) -> Res<Self> {
        let mut p = Self { input, z: zstd::bulk::Decompressor::new()?, buf: Vec::with_capacity(32 << 20) };
        // The output buffer written once before any measurement: page faults are not the probe.
        p.run()?;
        Ok(p)
    }

    /// One probe: (MB out, CPU seconds).
    fn run(&mut self) -> Res<(f64, f64)> {
        let c0 = cpu_s();
        let mut out = 0usize;
        for _ in 0..2 {
            self.buf.clear();
            out += self.z.decompress_to_buffer(self.input, &mut self.buf)?;
        }
        Ok((out as f64 / 1e6, cpu_s() - c0))
    }
}

/// `f(j)` on `jobs` threads (`j` = 0..jobs), their results in order.
fn on_threads<T: Send>(jobs: usize, f: impl Fn(usize) -> Res<T> + Sync) -> Res<Vec<T>> {
    let f = &f;
    let per: Vec<Result<T, String>> = std::thread::scope(|sc| {
        let handles: Vec<_> = (0..jobs).map(|j| sc.spawn(move || f(j).map_err(|e| e.to_string()))).collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|_| Err("a bench thread panicked".into()))).collect()
    });
    per.into_iter().map(|r| r.map_err(Into::into)).collect()
}

/// The [`Probe`] alone on `jobs` threads, 10 runs each: MB per CPU-second.
fn probe_alone(input: &[u8], jobs: usize) -> Res<f64> {
    let per = on_threads(jobs, |_| {
        let mut p = Probe::new(input)?;
        let (mut mb, mut cpu) = (0.0, 0.0);
        for _ in 0..10 {
            let (m, c) = p.run()?;
            (mb, cpu) = (mb + m, cpu + c);
        }
        Ok((mb, cpu))
    })?;
    let (mb, cpu) = per.iter().fold((0.0, 0.0), |(a, b), (m, c)| (a + m, b + c));
    Ok(mb / cpu)
}

/// Reads the files on `jobs` threads (file k on thread k mod jobs), with the [`Probe`] before each file when
/// `probe` is not empty (not counted in the reading time): samples, the threads' total CPU time of reading,
/// and the probe's MB per CPU-second (NaN without it).
fn read_all(sources: &[TripSource], mapping: Option<&Mapping>, jobs: usize, probe: &[u8]) -> Res<(usize, f64, f64)> {
    let per = on_threads(jobs, |j| {
        let mut p = if probe.is_empty() { None } else { Some(Probe::new(probe)?) };
        let (mut n, mut cpu, mut probe_mb, mut probe_cpu) = (0usize, 0.0, 0.0, 0.0);
        for src in sources.iter().skip(j).step_by(jobs) {
            if let Some(p) = p.as_mut() {
                let (mb, c) = p.run()?;
                (probe_mb, probe_cpu) = (probe_mb + mb, probe_cpu + c);
            }
            let c0 = cpu_s();
            n += ndrisk::ingest::read_trip(src, mapping)?.samples();
            cpu += cpu_s() - c0;
        }
        Ok((n, cpu, probe_mb, probe_cpu))
    })?;
    let (n, cpu, probe_mb, probe_cpu) =
        per.iter().fold((0, 0.0, 0.0, 0.0), |(n, c, m, pc), (a, b, x, y)| (n + a, c + b, m + x, pc + y));
    Ok((n, cpu, if probe.is_empty() { f64::NAN } else { probe_mb / probe_cpu }))
}
