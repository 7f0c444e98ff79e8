//! Hostile and broken input (issue 12): one case per class at least. Every case asserts no panic (exit code
//! not 101, no "panicked" in stderr), the exit code, that the message names the file (and key or row), and —
//! where there are trips — that a good trip beside the bad one is still processed. Memory cases measure the
//! child's peak RSS with `/usr/bin/time -f %M` (skipped with a note when that tool is absent) and assert a bound.
//! Every child runs under a timeout, so a hang is a failure, not a stuck test run.

use crate::{repo, s};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Outcome of one run.
struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    /// Peak resident set size of the child, KiB (when `/usr/bin/time` is available).
    peak_kib: Option<u64>,
}

const TIME: &str = "/usr/bin/time";

/// Runs `ndrisk args` with a timeout (a hang fails the test) and, when available, peak-RSS measurement.
fn run(args: &[&str]) -> Run {
    let tmp = tempfile::tempdir().unwrap();
    let (out_p, err_p, rss_p) = (tmp.path().join("out"), tmp.path().join("err"), tmp.path().join("rss"));
    let timed = Path::new(TIME).exists();
    let mut cmd = if timed {
        let mut c = Command::new(TIME);
        c.args(["-o", &s(&rss_p), "-f", "%M", env!("CARGO_BIN_EXE_ndrisk")]);
        c
    } else {
        Command::new(env!("CARGO_BIN_EXE_ndrisk"))
    };
    let mut child = cmd
        .args(args)
        .env("CI", "1")
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_p).unwrap())
        .stderr(std::fs::File::create(&err_p).unwrap())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("ndrisk {args:?} hung (killed after 120 s)");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let peak_kib = std::fs::read_to_string(&rss_p).ok().and_then(|t| t.trim().lines().last()?.trim().parse().ok());
    Run {
        code: status.code(),
        stdout: std::fs::read_to_string(&out_p).unwrap_or_default(),
        stderr: std::fs::read_to_string(&err_p).unwrap_or_default(),
        peak_kib,
    }
}

impl Run {
    /// No panic, the given exit code, and every `needle` in stderr or stdout.
    fn expect(&self, code: i32, needles: &[&str]) -> &Self {
        let all = format!("{}\n{}", self.stdout, self.stderr);
        assert!(self.code != Some(101) && !self.stderr.contains("panicked"), "panic:\n{all}");
        assert_eq!(self.code, Some(code), "exit code; output:\n{all}");
        for n in needles {
            assert!(all.contains(n), "{n:?} not in output:\n{all}");
        }
        self
    }
    /// Peak RSS below `mib` MiB (when measured).
    fn peak_below(&self, mib: u64) -> &Self {
        match self.peak_kib {
            Some(k) => {
                eprintln!("peak RSS {} MiB (bound {mib} MiB)", k / 1024);
                assert!(k < mib * 1024, "peak RSS {} KiB >= {mib} MiB", k);
            }
            None => eprintln!("note: {TIME} not available, peak RSS not measured"),
        }
        self
    }
}

/// A logs folder holding the good fixture trip `good` (CSV) — a bad trip is added beside it by each case.
fn logs_with_good(dir: &Path) -> PathBuf {
    let logs = dir.join("logs");
    let good = logs.join("good");
    std::fs::create_dir_all(&good).unwrap();
    for f in ["ego.csv", "targets.csv", "lanes.csv", "trip.toml"] {
        std::fs::copy(repo().join("fixtures/synth/csv/trip_0000").join(f), good.join(f)).unwrap();
    }
    logs
}

/// `extract` ran and read the good trip (summary.json counts it).
fn good_trip_extracted(out: &Path, read: usize) {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["trips_read"], read, "{summary:#}");
}

// ------------------------------------------------------------------ settings (Deliver 1)

fn config(dir: &Path, text: &str) -> String {
    let p = dir.join("bad.toml");
    std::fs::write(&p, text).unwrap();
    s(&p)
}

#[test]
fn invalid_settings_are_usage_errors_naming_file_and_key_in_every_section() {
    let d = tempfile::tempdir().unwrap();
    let out = s(&d.path().join("out"));
    // The inputs exist (a missing one is refused by clap first, exit 2 as well, without reading the config).
    let logs = s(&crate::repo().join("fixtures/synth/csv"));
    let ev = d.path().join("ev");
    std::fs::create_dir(&ev).unwrap();
    let ev = s(&ev);
    let cal = s(&crate::repo().join("fixtures/calibration/paper.toml"));
    let cases: [(&str, &[&str], &str); 6] = [
        ("[synth]\ndt_s = 0.0\n", &["synth", "--out", &out], "[synth] dt_s = 0"),
        ("[synth]\ndt_s = 1e-7\n", &["synth", "--out", &out], "[synth] dt_s = 1e-7"),
        ("[events]\nbridge_s = nan\n", &["extract", &logs, "--out", &out], "[events] bridge_s = NaN"),
        (
            "[calibrate.bootstrap]\nreplicates = 1000000000000\n",
            &["calibrate", &ev, "--out", &out],
            "[calibrate.bootstrap] replicates = 1000000000000",
        ),
        ("[simulate.lateral.mpc]\nnp = 100000\n", &["simulate", "--out", &out], "[simulate.lateral.mpc] np = 100000"),
        (
            "[replay.controller.limits]\nmin_accel = 4.0\nmax_accel = -9.0\n",
            &["replay", &ev, "--calibration", &cal, "--out", &out],
            "limits swapped",
        ),
    ];
    for (text, args, key) in cases {
        let cfg = config(d.path(), text);
        let mut a = vec!["--config", cfg.as_str()];
        a.extend_from_slice(args);
        run(&a).expect(2, &["bad.toml", key]);
    }
    assert!(!d.path().join("out").exists(), "nothing may be written on a config error");
}

