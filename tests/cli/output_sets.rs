//! Whole output sets (issue 12, Deliver 4; docs/reliability.md "Output sets"): `kill -9` at 20 points of a run of
//! `extract`, `calibrate`, `replay` and `roc` leaves the output holding the complete old set or the complete new
//! set — or, killed in the instant between two renames, the state the next run completes: a missing folder with
//! the complete old set beside it (folders), or a commit journal whose staged files complete the new set (file
//! pairs) — and a second writer of the same output is refused. The kill loop is [`kill_test`].

use crate::{ndrisk, ok, repo, s};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Every file of an output set by name (relative path), with its bytes.
type Snap = BTreeMap<String, Vec<u8>>;

/// The files under `dir` (recursively), or `None` when it is missing.
fn dir_snap(dir: &Path) -> Option<Snap> {
    fn walk(root: &Path, dir: &Path, out: &mut Snap) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().display().to_string();
                out.insert(rel, std::fs::read(&p).unwrap_or_default());
            }
        }
    }
    let mut out = Snap::new();
    dir.is_dir().then(|| walk(dir, dir, &mut out))?;
    Some(out)
}

/// The entries of `dir` whose names start with `prefix`.
fn starting_with(dir: &Path, prefix: &str) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(prefix)))
        .collect()
}

/// The state of the folder set `out` after a kill, and whether it was killed between the two renames (then
/// `out` is missing and the complete old set waits beside it as `.NAME.old-<pid>`, which the next run restores).
fn folder_state(out: &Path) -> (Snap, bool) {
    if let Some(set) = dir_snap(out) {
        return (set, false);
    }
    let name = out.file_name().unwrap().to_string_lossy();
    let old = starting_with(out.parent().unwrap(), &format!(".{name}.old-"));
    assert_eq!(old.len(), 1, "{} is missing and no old set waits beside it: {old:?}", out.display());
    (dir_snap(&old[0]).unwrap(), true)
}

/// The state of the file set `finals` (the first is the primary) after a kill, and whether it was killed after
/// its commit journal was written: then the set is what the journal rolls forward to (each listed staged file
/// still there replaces its final file), which the next writer or reader does.
fn files_state(finals: &[PathBuf]) -> (Snap, bool) {
    let name = |p: &Path| p.file_name().unwrap().to_string_lossy().into_owned();
    let mut set: Snap = finals.iter().map(|f| (name(f), std::fs::read(f).unwrap_or_default())).collect();
    let journal = finals[0].with_file_name(format!(".{}.commit", name(&finals[0])));
    let Ok(text) = std::fs::read_to_string(&journal) else { return (set, false) };
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    for r in j["renames"].as_array().unwrap() {
        let (staged, fin) = (Path::new(r[0].as_str().unwrap()), Path::new(r[1].as_str().unwrap()));
        if let Ok(bytes) = std::fs::read(staged) {
            set.insert(name(fin), bytes);
        }
    }
    (set, true)
}

/// A scripted `kill -9` test of one command.
struct KillTest<'a> {
    what: &'a str,
    /// The command writing the output with setting 0 or 1 (two settings that give different sets).
    cmd: &'a dyn Fn(usize) -> Command,
    /// The output's state after a kill and whether it was killed between renames ([`folder_state`],
    /// [`files_state`]).
    state: &'a dyn Fn() -> (Snap, bool),
    /// Folders and the name prefixes of what killed runs leave (staging, old sets, journals, locks); the next
    /// complete run must leave none.
    leftovers: &'a [(&'a Path, String)],
}

fn finish(mut c: Command, what: &str) -> f64 {
    let t0 = Instant::now();
    let o = c.stdout(Stdio::null()).stderr(Stdio::piped()).output().unwrap();
    ok(&o, what);
    t0.elapsed().as_secs_f64()
}

