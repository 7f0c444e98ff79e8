//! The exit-code matrix (README.md "Exit codes"): every command × a missing input path, a bad config, a bad flag,
//! a clean run and a run with warnings, each asserting the exact code (and for a missing path the message).
//! `synth` has no input and no warnings; `simulate` none but a calibration; `replay` with warnings: replay.rs.
//! Failures (exit 1) of extract and run: output_sets.rs. An input that holds nothing usable and a result the data
//! cannot support (not estimable) are 1 for every command: [`nothing_usable_and_not_estimable_exit_1`].

use crate::{exit, ndrisk, repo, s};
use std::path::Path;

/// Runs `args`, asserts the exact `code` and, when given, the last stderr line.
/// A path named on the command line that does not exist: exit 2, clap's message naming the argument and the path
/// first on stderr (the value parsers of `src/commands/args.rs`).
fn expect_missing(args: &[&str], what: &str, path: &str) {
    let o = ndrisk(args);
    exit(&o, 2, &args.join(" "));
    let err = String::from_utf8_lossy(&o.stderr);
    let want = format!("error: invalid value '{path}' for '{what}': no such file or folder");
    assert_eq!(err.lines().next(), Some(want.as_str()), "{args:?}");
}

fn expect(args: &[&str], code: i32, last_line: Option<&str>) {
    let o = ndrisk(args);
    exit(&o, code, &args.join(" "));
    if let Some(want) = last_line {
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().last(), Some(want), "{args:?}");
    }
}

#[test]
fn every_command_exits_2_on_a_missing_input_a_bad_config_and_a_bad_flag() {
    let d = tempfile::tempdir().unwrap();
    let out = s(&d.path().join("out"));
    let missing = "/nonexistent/ndrisk-input";
    let cal = s(&repo().join("fixtures/calibration/paper.toml"));
    let missing_cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["import", "openacc", missing, "--out", &out], "<INPUT>"),
        (vec!["validate", missing], "<LOGS>"),
        (vec!["extract", missing, "--out", &out], "<LOGS>"),
        (vec!["merge", missing, "--out", &out], "<DIR>..."),
        (vec!["calibrate", missing, "--out", &out], "<EVENTS_DIR>..."),
        (vec!["roc", missing, "--out", &out], "<EVENTS_DIR>..."),
        (vec!["simulate", "--scenario", "all", "--calibration", missing, "--out", &out], "--calibration <CALIBRATION>"),
        (vec!["replay", missing, "--calibration", &cal, "--out", &out], "<EVENTS_DIR>..."),
        (vec!["run", missing, "--out", &out], "[LOGS]"),
    ];
    for (args, what) in &missing_cases {
        expect_missing(args, what, missing);
    }
    assert!(!Path::new(&out).exists(), "nothing written");
    // A missing --calibration, --labels and --mapping are usage errors as well.
    let logs = s(&repo().join("fixtures/synth/csv"));
    expect_missing(&["extract", &logs, "--labels", missing, "--out", &out], "--labels <LABELS>", missing);
    expect_missing(&["validate", &logs, "--mapping", missing], "--mapping <MAPPING>", missing);

    let bad = d.path().join("bad.toml");
    std::fs::write(&bad, "[events]\nno_such_key = 1\n").unwrap();
    let bad = s(&bad);
    let all: Vec<Vec<&str>> = vec![
        vec!["synth", "--out", &out],
        vec!["import", "openacc", &logs, "--out", &out],
        vec!["validate", &logs],
        vec!["extract", &logs, "--out", &out],
        vec!["merge", &logs, "--out", &out],
        vec!["calibrate", &logs, "--out", &out],
        vec!["roc", &logs, "--out", &out],
        vec!["simulate", "--scenario", "all", "--out", &out],
        vec!["replay", &logs, "--calibration", &cal, "--out", &out],
        vec!["run", &logs, "--out", &out],
    ];
    for args in &all {
        let mut a = vec!["--config", bad.as_str()];
        a.extend(args);
        let o = ndrisk(&a);
        exit(&o, 2, &format!("bad config: {args:?}"));
        assert!(String::from_utf8_lossy(&o.stderr).contains("no_such_key"), "{args:?}");
        let mut a = args.clone();
        a.push("--no-such-flag");
        exit(&ndrisk(&a), 2, &format!("bad flag: {args:?}"));
    }
    assert!(!Path::new(&out).exists(), "nothing written");
}

