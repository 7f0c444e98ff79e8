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

/// A copy of the committed fixture trip `trip_0000` under `dir/name`.
fn fixture_trip(dir: &Path, name: &str) -> std::path::PathBuf {
    let from = crate::repo().join("fixtures/synth/csv/trip_0000");
    let to = dir.join(name);
    std::fs::create_dir_all(&to).unwrap();
    for f in ["ego.csv", "targets.csv", "lanes.csv", "trip.toml"] {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
    to
}

/// `text` without its last line, and that line.
fn split_last(text: &str) -> (&str, &str) {
    let body = text.strip_suffix('\n').unwrap_or(text);
    let i = body.rfind('\n').unwrap();
    (&body[..=i], &body[i + 1..])
}

#[test]
fn a_canonical_csv_cut_inside_its_last_number_drops_the_row_with_a_warning() {
    // The last row of ego.csv (`t,speed`) loses the end of its speed (`25.99` → `2`) and its line break, as an
    // interrupted copy leaves it. Read as a value it would be a −480 m/s² step (validate flags that once a line
    // break follows); read as what it is, the row is dropped with a warning naming file and row.
    let d = dataset(|d| {
        let mut t = clean_trip("c_bad");
        (t.ego.accel, t.ego.brake, t.ego.yaw_rate, t.ego.adas) = (None, None, None, None);
        write_csv(d, "c_bad", &t);
    });
    let ego = d.path().join("c_bad/ego.csv");
    let text = std::fs::read_to_string(&ego).unwrap();
    let (body, last) = split_last(&text);
    let cut = format!("{body}{},2", last.split(',').next().unwrap());
    let rows = body.lines().count(); // header + data rows before the cut one
    std::fs::write(&ego, &cut).unwrap();
    let root = d.path().display().to_string();
    let elsewhere = tempfile::tempdir().unwrap();
    let list = elsewhere.path().join("w.csv");
    let out = ndrisk(&["validate", &root, "--warnings", &list.display().to_string()]);
    let (so, se) = text_of(&out);
    assert_eq!(out.status.code(), Some(3), "{so}\n{se}");
    let expect =
        format!("c_bad/ego.csv: ego row {rows}: the file ends inside this row (truncated?): the row is dropped");
    assert!(so.contains(&expect), "{so}");
    assert!(!so.contains("speed jumps"), "the cut value was read:\n{so}");
    let csv = std::fs::read_to_string(&list).unwrap();
    assert!(csv.lines().any(|l| l.contains("c_bad/ego.csv,ego,") && l.contains("(truncated?)")), "{csv}");
    // The same row with its line break is a value: flagged as a jump (the test has teeth).
    std::fs::write(&ego, format!("{cut}\n")).unwrap();
    let (so, _) = text_of(&ndrisk(&["validate", &root]));
    assert!(so.contains("speed jumps") && !so.contains("truncated?"), "{so}");
    // A partial row with fewer fields is dropped the same way, not an error.
    std::fs::write(&ego, format!("{body}{}", &last[..3])).unwrap();
    let (so, _) = text_of(&ndrisk(&["validate", &root]));
    assert!(so.contains(&expect), "{so}");
}

#[test]
fn extract_of_a_truncated_canonical_csv_has_no_event_from_the_cut_row() {
    let d = tempfile::tempdir().unwrap();
    let (whole, cut) = (d.path().join("whole"), d.path().join("cut"));
    let a = fixture_trip(&whole, "trip_0000");
    let b = fixture_trip(&cut, "trip_0000");
    let text = std::fs::read_to_string(a.join("ego.csv")).unwrap();
    let (body, last) = split_last(&text);
    std::fs::write(a.join("ego.csv"), body).unwrap();
    // `1103.0827,9.73,…` cut inside its speed: `1103.0827,9`.
    std::fs::write(b.join("ego.csv"), format!("{body}{}", &last[..last.find('.').unwrap() + 7])).unwrap();
    let rows = body.lines().count();
    let (ea, eb) = (d.path().join("ev_whole"), d.path().join("ev_cut"));
    let o = ndrisk(&["extract", &crate::s(&whole), "--out", &crate::s(&ea)]);
    crate::exit(&o, 0, "extract of the whole rows");
    let o = ndrisk(&["extract", &crate::s(&cut), "--out", &crate::s(&eb)]);
    crate::exit(&o, 3, "extract of the cut file");
    let (_, se) = text_of(&o);
    let expect = format!("trip_0000/ego.csv: ego row {rows}: the file ends inside this row (truncated?)");
    assert!(se.contains(&expect), "{se}");
    let list = std::fs::read_to_string(eb.join("warnings.csv")).unwrap();
    assert!(list.lines().any(|l| l.contains("trip_0000/ego.csv,ego,") && l.contains("(truncated?)")), "{list}");
    for f in ["events.csv", "onsets.csv"] {
        let (x, y) = (std::fs::read(ea.join(f)).unwrap(), std::fs::read(eb.join(f)).unwrap());
        assert!(x == y, "{f}: the cut row changed the events");
    }
}

#[test]
fn a_header_field_that_is_an_optional_column_but_for_case_is_named() {
    let d = dataset(|d| write_csv(d, "c_bad", &clean_trip("c_bad")));
    let ego = d.path().join("c_bad/ego.csv");
    let text = std::fs::read_to_string(&ego).unwrap();
    let (head, rest) = text.split_once('\n').unwrap();
    std::fs::write(&ego, format!("{}\n{rest}", head.replace("adas", "ADAS").replace("brake,", "Brake,"))).unwrap();
    let out = ndrisk(&["validate", &d.path().display().to_string()]);
    let (so, se) = text_of(&out);
    assert_eq!(out.status.code(), Some(3), "{so}\n{se}");
    for (field, column) in [("ADAS", "adas"), ("Brake", "brake")] {
        let expect = format!(
            "c_bad/ego.csv: ego: header field `{field}` is not read: the optional column is `{column}` (column \
             names are case-sensitive); rename it to read it"
        );
        assert!(so.contains(&expect), "{so}");
    }
}

fn text_of(o: &Output) -> (String, String) {
    text(o)
}
