//! Sharded extraction (issue 14 "Must show"): `extract --shard I/3` × 3 then `merge` gives the unsharded tables
//! byte for byte; `calibrate` (and `roc`) on the three folders give what they give on the one; adding a trip moves
//! only that trip and redoes only its shard; `merge` refuses incomplete, overlapping or mismatched sets.
//!
//! Data: 6 synth trips, plus a copy of one trip under another path (same trip id: the later one in path order is
//! skipped, also across shards) and one unreadable trip (a skip with a reason), in a nested layout.

use crate::{exit, ndrisk, ndrisk_reproducible, s};
use std::path::{Path, PathBuf};

const TABLES: [&str; 6] =
    ["events.parquet", "events.csv", "onsets.csv", "series.parquet", "summary.json", "manifest.json"];

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
        }
    }
}

/// LOGS with 6 synth trips under `fleet/`, a same-id copy of trip_0002 under `zz/`, a broken trip under `bad/`.
fn dataset(root: &Path) -> PathBuf {
    let syn = root.join("synth");
    exit(&ndrisk(&["synth", "--trips", "6", "--format", "csv", "--seed", "14", "--out", &s(&syn)]), 0, "synth");
    let logs = root.join("logs");
    for e in std::fs::read_dir(syn.join("csv")).unwrap() {
        let p = e.unwrap().path();
        copy_dir(&p, &logs.join("fleet").join(p.file_name().unwrap()));
    }
    copy_dir(&syn.join("csv/trip_0002"), &logs.join("zz/trip_0002_copy"));
    std::fs::create_dir_all(logs.join("bad/broken")).unwrap();
    std::fs::write(logs.join("bad/broken/ego.csv"), "t,speed\n0,not-a-number\n").unwrap();
    logs
}

fn extract(logs: &Path, out: &Path, extra: &[&str]) -> String {
    let mut a = vec!["extract".to_string(), s(logs), "--out".into(), s(out), "--jobs".into(), "2".into()];
    a.extend(extra.iter().map(|x| x.to_string()));
    let refs: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = ndrisk(&refs);
    // Exactly 3 when the folder's summary lists a skipped trip or a warning (the shard holding the broken trip
    // or the duplicate id), else 0.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let clean = summary["skipped"].as_array().unwrap().is_empty() && summary["warnings"].as_array().unwrap().is_empty();
    exit(&o, if clean { 0 } else { 3 }, "extract");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn shards(logs: &Path, root: &Path, n: u32) -> Vec<PathBuf> {
    (0..n)
        .map(|i| {
            let d = root.join(format!("shard{i}"));
            extract(logs, &d, &["--shard", &format!("{i}/{n}")]);
            d
        })
        .collect()
}

fn inputs_of(dir: &Path) -> Vec<String> {
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    m["inputs"].as_array().unwrap().iter().map(|r| r["path"].as_str().unwrap().to_string()).collect()
}

fn assert_same(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{f} differs between {} and {}", a.display(), b.display());
    }
}

#[test]
fn three_shards_merged_are_the_unsharded_extract_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let logs = dataset(tmp.path());
    let one = tmp.path().join("one");
    extract(&logs, &one, &[]);
    let dirs = shards(&logs, tmp.path(), 3);
    // Every shard holds something, and together exactly the 8 trips.
    let mut all: Vec<String> = dirs.iter().flat_map(|d| inputs_of(d)).collect();
    assert!(dirs.iter().all(|d| !inputs_of(d).is_empty()), "a shard is empty; pick another seed");
    all.sort();
    assert_eq!(all.len(), 8);
    let merged = tmp.path().join("merged");
    let mut a = vec!["merge".to_string()];
    // Any order of the folders.
    a.extend(dirs.iter().rev().map(|d| s(d)));
    a.extend(["--out".to_string(), s(&merged)]);
    let o = ndrisk(&a.iter().map(String::as_str).collect::<Vec<_>>());
    exit(&o, 3, "merge");
    assert_same(&one, &merged, &TABLES);
    // The duplicate id and the broken trip are reported as the unsharded run reports them.
    let summary = std::fs::read_to_string(merged.join("summary.json")).unwrap();
    assert!(summary.contains("already used by an earlier trip") && summary.contains("broken"), "{summary}");

    // Calibration (and ROC) from the three folders = from the one.
    let cal = |inputs: &[PathBuf], name: &str| {
        let out = tmp.path().join(name);
        let mut a = vec!["calibrate".to_string()];
        a.extend(inputs.iter().map(|d| s(d)));
        a.extend(["--out".to_string(), s(&out.join("calibration.toml"))]);
        exit(&ndrisk_reproducible(&a.iter().map(String::as_str).collect::<Vec<_>>()), 0, "calibrate");
        let mut a = vec!["roc".to_string()];
        a.extend(inputs.iter().map(|d| s(d)));
        a.extend(["--calibration".into(), s(&out.join("calibration.toml")), "--out".into(), s(&out)]);
        exit(&ndrisk(&a.iter().map(String::as_str).collect::<Vec<_>>()), 0, "roc");
        out
    };
    let c1 = cal(std::slice::from_ref(&one), "cal_one");
    let c3 = cal(&dirs, "cal_three");
    assert_same(&c1, &c3, &["calibration.toml", "calibration.report.json", "roc.csv"]);
    // The ROC summary names the calibration file it used; apart from that path it is the same.
    let roc = |d: &Path| std::fs::read_to_string(d.join("roc_summary.json")).unwrap().replace(&s(d), "<dir>");
    assert_eq!(roc(&c1), roc(&c3));
}

