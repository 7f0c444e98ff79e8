//! `ndrisk import openacc|comma2k19`: end to end through the binary, read back with the library.
//!
//! The committed excerpts (fixtures/real/, attributed in fixtures/real/README.md) are tested unconditionally;
//! the full development samples (`NDRISK_REAL_DATA`, else `../shared/data/real` beside the repository) by the
//! `#[ignore]`d `real_data_*` tests, which `.ci/run` runs and which fail when the data is missing.

use crate::{ndrisk, repo, s};
use ndrisk::import::comma2k19::TRACK_ID_STRIDE;
use ndrisk::ingest::Trip;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn openacc_excerpt() -> PathBuf {
    repo().join("fixtures/real/openacc/short_setting__dynamic_part1_t315-350.csv")
}

fn comma_excerpt() -> PathBuf {
    repo().join("fixtures/real/comma2k19")
}

/// The real development data; a test that needs it is `#[ignore]`d (run by `.ci/run` with `--ignored
/// real_data`) and fails when it is missing rather than passing without running.
fn real_data() -> PathBuf {
    let p = crate::real_data_root();
    assert!(p.is_dir(), "real development data not found at {} (set NDRISK_REAL_DATA)", p.display());
    p
}

fn import(dataset: &str, input: &Path, out: &Path) -> (i32, String) {
    let o = ndrisk(&["import", dataset, &input.display().to_string(), "--out", &out.display().to_string()]);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    (o.status.code().unwrap_or(-1), stderr)
}

fn read(dir: &Path) -> Trip {
    ndrisk::ingest::csv::read_trip(dir, None).unwrap_or_else(|e| panic!("cannot read trip {}: {e}", dir.display()))
}

/// Trip folders (relative paths of folders holding ego.csv) under `root`, sorted.
fn trip_dirs(root: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n == "ego.csv") {
                let rel = d.strip_prefix(root).unwrap_or(&d).to_string_lossy().replace('\\', "/");
                out.push(rel);
            }
        }
    }
    out.sort();
    out
}

/// The raw OpenACC table: header names and rows of cells.
fn raw_openacc(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let mut lines = text.lines().skip(5);
    let names = lines.next().unwrap_or("").split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(str::to_string).collect()).collect();
    (names, rows)
}