#[test]
fn config_that_is_not_a_regular_file_does_not_hang() {
    let d = tempfile::tempdir().unwrap();
    let fifo = d.path().join("fifo.toml");
    let made = Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    if made {
        run(&["--config", &s(&fifo), "synth", "--out", &s(&d.path().join("o"))]).expect(2, &["fifo.toml", "FIFO"]);
    }
    run(&["--config", &s(d.path()), "synth", "--out", &s(&d.path().join("o"))]).expect(2, &["is a directory"]);
    let bad = config(d.path(), "[synth]\nno_such_key = 1\n");
    run(&["--config", &bad, "synth", "--out", &s(&d.path().join("o"))]).expect(2, &["bad.toml", "no_such_key"]);
}

// ------------------------------------------------------------------ input discovery (Deliver 3)

/// `extract logs` into `dir/out`, returning the run and the output folder. The tests plant more hostile trips
/// than good ones to show that each is skipped alone, so (unless `extra` gives a config) the run allows any
/// share of skipped trips (`[outcome] max_skipped_share = 1`; the default 0.5 is tested in output_sets.rs).
fn extract(dir: &Path, logs: &Path, extra: &[&str]) -> (Run, PathBuf) {
    let out = dir.join("out");
    let mut a: Vec<String> = extra.iter().map(|x| x.to_string()).collect();
    if !extra.contains(&"--config") {
        let cfg = dir.join("isolation.toml");
        std::fs::write(&cfg, "[outcome]\nmax_skipped_share = 1\n").unwrap();
        a.extend(["--config".into(), s(&cfg)]);
    }
    a.extend(["extract".into(), s(logs), "--out".into(), s(&out)]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    (run(&a), out)
}

#[cfg(unix)]
#[test]
fn symlink_loop_ends_and_a_linked_trip_counts_once() {
    use std::os::unix::fs::symlink;
    let d = tempfile::tempdir().unwrap();
    let logs = logs_with_good(d.path());
    symlink(&logs, logs.join("loop")).unwrap();
    symlink(logs.join("good"), logs.join("same_trip")).unwrap();
    std::fs::create_dir_all(logs.join("sub")).unwrap();
    symlink(&logs, logs.join("sub/back")).unwrap();
    let (r, out) = extract(d.path(), &logs, &[]);
    r.expect(3, &["loop: same folder as", "same_trip: same folder as", "back: same folder as"]);
    good_trip_extracted(&out, 1);
}

#[cfg(unix)]
#[test]
fn fifo_device_directory_and_dangling_link_where_a_file_should_be_are_refused_without_hanging() {
    use std::os::unix::fs::symlink;
    let d = tempfile::tempdir().unwrap();
    let logs = logs_with_good(d.path());
    let trip = |name: &str| {
        let p = logs.join(name);
        std::fs::create_dir_all(&p).unwrap();
        p
    };
    let fifo_ok = |p: &Path| Command::new("mkfifo").arg(p).status().is_ok_and(|s| s.success());
    let mut expect = vec!["is a device", "is a directory", "dangling link"];
    symlink("/dev/zero", trip("zero").join("ego.csv")).unwrap();
    std::fs::create_dir_all(trip("dir").join("ego.csv")).unwrap();
    symlink(d.path().join("nowhere.csv"), trip("dangling").join("ego.csv")).unwrap();
    // A good ego file but /dev/zero as targets.csv.
    let tz = trip("zero_targets");
    std::fs::copy(logs.join("good/ego.csv"), tz.join("ego.csv")).unwrap();
    symlink("/dev/zero", tz.join("targets.csv")).unwrap();
    // Good channels, but a dangling lanes.csv (was silently "no lanes").
    let tl = trip("dangling_lanes");
    std::fs::copy(logs.join("good/ego.csv"), tl.join("ego.csv")).unwrap();
    std::fs::copy(logs.join("good/targets.csv"), tl.join("targets.csv")).unwrap();
    symlink(d.path().join("nowhere.csv"), tl.join("lanes.csv")).unwrap();
    let mut named = vec!["zero/ego.csv", "dir/ego.csv", "dangling/ego.csv", "zero_targets/targets.csv"];
    named.push("dangling_lanes/lanes.csv");
    // A FIFO as ego.csv, as trip.toml (metadata is read first) and as an .mcap file.
    let tm = trip("fifo_meta");
    std::fs::copy(logs.join("good/ego.csv"), tm.join("ego.csv")).unwrap();
    if fifo_ok(&trip("fifo").join("ego.csv")) && fifo_ok(&logs.join("pipe.mcap")) && fifo_ok(&tm.join("trip.toml")) {
        expect.push("FIFO");
        named.extend(["fifo/ego.csv", "pipe.mcap", "fifo_meta/trip.toml"]);
    }
    let (r, out) = extract(d.path(), &logs, &[]);
    r.expect(3, &expect);
    for name in named {
        assert!(r.stderr.contains(name), "{name} not named:\n{}", r.stderr);
    }
    good_trip_extracted(&out, 1);
    // `validate` lists the same problems and also finishes.
    run(&["validate", &s(&logs)]).expect(3, &["zero/ego.csv", "is a device"]);
}

// ------------------------------------------------------------------ resource limits (Deliver 2)

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// A 25-byte MCAP: magic, then a Header record (opcode 1) whose length field claims `claim` bytes.
fn mcap_claiming(claim: u64) -> Vec<u8> {
    let mut b = MAGIC.to_vec();
    b.push(0x01);
    b.extend_from_slice(&claim.to_le_bytes());
    b.extend_from_slice(&[0u8; 8]);
    assert_eq!(b.len(), 25);
    b
}

#[test]
fn mcap_record_claiming_1_gib_reserves_no_1_gib() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs_with_good(d.path());
    std::fs::write(logs.join("bomb.mcap"), mcap_claiming(1 << 30)).unwrap();
    // Default limit (64 MiB): refused by the limit.
    let (r, out) = extract(d.path(), &logs, &["--jobs", "2"]);
    r.expect(3, &["bomb.mcap", "mcap_max_record_bytes = 67108864"]).peak_below(400);
    good_trip_extracted(&out, 1);
    // Limit raised to 2 GiB: the claim passes the limit, but only the bytes really in the file are buffered.
    let cfg = config(d.path(), "[ingest.limits]\nmcap_max_record_bytes = 2147483648\n");
    std::fs::remove_dir_all(&out).unwrap();
    let (r, out) = extract(d.path(), &logs, &["--config", &cfg, "--jobs", "2"]);
    r.expect(3, &["bomb.mcap", "damaged"]).peak_below(400);
    good_trip_extracted(&out, 1);
}

