//! Calibration files of every schema version this build reads, and what it does with not-estimable thresholds
//! (schema 3, `[not_estimable]`): it falls back to named defaults, lists them, and refuses the file where asked.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use takeover::calibration::{MIN_PERCENTILE_ONSETS, SCHEMA_VERSION};
use takeover::{Calibration, CalibrationError};

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}

/// Old files (the crate's committed examples before schema 3) still load, unchanged.
#[test]
fn schema_1_and_2_files_still_load() {
    let v1 = Calibration::load(&data("tests/data/schema_v1.toml")).unwrap();
    assert_eq!(v1.schema_version, 1);
    assert!(v1.fallbacks().is_empty() && v1.not_estimable.is_none());
    assert_eq!(v1.obvious_risk.intercept_p5, 0.6046838313258263);
    v1.require_estimable("v1").unwrap();
    let v2 = Calibration::load(&data("tests/data/schema_v2_drivers.toml")).unwrap();
    assert_eq!((v2.schema_version, v2.drivers.len()), (2, 2));
    assert!(v2.fallbacks().is_empty());
}

/// The committed files (written by ndrisk from the fixture, 21 onsets ≥ 20): schema 3, every threshold estimated.
#[test]
fn the_committed_files_are_full_schema_3_files() {
    for f in ["data/calibration.toml", "data/calibration_drivers.toml"] {
        let cal = Calibration::load(&data(f)).unwrap();
        assert_eq!(cal.schema_version, SCHEMA_VERSION, "{f}");
        assert!(cal.not_estimable.is_none() && cal.fallbacks().is_empty(), "{f}");
        cal.require_estimable(f).unwrap();
    }
}

/// A file of 12 onsets: the 5th/95th percentile keys are absent, the loader fills the named fallbacks, lists
/// them, `require_estimable` refuses with the keys, and the file round-trips (the keys stay absent).
#[test]
fn a_not_estimable_file_falls_back_to_named_defaults_and_says_so() {
    let mut cal = Calibration::paper();
    cal.obvious_risk.intercept_p50 = 1.9; // above the paper's c95 = 1.73: the fallback moves to c50
    cal.obvious_risk.intercept_p95 = 2.5;
    cal.potential_risk.tm_pr2 = 0.6;
    cal.mark_not_estimable(true, false, 12, format!("12 dangerous onsets < {MIN_PERCENTILE_ONSETS}"));
    let text = cal.to_toml_string().unwrap();
    assert!(text.contains("[not_estimable]") && text.contains("intercept_p50 = 1.9"), "{text}");
    for key in ["intercept_p5 =", "intercept_p95 =", "tm_pr1 =", "tm_pr3 ="] {
        assert!(!text.contains(key), "{key} written: {text}");
    }
    let back = Calibration::from_toml_str(&text, "small.toml").unwrap();
    assert_eq!(back, cal);
    let o = &back.obvious_risk;
    assert_eq!((o.intercept_p5, o.intercept_p95), (0.49, 1.9));
    assert_eq!((back.potential_risk.tm_pr1, back.potential_risk.tm_pr3), (1.4, 0.0));
    let keys: Vec<String> = back.fallbacks().into_iter().map(|f| f.key).collect();
    assert_eq!(
        keys,
        ["obvious_risk.intercept_p5", "obvious_risk.intercept_p95", "potential_risk.tm_pr1", "potential_risk.tm_pr3"]
    );
    let e = back.require_estimable("small.toml").unwrap_err();
    assert!(matches!(&e, CalibrationError::NotEstimable { keys, .. } if keys.len() == 4), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("small.toml") && msg.contains("obvious_risk.intercept_p5") && msg.contains("12 dangerous"),
        "{msg}"
    );
    // A controller built from it runs (on the fallbacks).
    takeover::LongitudinalController::new(&back, takeover::LongitudinalSettings::default()).unwrap();
}

#[test]
fn a_key_both_given_and_listed_or_an_unknown_key_is_an_error() {
    let mut cal = Calibration::paper();
    cal.mark_not_estimable(true, false, 5, "5 < 20".into());
    let text = cal.to_toml_string().unwrap();
    let both = text.replace("intercept_p50 =", "intercept_p5 = 0.4\nintercept_p50 =");
    let e = Calibration::from_toml_str(&both, "x.toml").unwrap_err().to_string();
    assert!(e.contains("obvious_risk.intercept_p5 is both given and listed"), "{e}");
    let unknown = text.replace("\"intercept_p95\"", "\"intercept_p50\"");
    let e = Calibration::from_toml_str(&unknown, "x.toml").unwrap_err().to_string();
    assert!(e.contains("intercept_p50") && e.contains("not one of"), "{e}");
    let old = text.replace("schema_version = 3", "schema_version = 2");
    let e = Calibration::from_toml_str(&old, "x.toml").unwrap_err().to_string();
    assert!(e.contains("schema_version = 3"), "{e}");
}

/// Per-driver tables: the driver's omitted thresholds are the population's shifted by its median offset.
#[test]
fn a_drivers_fallback_is_the_population_shifted_by_its_median_offset() {
    let mut cal = Calibration::load(&data("data/calibration_drivers.toml")).unwrap();
    cal.mark_not_estimable(false, true, 12, "the driver model has 12 onsets < 20".into());
    let text = cal.to_toml_string().unwrap();
    let back = Calibration::from_toml_str(&text, "d.toml").unwrap();
    assert_eq!(back, cal);
    let (id, d) = back.drivers.iter().next().unwrap();
    let o = &back.obvious_risk;
    assert!((d.intercept_p5 - (o.intercept_p5 + d.intercept_p50 - o.intercept_p50)).abs() < 1e-12);
    assert!(back.fallbacks().iter().any(|f| f.key == format!("drivers.{id}.tm_pr1")));
    assert!(back.fallbacks().iter().all(|f| !f.key.starts_with("obvious_risk")));
}
