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
    let cases: [(&str, &[&str], &str); 6] = [
        ("[synth]\ndt_s = 0.0\n", &["synth", "--out", &out], "[synth] dt_s = 0"),
        ("[synth]\ndt_s = 1e-7\n", &["synth", "--out", &out], "[synth] dt_s = 1e-7"),
        ("[events]\nbridge_s = nan\n", &["extract", "logs", "--out", &out], "[events] bridge_s = NaN"),
        (
            "[calibrate.bootstrap]\nreplicates = 1000000000000\n",
            &["calibrate", "ev", "--out", &out],
            "[calibrate.bootstrap] replicates = 1000000000000",
        ),
        ("[simulate.lateral.mpc]\nnp = 100000\n", &["simulate", "--out", &out], "[simulate.lateral.mpc] np = 100000"),
        (
            "[replay.controller.limits]\nmin_accel = 4.0\nmax_accel = -9.0\n",
            &["replay", "ev", "--calibration", "c.toml", "--out", &out],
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