#[test]
fn openacc_excerpt_gives_one_trip_per_pair_with_raw_values() {
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (code, stderr) = import("openacc", &openacc_excerpt(), out.path());
    assert_eq!(code, 0, "{stderr}");
    let stem = "short_setting__dynamic_part1_t315-350";
    let expected: Vec<String> = (1..=5).map(|i| format!("{stem}/{i}-{}", i + 1)).collect();
    assert_eq!(trip_dirs(out.path()), expected);

    let (names, rows) = raw_openacc(&openacc_excerpt());
    let col = |n: &str| names.iter().position(|h| h == n).unwrap_or_else(|| panic!("no column {n}"));
    let vehicles = ["SMART_TARGET", "MERCEDES_GLE450", "JAGUAR_I_PACE", "BMW_I3", "TESLA_MODELX", "TESLA_MODEL3"];
    for i in 1..=5usize {
        let f = i + 1;
        let trip = read(&out.path().join(format!("{stem}/{i}-{f}")));
        assert_eq!(trip.meta.id, format!("{stem}/{i}-{f}"));
        assert_eq!(trip.meta.vehicle, vehicles[f - 1]);
        assert_eq!(trip.meta.source, "openacc");
        assert!(trip.meta.notes.contains("Makridis") && trip.meta.notes.contains("103047"));
        assert_eq!(trip.ego.t.len(), 350);
        assert_eq!(trip.targets.len(), 350);
        assert!(trip.ego.adas.as_deref().is_some_and(|a| a.iter().all(|&x| x)), "ACC = 1 → adas all 1");
        assert!(trip.lanes.is_none());
        // Raw columns, row by row: t = Time, speed = Speed<f>, dx = IVS<i>, vx_rel = Speed<i> − Speed<f>.
        let (ct, cl, cf, cg) =
            (col("Time"), col(&format!("Speed{i}")), col(&format!("Speed{f}")), col(&format!("IVS{i}")));
        for (k, r) in rows.iter().enumerate() {
            let x = |c: usize| r[c].parse::<f64>().unwrap_or(f64::NAN);
            assert_eq!(trip.ego.t[k], x(ct), "row {}", k + 1);
            assert_eq!(trip.ego.speed[k], x(cf));
            assert_eq!(trip.targets.t[k], x(ct));
            assert_eq!(trip.targets.dx[k], x(cg));
            assert!((trip.targets.vx_rel[k] - (x(cl) - x(cf))).abs() < 1e-12);
            assert_eq!(trip.targets.dy[k], 0.0);
            assert_eq!(trip.targets.id[k], i as i64);
        }
        // Every follower in the excerpt brakes harder than 3 m/s² (fixtures/real/README.md).
        let amin = trip.ego.accel.as_deref().unwrap_or(&[]).iter().copied().fold(f64::INFINITY, f64::min);
        assert!(amin < -3.0, "{i}-{f}: hardest braking {amin}");
        // The 1 s slope at the hardest braking agrees with a plain centred difference over ±0.5 s.
        let accel = trip.ego.accel.as_deref().unwrap_or(&[]);
        let k = accel.iter().enumerate().fold(0, |m, (k, &a)| if a < accel[m] { k } else { m });
        if (5..345).contains(&k) {
            let diff = (trip.ego.speed[k + 5] - trip.ego.speed[k - 5]) / 1.0;
            assert!((accel[k] - diff).abs() < 1.0, "{i}-{f}: slope {} vs difference {diff}", accel[k]);
        }
    }
}