#[test]
fn mcap_chunk_claiming_1_gib_decompressed_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs_with_good(d.path());
    let mut chunk = Vec::new();
    chunk.extend_from_slice(&0u64.to_le_bytes()); // start time
    chunk.extend_from_slice(&0u64.to_le_bytes()); // end time
    chunk.extend_from_slice(&(1u64 << 30).to_le_bytes()); // uncompressed size: 1 GiB
    chunk.extend_from_slice(&1u32.to_le_bytes()); // uncompressed CRC (non-zero: checked before use)
    chunk.extend_from_slice(&4u32.to_le_bytes());
    chunk.extend_from_slice(b"zstd");
    let payload = [0x28u8, 0xb5, 0x2f, 0xfd, 0, 0, 0, 0];
    chunk.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    chunk.extend_from_slice(&payload);
    let mut b = MAGIC.to_vec();
    b.push(0x06);
    b.extend_from_slice(&(chunk.len() as u64).to_le_bytes());
    b.extend_from_slice(&chunk);
    std::fs::write(logs.join("zip.mcap"), b).unwrap();
    let (r, out) = extract(d.path(), &logs, &["--jobs", "2"]);
    r.expect(3, &["zip.mcap", "mcap_max_chunk_bytes = 67108864"]).peak_below(400);
    good_trip_extracted(&out, 1);
}

#[test]
fn messages_samples_targets_per_frame_and_line_length_limits_skip_only_that_trip() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs_with_good(d.path());
    // Messages per trip: the MCAP fixture has thousands; the CSV good trip has none.
    std::fs::copy(repo().join("fixtures/synth/mcap/trip_0001.mcap"), logs.join("many.mcap")).unwrap();
    // Targets per frame: 300 targets at one time (default limit 256).
    let frame = logs.join("frame");
    std::fs::create_dir_all(&frame).unwrap();
    std::fs::copy(logs.join("good/ego.csv"), frame.join("ego.csv")).unwrap();
    let mut t = String::from("t,id,class,dx,dy,vx_rel\n");
    for i in 0..300 {
        t.push_str(&format!("1.0,{i},car,10,0,0\n"));
    }
    std::fs::write(frame.join("targets.csv"), t).unwrap();
    // Line length: a 2 MiB line (default limit 1 MiB).
    let long = logs.join("long");
    std::fs::create_dir_all(&long).unwrap();
    std::fs::write(long.join("ego.csv"), format!("t,speed\n0,{}\n", "1".repeat(2 << 20))).unwrap();
    // Three of the four trips are skipped: allowed here (`[outcome] max_skipped_share = 1`, see [`extract`]).
    let cfg = config(d.path(), "[ingest.limits]\nmax_messages_per_trip = 1000\n[outcome]\nmax_skipped_share = 1\n");
    let (r, out) = extract(d.path(), &logs, &["--config", &cfg]);
    r.expect(
        3,
        &[
            "many.mcap: mcap row 1001: exceeds the limit [ingest.limits] max_messages_per_trip = 1000",
            "frame/targets.csv: targets row 257: exceeds the limit [ingest.limits] max_targets_per_frame = 256",
            "long/ego.csv: ego row 1: exceeds the limit [ingest.limits] max_csv_line_bytes = 1048576",
        ],
    );
    good_trip_extracted(&out, 1);
    // Samples per trip: a limit below the fixture's size refuses it, naming file, channel and row.
    let cfg = config(d.path(), "[ingest.limits]\nmax_samples_per_trip = 5000\n");
    run(&["--config", &cfg, "validate", &s(&logs.join("good"))])
        .expect(3, &["good/ego.csv: ego row 5001: exceeds the limit [ingest.limits] max_samples_per_trip = 5000"]);
}

