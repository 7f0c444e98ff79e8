//! `ndrisk run` end to end (issue 4, "Must show: CI regression on fixtures"):
//! - with no LOGS it runs on the committed fixture dataset (fixtures/synth/csv) and its `calibration.toml` and
//!   `roc.csv` equal the committed `fixtures/expected/` files byte for byte (SOURCE_DATE_EPOCH fixed);
//! - `--jobs 1` and `--jobs 2` give the same bytes for those files, the report page and every figure;
//! - the report is one self-contained page (no external requests, no scripts).
//!
//! Regenerate the expected files after an intended change: see fixtures/README.md ("Expected outputs of
//! `ndrisk run`").

#![allow(clippy::unwrap_used)]

use crate::exit;
use std::path::{Path, PathBuf};
use std::process::Output;

/// Fixed creation time of the calibration (any value works; the expected files were made with this one).
const EPOCH: &str = "1700000000";

fn ndrisk(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ndrisk"))
        .args(args)
        .env("CI", "1")
        .env("SOURCE_DATE_EPOCH", EPOCH)
        .env_remove("NDRISK_FIXTURES")
        .output()
        .unwrap_or_else(|e| panic!("cannot run ndrisk: {e}"))
}

fn expected_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/expected")
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()))
}

/// Files compared between the two `--jobs` runs (relative to DIR): all of them are path-free.
fn compared(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        ["calibration.toml", "calibration.report.json", "roc.csv", "report.html"].map(String::from).to_vec();
    let mut figs: Vec<String> = std::fs::read_dir(dir.join("figures"))
        .unwrap_or_else(|e| panic!("no figures in {}: {e}", dir.display()))
        .map(|e| format!("figures/{}", e.unwrap().file_name().to_string_lossy()))
        .collect();
    figs.sort();
    v.extend(figs);
    v
}

#[test]
fn run_on_fixture_matches_expected_files_for_any_jobs() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("jobs1"), tmp.path().join("jobs2"));
    let (sa, sb) = (a.display().to_string(), b.display().to_string());
    exit(&ndrisk(&["--jobs", "1", "run", "--out", &sa]), 0, "run --jobs 1");
    exit(&ndrisk(&["--jobs", "2", "run", "--out", &sb]), 0, "run --jobs 2");

    // Any --jobs: identical bytes.
    let files = compared(&a);
    assert!(files.iter().filter(|f| f.ends_with(".svg")).count() >= 4, "figures: {files:?}");
    for f in &files {
        assert!(read(&a.join(f)) == read(&b.join(f)), "{f} differs between --jobs 1 and --jobs 2");
    }

    // Regression against the committed expected outputs.
    for f in ["calibration.toml", "roc.csv"] {
        let exp = expected_dir().join(f);
        let got = read(&a.join(f));
        assert!(
            read(&exp) == got,
            "{f} differs from {} — if the change is intended, regenerate with the command in fixtures/README.md \
             (section \"Expected outputs of `ndrisk run`\"); got:\n{}",
            exp.display(),
            String::from_utf8_lossy(&got).lines().take(20).collect::<Vec<_>>().join("\n")
        );
    }

    // The page is self-contained: figures inlined, nothing fetched, no scripts.
    let html = String::from_utf8(read(&a.join("report.html"))).unwrap();
    for needle in ["<script", "<link", "src=\"http", "href=\"http", "url("] {
        assert!(!html.contains(needle), "report.html contains {needle}");
    }
    for id in ["summary", "calibration", "roc", "examples"] {
        assert!(html.contains(&format!("id=\"{id}\"")), "report.html lacks section {id}");
    }
    assert!(html.contains("Table 1") && html.matches("<svg").count() >= 4);
    // A second run into the same folder publishes it whole again (docs/reliability.md "Output sets"): the
    // previous events are found up to date, every compared file is the same, nothing names the staging folder,
    // and no staging folder, old folder or lock is left beside it.
    let before: Vec<Vec<u8>> = files.iter().map(|f| read(&b.join(f))).collect();
    let again = ndrisk(&["--jobs", "2", "run", "--out", &sb]);
    exit(&again, 0, "second run --jobs 2");
    let stdout = String::from_utf8_lossy(&again.stdout);
    assert!(stdout.contains("up to date: ") && !stdout.contains("staging"), "{stdout}");
    for (f, old) in files.iter().zip(&before) {
        assert!(&read(&b.join(f)) == old, "{f} changed in the second run");
    }
    for f in ["summary.json", "report.html", "roc_summary.json", "replay/replay_summary.json", "simulate/summary.json"]
    {
        let text = String::from_utf8_lossy(&read(&b.join(f))).into_owned();
        assert!(!text.contains(".staging-"), "{f} names a staging path");
    }
    let replay = String::from_utf8_lossy(&read(&b.join("replay/replay_summary.json"))).into_owned();
    assert!(replay.contains(&format!("{sb}/events")) && replay.contains(&format!("{sb}/calibration.toml")), "{replay}");
    let left: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "leftovers beside the run folders: {left:?}");

    let summary: serde_json::Value = serde_json::from_slice(&read(&a.join("summary.json"))).unwrap();
    let stages = summary["stages"].as_array().unwrap();
    for st in ["extract", "calibrate", "roc"] {
        assert!(stages.iter().any(|s| s["stage"] == st && s["status"] == "done"), "stage {st} not done: {stages:?}");
    }
}

#[test]
fn run_without_logs_and_without_fixtures_is_a_usage_error() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("nope");
    let out = ndrisk(&["run", &missing.display().to_string(), "--out", &tmp.path().join("o").display().to_string()]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("does not exist"));
}