#[test]
fn openacc_gaps_at_or_below_zero_and_empty_cells_are_reported_and_only_target_rows_dropped() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let text = std::fs::read_to_string(openacc_excerpt()).unwrap_or_default();
    let (names, _) = raw_openacc(&openacc_excerpt());
    let g4 = names.iter().position(|h| h == "IVS4").unwrap_or(usize::MAX);
    // Data row 10 gets IVS4 = -0.25 (as at standstill), data row 20 an empty IVS4.
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(n, l)| {
            let mut cells: Vec<String> = l.split(',').map(str::to_string).collect();
            match n.checked_sub(6).map(|r| r + 1) {
                Some(10) => cells[g4] = "-0.25".into(),
                Some(20) => cells[g4] = String::new(),
                _ => {}
            }
            cells.join(",")
        })
        .collect();
    let file = dir.path().join("bad_gaps.csv");
    std::fs::write(&file, lines.join("\n") + "\n").unwrap_or_else(|e| panic!("{e}"));
    let out = dir.path().join("out");
    let (code, stderr) = import("openacc", &file, &out);
    assert_eq!(code, 3, "warnings → exit 3: {stderr}");
    assert!(stderr.contains("bad_gaps.csv: IVS4 row 10:") && stderr.contains("gap ≤ 0 m (first -0.25 m"), "{stderr}");
    assert!(stderr.contains("bad_gaps.csv: IVS4 row 20:") && stderr.contains("gap empty"), "{stderr}");
    let trip = read(&out.join("bad_gaps/4-5"));
    assert_eq!(trip.ego.t.len(), 350, "ego rows kept");
    assert_eq!(trip.targets.len(), 348, "two target rows dropped");
    assert!(trip.targets.dx.iter().all(|&d| d > 0.0));
    // The other pairs are untouched.
    assert_eq!(read(&out.join("bad_gaps/3-4")).targets.len(), 350);
    // --strict stops at the first warning.
    let strict_out = out.with_extension("strict");
    let o = ndrisk(&["--strict", "import", "openacc", &s(&file), "--out", &s(&strict_out)]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
#[ignore = "needs the real development data (../shared/data/real or NDRISK_REAL_DATA); .ci/run runs it"]
fn real_data_openacc_sample_files_import_with_expected_trips_and_warnings() {
    let real = real_data();
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (code, stderr) = import("openacc", &real.join("openacc"), out.path());
    assert_eq!(code, 3, "the sample files have empty cells and gaps ≤ 0: {stderr}");
    let mut expected: Vec<String> = Vec::new();
    for (stem, pairs) in [
        ("medium_setting__dynamic_part8", vec![1, 2, 3, 4]),
        ("no_ACC__handling_part22", vec![2, 3, 4, 5, 6, 7, 10]),
        ("short_setting__dynamic_part1", vec![1, 2, 3, 4, 5]),
    ] {
        expected.extend(pairs.iter().map(|i| format!("{stem}/{i}-{}", i + 1)));
    }
    expected.sort();
    assert_eq!(trip_dirs(out.path()), expected);
    // Vehicles without columns and the gaps ≤ 0 at standstill (data README: min gap −0.3 m) are reported.
    assert!(stderr.contains("vehicle 1 (SKODA_TARGET) has no columns"), "{stderr}");
    assert!(stderr.contains("vehicle 9 (TOYOTA_RAV4) has no columns"), "{stderr}");
    assert!(stderr.contains("no_ACC__handling_part22.csv: IVS7 row 2962:") && stderr.contains("gap ≤ 0 m"), "{stderr}");
    let t78 = read(&out.path().join("no_ACC__handling_part22/7-8"));
    assert!(t78.targets.dx.iter().all(|&d| d > 0.0));
    assert!(t78.ego.adas.as_deref().is_some_and(|a| a.iter().all(|&x| !x)), "ACC = 0 → adas all 0");
    assert_eq!(t78.ego.t.len(), 3200, "every row has the follower's speed, so every ego row is kept");
    // Times kept as in the file.
    assert_eq!(t78.ego.t.first().copied(), Some(5370.0));
    let t12 = read(&out.path().join("short_setting__dynamic_part1/1-2"));
    assert_eq!((t12.ego.t.len(), t12.targets.len()), (5497, 5497));
    assert_eq!(t12.meta.vehicle, "MERCEDES_GLE450");
}

/// Raw radar rows: (t, slot, new_track, d_rel).
fn raw_radar(path: &Path) -> Vec<(f64, i64, bool, f64)> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (
                c[1].parse().unwrap_or(f64::NAN),
                c[2].parse().unwrap_or(-1),
                c[6] == "1",
                c[3].parse().unwrap_or(f64::NAN),
            )
        })
        .collect()
}

/// The ids change exactly at `new_track` rows, stay unique per slot, and agree row by row with the raw file.
fn check_track_ids(trip: &Trip, raw: &[(f64, i64, bool, f64)]) {
    assert_eq!(trip.targets.len(), raw.len());
    let mut last: BTreeMap<i64, i64> = BTreeMap::new();
    let mut owner: BTreeMap<i64, i64> = BTreeMap::new();
    for (k, &(t, slot, new, d)) in raw.iter().enumerate() {
        let id = trip.targets.id[k];
        assert_eq!(trip.targets.t[k], t);
        assert_eq!(trip.targets.dx[k], d);
        assert_eq!(id / TRACK_ID_STRIDE, slot, "row {}: id {id} names its slot", k + 1);
        match last.get(&slot) {
            Some(&prev) if new => assert_ne!(id, prev, "row {}: new_track must give a new id", k + 1),
            Some(&prev) => assert_eq!(id, prev, "row {}: same track, same id", k + 1),
            None => {}
        }
        assert!(*owner.entry(id).or_insert(slot) == slot);
        if new && last.contains_key(&slot) {
            assert!(!last.values().any(|&v| v == id), "row {}: id {id} reused", k + 1);
        }
        last.insert(slot, id);
    }
}

