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
    assert!(String::from_utf8_lossy(&out.stderr).contains("for '[LOGS]': no such file or folder"));
}

/// The run's final block (stage table, thresholds, AUCs, verdict, report path), the settings that differ from
/// the defaults on record (calibration provenance, summary.json, report header), and `-q`.
#[test]
fn run_ends_with_its_final_block_and_records_non_default_settings() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, "[events]\ndangerous_decel_g = 0.35\n").unwrap();
    let out = tmp.path().join("run");
    let logs = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/synth/csv");
    let args = |quiet: bool| {
        let mut a = vec!["--config".to_string(), cfg.display().to_string()];
        if quiet {
            a.push("-q".into());
        }
        a.extend(
            ["run", &logs.display().to_string(), "--out", &out.display().to_string(), "--no-simulate"]
                .map(String::from),
        );
        a.push("--no-replay".into());
        a
    };
    let a = args(false);
    let o = ndrisk(&a.iter().map(String::as_str).collect::<Vec<_>>());
    exit(&o, 0, "run");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    let start = lines.iter().position(|l| l.starts_with("run of ")).unwrap();
    let block = &lines[start..];
    assert_eq!(block[0], "run of fixtures/synth/csv:", "LOGS relative to the working directory");
    assert!(block[1].starts_with("  extract    done     "), "{stdout}");
    assert_eq!(block[2], "  calibrate  done     calibration.toml");
    assert_eq!(block[3], "  roc        done     roc.csv, roc_summary.json");
    assert_eq!(block[4], "  simulate   skipped  --no-simulate");
    assert_eq!(block[5], "  replay     skipped  --no-replay");
    assert_eq!(block[6], "  alarms     done     alarms.csv, alarms_summary.json");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("calibration.report.json")).unwrap()).unwrap();
    let pr = &rep["calibration"]["potential_risk"];
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    assert!(block[7].starts_with("  calibrated from "), "{stdout}");
    assert_eq!(
        block[10],
        format!(
            "    potential risk (TM, s): PR1 / PR2 / PR3 = {:.2} / {:.2} / {:.2}",
            f(&pr["tm_pr1"]),
            f(&pr["tm_pr2"]),
            f(&pr["tm_pr3"])
        )
    );
    let roc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("roc_summary.json")).unwrap()).unwrap();
    let ends: Vec<String> = roc["detectors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| format!("{} {:.3}", d["detector"].as_str().unwrap(), f(&d["support"]["fpr_max"])))
        .collect();
    assert!(block[11].starts_with("    speed dependence (naive OLS t-test: 2 recordings"), "{stdout}");
    assert_eq!(
        block[12],
        "    intervals: onset bootstrap, 2 recordings: clusters ignored (a cluster bootstrap needs 5)"
    );
    assert!(block[13].starts_with("  ROC of "), "{stdout}");
    assert_eq!(block[14], format!("    curves end at FPR: {}", ends.join(", ")));
    assert!(block[15].starts_with("    primary comparison (in sample, 2 clusters)"), "{stdout}");
    // The fixture's 2 recordings are 2 clusters: no significance verdict, no out-of-sample folds.
    assert_eq!(block[17], format!("    verdict (in sample): {}", roc["delong"]["risk_vs_ttc"].as_str().unwrap()));
    assert!(block[17].contains("not testable: 2 clusters"), "{stdout}");
    assert_eq!(
        block.last().unwrap(),
        &format!("report: {} (summary.json beside it)", out.join("report.html").display())
    );

    // Settings on record.
    let changed = "events.dangerous_decel_g = 0.35";
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["settings"], serde_json::json!([changed]));
    let cal = std::fs::read_to_string(out.join("calibration.toml")).unwrap();
    assert!(cal.contains(&format!("notes = \"settings that differ from the defaults: {changed}\"")), "{cal}");
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(page.contains(&format!("<p class=\"settings\">settings that differ from the defaults: {changed}</p>")));

    // -q: nothing but errors.
    let a = args(true);
    let o = ndrisk(&a.iter().map(String::as_str).collect::<Vec<_>>());
    exit(&o, 0, "run -q");
    assert_eq!((o.stdout.len(), String::from_utf8_lossy(&o.stderr).into_owned()), (0, String::new()));
}

/// README "Exit codes" (0 of N): a run whose replay stage replays none of its events marks the stage failed on
/// stdout and in `summary.json`, publishes no replay folder, and exits 1 with the stage named last on stderr; the
/// other stages' outputs are there.
#[test]
fn run_whose_replay_replays_0_of_n_events_marks_the_stage_failed_and_exits_1() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    // Every fixture event is shorter than 1000 s: replay skips all of them.
    std::fs::write(&cfg, "[replay]\nmin_event_s = 1000.0\n").unwrap();
    let out = tmp.path().join("run");
    let o =
        ndrisk(&["--config", &cfg.display().to_string(), "run", "--out", &out.display().to_string(), "--no-simulate"]);
    exit(&o, 1, "run with a replay of 0 of N");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let line = stdout.lines().find(|l| l.starts_with("  replay ")).unwrap_or_else(|| panic!("{stdout}"));
    assert!(line.starts_with("  replay     FAILED   replayed 0 of "), "{line}");
    let stderr = String::from_utf8_lossy(&o.stderr);
    let last = stderr.rfind("stage(s) failed").unwrap_or_else(|| panic!("{stderr}"));
    assert!(stderr[last..].contains("replay: replayed 0 of "), "{stderr}");
    let sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let replay = sum["stages"].as_array().unwrap().iter().find(|s| s["stage"] == "replay").unwrap();
    assert_eq!(replay["status"], "failed");
    assert!(replay["detail"].as_str().unwrap().contains("min_event_s = 1000 s"), "{replay}");
    assert!(!out.join("replay").exists(), "no replay folder is published");
    for f in ["calibration.toml", "roc.csv", "report.html", "events/events.parquet"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
}
