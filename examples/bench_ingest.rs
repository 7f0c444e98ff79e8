//! Ingest throughput benchmark (issue 2 "Must show"): generates ≥ 1 GB of logs (CSV folders + MCAP files) in a
//! temporary folder, then reads every trip back with `ndrisk::ingest::read_trip`, one trip at a time on one thread,
//! and reports MB/s (bytes on disk), samples/s and peak resident memory (VmHWM, reset before each phase).
//!
//! ```text
//! cargo run --release --example bench_ingest -- [--trips 20] [--hours 1.0] [--dir DIR]
//! ```
//!
//! Each trip: ego 50 Hz, 8 targets at 15 Hz, lanes 15 Hz, every optional column, full-precision noisy values.
//! Files are read right after being written, i.e. from the page cache: the figures are parsing throughput.

#![allow(clippy::print_stdout)]

use ndrisk::ingest::mcap::McapWriteOptions;
use ndrisk::ingest::{EgoChannel, LaneChannel, TargetChannel, TargetClass, Trip, TripMeta, TripSource};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// xorshift64* — a tiny deterministic generator (the bench needs no statistics, only varied digits).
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

fn make_trip(k: usize, hours: f64) -> Trip {
    let mut r = Rng(0x9e37_79b9_7f4a_7c15 ^ (k as u64 + 1));
    let dur = hours * 3600.0;
    let n = (dur * 50.0) as usize;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.02 + r.noise(1e-4).abs()).collect();
    let mut v = 20.0;
    let mut speed = Vec::with_capacity(n);
    let mut accel = Vec::with_capacity(n);
    for _ in 0..n {
        let a = r.noise(1.5);
        v = (v + a * 0.02).clamp(0.0, 40.0);
        speed.push(v + r.noise(0.05));
        accel.push(a);
    }
    let nf = (dur * 15.0) as usize;
    let per = 8;
    let mut tt = Vec::with_capacity(nf * per);
    let mut id = Vec::with_capacity(nf * per);
    for f in 0..nf {
        let tf = f as f64 / 15.0 + 0.013;
        for j in 0..per {
            tt.push(tf);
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
        t: tt.clone(),
        id,
    };
    let tl: Vec<f64> = (0..nf).map(|f| f as f64 / 15.0 + 0.021).collect();
    let lanes = LaneChannel {
        left: tl.iter().map(|_| 1.75 + r.noise(0.2)).collect(),
        right: tl.iter().map(|_| -1.75 + r.noise(0.2)).collect(),
        quality: Some(tl.iter().map(|_| (r.next() * 3.0).floor()).collect()),
        t: tl,
    };
    Trip {
        meta: TripMeta {
            id: format!("bench_{k:03}"),
            vehicle: "bench".into(),
            source: "bench_ingest".into(),
            notes: String::new(),
            driver: None,
        },
        ego: EgoChannel {
            brake: Some(accel.iter().map(|a| *a < -1.0).collect()),
            brake_pressure: Some(accel.iter().map(|a| (-a * 20.0).max(0.0)).collect()),
            yaw_rate: Some((0..n).map(|_| r.noise(0.1)).collect()),
            steer: Some((0..n).map(|_| r.noise(0.05)).collect()),
            adas: Some((0..n).map(|i| (i / 30_000) % 2 == 1).collect()),
            t,
            speed,
            accel: Some(accel),
        },
        targets,
        lanes: Some(lanes),
    }
}

fn dir_bytes(p: &Path) -> u64 {
    if p.is_file() {
        return std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
    }
    std::fs::read_dir(p).map(|rd| rd.flatten().map(|e| dir_bytes(&e.path())).sum()).unwrap_or(0)
}

/// Peak resident set (VmHWM) in MiB.
fn peak_rss_mib() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// Resets VmHWM to the current RSS (Linux `clear_refs` 5).
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1).cloned())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let trips: usize = arg(&args, "--trips").map_or(Ok(20), |s| s.parse())?;
    let hours: f64 = arg(&args, "--hours").map_or(Ok(1.0), |s| s.parse())?;
    let tmp;
    let root: PathBuf = match arg(&args, "--dir") {
        Some(d) => PathBuf::from(d),
        None => {
            tmp = tempfile::tempdir()?;
            tmp.path().to_path_buf()
        }
    };
    let (csv_root, mcap_root) = (root.join("csv"), root.join("mcap"));
    std::fs::create_dir_all(&mcap_root)?;
    println!("bench_ingest: {trips} trips x {hours} h in {}", root.display());
    let t0 = Instant::now();
    let mut largest_samples = 0usize;
    let mut largest_mib = 0.0f64;
    for k in 0..trips {
        let trip = make_trip(k, hours);
        largest_samples = largest_samples.max(trip.samples());
        largest_mib = largest_mib.max(trip_bytes(&trip) as f64 / 1048576.0);
        ndrisk::ingest::csv::write_trip(&csv_root.join(format!("trip_{k:03}")), &trip)?;
        ndrisk::ingest::mcap::write_trip(
            &mcap_root.join(format!("trip_{k:03}.mcap")),
            &trip,
            &McapWriteOptions::default(),
        )?;
    }
    let gen_s = t0.elapsed().as_secs_f64();
    let (csv_bytes, mcap_bytes) = (dir_bytes(&csv_root), dir_bytes(&mcap_root));
    println!(
        "generated {:.2} GB CSV + {:.2} GB MCAP (zstd) in {gen_s:.1} s; largest trip {largest_samples} samples",
        csv_bytes as f64 / 1e9,
        mcap_bytes as f64 / 1e9
    );
    println!();
    println!("| format | trips | bytes on disk | time (s) | MB/s | samples/s | peak RSS (MiB) |");
    println!("|---|---|---|---|---|---|---|");
    for (name, root, bytes) in [("CSV", &csv_root, csv_bytes), ("MCAP zstd", &mcap_root, mcap_bytes)] {
        let sources: Vec<TripSource> = ndrisk::ingest::find_trips(root)?;
        reset_peak();
        let base = peak_rss_mib();
        let t = Instant::now();
        let mut samples = 0usize;
        for s in &sources {
            let trip = ndrisk::ingest::read_trip(s, None)?;
            samples += trip.samples();
        }
        let secs = t.elapsed().as_secs_f64();
        let peak = peak_rss_mib();
        println!(
            "| {name} | {} | {:.3} GB | {secs:.2} | {:.0} | {:.3e} | {peak:.0} (+{:.0} over the {base:.0} before) |",
            sources.len(),
            bytes as f64 / 1e9,
            bytes as f64 / 1e6 / secs,
            samples as f64 / secs,
            peak - base
        );
    }
    println!();
    println!("largest trip: {largest_samples} samples, {largest_mib:.0} MiB as a columnar Trip");
    Ok(())
}

/// Memory of a trip's columns (8 bytes per f64/i64, 1 per flag or class).
fn trip_bytes(t: &Trip) -> usize {
    let f = |v: &Option<Vec<f64>>| v.as_ref().map_or(0, |v| v.len() * 8);
    let b = |v: &Option<Vec<bool>>| v.as_ref().map_or(0, Vec::len);
    let e = &t.ego;
    let g = &t.targets;
    let ego =
        e.t.len() * 16 + f(&e.accel) + f(&e.brake_pressure) + f(&e.yaw_rate) + f(&e.steer) + b(&e.brake) + b(&e.adas);
    let tg = g.t.len() * (8 * 5 + 1) + f(&g.ax_rel) + f(&g.width) + f(&g.length);
    let l = t.lanes.as_ref().map_or(0, |l| l.t.len() * 24 + f(&l.quality));
    ego + tg + l
}