/// Nearest in-lane (|dy| < 1.75 m, dx > 0) target id and gap at each radar time within [t0, t1].
fn leads(trip: &Trip, t0: f64, t1: f64) -> Vec<(f64, i64, f64)> {
    let tg = &trip.targets;
    let mut by_t: BTreeMap<u64, (f64, i64, f64)> = BTreeMap::new();
    for k in 0..tg.len() {
        // One radar cycle is ~50 ms; bin at 0.1 s so that every slot of a cycle is compared.
        if tg.t[k] < t0 || tg.t[k] > t1 || tg.dy[k].abs() >= 1.75 || tg.dx[k] <= 0.0 {
            continue;
        }
        let bin = (tg.t[k] * 10.0).floor() as u64;
        let e = by_t.entry(bin).or_insert((tg.t[k], tg.id[k], tg.dx[k]));
        if tg.dx[k] < e.2 {
            *e = (tg.t[k], tg.id[k], tg.dx[k]);
        }
    }
    by_t.into_values().collect()
}

fn check_lead_switch(trip: &Trip) {
    let before = leads(trip, 6.5, 7.7);
    let after = leads(trip, 8.1, 9.5);
    assert!(!before.is_empty() && !after.is_empty());
    let ids_before: BTreeSet<i64> = before.iter().map(|l| l.1).collect();
    let ids_after: BTreeSet<i64> = after.iter().map(|l| l.1).collect();
    // Before: the ≈ 42 m lead (reported by slots 530 and 536); after: one other track at ≈ 79 m.
    assert!(ids_before.iter().all(|id| [530, 536].contains(&(id / TRACK_ID_STRIDE))), "{ids_before:?}");
    assert_eq!(ids_after.len(), 1, "{after:?}");
    assert!(ids_before.is_disjoint(&ids_after), "the lead switch gives a new id");
    assert!(before.iter().all(|l| (40.0..45.0).contains(&l.2)), "{before:?}");
    assert!(after.iter().all(|l| (70.0..85.0).contains(&l.2)), "{after:?}");
    // No zero gap anywhere near the switch.
    assert!(leads(trip, 6.5, 9.5).iter().all(|l| l.2 > 20.0));
}

#[test]
fn comma2k19_excerpt_track_ids_and_lead_switch() {
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (code, stderr) = import("comma2k19", &comma_excerpt(), out.path());
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(trip_dirs(out.path()), ["rav4_seg40_t2-14"]);
    let trip = read(&out.path().join("rav4_seg40_t2-14"));
    assert_eq!(trip.meta.source, "comma2k19");
    assert!(trip.meta.notes.contains("MIT"));
    assert_eq!(trip.ego.t.len(), 995);
    assert!(trip.ego.t.windows(2).all(|w| w[1] > w[0]));
    assert!(trip.ego.adas.is_none() && trip.ego.steer.is_none());
    let raw = raw_radar(&comma_excerpt().join("rav4_seg40_t2-14_radar_tracks.csv"));
    check_track_ids(&trip, &raw);
    check_lead_switch(&trip);
}

#[test]
#[ignore = "needs the real development data (../shared/data/real or NDRISK_REAL_DATA); .ci/run runs it"]
fn real_data_comma2k19_segment() {
    let real = real_data();
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (code, stderr) = import("comma2k19", &real.join("comma2k19"), out.path());
    assert_eq!(code, 0, "{stderr}");
    let trip = read(&out.path().join("rav4_seg40"));
    assert_eq!(trip.ego.t.len(), 4974);
    let raw = raw_radar(&real.join("comma2k19/rav4_seg40_radar_tracks.csv"));
    check_track_ids(&trip, &raw);
    // Distinct ids = slots + restarts of slots already seen (computed from the raw file).
    let mut seen = BTreeSet::new();
    let mut expected = 0;
    for &(_, slot, new, _) in &raw {
        if seen.insert(slot) || new {
            expected += 1;
        }
    }
    let ids: BTreeSet<i64> = trip.targets.id.iter().copied().collect();
    assert_eq!(ids.len(), expected);
    check_lead_switch(&trip);
}

