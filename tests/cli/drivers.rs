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
    assert!(stdout.contains("drivers: 2 drivers, 23 dangerous onsets"), "{stdout}");
    let c = takeover::Calibration::load(&cal).unwrap();
    assert_eq!(c.schema_version, takeover::drivers::SCHEMA_VERSION_DRIVERS);
    assert_eq!(c.population_model.unwrap().n_drivers, 2);
    assert_eq!(c.drivers.keys().collect::<Vec<_>>(), ["d01", "d02"]);
    // 23 dangerous onsets of the fixture: 12 of trip_0000, 11 of trip_0001 (fixtures/synth/truth.csv).
    assert_eq!(c.drivers["d01"].n_onsets + c.drivers["d02"].n_onsets, 23);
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
    assert!(matches!(out.status.code(), Some(0 | 3)), "replay: {}", String::from_utf8_lossy(&out.stderr));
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
