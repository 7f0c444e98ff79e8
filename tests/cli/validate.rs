//! `ndrisk validate` end to end (issue 2, "Must show": a test per bad input of docs/data-format.md "What `validate`
//! checks"): each bad trip
//! sits next to a clean one; the message names file, channel and row; the clean trip is still checked ("ok");
//! exit 3; `--strict` exits 1; never a panic.

#![allow(clippy::unwrap_used)]

use crate::ndrisk;
use ndrisk::ingest::mcap::{Compression, McapWriteOptions};
use ndrisk::ingest::{EgoChannel, LaneChannel, TargetChannel, TargetClass, Trip, TripMeta};
use std::path::Path;
use std::process::Output;

/// 20 s at 20 Hz: ego at 22 m/s accelerating gently, one lead 30 m ahead at 10 Hz, lanes at 10 Hz.
fn clean_trip(id: &str) -> Trip {
    let n = 400;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.05).collect();
    let speed: Vec<f64> = t.iter().map(|x| 22.0 + 0.2 * x).collect();
    let m = 200;
    let tt: Vec<f64> = (0..m).map(|i| i as f64 * 0.1 + 0.02).collect();
    Trip {
        meta: TripMeta {
            id: id.into(),
            vehicle: "test".into(),
            source: "cli test".into(),
            notes: String::new(),
            driver: None,
        },
        ego: EgoChannel {
            t: t.clone(),
            speed,
            accel: Some(vec![0.2; n]),
            brake: Some(vec![false; n]),
            brake_pressure: None,
            yaw_rate: Some(vec![0.0; n]),
            steer: None,
            adas: Some(vec![false; n]),
        },
        targets: TargetChannel {
            t: tt.clone(),
            id: vec![7; m],
            class: vec![TargetClass::Car; m],
            dx: vec![30.0; m],
            dy: vec![0.2; m],
            vx_rel: vec![0.0; m],
            ax_rel: None,
            width: Some(vec![1.8; m]),
            length: None,
        },
        lanes: Some(LaneChannel { t: tt, left: vec![1.8; m], right: vec![-1.7; m], quality: None }),
    }
}

/// A dataset with the clean trip `a_clean` (CSV) and `b_clean.mcap`, plus what `bad` adds under `dir`.
fn dataset(bad: impl FnOnce(&Path)) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    ndrisk::ingest::csv::write_trip(&d.path().join("a_clean"), &clean_trip("a_clean")).unwrap();
    ndrisk::ingest::mcap::write_trip(
        &d.path().join("b_clean.mcap"),
        &clean_trip("b_clean"),
        &McapWriteOptions::default(),
    )
    .unwrap();
    bad(d.path());
    d
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// Runs validate plain and `--strict`; checks exit codes, that `expect` appears in one line of the report, and
/// that the clean trips were still checked.
fn check_bad(bad: impl FnOnce(&Path), expect: &[&str]) {
    let d = dataset(bad);
    let root = d.path().display().to_string();
    let out = ndrisk(&["validate", &root]);
    let (so, se) = text(&out);
    assert_eq!(out.status.code(), Some(3), "stdout:\n{so}\nstderr:\n{se}");
    assert!(!se.contains("panicked") && !so.contains("panicked"), "{se}");
    assert!(so.lines().any(|l| expect.iter().all(|e| l.contains(e))), "no line with {expect:?} in:\n{so}");
    assert!(so.contains("a_clean: ok") && so.contains("b_clean.mcap: ok"), "clean trips not checked:\n{so}");
    assert!(so.contains("2 clean, 1 with problems"), "{so}");
    assert!(se.contains("warning:"), "{se}");

    let out = ndrisk(&["validate", "--strict", &root]);
    let (so, se) = text(&out);
    assert_eq!(out.status.code(), Some(1), "--strict: stdout:\n{so}\nstderr:\n{se}");
    assert!(!se.contains("panicked"), "{se}");
    assert!(se.lines().any(|l| expect.iter().all(|e| l.contains(e))), "--strict: no line with {expect:?} in:\n{se}");
}

fn write_csv(dir: &Path, name: &str, trip: &Trip) {
    ndrisk::ingest::csv::write_trip(&dir.join(name), trip).unwrap();
}

#[test]
fn clean_dataset_exits_0() {
    let d = dataset(|_| {});
    let out = ndrisk(&["validate", &d.path().display().to_string()]);
    let (so, se) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{so}\n{se}");
    assert!(so.contains("validated 2 trip(s): 2 clean, 0 with problems"), "{so}");
}

#[test]
fn missing_column() {
    check_bad(
        |d| {
            write_csv(d, "c_bad", &clean_trip("c_bad"));
            std::fs::write(d.join("c_bad/ego.csv"), "t,accel\n0,0\n0.05,0\n").unwrap();
        },
        &["c_bad/ego.csv", "ego", "missing column `speed`"],
    );
}