// ------------------------------------------------------------------ silently accepted nonsense, unclear messages

#[test]
fn duplicate_columns_and_utf16_files_get_clear_messages() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs_with_good(d.path());
    let dup = logs.join("dup");
    std::fs::create_dir_all(&dup).unwrap();
    std::fs::write(dup.join("ego.csv"), "t,speed,speed\n0,1,2\n0.1,1,2\n").unwrap();
    std::fs::write(dup.join("targets.csv"), "t,id,class,dx,dy,vx_rel\n").unwrap();
    let u16 = logs.join("utf16");
    std::fs::create_dir_all(&u16).unwrap();
    let mut b = vec![0xFF, 0xFE];
    for c in "t,speed\n0,1\n".encode_utf16() {
        b.extend_from_slice(&c.to_le_bytes());
    }
    std::fs::write(u16.join("ego.csv"), b).unwrap();
    let (r, out) = extract(d.path(), &logs, &[]);
    r.expect(
        3,
        &["dup/ego.csv: ego: header names column `speed` 2 times (fields 2, 3)", "utf16/ego.csv: ego: is UTF-16"],
    );
    assert!(!r.stderr.contains("missing column `t`"), "{}", r.stderr);
    good_trip_extracted(&out, 1);
}

#[test]
fn importers_refuse_absurd_ids_and_counts_without_panic_and_keep_the_good_file() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("openacc");
    std::fs::create_dir_all(&input).unwrap();
    let excerpt = repo().join("fixtures/real/openacc/short_setting__dynamic_part1_t315-350.csv");
    std::fs::copy(&excerpt, input.join("good.csv")).unwrap();
    let head = "Date,8,10,2019\nVehicle_order,A,B\nACC,1\n";
    std::fs::write(input.join("overflow.csv"), format!("{head}Time,Speed1,Speed18446744073709551615,IVS1\n0,1,1,5\n"))
        .unwrap();
    std::fs::write(input.join("minus.csv"), format!("{head}Number_of_vehicles,-1\nTime,Speed1,Speed2,IVS1\n0,1,1,5\n"))
        .unwrap();
    std::fs::write(input.join("huge.csv"), format!("{head}Number_of_vehicles,1000000000\nTime,Speed1\n0,1\n")).unwrap();
    let out = d.path().join("logs");
    // Three hostile files beside one good one: allowed here to show each is skipped alone.
    let cfg = d.path().join("isolation.toml");
    std::fs::write(&cfg, "[outcome]\nmax_skipped_share = 1\n").unwrap();
    run(&["--config", &s(&cfg), "import", "openacc", &s(&input), "--out", &s(&out)]).expect(
        3,
        &[
            "overflow.csv: column `Speed18446744073709551615`: vehicle index must be a whole number in [1, 1000]",
            "minus.csv: line 4: Number_of_vehicles = -1",
            "huge.csv: line 4: Number_of_vehicles = 1000000000",
        ],
    );
    let trips = std::fs::read_dir(&out).unwrap().filter(|e| e.as_ref().is_ok_and(|e| e.path().is_dir())).count();
    assert!(trips >= 1, "the good file's trips must be imported");
    // A single bad file is an error (exit 1) naming it.
    run(&["import", "openacc", &s(&input.join("overflow.csv")), "--out", &s(&d.path().join("o2"))])
        .expect(1, &["overflow.csv", "Speed18446744073709551615"]);

    // comma2k19: a track_address near i64::MAX drops those rows with a warning naming file and row.
    let seg = d.path().join("comma");
    std::fs::create_dir_all(&seg).unwrap();
    for e in std::fs::read_dir(repo().join("fixtures/real/comma2k19")).unwrap().flatten() {
        std::fs::copy(e.path(), seg.join(e.file_name())).unwrap();
    }
    let radar =
        std::fs::read_dir(&seg).unwrap().flatten().map(|e| e.path()).find(|p| s(p).ends_with("_radar_tracks.csv"));
    let radar = radar.unwrap();
    let mut text = std::fs::read_to_string(&radar).unwrap();
    let header = text.lines().next().unwrap().to_string();
    let cols: Vec<&str> = header.split(',').collect();
    let row: Vec<String> = cols
        .iter()
        .map(|c| match *c {
            "track_address" => "9223372036854775807".to_string(),
            "new_track" => "1".to_string(),
            _ => "0".to_string(),
        })
        .collect();
    text.insert_str(header.len() + 1, &format!("{}\n", row.join(",")));
    std::fs::write(&radar, text).unwrap();
    run(&["import", "comma2k19", &s(&seg), "--out", &s(&d.path().join("o3"))])
        .expect(3, &["_radar_tracks.csv: track_address row 1", "not an integer in [0, 92233720368546]"]);
}

