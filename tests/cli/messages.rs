//! What the commands say (issue 33, Deliver 4 and 5): every command answers in one short block by default and
//! `-q` silences it; messages say what happened after it happened ("replaced DIR (previous contents: …)" only
//! after publication, "up to date … nothing redone" without "wrote …"); no message names a staging folder — on a
//! failure, an interrupted `run` (SIGINT) and a disk-full `extract`; the messages that name their cause
//! (calibrate/roc given a file or a logs folder, every unknown config key at once, warning groups by kind,
//! "1 cluster").

use crate::{exit, ndrisk, repo, s};
use std::path::{Path, PathBuf};
use std::process::Output;

fn out_err(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// No line of `o` names a staging folder (`.NAME.staging-<pid>`).
fn no_staging(o: &Output, what: &str) {
    let (so, se) = out_err(o);
    assert!(!so.contains(".staging-") && !se.contains(".staging-"), "{what} names a staging folder:\n{so}\n{se}");
}

fn fixture_logs() -> PathBuf {
    repo().join("fixtures/synth/csv")
}

/// The fixture's event set, extracted into `dir/ev`.
fn events(dir: &Path) -> PathBuf {
    let ev = dir.join("ev");
    exit(&ndrisk(&["extract", &s(&fixture_logs()), "--out", &s(&ev)]), 0, "extract the fixture");
    ev
}

#[test]
fn synth_simulate_and_replay_answer_by_default_and_q_silences_them() {
    let d = tempfile::tempdir().unwrap();
    let syn = d.path().join("syn");
    let o = ndrisk(&["synth", "--trips", "1", "--format", "csv", "--out", &s(&syn)]);
    exit(&o, 0, "synth");
    let (so, _) = out_err(&o);
    assert!(so.contains("1 synthetic trip (seed 1, profile default), ") && so.contains(" dangerous, "), "{so}");
    assert!(so.contains(&format!("wrote {}/{{csv/,truth.csv,", s(&syn))), "{so}");
    let sim = d.path().join("sim");
    let o = ndrisk(&["simulate", "--scenario", "cut-in-1", "--out", &s(&sim)]);
    exit(&o, 0, "simulate");
    let (so, _) = out_err(&o);
    assert!(so.contains("simulated 1 scenario with calibration paper"), "{so}");
    assert!(so.contains("  cut-in-1: min gap ") && so.contains("; no collision"), "{so}");
    let ev = events(d.path());
    let rp = d.path().join("rp");
    let cal = s(&repo().join("fixtures/calibration/paper.toml"));
    let replay = |q: bool| {
        let mut a = vec!["replay", ev.to_str().unwrap(), "--calibration", &cal, "--out", rp.to_str().unwrap()];
        a.extend(["--no-plots", "--variants", "late"]);
        if q {
            a.insert(0, "-q");
        }
        ndrisk(&a)
    };
    let o = replay(false);
    exit(&o, 0, "replay");
    let (so, _) = out_err(&o);
    assert!(so.contains("replayed ") && so.contains("(0 skipped) with calibration"), "{so}");
    assert!(so.contains("  late: collisions off → on "), "{so}");
    // -q: nothing at all, for a run that replaces its earlier set too.
    for o in [
        ndrisk(&["-q", "synth", "--trips", "1", "--format", "csv", "--out", &s(&syn)]),
        ndrisk(&["-q", "simulate", "--scenario", "cut-in-1", "--out", &s(&sim)]),
        replay(true),
    ] {
        exit(&o, 0, "-q");
        assert_eq!(out_err(&o), (String::new(), String::new()));
    }
}

#[test]
fn replaced_is_said_after_publication_and_never_for_a_failed_run() {
    let d = tempfile::tempdir().unwrap();
    let ev = events(d.path());
    let before = std::fs::read(ev.join("events.csv")).unwrap();
    // Logs whose every trip is unreadable: the extraction fails, the old set stays, nothing says "replac…".
    let bad = d.path().join("bad");
    for t in ["t1", "t2"] {
        std::fs::create_dir_all(bad.join(t)).unwrap();
        std::fs::write(bad.join(t).join("ego.csv"), "t,speed\n0,1\n").unwrap();
        std::fs::write(bad.join(t).join("targets.csv"), "nothing\n").unwrap();
    }
    let o = ndrisk(&["extract", &s(&bad), "--out", &s(&ev)]);
    exit(&o, 1, "extract of unreadable logs");
    let (so, se) = out_err(&o);
    assert!(!so.contains("replac") && !se.contains("replac"), "{so}\n{se}");
    no_staging(&o, "a failed extract");
    assert_eq!(std::fs::read(ev.join("events.csv")).unwrap(), before);
    // Up to date: said, and nothing claims to have been written.
    let o = ndrisk(&["extract", &s(&fixture_logs()), "--out", &s(&ev)]);
    exit(&o, 0, "extract again");
    let (so, se) = out_err(&o);
    assert!(so.contains("nothing redone") && !so.contains("wrote") && !se.contains("replac"), "{so}\n{se}");
    // Redone: the replacement is said once it happened, naming what the folder held.
    let o = ndrisk(&["extract", &s(&fixture_logs()), "--out", &s(&ev), "--force"]);
    exit(&o, 0, "extract --force");
    let (_, se) = out_err(&o);
    let held = format!("{} events from 2 of 2 trips under {}", events_of(&ev), s(&fixture_logs()));
    assert_eq!(se.lines().next(), Some(format!("replaced {} (previous contents: {held})", s(&ev)).as_str()), "{se}");
}

fn events_of(ev: &Path) -> u64 {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ev.join("summary.json")).unwrap()).unwrap();
    v["events"].as_u64().unwrap()
}

