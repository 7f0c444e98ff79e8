//! Drivers end to end (docs/ingest.md "Drivers", docs/statistics.md "Drivers: a mixed model"): `extract
//! --drivers FILE` names the trips' drivers in the tables (and redoes an up-to-date set when the file changes),
//! `calibrate --by driver` writes `[population_model]` and `[drivers]`, and `replay` uses the trip's driver's
//! thresholds; a bad drivers file is an error naming the file and row.

use crate::{exit, ndrisk_reproducible as ndrisk, repo, s};

/// The committed fixture trips (`fixtures/synth/csv`: trip_0000, trip_0001).
fn fixture() -> String {
    s(&repo().join("fixtures/synth/csv"))
}

#[test]
fn drivers_flow_from_the_drivers_file_to_the_calibration_and_the_replay() {
    let dir = tempfile::tempdir().unwrap();
    let drivers = dir.path().join("drivers.csv");
    std::fs::write(&drivers, "trip,driver\ntrip_0000,d01\ntrip_0001,d02\n").unwrap();
    let ev = dir.path().join("events");
    exit(&ndrisk(&["extract", &fixture(), "--out", &s(&ev), "--drivers", &s(&drivers)]), 0, "extract");
    let events = std::fs::read_to_string(ev.join("events.csv")).unwrap();
    assert!(events.lines().next().unwrap().ends_with(",driver"), "{events}");
    for line in events.lines().skip(1) {
        let want = if line.starts_with("trip_0000,") { ",d01" } else { ",d02" };
        assert!(line.ends_with(want), "{line}");
    }
    let onsets = std::fs::read_to_string(ev.join("onsets.csv")).unwrap();
    assert!(onsets.lines().skip(1).all(|l| l.ends_with(",d01") || l.ends_with(",d02")), "{onsets}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ev.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["drivers_file"], s(&drivers));

    // Up to date with the same file; a changed file redoes the set.
    let again = ndrisk(&["extract", &fixture(), "--out", &s(&ev), "--drivers", &s(&drivers)]);
    exit(&again, 0, "extract again");
    assert!(
        String::from_utf8_lossy(&again.stdout).contains("up to date"),
        "{}",
        String::from_utf8_lossy(&again.stdout)
    );
    std::fs::write(&drivers, "trip,driver\ntrip_0000,d01\ntrip_0001,d01\n").unwrap();
    let changed = ndrisk(&["extract", &fixture(), "--out", &s(&ev), "--drivers", &s(&drivers)]);
    exit(&changed, 0, "extract with a changed drivers file");
    assert!(!String::from_utf8_lossy(&changed.stdout).contains("up to date"));
    let events = std::fs::read_to_string(ev.join("events.csv")).unwrap();
    assert!(events.lines().skip(1).all(|l| l.ends_with(",d01")), "{events}");
    std::fs::write(&drivers, "trip,driver\ntrip_0000,d01\ntrip_0001,d02\n").unwrap();
    exit(&ndrisk(&["extract", &fixture(), "--out", &s(&ev), "--drivers", &s(&drivers)]), 0, "extract");

    // calibrate --by driver: the TOML holds the model and both drivers, and takeover reads it back.
    let cal = dir.path().join("cal.toml");
    let out = ndrisk(&["calibrate", &s(&ev), "--out", &s(&cal), "--by", "driver"]);
    exit(&out, 0, "calibrate --by driver");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("drivers: 2 drivers, 21 dangerous onsets"), "{stdout}");
    let c = takeover::Calibration::load(&cal).unwrap();
    assert_eq!(c.schema_version, takeover::calibration::SCHEMA_VERSION);
    assert_eq!(c.population_model.unwrap().n_drivers, 2);
    assert_eq!(c.drivers.keys().collect::<Vec<_>>(), ["d01", "d02"]);
    // 21 dangerous onsets of the fixture: 10 of trip_0000, 11 of trip_0001 (fixtures/synth/truth.csv).
    assert_eq!((c.drivers["d01"].n_onsets, c.drivers["d02"].n_onsets), (10, 11));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("cal.report.json")).unwrap()).unwrap();
    assert_eq!(report["drivers"]["drivers"].as_array().unwrap().len(), 2);

    // replay: every run of a trip with a driver in the calibration used that driver's thresholds.
    let rp = dir.path().join("replay");
    let out = ndrisk(&[
        "replay",
        &s(&ev),
        "--calibration",
        &s(&cal),
        "--out",
        &s(&rp),
        "--no-plots",
        "--variants",
        "as-recorded",
    ]);
    crate::exit(&out, 0, "replay");
    let csv = std::fs::read_to_string(rp.join("replay.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",driver,thresholds"));
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(!rows.is_empty());
    assert!(rows.iter().all(|l| l.ends_with(",d01,driver") || l.ends_with(",d02,driver")), "{csv}");
}

#[test]
fn a_bad_drivers_file_is_refused_naming_file_and_row() {
    let dir = tempfile::tempdir().unwrap();
    let drivers = dir.path().join("drivers.csv");
    for (text, want) in [
        ("trip,name\ntrip_0000,d01\n", "the header is `trip,name`, expected `trip,driver`"),
        ("trip,driver\ntrip_0000,d01\ntrip_0000,d02\n", "row 2: trip `trip_0000` is listed twice"),
        ("trip,driver\ntrip_0000,\n", "row 1 (trip `trip_0000`): the driver id is empty"),
    ] {
        std::fs::write(&drivers, text).unwrap();
        let ev = dir.path().join("events");
        let out = ndrisk(&["extract", &fixture(), "--out", &s(&ev), "--drivers", &s(&drivers)]);
        exit(&out, 1, text);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("drivers file {}: {want}", s(&drivers))), "{err}");
        assert!(!ev.exists(), "nothing is written for a refused drivers file");
    }
    let missing = dir.path().join("none.csv");
    exit(
        &ndrisk(&["extract", &fixture(), "--out", &s(&dir.path().join("e")), "--drivers", &s(&missing)]),
        2,
        "missing",
    );
}