#[test]
fn absurd_numbers_are_printed_bounded() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs_with_good(d.path());
    let bad = logs.join("huge");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("ego.csv"), "t,speed\n0,1\n0.1,-1e308\n0.2,1\n").unwrap();
    std::fs::write(bad.join("targets.csv"), "t,id,class,dx,dy,vx_rel\n").unwrap();
    let r = run(&["validate", &s(&logs)]);
    r.expect(3, &["huge/ego.csv: ego row 2: speed -1e308 m/s is below -0.5 m/s"]);
    assert!(!r.stdout.contains("00000000000000000000"), "{}", r.stdout);
}

// ------------------------------------------------------------------ per-event isolation in replay (Deliver 5)

#[test]
fn replay_skips_an_event_with_absurd_input_and_replays_the_others() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs_with_good(d.path());
    let (r, ev) = extract(d.path(), &logs, &[]);
    r.expect(0, &[]);
    let mut tables = ndrisk::event_set::read_tables(&ev).unwrap();
    assert!(tables.events.len() >= 3, "fixture trip has {} events", tables.events.len());
    // Three poisoned events: speeds of 1e200 (finite, consistent), a NaN-only acceleration, an infinite lead.
    let keys: Vec<(String, u32)> = tables.events.iter().take(3).map(|e| (e.trip.clone(), e.event_id)).collect();
    for (n, (trip, id)) in keys.iter().enumerate() {
        let s = tables.series.iter_mut().find(|s| &s.trip == trip && s.event_id == *id).unwrap();
        match n {
            0 => {
                s.v_host.iter_mut().for_each(|v| *v = 1e200);
                s.v_target.iter_mut().for_each(|v| *v = 1e200);
            }
            1 => s.a_host.iter_mut().for_each(|a| *a = f64::NAN),
            _ => s.v_target.iter_mut().for_each(|v| *v = f64::INFINITY),
        }
    }
    let poisoned = d.path().join("poisoned");
    ndrisk::event_set::write_tables(&poisoned, &tables).unwrap();
    let cal = s(&repo().join("fixtures/calibration/paper.toml"));
    let out = d.path().join("replay");
    let r = run(&["replay", &s(&poisoned), "--calibration", &cal, "--out", &s(&out)]);
    r.expect(3, &[&format!("trip {} event {} skipped: v_host = 1e200 at t = ", keys[0].0, keys[0].1), "not plausible"]);
    let csv = std::fs::read_to_string(out.join("replay.csv")).unwrap();
    assert!(csv.lines().count() > 1, "the other events must be replayed");
}

#[test]
fn mapping_units_on_a_flag_column_are_refused_naming_file_and_key() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs_with_good(d.path());
    let m = d.path().join("map.toml");
    std::fs::write(&m, "[ego.units]\nbrake = \"bar\"\n").unwrap();
    run(&["validate", &s(&logs), "--mapping", &s(&m)]).expect(1, &["map.toml: mapping: [ego.units] brake", "0/1 flag"]);
    // The same mapping without the nonsense is used.
    std::fs::write(&m, "[ego.units]\nspeed = \"m/s\"\n").unwrap();
    run(&["validate", &s(&logs), "--mapping", &s(&m)]).expect(0, &["1 clean"]);
}

#[cfg(unix)]
#[test]
fn import_input_folder_with_a_symlink_loop_ends() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("openacc");
    std::fs::create_dir_all(input.join("sub")).unwrap();
    let excerpt = repo().join("fixtures/real/openacc/short_setting__dynamic_part1_t315-350.csv");
    std::fs::copy(&excerpt, input.join("sub/good.csv")).unwrap();
    std::os::unix::fs::symlink(&input, input.join("sub/loop")).unwrap();
    std::os::unix::fs::symlink(input.join("sub/good.csv"), input.join("again.csv")).unwrap();
    let r = run(&["import", "openacc", &s(&input), "--out", &s(&d.path().join("logs"))]);
    // Each repeat is reported by path (the loop and the second link to good.csv), the file imported once.
    r.expect(3, &["sub/loop: same folder as ", "(symbolic link or loop); not read twice", "same file as "]);
    assert!(!r.stderr.contains("collide"), "the linked file must be imported once:\n{}", r.stderr);
}

// ------------------------------------------------------- per-event isolation in calibrate and roc (Deliver 5)

