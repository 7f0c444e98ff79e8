//! Every command's default output on the committed fixture (issue 33, "Must show": every command's default output
//! pinned by snapshot tests): stdout, stderr and the exit code of `validate`, `import` (highD), `extract`,
//! `merge`, `calibrate`, `roc`, `alarms`, `replay`, `simulate`, `synth` and `run`, with the temporary folder, the
//! repository path and the timings (throughput, merge time) redacted by insta filters. `cargo insta review` (or
//! `INSTA_UPDATE=always`) accepts a changed output after reading it.

use crate::repo;
use std::path::Path;
use std::process::Command;

/// Runs `ndrisk ARGS` in the repository (fixture paths relative to it) with a fixed clock and two threads, and
/// renders what it printed.
fn shown(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_ndrisk"))
        .args(["--jobs", "2"])
        .args(args)
        .current_dir(repo())
        .env("CI", "1")
        .env("SOURCE_DATE_EPOCH", "1700000000")
        .output()
        .unwrap_or_else(|e| panic!("cannot run ndrisk: {e}"));
    format!(
        "$ ndrisk {}\n--- stdout\n{}--- stderr\n{}--- exit {}\n",
        args.join(" "),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
        o.status.code().map_or("signal".to_string(), |c| c.to_string())
    )
}

/// The snapshot of `args` run with `tmp` as the temporary folder (shown as `[TMP]`).
fn snapshot(name: &str, tmp: &Path, args: &[&str]) {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_suffix(name);
    settings.set_prepend_module_to_snapshot(false);
    let tmp = tmp.canonicalize().unwrap_or_else(|_| tmp.to_path_buf());
    settings.add_filter(&regex_escape(&tmp.display().to_string()), "[TMP]");
    settings.add_filter(&regex_escape(&repo().display().to_string()), "[REPO]");
    settings.add_filter(r"throughput: .*", "throughput: [timing]");
    settings.add_filter(r"series rows in [0-9.]+ s \([0-9.]+ s per million series rows\)", "series rows in [timing]");
    settings.bind(|| insta::assert_snapshot!("default_output", shown(args)));
}

fn regex_escape(s: &str) -> String {
    s.chars().map(|c| if "\\.+*?()|[]{}^$#&-~".contains(c) { format!("\\{c}") } else { c.to_string() }).collect()
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// `DIR/ev`: the fixture's event set, and `DIR/cal.toml`: its calibration.
fn events_and_calibration(d: &Path) -> (String, String) {
    let (ev, cal) = (d.join("ev").display().to_string(), d.join("cal.toml").display().to_string());
    let o = Command::new(env!("CARGO_BIN_EXE_ndrisk"))
        .args(["extract", "fixtures/synth/csv", "--out", &ev])
        .current_dir(repo())
        .env("CI", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    let o = Command::new(env!("CARGO_BIN_EXE_ndrisk"))
        .args(["calibrate", &ev, "--out", &cal])
        .current_dir(repo())
        .env("CI", "1")
        .env("SOURCE_DATE_EPOCH", "1700000000")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    (ev, cal)
}

#[test]
fn validate() {
    let d = tmp();
    snapshot("validate", d.path(), &["validate", "fixtures/synth/csv"]);
}

#[test]
fn import() {
    let d = tmp();
    let out = d.path().join("imported").display().to_string();
    snapshot("import", d.path(), &["import", "highd", "fixtures/highd", "--out", &out]);
}

#[test]
fn extract() {
    let d = tmp();
    let out = d.path().join("ev").display().to_string();
    snapshot("extract", d.path(), &["extract", "fixtures/synth/csv", "--out", &out]);
}

#[test]
fn merge() {
    let d = tmp();
    let shard = |i: usize| {
        let out = d.path().join(format!("s{i}")).display().to_string();
        let o = Command::new(env!("CARGO_BIN_EXE_ndrisk"))
            .args(["extract", "fixtures/synth/csv", "--shard", &format!("{i}/2"), "--out", &out])
            .current_dir(repo())
            .env("CI", "1")
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0));
        out
    };
    let (a, b) = (shard(0), shard(1));
    let out = d.path().join("merged").display().to_string();
    snapshot("merge", d.path(), &["merge", &a, &b, "--out", &out]);
}

#[test]
fn calibrate() {
    let d = tmp();
    let (ev, _) = events_and_calibration(d.path());
    let out = d.path().join("calibration.toml").display().to_string();
    snapshot("calibrate", d.path(), &["calibrate", &ev, "--out", &out]);
}

#[test]
fn roc() {
    let d = tmp();
    let (ev, cal) = events_and_calibration(d.path());
    let out = d.path().join("roc").display().to_string();
    snapshot("roc", d.path(), &["roc", &ev, "--calibration", &cal, "--out", &out]);
}

#[test]
fn alarms() {
    let d = tmp();
    let (_, cal) = events_and_calibration(d.path());
    let out = d.path().join("alarms").display().to_string();
    snapshot("alarms", d.path(), &["alarms", "fixtures/synth/csv", "--calibration", &cal, "--out", &out]);
}

#[test]
fn replay() {
    let d = tmp();
    let (ev, _) = events_and_calibration(d.path());
    let out = d.path().join("replay").display().to_string();
    snapshot("replay", d.path(), &["replay", &ev, "--calibration", "fixtures/calibration/paper.toml", "--out", &out]);
}

#[test]
fn simulate() {
    let d = tmp();
    let out = d.path().join("sim").display().to_string();
    snapshot("simulate", d.path(), &["simulate", "--out", &out]);
}

#[test]
fn synth() {
    let d = tmp();
    let out = d.path().join("synth").display().to_string();
    snapshot("synth", d.path(), &["synth", "--trips", "2", "--seed", "7", "--out", &out]);
}

#[test]
fn run() {
    let d = tmp();
    let out = d.path().join("run").display().to_string();
    snapshot("run", d.path(), &["run", "fixtures/synth/csv", "--out", &out]);
}
