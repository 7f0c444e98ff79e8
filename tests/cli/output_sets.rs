//! Whole output sets (issue 12, Deliver 4; docs/reliability.md "Output sets"): `kill -9` at 20 points of a run of
//! `extract`, `calibrate`, `replay` and `roc` leaves the output holding the complete old set or the complete new
//! set — or, killed in the instant between two renames, the state the next run completes: a missing folder with
//! the complete old set beside it (folders), or a commit journal whose staged files complete the new set (file
//! pairs) — and a second writer of the same output is refused. The kill loop is [`kill_test`].

use crate::{exit, ndrisk, repo, s};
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
    exit(&o, 0, what);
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
                assert_eq!(st.code(), Some(0), "{} kill point {i}: the run failed: {st:?}", t.what);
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
    exit(&ndrisk(&["extract", &s(&logs), "--out", &s(&ev)]), 0, "extract");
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
    exit(&ndrisk(&["calibrate", &s(&ev), "--out", &s(&cal)]), 0, "calibrate");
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
    exit(&ndrisk(&["calibrate", &s(&ev), "--out", &s(&toml)]), 0, "calibrate");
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
    exit(&o, 0, "roc");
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
    exit(&ndrisk(&["calibrate", &s(&ev), "--out", &s(&cal)]), 0, "calibrate");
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
    // A file put into the set by hand is not synth's to delete (issue 33): refused, kept byte for byte.
    std::fs::write(out.join("by-hand.txt"), "x").unwrap();
    let o = synth("2").output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(out.join("by-hand.txt")).unwrap(), b"x");
    std::fs::remove_file(out.join("by-hand.txt")).unwrap();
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

// ------------------------------------------------------------- --out safety and failures (issue 28, items 1–2)