/// The fixture's event set (both trips: enough onsets to calibrate), extracted into `dir/events`.
fn fixture_events(dir: &Path) -> (ndrisk::events::EventTables, PathBuf) {
    let ev = dir.join("events");
    let r = run(&["extract", &s(&repo().join("fixtures/synth/csv")), "--out", &s(&ev)]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    (ndrisk::event_set::read_tables(&ev).unwrap(), ev)
}

/// Dangerous or normal car-following events (trip, id) with a series.
fn car_following(t: &ndrisk::events::EventTables, label: ndrisk::events::Label) -> Vec<(String, u32)> {
    use ndrisk::events::EventKind;
    t.events
        .iter()
        .filter(|e| e.kind == EventKind::CarFollowing && e.label == label)
        .filter(|e| t.series.iter().any(|s| s.trip == e.trip && s.event_id == e.event_id))
        .map(|e| (e.trip.clone(), e.event_id))
        .collect()
}

#[test]
fn calibrate_drops_an_onset_with_absurd_values_naming_file_and_event_and_fits_the_others() {
    use ndrisk::events::Label;
    let d = tempfile::tempdir().unwrap();
    let (mut tables, ev) = fixture_events(d.path());
    let clean = run(&["calibrate", &s(&ev), "--out", &s(&d.path().join("clean.toml"))]);
    assert_eq!(clean.code, Some(0), "{}", clean.stderr);
    // Hand-edited onsets.csv: a speed of 1e200 (finite, would dominate the fit), a NaN 1/TTC, a TM of -1e9.
    let keys = car_following(&tables, Label::Dangerous);
    assert!(keys.len() >= 6, "fixture has {} dangerous car-following events", keys.len());
    for (n, (trip, id)) in keys.iter().take(3).enumerate() {
        for o in tables.onsets.iter_mut().filter(|o| &o.trip == trip && o.event_id == *id) {
            match n {
                0 => o.v_host = 1e200,
                1 => o.ittc = f64::NAN,
                _ => o.tm = -1e9,
            }
        }
    }
    let poisoned = d.path().join("poisoned");
    ndrisk::event_set::write_tables(&poisoned, &tables).unwrap();
    let cal = d.path().join("cal.toml");
    let r = run(&["calibrate", &s(&poisoned), "--out", &s(&cal)]);
    r.expect(
        3,
        &[
            &format!("onsets.csv: trip {} event {} onset", keys[0].0, keys[0].1),
            "dropped, v_host = 1e200 m/s is not plausible",
            &format!("onsets.csv: trip {} event {} onset", keys[1].0, keys[1].1),
            "ittc = NaN is not finite",
            "tm = -1000000000 s is not plausible",
        ],
    );
    // The others were fitted: three onsets fewer than from the clean tables, every threshold finite.
    let used = |p: &Path| -> u64 {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        v["counts"]["used"].as_u64().unwrap()
    };
    assert_eq!(used(&d.path().join("cal.report.json")) + 3, used(&d.path().join("clean.report.json")));
    let text = std::fs::read_to_string(&cal).unwrap();
    let values: Vec<&str> = text.lines().filter_map(|l| l.split_once('=')).map(|(_, v)| v.trim()).collect();
    assert!(values.len() > 10, "{text}");
    assert!(!values.iter().any(|v| v.contains("nan") || v.contains("inf") || v.contains("e200")), "{text}");
}

#[test]
fn roc_leaves_out_events_with_absurd_series_naming_file_and_event_and_scores_the_others() {
    use ndrisk::events::Label;
    let d = tempfile::tempdir().unwrap();
    let (mut tables, _) = fixture_events(d.path());
    let with_onset = |(trip, id): &(String, u32)| {
        tables.events.iter().any(|e| &e.trip == trip && e.event_id == *id && e.onset_t.is_some())
    };
    let dangerous: Vec<_> = car_following(&tables, Label::Dangerous).into_iter().filter(with_onset).collect();
    // The main ROC's negatives: calm following (normal without onset; light brakings are a stratum of their own).
    let normal: Vec<_> = car_following(&tables, Label::Normal).into_iter().filter(|x| !with_onset(x)).collect();
    assert!(dangerous.len() >= 3 && normal.len() >= 3, "{} dangerous, {} normal", dangerous.len(), normal.len());
    // A dangerous event whose gaps are 1e300 m, a normal one with infinite host speeds, one with a NaN start time
    // (NaN samples are samples without a measurement, which extract writes too: they are not skipped).
    let series = |t: &mut ndrisk::events::EventTables, (trip, id): &(String, u32)| -> usize {
        t.series.iter().position(|s| &s.trip == trip && s.event_id == *id).unwrap()
    };
    let i = series(&mut tables, &dangerous[0]);
    tables.series[i].gap.iter_mut().for_each(|g| *g = 1e300);
    let i = series(&mut tables, &normal[0]);
    tables.series[i].v_host.iter_mut().for_each(|v| *v = f64::INFINITY);
    let e = tables.events.iter_mut().find(|e| e.trip == normal[1].0 && e.event_id == normal[1].1).unwrap();
    e.t_start = f64::NAN;
    let poisoned = d.path().join("poisoned");
    ndrisk::event_set::write_tables(&poisoned, &tables).unwrap();
    let out = d.path().join("roc");
    let r = run(&["roc", &s(&poisoned), "--out", &s(&out)]);
    let left_out = |(trip, id): &(String, u32)| format!("trip {trip} event {id} left out of the ROC: ");
    r.expect(
        3,
        &[
            &left_out(&dangerous[0]),
            "series.parquet sample 0: gap = 1e300 m is not plausible",
            &left_out(&normal[0]),
            "v_host = inf m/s is not finite",
            &left_out(&normal[1]),
            "t_start = NaN",
        ],
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("roc_summary.json")).unwrap()).unwrap();
    // Scored: the main ROC's cases (full alarm window) plus those left out of it for short exposure.
    let scored = |label: &str| {
        summary["counts"][label].as_u64().unwrap()
            + summary["counts"][format!("{label}_short_exposure")].as_u64().unwrap()
    };
    assert_eq!(scored("dangerous") as usize, dangerous.len() - 1, "{summary:#}");
    assert_eq!(scored("normal") as usize, normal.len() - 2);
    assert!(std::fs::read_to_string(out.join("roc.csv")).unwrap().lines().count() > 10);
}

