//! Nothing a user owns is overwritten (issue 33, Deliver 1 and "Must show": one CLI test per data-loss case,
//! each proving the user's file is byte-identical afterwards and the exit code is README.md's "Exit codes" one):
//! warnings lists (`validate --warnings FILE`, `roc`'s `DIR/warnings.csv`), an `--out` inside the input, an events
//! folder holding a calibration or ROC that `extract` would delete; and a clean rerun leaves a header-only
//! warnings list, never the old rows.

use crate::{exit, ndrisk, repo, s, snap};
use std::path::{Path, PathBuf};

/// A copy of the fixture trip `fixtures/synth/csv/trip_0000` under `root/logs/trip_0000` (LOGS = `root/logs`).
fn logs(root: &Path) -> PathBuf {
    let from = repo().join("fixtures/synth/csv/trip_0000");
    let to = root.join("logs/trip_0000");
    std::fs::create_dir_all(&to).unwrap();
    for e in std::fs::read_dir(&from).unwrap().flatten() {
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
    root.join("logs")
}

/// `logs(root)` extracted into `root/ev`.
fn events(root: &Path) -> (PathBuf, PathBuf) {
    let logs = logs(root);
    let ev = root.join("ev");
    exit(&ndrisk(&["extract", &s(&logs), "--out", &s(&ev)]), 0, "extract");
    (logs, ev)
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const HEADER: &str = "file,channel,row,message\n";
const OLD_ROWS: &str = "file,channel,row,message\nold/ego.csv,ego,3,an old run's warning\n";

#[test]
fn validate_warnings_file_inside_logs_is_refused_and_the_trip_log_kept() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs(d.path());
    let before = snap(&logs);
    let ego = logs.join("trip_0000/ego.csv");
    let o = ndrisk(&["validate", &s(&logs), "--warnings", &s(&ego)]);
    exit(&o, 2, "validate --warnings LOGS/trip/ego.csv");
    assert!(stderr(&o).contains("inside LOGS"), "{}", stderr(&o));
    // Refused even with --replace: nothing is written inside an input.
    exit(&ndrisk(&["validate", &s(&logs), "--warnings", &s(&ego), "--replace"]), 2, "with --replace");
    // A new file inside LOGS too (it would be read as part of the logs).
    exit(&ndrisk(&["validate", &s(&logs), "--warnings", &s(&logs.join("w.csv"))]), 2, "new file in LOGS");
    assert_eq!(snap(&logs), before, "LOGS is byte-identical");
}

#[test]
fn validate_warnings_file_that_is_not_a_warnings_list_is_refused_unless_replace() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs(d.path());
    let notes = d.path().join("notes.txt");
    std::fs::write(&notes, "my notes\n").unwrap();
    let o = ndrisk(&["validate", &s(&logs), "--warnings", &s(&notes)]);
    exit(&o, 2, "validate --warnings notes.txt");
    assert!(stderr(&o).contains("is not an ndrisk warnings list"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&notes).unwrap(), b"my notes\n", "notes.txt is byte-identical");
    exit(&ndrisk(&["validate", &s(&logs), "--warnings", &s(&notes), "--replace"]), 0, "with --replace");
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), HEADER);
}

#[test]
fn validate_warnings_file_clean_rerun_is_header_only() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs(d.path());
    let list = d.path().join("problems.csv");
    std::fs::write(&list, OLD_ROWS).unwrap();
    exit(&ndrisk(&["validate", &s(&logs), "--warnings", &s(&list)]), 0, "clean validate");
    assert_eq!(std::fs::read_to_string(&list).unwrap(), HEADER, "no old rows");
}

#[test]
fn roc_never_overwrites_a_users_warnings_csv() {
    let d = tempfile::tempdir().unwrap();
    let (_, ev) = events(d.path());
    let out = d.path().join("roc");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("warnings.csv"), "my own table\n").unwrap();
    let o = ndrisk(&["roc", &s(&ev), "--out", &s(&out)]);
    exit(&o, 2, "roc --out DIR holding a user's warnings.csv");
    assert_eq!(std::fs::read(out.join("warnings.csv")).unwrap(), b"my own table\n");
    assert!(!out.join("roc.csv").exists(), "nothing written");
}

#[test]
fn roc_into_an_events_folder_never_overwrites_extracts_warnings_list() {
    let d = tempfile::tempdir().unwrap();
    let (_, ev) = events(d.path());
    // extract's list (written beside the set when it has warnings).
    std::fs::write(ev.join("warnings.csv"), OLD_ROWS).unwrap();
    let before = snap(&ev);
    let o = ndrisk(&["roc", &s(&ev), "--out", &s(&ev)]);
    exit(&o, 2, "roc ev --out ev over extract's warnings.csv");
    assert!(stderr(&o).contains("belongs to the output of `ndrisk extract`"), "{}", stderr(&o));
    assert_eq!(snap(&ev), before, "the events folder is byte-identical");
}