#[test]
fn a_speed_jump_of_minus_18_m_s2_is_flagged_at_its_row() {
    // From row 101 on the speed is 0.9 m/s lower: 22 + 0.2·4.95 = 22.99 m/s, then 22 + 0.2·5 − 0.9 = 22.1 m/s
    // 0.05 s later, −17.8 m/s² (a spike, or a cut-off number).
    check_bad(
        |d| {
            let mut t = clean_trip("c_bad");
            t.ego.speed[100..].iter_mut().for_each(|v| *v -= 0.9);
            write_csv(d, "c_bad", &t);
        },
        &["c_bad", "ego row 101", "speed jumps from 22.99 to 22.1 m/s in 0.05 s (-17.8 m/s²)"],
    );
}

#[test]
fn a_time_column_in_milliseconds_is_named() {
    check_bad(
        |d| {
            let mut t = clean_trip("c_bad");
            t.ego.t.iter_mut().for_each(|x| *x *= 1000.0);
            t.targets.t.iter_mut().for_each(|x| *x *= 1000.0);
            write_csv(d, "c_bad", &t);
        },
        &["c_bad", "ego", "`t` looks like milliseconds, not seconds", "t = \"ms\""],
    );
}

#[test]
fn a_semicolon_separated_file_names_the_delimiter() {
    check_bad(
        |d| {
            write_csv(d, "c_bad", &clean_trip("c_bad"));
            std::fs::write(d.join("c_bad/ego.csv"), "t;speed\n0;22\n0.05;22\n").unwrap();
        },
        &["c_bad/ego.csv", "missing column `t`", "separated by `;`, not by commas"],
    );
}

#[test]
fn wrong_type() {
    check_bad(
        |d| {
            write_csv(d, "c_bad", &clean_trip("c_bad"));
            let p = d.join("c_bad/targets.csv");
            let text = std::fs::read_to_string(&p).unwrap();
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            // Data row 5 is line 6; its dx (4th column) becomes text.
            let mut cells: Vec<String> = lines[5].split(',').map(String::from).collect();
            cells[3] = "thirty".into();
            lines[5] = cells.join(",");
            std::fs::write(&p, lines.join("\n") + "\n").unwrap();
        },
        &["c_bad/targets.csv", "targets row 5", "`dx`", "\"thirty\""],
    );
}

#[test]
fn nan_value() {
    check_bad(
        |d| {
            let mut t = clean_trip("c_bad");
            t.ego.speed[6] = f64::NAN;
            write_csv(d, "c_bad", &t);
        },
        &["c_bad/ego.csv", "ego row 7", "`speed` is NaN"],
    );
}

#[test]
fn non_monotonic_time() {
    check_bad(
        |d| {
            let mut t = clean_trip("c_bad");
            t.ego.t.swap(9, 10);
            write_csv(d, "c_bad", &t);
        },
        &["c_bad/ego.csv", "ego row 11", "not strictly increasing"],
    );
}

#[test]
fn non_monotonic_time_in_mcap() {
    check_bad(
        |d| {
            let mut t = clean_trip("c_bad");
            t.lanes.as_mut().unwrap().t.swap(3, 4);
            ndrisk::ingest::mcap::write_trip(&d.join("c_bad.mcap"), &t, &McapWriteOptions::default()).unwrap();
        },
        &["c_bad.mcap", "lanes row 5", "not strictly increasing"],
    );
}

#[test]
fn truncated_mcap() {
    check_bad(
        |d| {
            let p = d.join("c_bad.mcap");
            let o = McapWriteOptions { chunk_size: 4096, ..Default::default() };
            ndrisk::ingest::mcap::write_trip(&p, &clean_trip("c_bad"), &o).unwrap();
            let bytes = std::fs::read(&p).unwrap();
            std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        },
        &["c_bad.mcap", "MCAP file is damaged"],
    );
}

#[test]
fn corrupt_chunk_crc() {
    check_bad(
        |d| {
            let p = d.join("c_bad.mcap");
            let o = McapWriteOptions { compression: Compression::None, ..Default::default() };
            ndrisk::ingest::mcap::write_trip(&p, &clean_trip("c_bad"), &o).unwrap();
            let mut bytes = std::fs::read(&p).unwrap();
            // The last ego message's speed digit (inside the last chunk; the summary holds no messages).
            let pos = bytes.windows(9).rposition(|w| w == b"\"speed\":2").unwrap();
            bytes[pos + 8] = b'3';
            std::fs::write(&p, &bytes).unwrap();
        },
        &["c_bad.mcap", "MCAP file is damaged", "CRC"],
    );
}

#[test]
fn empty_csv_file() {
    check_bad(
        |d| {
            write_csv(d, "c_bad", &clean_trip("c_bad"));
            std::fs::write(d.join("c_bad/ego.csv"), "").unwrap();
        },
        &["c_bad/ego.csv", "ego", "empty"],
    );
}