// ------------------------------------------------------------------ damaged inputs of the later stages

#[test]
fn damaged_event_tables_and_calibration_are_clear_errors_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let (_, ev) = fixture_events(d.path());
    let copy = |name: &str| {
        let dir = d.path().join(name);
        std::fs::create_dir_all(&dir).unwrap();
        for e in std::fs::read_dir(&ev).unwrap().flatten() {
            std::fs::copy(e.path(), dir.join(e.file_name())).unwrap();
        }
        dir
    };
    // events.parquet cut in half, series.parquet replaced by text: each reader names the file.
    let truncated = copy("truncated");
    let bytes = std::fs::read(truncated.join("events.parquet")).unwrap();
    std::fs::write(truncated.join("events.parquet"), &bytes[..bytes.len() / 2]).unwrap();
    let garbage = copy("garbage");
    std::fs::write(garbage.join("series.parquet"), "this is not a parquet file\n").unwrap();
    let out = s(&d.path().join("out"));
    let cal_out = s(&d.path().join("c.toml"));
    let paper = s(&repo().join("fixtures/calibration/paper.toml"));
    for dir in [&truncated, &garbage] {
        let file = if dir == &truncated { "truncated/events.parquet" } else { "garbage/series.parquet" };
        run(&["calibrate", &s(dir), "--out", &cal_out]).expect(1, &[file]);
        run(&["roc", &s(dir), "--out", &out]).expect(1, &[file]);
        run(&["replay", &s(dir), "--calibration", &paper, "--out", &out]).expect(1, &[file]);
    }
    // A garbage calibration.toml given to replay, roc and simulate.
    let bad = d.path().join("bad.toml");
    std::fs::write(&bad, "obvious_risk = [\u{0}\u{1}garbage\n").unwrap();
    run(&["replay", &s(&ev), "--calibration", &s(&bad), "--out", &out]).expect(1, &["bad.toml"]);
    run(&["roc", &s(&ev), "--calibration", &s(&bad), "--out", &out]).expect(1, &["bad.toml"]);
    run(&["simulate", "--scenario", "cut-in-1", "--calibration", &s(&bad), "--out", &out]).expect(1, &["bad.toml"]);
    for f in ["out/roc.csv", "out/replay.csv", "out/summary.json", "c.toml", "c.report.json"] {
        assert!(!d.path().join(f).exists(), "{f} published");
    }
}