#[test]
fn roc_and_calibrate_clean_reruns_leave_header_only_warnings_lists() {
    let d = tempfile::tempdir().unwrap();
    let (_, ev) = events(d.path());
    let out = d.path().join("roc");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("warnings.csv"), OLD_ROWS).unwrap();
    exit(&ndrisk(&["roc", &s(&ev), "--out", &s(&out)]), 0, "clean roc");
    assert_eq!(std::fs::read_to_string(out.join("warnings.csv")).unwrap(), HEADER, "roc: no old rows");
    let cal = d.path().join("cal.toml");
    std::fs::write(d.path().join("cal.toml.warnings.csv"), OLD_ROWS).unwrap();
    exit(&ndrisk(&["calibrate", &s(&ev), "--out", &s(&cal)]), 0, "clean calibrate");
    let list = std::fs::read_to_string(d.path().join("cal.toml.warnings.csv")).unwrap();
    assert_eq!(list, HEADER, "calibrate: no old rows");
    // A calibrate's FILE.warnings.csv that is not a warnings list is refused, kept byte for byte.
    std::fs::write(d.path().join("cal.toml.warnings.csv"), "mine\n").unwrap();
    exit(&ndrisk(&["calibrate", &s(&ev), "--out", &s(&cal)]), 2, "calibrate over a user's FILE.warnings.csv");
    assert_eq!(std::fs::read(d.path().join("cal.toml.warnings.csv")).unwrap(), b"mine\n");
}

#[test]
fn import_out_inside_input_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    std::fs::copy(
        repo().join("fixtures/real/openacc/short_setting__dynamic_part1_t315-350.csv"),
        input.join("short_setting__dynamic_part1_t315-350.csv"),
    )
    .unwrap();
    let before = snap(&input);
    let o = ndrisk(&["import", "openacc", &s(&input), "--out", &s(&input.join("sub"))]);
    exit(&o, 2, "import openacc IN --out IN/sub");
    assert!(stderr(&o).contains("is inside the input"), "{}", stderr(&o));
    assert_eq!(snap(&input), before, "IN is byte-identical, nothing written into it");
}

/// `calibrate ev --out ev/cal.toml`, then `extract … --out ev`: refused naming the calibration's files.
#[test]
fn extract_refuses_to_delete_a_calibration_put_in_its_events_folder() {
    let d = tempfile::tempdir().unwrap();
    let (logs, ev) = events(d.path());
    exit(&ndrisk(&["calibrate", &s(&ev), "--out", &s(&ev.join("cal.toml"))]), 0, "calibrate into ev");
    let before = snap(&ev);
    // An up-to-date extract redoes nothing and deletes nothing (exit 0); one that replaces the set (`--force`, as
    // after a change of settings or logs) is refused.
    exit(&ndrisk(&["extract", &s(&logs), "--out", &s(&ev)]), 0, "up-to-date extract");
    assert_eq!(snap(&ev), before, "up to date: nothing touched");
    let o = ndrisk(&["extract", &s(&logs), "--out", &s(&ev), "--force"]);
    exit(&o, 2, "extract over an events folder holding a calibration");
    assert!(stderr(&o).contains("cal.toml"), "{}", stderr(&o));
    assert_eq!(snap(&ev), before, "the events folder and the calibration are byte-identical");
    exit(&ndrisk(&["extract", &s(&logs), "--out", &s(&ev), "--force", "--replace"]), 0, "with --replace");
    assert!(!ev.join("cal.toml").exists());
    // Its own set alone is still replaced without --replace.
    exit(&ndrisk(&["extract", &s(&logs), "--out", &s(&ev), "--force"]), 0, "rerun");
}

/// `roc ev --out ev`, then `extract … --out ev`: refused naming the ROC files.
#[test]
fn extract_refuses_to_delete_a_roc_put_in_its_events_folder() {
    let d = tempfile::tempdir().unwrap();
    let (logs, ev) = events(d.path());
    exit(&ndrisk(&["roc", &s(&ev), "--out", &s(&ev)]), 0, "roc into ev");
    let before = snap(&ev);
    let o = ndrisk(&["extract", &s(&logs), "--out", &s(&ev), "--force"]);
    exit(&o, 2, "extract over an events folder holding a ROC");
    assert!(stderr(&o).contains("roc.csv"), "{}", stderr(&o));
    assert_eq!(snap(&ev), before, "the events folder and the ROC are byte-identical");
}

#[test]
fn jobs_zero_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let logs = logs(d.path());
    let o = ndrisk(&["--jobs", "0", "validate", &s(&logs)]);
    exit(&o, 2, "--jobs 0");
    assert!(stderr(&o).contains("--jobs"), "{}", stderr(&o));
}