#[test]
fn import_usage_errors() {
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let o = out.path().join("logs").display().to_string();
    assert_eq!(ndrisk(&["import", "openacc", "/nonexistent/x.csv", "--out", &o]).status.code(), Some(2));
    assert_eq!(ndrisk(&["import", "nuscenes", "x", "--out", &o]).status.code(), Some(2));
    // A file that is not OpenACC: error, nothing written.
    let f = out.path().join("x.csv");
    std::fs::write(&f, "a,b\n1,2\n").unwrap_or_else(|e| panic!("{e}"));
    let r = ndrisk(&["import", "openacc", &f.display().to_string(), "--out", &o]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("x.csv"));
    assert!(!out.path().join("logs").exists(), "nothing written");
    // An --out that holds the input would be replaced with it: a usage error.
    let r = ndrisk(&["import", "openacc", &f.display().to_string(), "--out", &out.path().display().to_string()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("holds the input"));
    // A folder without comma2k19 segments holds nothing usable: a failure, as for every command (README "Exit
    // codes"; tests/cli/exit_codes.rs).
    let empty = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let r = ndrisk(&["import", "comma2k19", &empty.path().display().to_string(), "--out", &o]);
    assert_eq!(r.status.code(), Some(1));
}

/// Rows of a CSV file as maps column → text.
fn csv_rows(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let names: Vec<String> = r.headers().map(|h| h.iter().map(str::to_string).collect()).unwrap_or_default();
    r.records().flatten().map(|rec| names.iter().cloned().zip(rec.iter().map(str::to_string)).collect()).collect()
}

fn num(row: &BTreeMap<String, String>, col: &str) -> f64 {
    row.get(col).and_then(|s| s.parse().ok()).unwrap_or(f64::NAN)
}

/// docs/events.md §7: 1/TTC = (v_h − v_t)/D, THW = D/v_h, TM (eq. 3) = (D + v_t²/2a_t − v_h²/2a_h)/v_h with
/// a_h = a_t = 7 m/s². Computed here from the raw OpenACC columns, independently of takeover::risk.
fn hand_measures(d: f64, vh: f64, vt: f64) -> (f64, f64, f64) {
    let a = 7.0;
    ((vh - vt) / d, (d + vt * vt / (2.0 * a) - vh * vh / (2.0 * a)) / vh, d / vh)
}

/// Import `input` (one OpenACC file or a folder of them) with the ACC header off, extract, and check the event
/// model of docs/events.md §4 against the raw file (issue 10, "Must show"):
///
/// - every follower braking harder than 3 m/s² — a run of the imported acceleration below −0.5 m/s² whose
///   minimum is below −3 m/s² — has an onset of its own event in the 5 s up to its hardest point;
/// - no car-following event lasts longer than 60 s;
/// - gap, speeds, 1/TTC, TM and THW at every onset equal the hand computation from the raw columns of the file.
///
/// `import_code` is the import's exact exit code, which depends on the files: 0 for the committed excerpt, 3
/// for the full drives of the real data (files with rows the importer drops, each a warning).
///
/// Returns (follower brakings beyond 3 m/s², onsets checked by hand, longest car-following event in s).
fn openacc_braking_events(input: &Path, files: &[PathBuf], import_code: i32) -> (usize, usize, f64) {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    // With `adas` from the ACC header the extractor (rightly) takes no event from ACC drives. To study the
    // followers' braking, import without the ACC flag.
    let cfg = dir.path().join("no_adas.toml");
    std::fs::write(&cfg, "[import.openacc]\nuse_acc_header = false\n").unwrap_or_else(|e| panic!("{e}"));
    let (logs, ev) = (dir.path().join("logs"), dir.path().join("events"));
    let (cfg_s, logs_s, ev_s) = (cfg.display().to_string(), logs.display().to_string(), ev.display().to_string());
    let o = ndrisk(&["--config", &cfg_s, "import", "openacc", &input.display().to_string(), "--out", &logs_s]);
    crate::exit(&o, import_code, "import openacc");
    let o = ndrisk(&["extract", &logs_s, "--out", &ev_s]);
    crate::exit(&o, 0, "extract");
    let onsets = csv_rows(&ev.join("onsets.csv"));
    let events = csv_rows(&ev.join("events.csv"));
    let longest = events
        .iter()
        .filter(|e| e.get("kind").map(String::as_str) == Some("car_following"))
        .map(|e| num(e, "t_end") - num(e, "t_start"))
        .fold(0.0_f64, f64::max);
    assert!(longest <= 60.0, "a car-following event lasts {longest} s");

    let (mut brakings, mut checked) = (0, 0);
    for file in files {
        let stem = file.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        let (names, rows) = raw_openacc(file);
        let col = |n: &str| names.iter().position(|h| h == n).unwrap_or(usize::MAX);
        for id in trip_dirs(&logs).into_iter().filter(|d| d.starts_with(&format!("{stem}/"))) {
            let pair = id.rsplit('/').next().unwrap_or("");
            let (i, f): (usize, usize) = match pair.split_once('-') {
                Some((a, b)) => (a.parse().unwrap_or(0), b.parse().unwrap_or(0)),
                None => (0, 0),
            };
            let trip = read(&logs.join(&id));
            let (t, accel) = (&trip.ego.t, trip.ego.accel.as_deref().unwrap_or(&[]));
            let mine: Vec<_> = onsets.iter().filter(|r| r.get("trip") == Some(&id)).collect();
            // Runs of accel < −0.5 m/s² with a minimum below −3 m/s².
            let mut k = 0;
            let mut used = BTreeSet::new();
            while k < accel.len() {
                if accel[k] >= -0.5 {
                    k += 1;
                    continue;
                }
                let start = k;
                while k < accel.len() && accel[k] < -0.5 {
                    k += 1;
                }
                let kmin = (start..k).fold(start, |m, j| if accel[j] < accel[m] { j } else { m });
                if accel[kmin] >= -3.0 {
                    continue;
                }
                brakings += 1;
                let t_peak = t[kmin];
                let hit = mine.iter().find(|r| (t_peak - 5.0..=t_peak).contains(&num(r, "onset_t")));
                let hit = hit.unwrap_or_else(|| {
                    panic!(
                        "{id}: no onset in the 5 s before the {:.2} m/s² braking at {t_peak} s: {mine:?}",
                        accel[kmin]
                    )
                });
                let event = hit.get("event_id").cloned().unwrap_or_default();
                assert!(used.insert(event.clone()), "{id}: two brakings share event {event}");
            }
            // Every onset against the raw row nearest in time (the onset time is interpolated between samples;
            // the measures are those of the nearest sample, docs/events.md §7).
            for onset in &mine {
                let t_on = num(onset, "onset_t");
                let time = |r: &Vec<String>| r[col("Time")].parse::<f64>().unwrap_or(f64::NAN);
                let Some(row) = rows
                    .iter()
                    .min_by(|a, b| (time(a) - t_on).abs().total_cmp(&(time(b) - t_on).abs()))
                    .filter(|r| (time(r) - t_on).abs() <= 0.05 + 1e-9)
                else {
                    panic!("{id}: no row of the file within 0.05 s of onset_t {t_on}")
                };
                let x = |c: String| row.get(col(&c)).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
                let (d, vh, vt) = (x(format!("IVS{i}")), x(format!("Speed{f}")), x(format!("Speed{i}")));
                if d.is_nan() || d <= 0.0 {
                    continue; // the importer drops gaps ≤ 0 and empty cells; the onset took a neighbour
                }
                let (ittc, tm, thw) = hand_measures(d, vh, vt);
                for (name, want) in
                    [("gap", d), ("v_host", vh), ("v_target", vt), ("ittc", ittc), ("tm", tm), ("thw", thw)]
                {
                    let got = num(onset, name);
                    assert!(
                        (got - want).abs() <= 1e-6 * want.abs().max(1.0),
                        "{id} at {t_on} s: {name} = {got}, by hand {want}"
                    );
                }
                checked += 1;
            }
        }
    }
    (brakings, checked, longest)
}

#[test]
fn openacc_excerpt_every_hard_braking_is_an_onset_of_its_own_event_with_hand_computed_measures() {
    let file = openacc_excerpt();
    let (brakings, checked, longest) = openacc_braking_events(&file, std::slice::from_ref(&file), 0);
    println!(
        "OpenACC excerpt: {brakings} follower brakings beyond 3 m/s², {checked} onsets by hand, longest {longest} s"
    );
    // Every follower (vehicles 2…6) brakes harder than 3 m/s² once in the excerpt (fixtures/real/README.md).
    assert!(brakings >= 5, "{brakings}");
    assert!(checked >= brakings);
}

#[test]
#[ignore = "needs the real development data (../shared/data/real or NDRISK_REAL_DATA); .ci/run runs it"]
fn real_data_openacc_full_drives_every_hard_braking_is_an_onset_of_its_own_event() {
    let root = real_data().join("openacc");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&root)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    let (brakings, checked, longest) = openacc_braking_events(&root, &files, 3);
    println!(
        "OpenACC full drives: {brakings} follower brakings beyond 3 m/s², {checked} onsets by hand, longest {longest} s"
    );
    assert!(brakings >= 10, "{brakings}");
    assert!(checked >= brakings);
}