/// Runs setting 1 then 0 to completion (the two reference sets, which must differ), then 20 runs alternating the
/// settings, each killed (SIGKILL) at a point spread over the first 80 % of one run's duration, asserting after each that the output
/// is one of the two complete sets; then a complete run, which must leave setting 0's set and no leftovers.
/// Returns (kills that hit a running process, kills between renames).
fn kill_test(t: &KillTest<'_>) -> (usize, usize) {
    let mut refs = Vec::new();
    let mut full: f64 = 0.0;
    for k in [1, 0] {
        full = full.max(finish((t.cmd)(k), t.what));
        let (set, between) = (t.state)();
        assert!(!between && !set.is_empty(), "{}: a complete run left no whole set", t.what);
        refs.push(set);
    }
    assert_ne!(refs[0], refs[1], "{}: the two settings must give different sets", t.what);
    let (mut running, mut between, first) = (0, 0, full);
    for i in 0..20 {
        let mut child = (t.cmd)(i % 2).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        // Kill points spread over the first 80 % of one run (the first at the start). A run that ends before its
        // kill point shows the runs got faster (the load of the other tests varies): later points use its time.
        let (t0, at) = (Instant::now(), full * f64::from(i as u32) / 24.0);
        let mut ended = false;
        while t0.elapsed().as_secs_f64() < at {
            if let Some(st) = child.try_wait().unwrap() {
                assert!(matches!(st.code(), Some(0 | 3)), "{} kill point {i}: the run failed: {st:?}", t.what);
                full = full.min(t0.elapsed().as_secs_f64());
                ended = true;
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        if !ended && child.try_wait().unwrap().is_none() {
            running += 1;
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        let (set, b) = (t.state)();
        assert!(set == refs[0] || set == refs[1], "{} kill point {i}: the output holds a mixture", t.what);
        between += usize::from(b);
    }
    eprintln!(
        "output sets: {}: 20 kill points over a run of {first:.2} s (at the end {full:.2} s), {running} while running, \
         {between} between renames",
        t.what
    );
    assert!(running >= 10, "{}: only {running} of 20 kills hit a running process (run {full:.2} s)", t.what);
    // The next run cleans up what the killed ones left and publishes a whole set.
    finish((t.cmd)(0), t.what);
    assert!((t.state)() == (refs[1].clone(), false), "{}: the last run did not publish its whole set", t.what);
    for (dir, prefix) in t.leftovers {
        let left = starting_with(dir, prefix);
        assert!(left.is_empty(), "{}: leftovers of killed runs: {left:?}", t.what);
    }
    (running, between)
}

/// A live writer (this test process) holds `lock`: `cmd` is refused (exit 1, message naming the lock) and the
/// output's state is untouched.
fn refused_while_locked(mut cmd: Command, lock: &Path, state: &dyn Fn() -> (Snap, bool)) {
    let before = state();
    std::fs::write(lock, format!("{}\n", std::process::id())).unwrap();
    let o = cmd.stdout(Stdio::null()).stderr(Stdio::piped()).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let lock_name = lock.file_name().unwrap().to_string_lossy();
    assert!(err.contains("another ndrisk") && err.contains(&*lock_name) && err.contains("is writing"), "{err}");
    assert!(state() == before, "the refused writer changed the output");
    std::fs::remove_file(lock).unwrap();
}

fn bin(cfg: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ndrisk"));
    c.args(["--config", &s(cfg), "--jobs", "2"]).args(args).env("CI", "1").env("SOURCE_DATE_EPOCH", "1700000000");
    c
}

/// Config files `a.toml` and `b.toml` in `dir` with the given texts.
fn configs(dir: &Path, a: &str, b: &str) -> [PathBuf; 2] {
    let p = [dir.join("a.toml"), dir.join("b.toml")];
    std::fs::write(&p[0], a).unwrap();
    std::fs::write(&p[1], b).unwrap();
    p
}

fn extract_cmd(cfg: &Path, out: &Path) -> Command {
    let logs = repo().join("fixtures/synth/csv");
    bin(cfg, &["extract", &s(&logs), "--out", &s(out), "--force"])
}

/// The fixture's event set (both trips, or only `trip_0000`), extracted into `dir/events`.
fn events(dir: &Path, one_trip: bool) -> PathBuf {
    let ev = dir.join("events");
    let mut logs = repo().join("fixtures/synth/csv");
    if one_trip {
        logs.push("trip_0000");
    }
    ok(&ndrisk(&["extract", &s(&logs), "--out", &s(&ev)]), "extract");
    ev
}

#[test]
fn extract_killed_at_20_points_leaves_the_old_or_the_new_set() {
    let d = tempfile::tempdir().unwrap();
    // Two settings that give different sets: A (defaults) and B (15 s normal windows).
    let cfg = configs(d.path(), "", "[events]\nnormal_window_s = 15.0\n");
    let out = d.path().join("out");
    let state = || folder_state(&out);
    kill_test(&KillTest {
        what: "extract",
        cmd: &|k| extract_cmd(&cfg[k], &out),
        state: &state,
        leftovers: &[(d.path(), ".out.".into())],
    });
}

#[test]
fn calibrate_killed_at_20_points_leaves_the_old_or_the_new_pair() {
    let d = tempfile::tempdir().unwrap();
    let ev = events(d.path(), false);
    // The pair in two folders, the TOML beside another file that must stay.
    let (toml, report) = (d.path().join("shared/cal.toml"), d.path().join("reports/cal.json"));
    std::fs::create_dir_all(d.path().join("shared")).unwrap();
    std::fs::write(d.path().join("shared/other.txt"), "not ours").unwrap();
    let cfg = configs(
        d.path(),
        "[calibrate]\nnotes = \"A\"\n[calibrate.bootstrap]\nreplicates = 10000\n",
        "[calibrate]\nnotes = \"B\"\n[calibrate.bootstrap]\nreplicates = 10000\nseed = 7\n",
    );
    let cmd = |k: usize| bin(&cfg[k], &["calibrate", &s(&ev), "--out", &s(&toml), "--report", &s(&report)]);
    let finals = [toml.clone(), report.clone()];
    let state = || files_state(&finals);
    kill_test(&KillTest {
        what: "calibrate",
        cmd: &cmd,
        state: &state,
        leftovers: &[(&d.path().join("shared"), ".cal.toml.".into()), (&d.path().join("reports"), ".cal.json.".into())],
    });
    assert_eq!(std::fs::read_to_string(d.path().join("shared/other.txt")).unwrap(), "not ours");
    // A second writer of either file is refused.
    refused_while_locked(cmd(0), &d.path().join("shared/.cal.toml.lock"), &state);
    refused_while_locked(cmd(1), &d.path().join("reports/.cal.json.lock"), &state);
}

#[test]
fn replay_killed_at_20_points_leaves_the_old_or_the_new_set() {
    let d = tempfile::tempdir().unwrap();
    // One trip and one worst-event figure keep a run near 1 s (debug build).
    let ev = events(d.path(), true);
    let cal = repo().join("fixtures/calibration/paper.toml");
    let cfg = configs(d.path(), "[replay]\nplot_worst_events = 1\n", "[replay]\nplot_worst_events = 1\n");
    let out = d.path().join("rp");
    // Two settings: the as-recorded driver, and the late one (different rows and figures).
    let cmd = |k: usize| {
        let variant = ["as-recorded", "late"][k];
        bin(&cfg[k], &["replay", &s(&ev), "--calibration", &s(&cal), "--out", &s(&out), "--variants", variant])
    };
    let state = || folder_state(&out);
    kill_test(&KillTest { what: "replay", cmd: &cmd, state: &state, leftovers: &[(d.path(), ".rp.".into())] });
    refused_while_locked(cmd(0), &d.path().join(".rp.lock"), &state);
}

#[test]
fn roc_killed_at_20_points_leaves_the_old_or_the_new_pair() {
    let d = tempfile::tempdir().unwrap();
    let ev = events(d.path(), false);
    // The ROC goes into the folder holding the calibration it uses, which must stay.
    let out = d.path().join("res");
    let cal = out.join("cal.toml");
    ok(&ndrisk(&["calibrate", &s(&ev), "--out", &s(&cal)]), "calibrate");
    let cfg = configs(d.path(), "[roc.bootstrap]\nreplicates = 5000\n", "[roc.bootstrap]\nreplicates = 5000\n");
    let cmd = |k: usize| {
        let mut c = bin(&cfg[k], &["roc", &s(&ev), "--out", &s(&out)]);
        if k == 1 {
            c.args(["--calibration", &s(&cal)]);
        }
        c
    };
    let finals = [out.join("roc.csv"), out.join("roc_summary.json")];
    let state = || files_state(&finals);
    let cal_bytes = std::fs::read(&cal).unwrap();
    kill_test(&KillTest { what: "roc", cmd: &cmd, state: &state, leftovers: &[(&out, ".roc".into())] });
    assert_eq!(std::fs::read(&cal).unwrap(), cal_bytes, "the calibration beside the ROC stays");
    refused_while_locked(cmd(0), &out.join(".roc_summary.json.lock"), &state);
}

#[test]
fn merge_killed_at_20_points_leaves_the_old_or_the_new_set() {
    let d = tempfile::tempdir().unwrap();
    // Two shard sets of the fixture, extracted with the two settings of the extract test.
    let cfg = configs(d.path(), "", "[events]\nnormal_window_s = 15.0\n");
    let logs = repo().join("fixtures/synth/csv");
    let shards: Vec<[PathBuf; 2]> = (0..2)
        .map(|k| {
            [0, 1].map(|i| {
                let dir = d.path().join(format!("s{k}_{i}"));
                finish(
                    bin(&cfg[k], &["extract", &s(&logs), "--shard", &format!("{i}/2"), "--out", &s(&dir)]),
                    "extract",
                );
                dir
            })
        })
        .collect();
    let out = d.path().join("merged");
    let cmd = |k: usize| bin(&cfg[k], &["merge", &s(&shards[k][0]), &s(&shards[k][1]), "--out", &s(&out)]);
    let state = || folder_state(&out);
    kill_test(&KillTest { what: "merge", cmd: &cmd, state: &state, leftovers: &[(d.path(), ".merged.".into())] });
    refused_while_locked(cmd(0), &d.path().join(".merged.lock"), &state);
}

/// A `calibrate` killed after its commit journal and the first rename (made by hand here, the instant is too
/// short to hit reliably): a reader of the calibration (`roc --calibration`) completes the publication first and
/// reads the new pair; nothing is left.
#[test]
fn a_calibration_reader_rolls_a_killed_writers_commit_forward() {
    let d = tempfile::tempdir().unwrap();
    let ev = events(d.path(), false);
    let (toml, report) = (d.path().join("cal.toml"), d.path().join("cal.report.json"));
    ok(&ndrisk(&["calibrate", &s(&ev), "--out", &s(&toml)]), "calibrate");
    let new_toml = std::fs::read_to_string(&toml).unwrap();
    let dead = 4_194_305; // beyond pid_max: no such process
    let staged = d.path().join(format!(".cal.report.json.staging-{dead}"));
    std::fs::write(&staged, "{\"new\": true}\n").unwrap();
    std::fs::write(&report, "{\"old\": true}\n").unwrap();
    let j = serde_json::json!({
        "format": "ndrisk-commit-1",
        "renames": [[s(&d.path().join(format!(".cal.toml.staging-{dead}"))), s(&toml)], [s(&staged), s(&report)]],
    });
    std::fs::write(d.path().join(".cal.toml.commit"), j.to_string()).unwrap();
    std::fs::write(d.path().join(".cal.toml.lock"), format!("{dead}\n")).unwrap();
    let o = ndrisk(&["roc", &s(&ev), "--calibration", &s(&toml), "--out", &s(&d.path().join("roc"))]);
    ok(&o, "roc");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("note: completed the publication of") && err.contains("cal.report.json"), "{err}");
    assert_eq!(std::fs::read_to_string(&report).unwrap(), "{\"new\": true}\n");
    assert_eq!(std::fs::read_to_string(&toml).unwrap(), new_toml);
    assert!(starting_with(d.path(), ".cal.").is_empty(), "{:?}", starting_with(d.path(), ".cal."));
}

#[test]
fn two_concurrent_extracts_end_with_one_whole_set() {
    let d = tempfile::tempdir().unwrap();
    let cfg = configs(d.path(), "", "");
    let out = d.path().join("out");
    finish(extract_cmd(&cfg[0], &out), "extract");
    let state = || folder_state(&out);
    refused_while_locked(extract_cmd(&cfg[0], &out), &d.path().join(".out.lock"), &state);
    let before = state();
    // Two real writers at once: whatever order they finish in, the folder holds one whole set.
    let mut a = extract_cmd(&cfg[0], &out).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let mut b = extract_cmd(&cfg[0], &out).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let (ra, rb) = (a.wait().unwrap(), b.wait().unwrap());
    assert!(ra.code().is_some() && rb.code().is_some(), "no crash: {ra:?} {rb:?}");
    assert!(state() == before, "one whole set after two concurrent writers");
}

#[test]
fn an_out_folder_holding_an_input_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let ev = events(d.path(), false);
    let cal = d.path().join("res/cal.toml");
    ok(&ndrisk(&["calibrate", &s(&ev), "--out", &s(&cal)]), "calibrate");
    for args in [
        vec!["replay", &s(&ev), "--calibration", &s(&cal), "--out", &s(&d.path().join("res"))],
        vec!["replay", &s(&ev), "--calibration", &s(&cal), "--out", &s(d.path())],
        vec!["simulate", "--scenario", "cut-in-1", "--calibration", &s(&cal), "--out", &s(&d.path().join("res"))],
    ]
    .iter()
    .map(|a| a.iter().map(|x| x.to_string()).collect::<Vec<String>>())
    {
        let o = ndrisk(&args.iter().map(String::as_str).collect::<Vec<_>>());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("holds the input") && (err.contains("cal.toml") || err.contains("events")), "{err}");
    }
    assert!(cal.is_file() && ev.join("events.csv").is_file(), "the inputs stay");
}