#[test]
fn empty_mcap_file() {
    check_bad(|d| std::fs::write(d.join("c_bad.mcap"), b"").unwrap(), &["c_bad.mcap", "empty"]);
}

#[test]
fn gap_not_positive() {
    check_bad(
        |d| {
            let mut t = clean_trip("c_bad");
            t.targets.dx[2] = -0.5;
            write_csv(d, "c_bad", &t);
        },
        &["c_bad/targets.csv", "targets row 3: target id 7 overlaps the ego: gap dx = -0.50 m, dy = 0.20 m"],
    );
}

/// Import the CommonRoad scenarios in `input` and validate the result: the targets behind each ego are ordinary
/// targets, so no trip has a problem; a target planted on top of the ego in its lane is still reported.
fn commonroad_validates_clean(input: &Path) {
    let d = tempfile::tempdir().unwrap();
    let logs = d.path().join("logs");
    let o = ndrisk(&["import", "commonroad", &crate::s(input), "--out", &crate::s(&logs)]);
    crate::exit(&o, 3, "import commonroad (vehicles entering and leaving are reported)");
    let o = ndrisk(&["validate", &crate::s(&logs)]);
    crate::exit(&o, 0, "validate");
    let out = String::from_utf8_lossy(&o.stdout);
    let last = out.lines().last().unwrap();
    assert!(last.ends_with(" clean, 0 with problems (0 problem(s))"), "{last}");
    // Plant an overlap: the first target row of the first trip moved on top of the ego.
    let trip = out.lines().next().unwrap().split(':').next().unwrap().to_string();
    let targets = Path::new(&trip).join("targets.csv");
    let text = std::fs::read_to_string(&targets).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let (ix, iy) = (header.iter().position(|c| *c == "dx").unwrap(), header.iter().position(|c| *c == "dy").unwrap());
    let mut row: Vec<String> = lines[1].split(',').map(str::to_string).collect();
    row[ix] = "-1.25".into();
    row[iy] = "0.1".into();
    lines[1] = row.join(",");
    std::fs::write(&targets, lines.join("\n") + "\n").unwrap();
    let o = ndrisk(&["validate", &crate::s(&logs)]);
    crate::exit(&o, 3, "validate with a planted overlap");
    let out = String::from_utf8_lossy(&o.stdout);
    let hit: Vec<&str> = out.lines().filter(|l| l.contains("overlaps the ego")).collect();
    assert_eq!(hit.len(), 1, "{out}");
    assert!(hit[0].contains(&format!("{}: targets row 1: target id ", targets.display())), "{}", hit[0]);
    assert!(hit[0].contains("overlaps the ego: gap dx = -1.25 m, dy = 0.10 m"), "{}", hit[0]);
    assert!(out.lines().last().unwrap().ends_with(" 1 with problems (1 problem(s))"), "{out}");
}

#[test]
fn commonroad_import_validates_clean_and_a_planted_overlap_is_reported() {
    commonroad_validates_clean(&crate::repo().join("fixtures/commonroad"));
}

#[test]
#[ignore = "needs the real development data (../shared/data/real or NDRISK_REAL_DATA); .ci/run runs it"]
fn real_data_commonroad_windows_validate_clean() {
    let dir = crate::real_data_root().join("commonroad");
    assert!(dir.is_dir(), "real development data not found at {} (set NDRISK_REAL_DATA)", dir.display());
    commonroad_validates_clean(&dir);
}

#[test]
fn speed_in_kmh() {
    check_bad(
        |d| {
            let mut t = clean_trip("c_bad");
            t.ego.speed.iter_mut().for_each(|v| *v *= 3.6);
            write_csv(d, "c_bad", &t);
        },
        &["c_bad/ego.csv", "ego row 1", "looks like km/h"],
    );
}

#[test]
fn no_trips_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let out = ndrisk(&["validate", &d.path().display().to_string()]);
    let (_, se) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{se}");
    assert!(se.contains("no trips"), "{se}");
}

#[test]
fn mapping_that_renames_the_ego_file_is_used_to_find_trips() {
    let d = tempfile::tempdir().unwrap();
    write_csv(d.path(), "renamed", &clean_trip("renamed"));
    std::fs::rename(d.path().join("renamed/ego.csv"), d.path().join("renamed/can.csv")).unwrap();
    let mapping = d.path().join("mapping.toml");
    std::fs::write(&mapping, "[ego]\nfile = \"can.csv\"\n").unwrap();
    let root = d.path().display().to_string();
    let out = ndrisk(&["validate", &root, "--mapping", &mapping.display().to_string()]);
    let (so, se) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{so}\n{se}");
    assert!(so.contains("renamed: ok") && so.contains("validated 1 trip(s)"), "{so}");
    // Without the mapping there is no trip folder, and the message says what one is.
    let out = ndrisk(&["validate", &root]);
    let (_, se) = text(&out);
    assert_ne!(out.status.code(), Some(0));
    assert!(se.contains("a folder with ego.csv or an .mcap file"), "{se}");
}