/// A folder of someone's files: `notes.txt` and `sub/thesis.tex`.
fn precious(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    std::fs::write(dir.join("sub/thesis.tex"), "\\section{mine}").unwrap();
    dir.to_path_buf()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_foreign_out_is_refused_by_every_command_with_out_and_left_intact() {
    let d = tempfile::tempdir().unwrap();
    let ev = events(d.path(), true);
    let cal = repo().join("fixtures/calibration/paper.toml");
    let logs = repo().join("fixtures/synth/csv/trip_0000");
    let p = precious(&d.path().join("precious"));
    let before = dir_snap(&p).unwrap();
    let (ps, evs, cals, logss) = (s(&p), s(&ev), s(&cal), s(&logs));
    let openacc = s(&repo().join("fixtures/real/openacc"));
    let folder_commands: Vec<Vec<&str>> = vec![
        vec!["synth", "--trips", "1", "--out", &ps],
        vec!["import", "openacc", &openacc, "--out", &ps],
        vec!["extract", &logss, "--out", &ps],
        vec!["merge", &evs, "--out", &ps],
        vec!["simulate", "--scenario", "cut-in-1", "--out", &ps],
        vec!["replay", &evs, "--calibration", &cals, "--out", &ps],
        vec!["run", &logss, "--out", &ps],
    ];
    for args in &folder_commands {
        let o = ndrisk(args);
        let err = stderr(&o);
        exit(&o, 2, &args[0..1].join(" "));
        let want = format!(
            "error: --out {ps} is not empty and not an ndrisk output set (2 entries: notes.txt, sub); it is not \
             replaced (that would delete them): choose another --out, or pass --replace to replace it as a whole"
        );
        assert_eq!(err.lines().last(), Some(want.as_str()), "{args:?}");
        assert!(dir_snap(&p).unwrap() == before, "{args:?} changed the folder");
    }
    // The file outputs leave other files beside them alone, and refuse to overwrite a file they did not write.
    let (notes, roc_dir) = (p.join("notes.txt"), d.path().join("roc"));
    std::fs::create_dir_all(&roc_dir).unwrap();
    std::fs::write(roc_dir.join("roc.csv"), "my,own,table\n").unwrap();
    let o = ndrisk(&["calibrate", &evs, "--out", &s(&notes)]);
    exit(&o, 2, "calibrate");
    assert_eq!(
        stderr(&o).lines().last(),
        Some(
            format!(
                "error: {} exists and is not an ndrisk calibration; it is not overwritten: choose another path, or \
                 pass --replace",
                s(&notes)
            )
            .as_str()
        )
    );
    let o = ndrisk(&["roc", &evs, "--out", &s(&roc_dir)]);
    exit(&o, 2, "roc");
    assert!(stderr(&o).contains("roc.csv exists and is not an ndrisk ROC table"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(roc_dir.join("roc.csv")).unwrap(), "my,own,table\n");
    assert!(dir_snap(&p).unwrap() == before);
    // A calibration beside the notes is fine: they stay.
    exit(&ndrisk(&["calibrate", &evs, "--out", &s(&p.join("cal.toml"))]), 0, "calibrate beside");
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), "mine");

    // --replace replaces, saying so; a second run of the same command replaces its own set, saying what it held.
    let o = ndrisk(&["extract", &logss, "--out", &ps, "--replace"]);
    exit(&o, 0, "extract --replace");
    assert!(
        stderr(&o).contains(&format!("replaced {ps} (--replace; it is not empty and not an ndrisk output set")),
        "{}",
        stderr(&o)
    );
    assert!(!p.join("notes.txt").exists() && p.join("events.csv").is_file() && p.join(".ndrisk-set").is_file());
    let o = ndrisk(&["extract", &logss, "--out", &ps, "--force"]);
    exit(&o, 0, "extract again");
    let events = std::fs::read_to_string(p.join("summary.json")).unwrap();
    let n: serde_json::Value = serde_json::from_str(&events).unwrap();
    assert_eq!(
        stderr(&o).lines().next(),
        Some(
            format!("replaced {ps} (previous contents: {} events from 1 of 1 trips under {logss})", n["events"])
                .as_str()
        )
    );
    // Another command's set is not replaced either.
    let o = ndrisk(&["simulate", "--scenario", "cut-in-1", "--out", &ps]);
    exit(&o, 2, "simulate into extract's set");
    assert!(stderr(&o).contains(&format!("--out {ps} holds the output of `ndrisk extract` (")), "{}", stderr(&o));
}

#[test]
fn a_second_import_is_refused_and_append_gives_the_trips_of_one_import() {
    let d = tempfile::tempdir().unwrap();
    // Two OpenACC files (copies of the fixture under two names) in one folder.
    let src = d.path().join("src");
    std::fs::create_dir_all(&src).unwrap();
    let fixture = repo().join("fixtures/real/openacc/short_setting__dynamic_part1_t315-350.csv");
    for name in ["drive_a.csv", "drive_b.csv"] {
        std::fs::copy(&fixture, src.join(name)).unwrap();
    }
    let (whole, parts) = (d.path().join("whole"), d.path().join("parts"));
    let import = |input: &Path, out: &Path, extra: &[&str]| {
        let mut a = vec!["import", "openacc"];
        let (i, o) = (s(input), s(out));
        a.extend([i.as_str(), "--out", o.as_str()]);
        a.extend(extra);
        ndrisk(&a)
    };
    exit(&import(&src, &whole, &[]), 0, "import of the folder");
    exit(&import(&src.join("drive_a.csv"), &parts, &[]), 0, "first import");
    let before = dir_snap(&parts).unwrap();
    let o = import(&src.join("drive_b.csv"), &parts, &[]);
    exit(&o, 2, "second import");
    assert!(
        stderr(&o).contains(&format!(
            "--out {} already holds an import ({} trips from {}); pass --append",
            s(&parts),
            before.keys().filter(|k| k.ends_with("/ego.csv")).count(),
            s(&src.join("drive_a.csv"))
        )),
        "{}",
        stderr(&o)
    );
    assert!(dir_snap(&parts).unwrap() == before, "refused: the first import stays");
    let o = import(&src.join("drive_b.csv"), &parts, &["--append"]);
    exit(&o, 0, "import --append");
    assert!(stderr(&o).contains(&format!("appending to {}: ", s(&parts))), "{}", stderr(&o));
    let trips = |set: Snap| -> Snap { set.into_iter().filter(|(k, _)| k.contains('/')).collect() };
    let (w, p) = (trips(dir_snap(&whole).unwrap()), trips(dir_snap(&parts).unwrap()));
    assert_eq!(w.keys().collect::<Vec<_>>(), p.keys().collect::<Vec<_>>());
    assert!(w == p, "the same trips, byte for byte");
    // Appending the same file again keeps the earlier trips and says so.
    let o = import(&src.join("drive_b.csv"), &parts, &["--append"]);
    exit(&o, 3, "append again");
    assert!(stderr(&o).contains("is already in"), "{}", stderr(&o));
    assert!(trips(dir_snap(&parts).unwrap()) == w);
}