#[test]
fn synth_and_import_replace_their_out_folder_as_a_whole() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("logs");
    let synth = |trips: &str| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_ndrisk"));
        c.args(["synth", "--trips", trips, "--seed", "3", "--format", "csv", "--out", &s(&out)]).env("CI", "1");
        c
    };
    let trips = |set: &Snap| {
        let mut t: Vec<String> = set.keys().filter_map(|k| k.strip_suffix("/ego.csv").map(str::to_string)).collect();
        t.sort();
        t
    };
    finish(synth("3"), "synth");
    let (three, _) = folder_state(&out);
    assert_eq!(trips(&three).len(), 3, "{:?}", three.keys());
    std::fs::write(out.join("by-hand.txt"), "x").unwrap();
    // A smaller set replaces the larger one whole: no trip folder of the first run is left beside the new ones.
    finish(synth("2"), "synth");
    let (two, _) = folder_state(&out);
    assert_eq!(trips(&two), trips(&three)[..2].to_vec(), "{:?}", two.keys());
    assert!(!two.contains_key("by-hand.txt") && two.contains_key("truth.csv"), "{:?}", two.keys());
    refused_while_locked(synth("1"), &d.path().join(".logs.lock"), &|| folder_state(&out));
    assert!(starting_with(d.path(), ".logs.staging-").is_empty(), "no staging folder left");

    let imported = d.path().join("openacc");
    let input = repo().join("fixtures/real/openacc");
    let import = || {
        let mut c = Command::new(env!("CARGO_BIN_EXE_ndrisk"));
        c.args(["import", "openacc", &s(&input), "--out", &s(&imported)]).env("CI", "1");
        c
    };
    finish(import(), "import");
    let (first, _) = folder_state(&imported);
    assert!(!first.is_empty() && first.keys().all(|k| !k.contains("staging")), "{:?}", first.keys());
    refused_while_locked(import(), &d.path().join(".openacc.lock"), &|| folder_state(&imported));
    // Importing into LOGS' own folder would replace the input: refused before anything is written.
    let o = ndrisk(&["import", "openacc", &s(&out), "--out", &s(d.path())]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(folder_state(&out).0 == two, "the input stays");
}