#[test]
fn an_interrupted_run_names_no_staging_folder() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_ndrisk"))
        .args(["run", &s(&fixture_logs()), "--out", &s(&out)])
        .env("CI", "1")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Interrupted once it writes: its staging folder holds the event set.
    let staging = d.path().join(format!(".run.staging-{}", child.id()));
    let t0 = std::time::Instant::now();
    while !staging.join("events").exists() && t0.elapsed().as_secs() < 120 {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(staging.join("events").exists(), "the run never started writing");
    let k = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    assert_ne!(o.status.code(), Some(0), "the run was not interrupted");
    no_staging(&o, "an interrupted run");
    // The next run cleans up what the interrupted one left, saying so without naming the staging folder.
    let o = ndrisk(&["run", &s(&fixture_logs()), "--out", &s(&out), "--no-simulate", "--no-replay", "--no-alarms"]);
    exit(&o, 0, "the next run");
    let (_, se) = out_err(&o);
    assert!(se.contains(&format!("removed the unfinished new set of {} left by a killed run", s(&out))), "{se}");
    no_staging(&o, "the run after an interrupted one");
}

#[test]
fn a_disk_full_extract_names_no_staging_folder() {
    // A 1 MiB tmpfs in a user and mount namespace of its own (unshare -rm): the event set does not fit.
    let d = tempfile::tempdir().unwrap();
    let script = "mount -t tmpfs -o size=1m tmpfs \"$1\" && exec \"$2\" extract \"$3\" --out \"$1/ev\"";
    let o = std::process::Command::new("unshare")
        .args(["-rm", "sh", "-c", script, "sh", &s(d.path()), env!("CARGO_BIN_EXE_ndrisk"), &s(&fixture_logs())])
        .env("CI", "1")
        .output();
    let o = match o {
        Ok(o) if !String::from_utf8_lossy(&o.stderr).contains("unshare:") && o.status.code() != Some(0) => o,
        Ok(o) => {
            eprintln!(
                "skipped: no tmpfs in a private namespace here ({:?}): {}",
                o.status,
                String::from_utf8_lossy(&o.stderr)
            );
            return;
        }
        Err(e) => {
            eprintln!("skipped: cannot run unshare: {e}");
            return;
        }
    };
    exit(&o, 1, "a disk-full extract");
    let (_, se) = out_err(&o);
    assert!(se.contains("No space left on device"), "{se}");
    assert!(se.contains(&format!("{}/ev", s(d.path()))), "the error names the output: {se}");
    no_staging(&o, "a disk-full extract");
}