#[test]
fn comma2k19_excerpt_lead_switch_is_one_episode_boundary() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (logs, ev) = (dir.path().join("logs"), dir.path().join("events"));
    let (code, stderr) = import("comma2k19", &comma_excerpt(), &logs);
    assert_eq!(code, 0, "{stderr}");
    // The excerpt is 12 s of calm following (no braking): two episodes of ≈ 6 s, too short for the default 20 s
    // normal windows (docs/events.md §4). With 1 s windows each episode is cut from its start into windows,
    // so the episodes' extents show in the events table.
    let cfg = dir.path().join("short_windows.toml");
    std::fs::write(&cfg, "[events]\nnormal_window_s = 1.0\nalarm_window_s = 1.0\n").unwrap_or_else(|e| panic!("{e}"));
    let o = ndrisk(&[
        "--config",
        &cfg.display().to_string(),
        "extract",
        &logs.display().to_string(),
        "--out",
        &ev.display().to_string(),
    ]);
    crate::exit(&o, 0, "extract");
    let events: Vec<_> = csv_rows(&ev.join("events.csv"))
        .into_iter()
        .filter(|r| r.get("kind").map(String::as_str) == Some("car_following"))
        .collect();
    // Group consecutive windows into episodes (windows of one episode follow each other sample by sample; the
    // lead's track id may switch inside an episode, bridged): exactly two, switching near 7.9 s.
    let mut spans: Vec<(f64, f64, String, String)> = Vec::new(); // start, end, first lead id, last lead id
    for e in &events {
        let (t0, t1, id) = (num(e, "t_start"), num(e, "t_end"), e.get("lead_id").cloned().unwrap_or_default());
        match spans.last_mut() {
            Some(last) if t0 - last.1 < 0.3 => {
                last.1 = t1;
                last.3 = id;
            }
            _ => spans.push((t0, t1, id.clone(), id)),
        }
    }
    assert_eq!(spans.len(), 2, "two episodes: {spans:?}");
    assert_ne!(spans[0].3, spans[1].2, "a new lead across the boundary: {spans:?}");
    let near = |x: f64| (6.9..=8.8).contains(&x);
    assert!(near(spans[0].1) && near(spans[1].0), "one boundary near 7.9 s: {spans:?}");
    assert!(spans[1].0 >= spans[0].1, "{spans:?}");
    // Each episode lasts ≥ 5 s (its windows cover it up to a remainder shorter than one window).
    assert!(spans[0].1 - spans[0].0 >= 4.0 && spans[1].1 - spans[1].0 >= 4.0, "{spans:?}");
    for e in &events {
        let g = num(e, "min_thw");
        assert!(g.is_nan() || g > 0.0, "no zero gap: {e:?}");
    }
}
