//! `ndrisk synth` end to end: the committed fixture regenerates byte for byte, output does not depend on
//! `--jobs`, CSV and MCAP carry the same trips, and the truth file has the documented columns.
#![allow(clippy::expect_used)] // tests may use expect (workspace lints warn on it elsewhere)

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

fn ndrisk(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ndrisk"))
        .args(args)
        .env("CI", "1")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run ndrisk: {e}"))
}

/// Every file under `dir`, by relative path.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        let Ok(rd) = std::fs::read_dir(d) else { return };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else if let (Ok(rel), Ok(b)) = (p.strip_prefix(root), std::fs::read(&p)) {
                out.insert(rel.to_path_buf(), b);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn assert_same(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>(), "different file lists");
    for (k, v) in &fa {
        assert!(v == &fb[k], "{} differs", k.display());
    }
}

#[test]
fn fixture_regenerates_byte_identically() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = tmp.path().join("synth");
    let o = ndrisk(&[
        "--config",
        "fixtures/synth.toml",
        "--jobs",
        "2",
        "synth",
        "--out",
        &out.display().to_string(),
        "--trips",
        "2",
        "--seed",
        "7",
        "--format",
        "both",
    ]);
    assert!(o.status.success(), "synth failed: {}", String::from_utf8_lossy(&o.stderr));
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/synth");
    assert_same(&fixture, &out);
}

#[test]
fn output_does_not_depend_on_jobs_and_truth_has_spec_columns() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let run = |jobs: &str, name: &str| {
        let out = tmp.path().join(name);
        let o = ndrisk(&["--jobs", jobs, "synth", "--out", &out.display().to_string(), "--trips", "3", "--seed", "3"]);
        assert!(o.status.success(), "synth failed: {}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let a = run("1", "a");
    let b = run("2", "b");
    assert_same(&a, &b);
    let truth = std::fs::read_to_string(a.join("truth.csv")).expect("truth.csv");
    assert_eq!(truth.lines().next(), Some("trip,event_id,kind,label,onset_t,lead_id,crossing_t"));
    assert!(truth.lines().any(|l| l.contains(",dangerous,")) && truth.lines().any(|l| l.contains(",normal,")));
    for i in 0..3 {
        let id = format!("trip_{i:04}");
        assert!(a.join("csv").join(&id).join("ego.csv").is_file());
        assert!(a.join("mcap").join(format!("{id}.mcap")).is_file());
    }
}

#[test]
fn csv_and_mcap_carry_the_same_trip() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = tmp.path().join("s");
    let o = ndrisk(&["synth", "--out", &out.display().to_string(), "--trips", "1", "--seed", "5", "--format", "both"]);
    assert!(o.status.success(), "synth failed: {}", String::from_utf8_lossy(&o.stderr));
    let c = ndrisk::ingest::csv::read_trip(&out.join("csv/trip_0000"), None).expect("read csv");
    let m = ndrisk::ingest::mcap::read_trip(&out.join("mcap/trip_0000.mcap"), None).expect("read mcap");
    assert_eq!(c.ego, m.ego);
    assert_eq!(c.targets, m.targets);
    assert_eq!(c.lanes, m.lanes);
    let (g, _) = ndrisk::synth::generate_trip(
        &ndrisk::synth::SynthSettings::default(),
        ndrisk::synth::Profile::Default,
        1,
        5,
        0,
    );
    assert_eq!(c.ego, g.ego);
}

#[test]
fn zero_trips_is_a_usage_error() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let o = ndrisk(&["synth", "--out", &tmp.path().display().to_string(), "--trips", "0"]);
    assert_eq!(o.status.code(), Some(2));
}

/// `ndrisk run` on `synth --profile paper` (a small population: the paper's mix of kinds at about 1/15 of its
/// counts, so the test stays fast) exits 0 with the default config: synth builds 16 s of following before every
/// braking that is an ROC case, so the default 15 s main ROC has its dangerous cases; replay's lead
/// reconstruction tolerance grows with range, so synth's range noise at 60–80 m does not skip events; and the
/// synth's own short lead dropouts are bridged by replay as by the extraction.
#[test]
fn run_on_synth_paper_profile_exits_0() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let cfg = tmp.path().join("cfg.toml");
    let mix = "[synth.paper_mix]\ndangerous_following = 6\nnormal_following = 55\nmoderate_following = 0\n\
               dangerous_cut_in = 6\nnormal_cut_in = 17\nadas = 8\nlong_following = 0\n";
    std::fs::write(&cfg, mix).unwrap_or_else(|e| panic!("{e}"));
    let logs = tmp.path().join("logs");
    let o = ndrisk(&[
        "--config",
        &cfg.to_string_lossy(),
        "synth",
        "--profile",
        "paper",
        "--out",
        &logs.to_string_lossy(),
        "--trips",
        "3",
        "--seed",
        "3",
        "--format",
        "csv",
    ]);
    assert_eq!(o.status.code(), Some(0), "synth: {}", String::from_utf8_lossy(&o.stderr));
    let out = tmp.path().join("run");
    let (logs_csv, out_s) = (logs.join("csv"), out.to_string_lossy());
    let o = ndrisk(&["run", &logs_csv.to_string_lossy(), "--out", &out_s, "--no-simulate"]);
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(0), "run exit {:?}:\n{stdout}\n{stderr}", o.status.code());
}