#[test]
fn calibrate_and_roc_given_a_file_or_a_logs_folder_say_what_folder_they_need() {
    let d = tempfile::tempdir().unwrap();
    let logs = s(&fixture_logs());
    let readme = s(&repo().join("README.md"));
    let cal = s(&d.path().join("cal.toml"));
    let roc = s(&d.path().join("roc"));
    for (args, expect) in [
        (
            vec!["calibrate", &logs, "--out", &cal],
            format!(
                "error: {logs} is a logs folder (2 trips found); calibrate needs an events folder written by `ndrisk \
                 extract` (`ndrisk extract {logs} --out EVENTS` writes one)"
            ),
        ),
        (
            vec!["calibrate", &readme, "--out", &cal],
            format!(
                "error: {readme} is a file, not a folder; calibrate needs an events folder written by `ndrisk extract`"
            ),
        ),
        (
            vec!["roc", &logs, "--out", &roc],
            format!(
                "error: {logs} is a logs folder (2 trips found); roc needs an events folder written by `ndrisk extract`"
            ),
        ),
        (
            vec!["roc", &readme, "--out", &roc],
            format!("error: {readme} is a file, not a folder; roc needs an events folder written by `ndrisk extract`"),
        ),
    ] {
        let o = ndrisk(&args);
        exit(&o, 1, &args.join(" "));
        let (_, se) = out_err(&o);
        assert!(se.starts_with(&expect), "{args:?}:\n{se}");
        assert!(!se.contains("Not a directory") && !se.contains("No such file"), "{se}");
    }
    assert!(!d.path().join("cal.toml").exists() && !d.path().join("roc").exists());
}

#[test]
fn every_unknown_config_key_is_reported_in_one_message() {
    let d = tempfile::tempdir().unwrap();
    let c = d.path().join("c.toml");
    std::fs::write(&c, "[events]\ndangerous_decel = 0.3\na_host = 1\n[roc]\nalarm_windw_s = 2\n").unwrap();
    let o = ndrisk(&["--config", &s(&c), "simulate", "--out", &s(&d.path().join("sim"))]);
    exit(&o, 2, "unknown keys");
    let (_, se) = out_err(&o);
    let f = s(&c);
    assert_eq!(
        se.trim_end(),
        format!(
            "error: {f}: 3 keys are not settings (data-schema/pipeline-config.schema.json lists the settings):\n\
             {f}: [events] a_host is not a setting\n\
             {f}: [events] dangerous_decel is not a setting; did you mean dangerous_decel_g?\n\
             {f}: [roc] alarm_windw_s is not a setting; did you mean alarm_window_s?"
        )
    );
    assert!(!se.contains("expected one of") && !se.contains("a_host_mps2"), "{se}");
}

#[test]
fn warnings_group_by_kind_and_one_cluster_is_singular() {
    // Two trips whose headers spell `ADAS` and `Brake`: one group per kind, across both files.
    let d = tempfile::tempdir().unwrap();
    let logs = d.path().join("logs");
    for t in ["trip_0000", "trip_0001"] {
        let to = logs.join(t);
        std::fs::create_dir_all(&to).unwrap();
        for f in ["ego.csv", "targets.csv", "lanes.csv", "trip.toml"] {
            std::fs::copy(fixture_logs().join(t).join(f), to.join(f)).unwrap();
        }
        let ego = to.join("ego.csv");
        let text = std::fs::read_to_string(&ego).unwrap();
        let (head, rest) = text.split_once('\n').unwrap();
        std::fs::write(&ego, format!("{}\n{rest}", head.replace("adas", "ADAS").replace("brake,", "Brake,"))).unwrap();
    }
    let o = ndrisk(&["validate", &s(&logs)]);
    exit(&o, 3, "validate");
    let (_, se) = out_err(&o);
    assert!(
        se.contains("  4 warnings in 2 files: a header field is an optional column but for case: not read\n"),
        "{se}"
    );
    // roc on one trip: one cluster.
    let ev = d.path().join("ev");
    exit(&ndrisk(&["extract", &s(&fixture_logs().join("trip_0000")), "--out", &s(&ev)]), 0, "extract one trip");
    let o = ndrisk(&["roc", &s(&ev), "--out", &s(&d.path().join("roc"))]);
    let (so, _) = out_err(&o);
    assert!(so.contains("not testable: 1 cluster (") && !so.contains("1 clusters"), "{so}");
}