/// Issue's end-to-end check: `synth --drivers 40 --driver-sd-ittc 0.2` (fixtures/synth_drivers.toml: one trip of
/// 32 dangerous car-following episodes per driver) → `extract` → `calibrate --by driver` gives ≥ 30 onsets per
/// driver, τ of 1/TTC within 3 SE of the true 0.2 (SE from the profile interval, width / 2·1.96), and BLUPs
/// correlated ≥ 0.9 with the true offsets of `truth_drivers.csv`. Bootstraps shortened for a debug build.
#[test]
fn synth_drivers_come_back_from_extract_and_calibrate_by_driver() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("cfg.toml");
    let mut text = std::fs::read_to_string(repo().join("fixtures/synth_drivers.toml")).unwrap();
    text.push_str("\n[calibrate]\ndriver_replicates = 50\n\n[calibrate.bootstrap]\nreplicates = 50\n");
    std::fs::write(&cfg, text).unwrap();
    let (logs, ev, cal) = (dir.path().join("s40"), dir.path().join("ev"), dir.path().join("cal.toml"));
    let cfg = s(&cfg);
    let synth = ["--config", &cfg, "synth", "--out", &s(&logs), "--trips", "40", "--seed", "1", "--format", "csv"];
    exit(&ndrisk(&synth), 0, "synth --drivers 40");
    exit(&ndrisk(&["extract", &s(&logs.join("csv")), "--out", &s(&ev)]), 0, "extract");
    let out = ndrisk(&["--config", &cfg, "calibrate", &s(&ev), "--out", &s(&cal), "--by", "driver"]);
    exit(&out, 0, "calibrate --by driver");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("cal.report.json")).unwrap()).unwrap();
    let d = &report["drivers"];
    let rows = d["drivers"].as_array().unwrap();
    assert_eq!(rows.len(), 40);
    let n_min = rows.iter().map(|r| r["thresholds"]["n_onsets"].as_u64().unwrap()).min().unwrap();
    assert!(n_min >= 30, "fewest onsets of a driver: {n_min}");
    let tau = d["model"]["tau_ittc"].as_f64().unwrap();
    let ci: Vec<f64> = d["tau_ittc_ci"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let se = (ci[1] - ci[0]) / (2.0 * 1.96);
    assert!((tau - 0.2).abs() <= 3.0 * se, "τ = {tau} (interval {ci:?}, SE {se}) vs the true 0.2");
    // truth_drivers.csv: driver,ittc_offset,tm_offset in id order, as the report's rows.
    let truth = std::fs::read_to_string(logs.join("truth_drivers.csv")).unwrap();
    let truth: Vec<(String, f64, f64)> = truth
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].to_string(), f[1].parse().unwrap(), f[2].parse().unwrap())
        })
        .collect();
    let ids: Vec<&str> = rows.iter().map(|r| r["driver"].as_str().unwrap()).collect();
    assert_eq!(ids, truth.iter().map(|t| t.0.as_str()).collect::<Vec<_>>());
    let corr = |a: &[f64], b: &[f64]| {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        cov / (a.iter().map(|x| (x - ma).powi(2)).sum::<f64>() * b.iter().map(|y| (y - mb).powi(2)).sum::<f64>()).sqrt()
    };
    let blup = |k: &str| rows.iter().map(|r| r["thresholds"][k].as_f64().unwrap()).collect::<Vec<f64>>();
    let (ci_corr, tm_corr) = (
        corr(&blup("ittc_offset"), &truth.iter().map(|t| t.1).collect::<Vec<_>>()),
        corr(&blup("tm_offset"), &truth.iter().map(|t| t.2).collect::<Vec<_>>()),
    );
    println!(
        "synth drivers end to end: τ(1/TTC) = {tau:.3} [{:.3}, {:.3}], fewest onsets {n_min}, BLUP correlation 1/TTC {ci_corr:.3}, TM {tm_corr:.3}",
        ci[0], ci[1]
    );
    assert!(ci_corr >= 0.9, "BLUP correlation of 1/TTC: {ci_corr}");
}