#[test]
fn adding_a_trip_moves_only_that_trip_and_redoes_only_its_shard() {
    let tmp = tempfile::tempdir().unwrap();
    let logs = dataset(tmp.path());
    let dirs = shards(&logs, tmp.path(), 3);
    let before: Vec<Vec<String>> = dirs.iter().map(|d| inputs_of(d)).collect();
    let digests = |d: &Path| std::fs::read(d.join("series.parquet")).unwrap();
    let series_before: Vec<Vec<u8>> = dirs.iter().map(|d| digests(d)).collect();

    // A new trip: only its shard gains it, every other trip stays where it was.
    copy_dir(&logs.join("fleet/trip_0001"), &logs.join("fleet/trip_0001_b"));
    let toml = std::fs::read_to_string(logs.join("fleet/trip_0001/trip.toml")).unwrap();
    std::fs::write(logs.join("fleet/trip_0001_b/trip.toml"), toml.replace("trip_0001", "trip_0001_b")).unwrap();
    let key = "fleet/trip_0001_b";
    let target = ndrisk::event_set::shard::shard_of(key, 3) as usize;
    let mut redone = Vec::new();
    for (i, d) in dirs.iter().enumerate() {
        let out = extract(&logs, d, &["--shard", &format!("{i}/3")]);
        if !out.contains("up to date") {
            redone.push(i);
        }
    }
    // Only the shard that gained the trip is redone; the others only record the new listing of LOGS.
    assert_eq!(redone, vec![target]);
    for (i, d) in dirs.iter().enumerate() {
        let mut expect = before[i].clone();
        if i == target {
            expect.push(key.to_string());
            expect.sort_by(|a, b| Path::new(a).cmp(Path::new(b)));
        }
        assert_eq!(inputs_of(d), expect, "shard {i}");
        if i != target {
            assert_eq!(digests(d), series_before[i], "shard {i} series changed");
        }
    }

    // The updated set still merges into the unsharded extract of the new LOGS.
    let (one, merged) = (tmp.path().join("one"), tmp.path().join("merged"));
    extract(&logs, &one, &[]);
    let mut a = vec!["merge".to_string()];
    a.extend(dirs.iter().map(|d| s(d)));
    a.extend(["--out".to_string(), s(&merged)]);
    exit(&ndrisk(&a.iter().map(String::as_str).collect::<Vec<_>>()), 3, "merge");
    assert_same(&one, &merged, &TABLES);

    // Resume: nothing changed → nothing redone; a changed input redoes its shard only; --force redoes anyway.
    for (i, d) in dirs.iter().enumerate() {
        assert!(extract(&logs, d, &["--shard", &format!("{i}/3")]).contains("up to date"), "shard {i}");
    }
    let changed = "fleet/trip_0003";
    let owner = ndrisk::event_set::shard::shard_of(changed, 3) as usize;
    let ego = logs.join(changed).join("targets.csv");
    let mut text = std::fs::read_to_string(&ego).unwrap();
    text.push('\n');
    std::fs::write(&ego, text).unwrap();
    for (i, d) in dirs.iter().enumerate() {
        let out = extract(&logs, d, &["--shard", &format!("{i}/3")]);
        assert_eq!(!out.contains("up to date"), i == owner, "shard {i} after changing {changed}:\n{out}");
    }
    assert!(!extract(&logs, &dirs[0], &["--shard", "0/3", "--force"]).contains("up to date"));
}

#[test]
fn merge_refuses_incomplete_overlapping_or_mismatched_sets() {
    let tmp = tempfile::tempdir().unwrap();
    let logs = dataset(tmp.path());
    let dirs = shards(&logs, tmp.path(), 3);
    let out = tmp.path().join("m");
    let merge = |ds: &[&Path]| {
        let mut a = vec!["merge".to_string()];
        a.extend(ds.iter().map(|d| s(d)));
        a.extend(["--out".to_string(), s(&out)]);
        let o = ndrisk(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(o.status.code(), Some(1), "merge of {ds:?} should fail");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = merge(&[&dirs[0], &dirs[1]]);
    assert!(e.contains("2/3") && e.contains("missing") && e.contains(&s(&dirs[1])), "{e}");
    let e = merge(&[&dirs[0], &dirs[1], &dirs[2], &dirs[1]]);
    assert!(e.contains("overlap") && e.contains(&s(&dirs[1])), "{e}");
    // Other settings: one shard extracted with another [events] value.
    let cfg = tmp.path().join("other.toml");
    std::fs::write(&cfg, "[events]\nmin_episode_s = 6.0\n").unwrap();
    let other = tmp.path().join("other2");
    extract(&logs, &other, &["--shard", "2/3", "--config", &s(&cfg)]);
    let e = merge(&[&dirs[0], &dirs[1], &other]);
    assert!(e.contains("settings digest") && e.contains(&s(&dirs[0])) && e.contains(&s(&other)), "{e}");
    // Other N.
    let two = tmp.path().join("two");
    extract(&logs, &two, &["--shard", "1/2"]);
    let e = merge(&[&dirs[0], &dirs[1], &two]);
    assert!(e.contains("shard count") && e.contains(&s(&two)), "{e}");
    // A damaged shard.
    std::fs::write(dirs[2].join("onsets.csv"), "trip,event_id\n").unwrap();
    let e = merge(&[&dirs[0], &dirs[1], &dirs[2]]);
    assert!(e.contains(&s(&dirs[2])) && e.contains("do not match"), "{e}");
    // Folders that are not shards at all (the logs; not a folder holding --out, which is refused as usage).
    let e = merge(&[&dirs[0], &logs]);
    assert!(e.contains("manifest.json"), "{e}");
    // Bad --shard is a usage error.
    let o = ndrisk(&["extract", &s(&logs), "--out", &s(&out), "--shard", "3/3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("0..N-1"));
}