#[test]
fn clean_runs_exit_0_and_runs_with_warnings_exit_3() {
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| s(&d.path().join(n));
    let trip = s(&repo().join("fixtures/synth/csv/trip_0000"));
    let cal = s(&repo().join("fixtures/calibration/paper.toml"));
    // Clean: every input used.
    expect(&["synth", "--trips", "1", "--format", "csv", "--out", &p("synth")], 0, None);
    expect(&["validate", &trip], 0, None);
    expect(&["extract", &trip, "--out", &p("ev")], 0, None);
    expect(&["merge", &p("ev"), "--out", &p("merged")], 0, None);
    expect(&["calibrate", &p("ev"), "--out", &p("cal.toml")], 0, None);
    expect(&["roc", &p("ev"), "--calibration", &p("cal.toml"), "--out", &p("roc")], 0, None);
    expect(&["simulate", "--scenario", "cut-in-1", "--out", &p("sim")], 0, None);
    expect(&["replay", &p("ev"), "--calibration", &cal, "--out", &p("replay")], 0, None);
    expect(&["import", "highd", &s(&repo().join("fixtures/highd")), "--out", &p("highd")], 0, None);
    expect(&["run", &trip, "--out", &p("run"), "--no-simulate", "--no-replay"], 0, None);
    // Warnings: a trip with a problem beside a good one (replay with warnings, exit 3: tests/cli/replay.rs).
    let logs = d.path().join("logs");
    for (name, speed) in [("good", None), ("negative", Some("-5"))] {
        let to = logs.join(name);
        std::fs::create_dir_all(&to).unwrap();
        for e in std::fs::read_dir(repo().join("fixtures/synth/csv/trip_0000")).unwrap().flatten() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
        if let Some(v) = speed {
            let ego = std::fs::read_to_string(to.join("ego.csv")).unwrap();
            let mut lines: Vec<String> = ego.lines().map(str::to_string).collect();
            let speed_col = lines[0].split(',').position(|c| c == "speed").unwrap();
            let mut cells: Vec<String> = lines[1].split(',').map(str::to_string).collect();
            cells[speed_col] = v.to_string();
            lines[1] = cells.join(",");
            std::fs::write(to.join("ego.csv"), lines.join("\n") + "\n").unwrap();
        }
    }
    expect(&["validate", &s(&logs)], 3, None);
    expect(&["extract", &s(&logs), "--out", &p("ev3")], 3, None);
    expect(&["merge", &p("ev3"), "--out", &p("merged3")], 3, None);
    // An event set with an onsets.csv row that cannot be parsed: the row is skipped, calibrate and roc warn.
    let ev_bad = d.path().join("ev_bad");
    std::fs::create_dir_all(&ev_bad).unwrap();
    for e in std::fs::read_dir(d.path().join("ev")).unwrap().flatten() {
        std::fs::copy(e.path(), ev_bad.join(e.file_name())).unwrap();
    }
    let onsets = std::fs::read_to_string(ev_bad.join("onsets.csv")).unwrap();
    std::fs::write(ev_bad.join("onsets.csv"), onsets + "garbage,row\n").unwrap();
    expect(&["calibrate", &s(&ev_bad), "--out", &p("cal_bad.toml")], 3, None);
    let listed = std::fs::read_to_string(d.path().join("cal_bad.toml.warnings.csv")).unwrap();
    assert_eq!(listed.lines().count(), 2, "{listed}");
    expect(&["roc", &s(&ev_bad), "--out", &p("roc_bad")], 3, None);
    expect(&["import", "commonroad", &s(&repo().join("fixtures/commonroad")), "--out", &p("cr")], 3, None);
    expect(&["run", &s(&logs), "--out", &p("run3"), "--no-simulate", "--no-replay"], 3, None);
    // `extract /nonexistent` (issue 27): the user typed it wrong.
    expect_missing(&["extract", "/nonexistent", "--out", &p("x")], "<LOGS>", "/nonexistent");
}

/// README "Exit codes" row 1, the two decisions: an input path that exists but holds nothing usable is 1 for every
/// command (not 2: the path was typed right); a result the data cannot support is 1 (not 3: the Slurm chain takes
/// 3 as done and would run roc and replay on a calibration that was not made), and nothing is written.
#[test]
fn nothing_usable_and_not_estimable_exit_1() {
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| s(&d.path().join(n));
    let empty = d.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let empty = s(&empty);
    let nothing: Vec<Vec<&str>> = vec![
        vec!["validate", &empty],
        vec!["extract", &empty, "--out", "OUT"],
        vec!["import", "openacc", &empty, "--out", "OUT"],
        vec!["import", "comma2k19", &empty, "--out", "OUT"],
        vec!["import", "commonroad", &empty, "--out", "OUT"],
        vec!["import", "highd", &empty, "--out", "OUT"],
        vec!["run", &empty, "--out", "OUT"],
    ];
    for (i, args) in nothing.iter().enumerate() {
        let out = p(&format!("out{i}"));
        let args: Vec<&str> = args.iter().map(|a| if *a == "OUT" { out.as_str() } else { a }).collect();
        expect(&args, 1, None);
        assert!(!Path::new(&out).exists(), "{args:?}: nothing published");
    }
    // One trip with no dangerous onset (the fixture's first trip): calibrate cannot estimate Table 1.
    let trip = s(&repo().join("fixtures/synth/csv/trip_0000"));
    expect(&["extract", &trip, "--out", &p("ev")], 0, None);
    let strict_onsets = d.path().join("min_onsets.toml");
    std::fs::write(&strict_onsets, "[calibrate]\nmin_onsets = 100000\n").unwrap();
    let o = ndrisk(&["--config", &s(&strict_onsets), "calibrate", &p("ev"), "--out", &p("cal.toml")]);
    exit(&o, 1, "calibrate, too few onsets");
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot calibrate from"), "{o:?}");
    assert!(!d.path().join("cal.toml").exists(), "no calibration written");
    // An event set without dangerous cases: roc cannot estimate a true-positive rate.
    let no_dangerous = d.path().join("no_dangerous.toml");
    std::fs::write(&no_dangerous, "[events]\ndangerous_decel_g = 2.0\n").unwrap();
    expect(&["--config", &s(&no_dangerous), "extract", &trip, "--out", &p("ev_normal")], 0, None);
    let o = ndrisk(&["roc", &p("ev_normal"), "--out", &p("roc")]);
    exit(&o, 1, "roc without dangerous cases");
    assert!(String::from_utf8_lossy(&o.stderr).contains("ROC needs dangerous"), "{o:?}");
    assert!(!d.path().join("roc/roc.csv").exists(), "no ROC written");
}
