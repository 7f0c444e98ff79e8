//! Whole output sets of `extract` (issue 12, Deliver 4; docs/reliability.md "Output sets"): `kill -9` at 20
//! points of a run leaves `--out` holding the complete old set or the complete new set (or, between the two
//! renames of the publish, no folder and the complete old set beside it, which the next run restores); a second
//! writer of the same `--out` is refused.

use crate::{repo, s};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The files of an extract set.
const FILES: [&str; 6] =
    ["events.parquet", "events.csv", "onsets.csv", "series.parquet", "summary.json", "manifest.json"];

fn extract(cfg: &Path, out: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ndrisk"));
    let logs = repo().join("fixtures/synth/csv");
    c.args(["--config", &s(cfg), "--jobs", "2", "extract", &s(&logs), "--out", &s(out), "--force"])
        .env("CI", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// Every file of the set by name, or `None` when the folder is missing.
fn set_of(dir: &Path) -> Option<BTreeMap<&'static str, Vec<u8>>> {
    dir.is_dir().then(|| FILES.iter().map(|f| (*f, std::fs::read(dir.join(f)).unwrap_or_default())).collect())
}

#[test]
fn kill_9_at_20_points_leaves_the_old_or_the_new_set_never_a_mixture() {
    let d = tempfile::tempdir().unwrap();
    // Two settings that give different sets: A (defaults) and B (15 s normal windows).
    let (cfg_a, cfg_b) = (d.path().join("a.toml"), d.path().join("b.toml"));
    std::fs::write(&cfg_a, "").unwrap();
    std::fs::write(&cfg_b, "[events]\nnormal_window_s = 15.0\n").unwrap();
    let mut refs = Vec::new();
    let mut run_s = Vec::new();
    for (cfg, name) in [(&cfg_a, "ref_a"), (&cfg_b, "ref_b")] {
        let out = d.path().join(name);
        let t0 = Instant::now();
        let o = extract(cfg, &out).output().unwrap();
        assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
        run_s.push(t0.elapsed().as_secs_f64());
        refs.push(set_of(&out).unwrap());
    }
    assert_ne!(refs[0]["events.csv"], refs[1]["events.csv"], "the two settings must give different sets");
    let full = run_s.iter().copied().fold(0.0, f64::max);

    let out = d.path().join("out");
    let o = extract(&cfg_a, &out).output().unwrap();
    assert!(matches!(o.status.code(), Some(0 | 3)));
    let (mut killed_running, mut absent) = (0, 0);
    for i in 0..20 {
        let cfg = if i % 2 == 0 { &cfg_b } else { &cfg_a };
        let mut child = extract(cfg, &out).spawn().unwrap();
        // Kill points spread over the first 80 % of one run (the first at the start).
        std::thread::sleep(Duration::from_secs_f64(full * f64::from(i) / 24.0));
        if child.try_wait().unwrap().is_none() {
            killed_running += 1;
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        match set_of(&out) {
            Some(set) => assert!(set == refs[0] || set == refs[1], "kill point {i}: {} holds a mixture", out.display()),
            None => {
                // Killed between the two renames: the complete old set waits beside it for the next run.
                absent += 1;
                let old: Vec<PathBuf> = std::fs::read_dir(d.path())
                    .unwrap()
                    .flatten()
                    .map(|e| e.path())
                    .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(".out.old-")))
                    .collect();
                assert_eq!(old.len(), 1, "kill point {i}: no folder and no old set");
                let set = set_of(&old[0]).unwrap();
                assert!(set == refs[0] || set == refs[1], "kill point {i}: the old set is incomplete");
            }
        }
    }
    eprintln!("output sets: 20 kill points over {full:.2} s, {killed_running} while running, {absent} between renames");
    assert!(killed_running >= 10, "only {killed_running} of 20 kills hit a running extract (run {full:.2} s)");
    // The next run cleans up what the killed ones left and publishes a whole set.
    let o = extract(&cfg_a, &out).output().unwrap();
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(set_of(&out).is_some_and(|s| s == refs[0]));
    let left: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".out."))
        .collect();
    assert!(left.is_empty(), "leftovers of killed runs: {left:?}");
}

#[test]
fn a_second_writer_of_the_same_out_is_refused_and_the_set_is_untouched() {
    let d = tempfile::tempdir().unwrap();
    let cfg = d.path().join("a.toml");
    std::fs::write(&cfg, "").unwrap();
    let out = d.path().join("out");
    assert!(matches!(extract(&cfg, &out).output().unwrap().status.code(), Some(0 | 3)));
    let before = set_of(&out).unwrap();
    // A live writer holds the lock (this test process).
    let lock = d.path().join(".out.lock");
    std::fs::write(&lock, format!("{}\n", std::process::id())).unwrap();
    let o = extract(&cfg, &out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("another ndrisk") && err.contains(".out.lock") && err.contains("is writing"), "{err}");
    assert!(set_of(&out).is_some_and(|s| s == before));
    // Two real writers at once: whatever order they finish in, the folder holds one whole set.
    std::fs::remove_file(&lock).unwrap();
    let mut a = extract(&cfg, &out).spawn().unwrap();
    let mut b = extract(&cfg, &out).spawn().unwrap();
    let (ra, rb) = (a.wait().unwrap(), b.wait().unwrap());
    assert!(ra.code().is_some() && rb.code().is_some(), "no crash: {ra:?} {rb:?}");
    assert!(set_of(&out).is_some_and(|s| s == before), "one whole set after two concurrent writers");
}