#[test]
fn an_unparseable_onsets_row_is_skipped_naming_file_and_row_and_the_others_are_used() {
    let d = tempfile::tempdir().unwrap();
    let (tables, ev) = fixture_events(d.path());
    assert!(tables.onsets.len() >= 4, "fixture has {} onsets", tables.onsets.len());
    let clean = run(&["calibrate", &s(&ev), "--out", &s(&d.path().join("clean.toml"))]);
    assert_eq!(clean.code, Some(0), "{}", clean.stderr);
    // Hand-edited onsets.csv: row 2 gets a speed that is not a number, row 3 one field too few.
    let text = std::fs::read_to_string(ev.join("onsets.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut f: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    f[4] = "fast".into();
    lines[2] = f.join(",");
    let cut = lines[3].rfind(',').unwrap();
    lines[3].truncate(cut);
    std::fs::write(ev.join("onsets.csv"), lines.join("\n") + "\n").unwrap();
    let cal = d.path().join("cal.toml");
    let r = run(&["calibrate", &s(&ev), "--out", &s(&cal)]);
    r.expect(3, &["events/onsets.csv: row 2: ", "events/onsets.csv: row 3: ", "row skipped"]);
    let used = |p: &Path| -> u64 {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        v["counts"]["used"].as_u64().unwrap()
    };
    assert_eq!(used(&d.path().join("cal.report.json")) + 2, used(&d.path().join("clean.report.json")));
    // roc and replay go on with the same warning; --strict turns it into an error, nothing written.
    let roc = d.path().join("roc");
    run(&["roc", &s(&ev), "--out", &s(&roc)]).expect(3, &["events/onsets.csv: row 2: "]);
    assert!(roc.join("roc.csv").is_file());
    let paper = s(&repo().join("fixtures/calibration/paper.toml"));
    let rep = d.path().join("replay");
    run(&["replay", &s(&ev), "--calibration", &paper, "--out", &s(&rep)]).expect(3, &["events/onsets.csv: row 3: "]);
    assert!(rep.join("replay.csv").is_file());
    let strict = d.path().join("strict.toml");
    run(&["--strict", "calibrate", &s(&ev), "--out", &s(&strict)]).expect(1, &["--strict: ", "onsets.csv: row 2"]);
    assert!(!strict.exists());
    // merge copies rows and must not lose one: it refuses tables that differ from their manifest (hand-edited).
    run(&["merge", &s(&ev), "--out", &s(&d.path().join("merged"))]).expect(1, &["do not match its manifest.json"]);
}

#[cfg(unix)]
#[test]
fn event_tables_calibration_labels_and_mapping_that_are_not_regular_files_are_refused_without_hanging() {
    let d = tempfile::tempdir().unwrap();
    let (_, ev) = fixture_events(d.path());
    let fifo = |p: &Path| {
        let _ = std::fs::remove_file(p);
        let ok = Command::new("mkfifo").arg(p).status().unwrap().success();
        assert!(ok, "mkfifo {}", p.display());
    };
    let out = s(&d.path().join("out"));
    // A FIFO where events.parquet and series.parquet should be, a directory where onsets.csv should be.
    for (name, kind) in [("events.parquet", "FIFO"), ("series.parquet", "FIFO"), ("onsets.csv", "directory")] {
        let dir = d.path().join(format!("bad-{name}"));
        std::fs::create_dir_all(&dir).unwrap();
        for e in std::fs::read_dir(&ev).unwrap().flatten() {
            std::fs::copy(e.path(), dir.join(e.file_name())).unwrap();
        }
        let p = dir.join(name);
        std::fs::remove_file(&p).unwrap();
        if kind == "FIFO" {
            fifo(&p)
        } else {
            std::fs::create_dir(&p).unwrap()
        }
        let msg = format!("bad-{name}/{name}: is a");
        run(&["calibrate", &s(&dir), "--out", &s(&d.path().join("c.toml"))]).expect(1, &[&msg, "not a regular file"]);
        run(&["roc", &s(&dir), "--out", &out]).expect(1, &[&msg]);
    }
    // A FIFO as the calibration, the labels file and the mapping.
    let f = d.path().join("pipe");
    fifo(&f);
    run(&["replay", &s(&ev), "--calibration", &s(&f), "--out", &out]).expect(1, &["pipe", "not a regular file"]);
    let logs = repo().join("fixtures/synth/csv");
    let ex = s(&d.path().join("ex"));
    run(&["extract", &s(&logs), "--labels", &s(&f), "--out", &ex]).expect(1, &["labels file", "pipe", "FIFO"]);
    run(&["validate", &s(&logs), "--mapping", &s(&f)]).expect(1, &["pipe", "FIFO"]);
    for f in ["ex/events.parquet", "out/roc.csv", "out/replay.csv", "c.toml"] {
        assert!(!d.path().join(f).exists(), "{f} published");
    }
}

#[test]
fn an_import_file_above_max_import_file_bytes_is_skipped_naming_file_and_key_and_the_other_is_imported() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("openacc");
    std::fs::create_dir_all(&input).unwrap();
    let excerpt = repo().join("fixtures/real/openacc/short_setting__dynamic_part1_t315-350.csv");
    std::fs::copy(&excerpt, input.join("good.csv")).unwrap();
    let len = std::fs::metadata(&excerpt).unwrap().len();
    // The big file: the excerpt with padding comment lines after it, beyond the limit set just above the excerpt.
    let mut big = std::fs::read(&excerpt).unwrap();
    big.extend(std::iter::repeat_n(b'\n', 4096));
    std::fs::write(input.join("big.csv"), &big).unwrap();
    let cfg = config(d.path(), &format!("[ingest.limits]\nmax_import_file_bytes = {}\n", len + 100));
    let out = d.path().join("logs");
    let r = run(&["--config", &cfg, "import", "openacc", &s(&input), "--out", &s(&out)]);
    r.expect(3, &["big.csv: file: exceeds the limit [ingest.limits] max_import_file_bytes", "(1 warning(s))"]);
    assert!(!r.stderr.contains("good.csv"), "{}", r.stderr);
    let trips = std::fs::read_dir(out.join("good")).map(|d| d.count()).unwrap_or(0);
    assert!(trips > 0 && !out.join("big").exists(), "good.csv imported, big.csv not");
}

/// A trip 100 folders deep is beyond `[ingest.limits] max_folder_depth`: the error says so and names the folder,
/// not only "no trips".
#[test]
fn a_trip_beyond_max_folder_depth_is_named_with_the_limit() {
    let d = tempfile::tempdir().unwrap();
    let logs = d.path().join("logs");
    let mut deep = logs.clone();
    for i in 0..100 {
        deep.push(format!("d{i}"));
    }
    std::fs::create_dir_all(&deep).unwrap();
    for e in std::fs::read_dir(repo().join("fixtures/synth/csv/trip_0000")).unwrap().flatten() {
        std::fs::copy(e.path(), deep.join(e.file_name())).unwrap();
    }
    let r = run(&["validate", &s(&logs)]);
    r.expect(1, &[&format!("error: no trips under {} (a trip is a folder with ego.csv or an .mcap file)", s(&logs))]);
    let line = r.stderr.lines().nth(1).unwrap_or_default();
    assert!(line.starts_with(&format!("  {}/d0/", s(&logs))), "{}", r.stderr);
    assert!(line.ends_with("folder deeper than [ingest.limits] max_folder_depth = 32; not searched"), "{}", r.stderr);
}