/// `--drivers N`: every trip names its driver (trip i → driver i mod N, in trip.toml and the MCAP metadata),
/// `truth_drivers.csv` lists the N drivers in id order, and the output depends on the seed but not on `--jobs`;
/// SDs that do not fit inside the population's, or an SD without drivers, are usage errors naming the flag.
#[test]
fn drivers_are_named_in_every_trip_and_listed_with_their_offsets() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let cfg = tmp.path().join("cfg.toml");
    let mix = "[synth.default_mix]\ndangerous_following = 2\nnormal_following = 1\nmoderate_following = 0\n\
               dangerous_cut_in = 0\nnormal_cut_in = 0\nadas = 0\nlong_following = 0\n";
    std::fs::write(&cfg, mix).expect("config");
    let cfg = cfg.display().to_string();
    let run = |jobs: &str, seed: &str, name: &str, extra: &[&str]| {
        let out = tmp.path().join(name);
        let out_s = out.display().to_string();
        let mut args = vec!["--config", &cfg, "--jobs", jobs, "synth", "--out", &out_s, "--trips", "4", "--seed", seed];
        args.extend_from_slice(extra);
        (out, ndrisk(&args))
    };
    let flags = ["--drivers", "3", "--driver-sd-ittc", "0.2", "--driver-sd-tm", "0.1"];
    let (a, o) = run("1", "3", "a", &flags);
    assert!(o.status.success(), "synth failed: {}", String::from_utf8_lossy(&o.stderr));
    let (b, o) = run("2", "3", "b", &flags);
    assert!(o.status.success(), "synth failed: {}", String::from_utf8_lossy(&o.stderr));
    assert_same(&a, &b);
    for i in 0..4 {
        let want = format!("d0{}", i % 3 + 1);
        let toml = std::fs::read_to_string(a.join(format!("csv/trip_{i:04}/trip.toml"))).expect("trip.toml");
        assert!(toml.contains(&format!("driver = \"{want}\"")), "trip {i}: {toml}");
        let m = ndrisk::ingest::mcap::read_trip(&a.join(format!("mcap/trip_{i:04}.mcap")), None).expect("mcap");
        assert_eq!(m.meta.driver.as_deref(), Some(want.as_str()), "trip {i}");
    }
    let truth = std::fs::read_to_string(a.join("truth_drivers.csv")).expect("truth_drivers.csv");
    let lines: Vec<&str> = truth.lines().collect();
    assert_eq!(lines[0], "driver,ittc_offset,tm_offset");
    assert_eq!(lines[1..].iter().map(|l| &l[..3]).collect::<Vec<_>>(), ["d01", "d02", "d03"]);
    let offsets: Vec<f64> =
        lines[1..].iter().flat_map(|l| l.split(',').skip(1)).map(|x| x.parse().expect("number")).collect();
    assert!(offsets.iter().all(|x| x.is_finite() && x.abs() < 1.0) && offsets.iter().any(|&x| x != 0.0), "{truth}");
    let (c, o) = run("2", "4", "c", &flags);
    assert!(o.status.success(), "synth failed: {}", String::from_utf8_lossy(&o.stderr));
    assert_ne!(std::fs::read(c.join("truth_drivers.csv")).expect("c"), truth.as_bytes(), "offsets follow the seed");
    // Without drivers there is no driver key and no truth_drivers.csv.
    let (d, o) = run("2", "3", "d", &[]);
    assert!(o.status.success(), "synth failed: {}", String::from_utf8_lossy(&o.stderr));
    assert!(!d.join("truth_drivers.csv").exists());
    assert!(!std::fs::read_to_string(d.join("csv/trip_0000/trip.toml")).expect("toml").contains("driver"));
    for (bad, says) in [
        (vec!["--drivers", "3", "--driver-sd-ittc", "0.5"], "--driver-sd-ittc 0.5"),
        (vec!["--drivers", "3", "--driver-sd-tm=-0.1"], "--driver-sd-tm -0.1"),
        (vec!["--driver-sd-ittc", "0.1"], "--driver-sd-ittc 0.1: needs --drivers"),
        (vec!["--drivers", "5"], "--drivers 5: needs at least as many trips"),
    ] {
        let (_, o) = run("1", "3", "e", &bad);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {err}");
        assert!(err.contains(says), "{bad:?}: {err}");
    }
}