/// Two trips under `dir/bad` that cannot be read, and one good trip when `good`.
fn logs_with_broken(dir: &Path, good: bool) -> PathBuf {
    let logs = dir.join("bad");
    for t in ["broken1", "broken2"] {
        std::fs::create_dir_all(logs.join(t)).unwrap();
        std::fs::write(logs.join(t).join("ego.csv"), "t,speed\n0,not-a-number\n").unwrap();
    }
    if good {
        let to = logs.join("good");
        std::fs::create_dir_all(&to).unwrap();
        for e in std::fs::read_dir(repo().join("fixtures/synth/csv/trip_0000")).unwrap().flatten() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
    logs
}

#[test]
fn extract_reading_no_trip_or_too_few_exits_1_and_keeps_the_previous_events() {
    let d = tempfile::tempdir().unwrap();
    let ev = events(d.path(), false);
    let before = dir_snap(&ev).unwrap();
    let bad = logs_with_broken(d.path(), false);
    let o = ndrisk(&["extract", &s(&bad), "--out", &s(&ev)]);
    exit(&o, 1, "extract of 0 of 2");
    let err = stderr(&o);
    let first = err.lines().find(|l| l.starts_with("error: ")).unwrap();
    assert_eq!(
        first,
        format!("error: read 0 of 2 trip(s) under {}; nothing written ({} is left as it was)", s(&bad), s(&ev))
    );
    assert!(dir_snap(&ev).unwrap() == before, "the previous events are byte-identical");
    // 2 of 3 skipped: more than the default max_skipped_share 0.5.
    let mixed = logs_with_broken(&d.path().join("m"), true);
    let o = ndrisk(&["extract", &s(&mixed), "--out", &s(&ev)]);
    exit(&o, 1, "extract of 1 of 3");
    assert!(
        stderr(&o).contains(&format!(
            "error: skipped 2 of 3 trips under {} (67 %), more than [outcome] max_skipped_share = 0.5 (50 %)",
            s(&mixed)
        )),
        "{}",
        stderr(&o)
    );
    assert!(dir_snap(&ev).unwrap() == before);
    let cfg = d.path().join("lenient.toml");
    std::fs::write(&cfg, "[outcome]\nmax_skipped_share = 0.7\n").unwrap();
    let o = ndrisk(&["--config", &s(&cfg), "extract", &s(&mixed), "--out", &s(&ev)]);
    exit(&o, 3, "extract of 1 of 3 allowed");
    // Every warning is in warnings.csv beside the events; the terminal groups them.
    let csv = std::fs::read_to_string(ev.join("warnings.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "file,channel,row,message");
    assert_eq!(lines.len(), 3, "{csv}");
    assert_eq!(
        lines[1],
        format!(
            "{},ego,1,skipped: column `speed`: cannot read \"\"not-a-number\"\" as a number",
            s(&mixed.join("broken1/ego.csv"))
        )
        .replace(",skipped", ",\"skipped")
            + "\""
    );
    let err = stderr(&o);
    let group: Vec<&str> = err.lines().skip_while(|l| !l.starts_with("finished with")).collect();
    assert_eq!(group[0], format!("finished with 2 warning(s) (every one in {}):", s(&ev.join("warnings.csv"))));
    assert_eq!(group[1], "  2 rows in 2 files: ego: skipped: column `speed`: cannot read \"not-a-number\" as a number");
}

#[test]
fn run_with_a_failed_stage_exits_1_and_names_it_last() {
    let d = tempfile::tempdir().unwrap();
    let cfg = d.path().join("c.toml");
    std::fs::write(&cfg, "[calibrate]\nmin_onsets = 100000\n").unwrap();
    let out = d.path().join("run");
    let logs = s(&repo().join("fixtures/synth/csv"));
    let o = ndrisk(&["--config", &s(&cfg), "run", &logs, "--out", &s(&out), "--no-simulate", "--no-replay"]);
    exit(&o, 1, "run with a failing calibrate");
    let err = stderr(&o);
    let lines: Vec<&str> = err.lines().collect();
    let n = lines.len();
    assert_eq!(
        lines[n - 2],
        format!("error: 1 stage(s) failed ({} marks them failed):", s(&out.join("report.html"))),
        "{err}"
    );
    assert!(lines[n - 1].starts_with("  calibrate: cannot calibrate from "), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let cal = summary["stages"].as_array().unwrap().iter().find(|s| s["stage"] == "calibrate").unwrap();
    assert_eq!(cal["status"], "failed");
    assert!(std::fs::read_to_string(out.join("report.html")).unwrap().contains("failed"));
}

#[test]
fn every_help_with_out_states_the_rule() {
    let folder = "Replaced as a whole only when it holds an earlier output of this command (its `.ndrisk-set` marker \
                  says so); an existing non-empty folder that does not is refused unless --replace";
    for cmd in ["synth", "import", "extract", "merge", "simulate", "replay", "run"] {
        let o = ndrisk(&[cmd, "--help"]);
        exit(&o, 0, cmd);
        let help = String::from_utf8_lossy(&o.stdout).split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(help.contains(folder), "{cmd}: {help}");
        assert!(help.contains("--replace Replace --out even when it is not an earlier output"), "{cmd}: {help}");
    }
    for (cmd, rule) in [
        ("calibrate", "An existing file that is not an ndrisk calibration is refused unless --replace"),
        ("roc", "an existing roc.csv or roc_summary.json that ndrisk did not write is refused unless --replace"),
    ] {
        let o = ndrisk(&[cmd, "--help"]);
        let help = String::from_utf8_lossy(&o.stdout).split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(help.contains(rule), "{cmd}: {help}");
    }
    let help = String::from_utf8_lossy(&ndrisk(&["import", "--help"]).stdout).into_owned();
    assert!(help.contains("--append"), "{help}");
}

#[test]
fn an_import_skipping_more_than_max_skipped_share_exits_1() {
    let d = tempfile::tempdir().unwrap();
    let src = d.path().join("src");
    std::fs::create_dir_all(&src).unwrap();
    std::fs::copy(repo().join("fixtures/real/openacc/short_setting__dynamic_part1_t315-350.csv"), src.join("a.csv"))
        .unwrap();
    for bad in ["b.csv", "c.csv"] {
        std::fs::write(src.join(bad), "not,openacc\n1,2\n").unwrap();
    }
    let out = d.path().join("out");
    let o = ndrisk(&["import", "openacc", &s(&src), "--out", &s(&out)]);
    exit(&o, 1, "import of 1 good and 2 bad files");
    let err = stderr(&o);
    assert!(
        err.contains(&format!(
            "error: skipped 2 of 3 inputs under {} (67 %), more than [outcome] max_skipped_share = 0.5 (50 %); \
             nothing written ({} is left as it was)",
            s(&src),
            s(&out)
        )),
        "{err}"
    );
    assert!(!out.exists(), "nothing published");
}
