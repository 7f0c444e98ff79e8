//! `ndrisk roc` (issue 25): every case of the main ROC is scored over the same alarm window, on the bundled
//! fixture and on the paper profile; `--folds K --seed S` is deterministic, another seed deals other folds, and K
//! above the number of clusters is refused.

#![allow(clippy::unwrap_used)]

use crate::{exit, ndrisk_reproducible as ndrisk, repo, s};
use ndrisk::roc::{RocSettings, scored_windows};
use std::path::Path;

/// Least share of the fixture's dangerous brakings scored at the full alarm window: measured 100 % (21 of 21,
/// this test's `--nocapture` output); the bound leaves room for a case or two a future fixture may clip.
const FIXTURE_BOUND: f64 = 0.9;
/// The same for `synth --profile paper --trips 12 --seed 5`: measured 100 %.
const PAPER_BOUND: f64 = 0.95;

/// Extracts `logs` into `out` and reads the event tables back.
fn extract(logs: &Path, out: &Path) -> ndrisk::events::EventTables {
    exit(&ndrisk(&["extract", &s(logs), "--out", &s(out)]), 0, "extract");
    ndrisk::event_set::read_tables(out).unwrap()
}

/// Every scored case: window length exactly `alarm_window_s` − `min_lead_s`, its samples spanning it up to about
/// one sample interval at each end (sample times are jittered by up to 1.4 × the median interval, and neither
/// end, onset − 15 s nor onset − min_lead_s, is a sample: 3 median intervals of slack in all).
/// Returns the number of scored cases and the share of the dangerous car-following brakings (with an onset)
/// that the main ROC scores at the full window.
fn assert_equal_windows(tables: &ndrisk::events::EventTables, what: &str) -> (usize, f64) {
    let settings = RocSettings::default();
    let w = scored_windows(tables, &settings);
    assert!(w.len() > 10, "{what}: only {} scored cases", w.len());
    for x in &w {
        // Every scored stretch is the window less the minimum lead, ending min_lead_s before the onset.
        let len = settings.alarm_window_s - settings.min_lead_s;
        assert!((x.end - x.start - len).abs() < 1e-9, "{what}: {x:?}");
        assert!(
            x.sample_span_s <= len + 1e-6 && x.sample_span_s >= len - 3.0 * x.sample_interval_s - 1e-6,
            "{what}: {x:?}"
        );
    }
    let dangerous = tables
        .events
        .iter()
        .filter(|e| {
            e.kind == ndrisk::events::EventKind::CarFollowing
                && e.label == ndrisk::events::Label::Dangerous
                && e.onset_t.is_some()
        })
        .count();
    let scored = w.iter().filter(|x| x.label == ndrisk::events::Label::Dangerous).count();
    assert!(dangerous > 0, "{what}: no dangerous braking");
    (w.len(), scored as f64 / dangerous as f64)
}

#[test]
fn roc_scores_every_case_over_the_same_alarm_window_on_the_fixture_and_the_paper_profile() {
    let tmp = tempfile::tempdir().unwrap();
    let fixture = extract(&repo().join("fixtures/synth/csv"), &tmp.path().join("fixture-events"));
    // synth builds `[synth.episodes] history_s` = 16 s of following before every braking that is a case
    // (docs/synth.md), so nearly every dangerous braking has the full 15 s window (bounds: FIXTURE_BOUND,
    // PAPER_BOUND, below the measured shares).
    let (n, share) = assert_equal_windows(&fixture, "fixture");
    eprintln!("fixture: {n} cases scored over 15 s, {:.1} % of the dangerous brakings", 100.0 * share);
    assert!(share >= FIXTURE_BOUND, "fixture: only {:.1} % of the dangerous brakings scored", 100.0 * share);
    let logs = tmp.path().join("paper");
    exit(&ndrisk(&["synth", "--profile", "paper", "--trips", "12", "--seed", "5", "--out", &s(&logs)]), 0, "synth");
    let paper = extract(&logs.join("csv"), &tmp.path().join("paper-events"));
    let (n, share) = assert_equal_windows(&paper, "paper profile");
    eprintln!("paper profile: {n} cases scored over 15 s, {:.1} % of the dangerous brakings", 100.0 * share);
    assert!(share >= PAPER_BOUND, "paper profile: only {:.1} % of the dangerous brakings scored", 100.0 * share);
}

#[test]
fn roc_folds_are_deterministic_for_a_seed() {
    let tmp = tempfile::tempdir().unwrap();
    let logs = tmp.path().join("paper");
    exit(&ndrisk(&["synth", "--profile", "paper", "--trips", "12", "--seed", "9", "--out", &s(&logs)]), 0, "synth");
    let events = tmp.path().join("events");
    extract(&logs.join("csv"), &events);
    let run = |name: &str, extra: &[&str]| -> Vec<u8> {
        let out = tmp.path().join(name);
        let mut args = vec!["roc", events.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        exit(&ndrisk(&args), 0, name);
        std::fs::read(out.join("roc_summary.json")).unwrap()
    };
    let a = run("a", &["--folds", "4", "--seed", "3"]);
    let b = run("b", &["--folds", "4", "--seed", "3"]);
    assert!(a == b, "roc --folds 4 --seed 3 gave different summaries");
    let c = run("c", &["--folds", "4", "--seed", "4"]);
    assert!(a != c, "another seed should deal other folds");
    let j: serde_json::Value = serde_json::from_slice(&a).unwrap();
    assert_eq!(j["out_of_sample"]["folds"], 4);
    assert!(j["verdict"].as_str().unwrap().starts_with("out of sample (4 folds"), "{}", j["verdict"]);
    // 12 trips without '/' are 12 clusters: 13 folds are refused.
    let out =
        ndrisk(&["roc", events.to_str().unwrap(), "--out", tmp.path().join("d").to_str().unwrap(), "--folds", "13"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("roc.folds = 13") && err.contains("12 clusters"), "{err}");
}

/// The fixture's `roc` with the paper's calibration (fitted elsewhere): every number is labelled "external
/// calibration" (not "in sample"), each curve says where it ends, the primary comparison is there, and its 2
/// recordings give no significance verdict ("not testable: 2 clusters"), no p value and no band.
#[test]
fn roc_with_the_papers_calibration_is_external_and_claims_nothing_from_2_clusters() {
    let tmp = tempfile::tempdir().unwrap();
    let events = tmp.path().join("events");
    extract(&repo().join("fixtures/synth/csv"), &events);
    let out = tmp.path().join("roc");
    let cal = repo().join("fixtures/calibration/paper.toml");
    let o = ndrisk(&["roc", &s(&events), "--calibration", &s(&cal), "--out", &s(&out)]);
    exit(&o, 0, "roc --calibration paper.toml");
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{stdout}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("roc_summary.json")).unwrap()).unwrap();
    assert_eq!(j["delong"]["evidence"], "external calibration");
    assert!(j["verdict"].as_str().unwrap().starts_with("external calibration"), "{}", j["verdict"]);
    assert!(!stdout.contains("in sample"), "{stdout}");
    assert!(stdout.contains("verdict (external calibration): not testable: 2 clusters"), "{stdout}");
    for d in j["detectors"].as_array().unwrap() {
        let f = d["support"]["fpr_max"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&f), "{d}");
    }
    let p = &j["delong"]["primary"];
    assert_eq!(p["clusters"], 2);
    assert_eq!(p["testable"], false);
    for r in p["rows"].as_array().unwrap() {
        assert!(r["p"].is_null() && r["verdict"].as_str().unwrap().contains("not testable: 2 clusters"), "{r}");
    }
    for t in j["delong"]["support_tests"].as_array().unwrap() {
        assert!(t["p"].is_null(), "{t}");
    }
    for b in j["delong"]["bands"].as_array().unwrap() {
        assert_eq!(b["contains"], false, "{b}");
        assert!(
            b["verdict"].as_str().unwrap().starts_with("no band")
                || b["verdict"].as_str().unwrap().contains("not testable")
        );
    }
    assert!(!j["verdict"].as_str().unwrap().contains("p < 0.001"), "{}", j["verdict"]);
}

/// `roc_summary.json` on the committed fixture has the four strata of negatives with their counts (measured: 21
/// calm-following windows, 4 light brakings, 2 brakings of the 0.25–0.4 g band, 27 in all), each with its own
/// primary comparison; the calm-following stratum is the main ROC, and the harder negatives lower TTC's TPR at
/// the matched FPR (0.857 against calm following, 0.619 against light braking). The CLI prints one line per
/// stratum and the overall verdict names every stratum.
#[test]
fn roc_summary_has_the_negative_strata_with_counts_on_the_fixture() {
    let tmp = tempfile::tempdir().unwrap();
    let events = tmp.path().join("events");
    extract(&repo().join("fixtures/synth/csv"), &events);
    let out = tmp.path().join("roc");
    let o = ndrisk(&["roc", &s(&events), "--out", &s(&out)]);
    exit(&o, 0, "roc");
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("roc_summary.json")).unwrap()).unwrap();
    let strata = j["strata"]["strata"].as_array().unwrap();
    let got: Vec<(&str, u64, u64)> = strata
        .iter()
        .map(|x| (x["stratum"].as_str().unwrap(), x["negatives"].as_u64().unwrap(), x["dangerous"].as_u64().unwrap()))
        .collect();
    assert_eq!(
        got,
        vec![
            ("calm_following", 21, 21),
            ("light_braking", 4, 21),
            ("moderate_braking", 2, 21),
            ("all_non_dangerous", 27, 21)
        ]
    );
    assert_eq!(j["counts"]["normal"], 21);
    assert_eq!(strata[0]["primary"], j["delong"]["primary"]);
    let ttc = |x: &serde_json::Value| {
        x["primary"]["rows"].as_array().unwrap().iter().find(|r| r["detector"] == "ttc").unwrap()["tpr"]
            .as_f64()
            .unwrap()
    };
    assert!((ttc(&strata[0]) - 18.0 / 21.0).abs() < 1e-12, "{}", ttc(&strata[0]));
    assert!((ttc(&strata[1]) - 13.0 / 21.0).abs() < 1e-12, "{}", ttc(&strata[1]));
    assert_eq!(j["strata"]["moderate_band_g"], serde_json::json!([0.25, 0.4]));
    assert_eq!(j["overlap_confirm_s"], 0.2);
    for (name, n) in [("calm_following", 21), ("light_braking", 4), ("moderate_braking", 2), ("all_non_dangerous", 27)]
    {
        assert!(stdout.contains(&format!("negatives {name} ({n}, ")), "{stdout}");
        assert!(j["verdict"].as_str().unwrap().contains(name), "{}", j["verdict"]);
    }
}

/// With normal windows all shorter than `[roc] alarm_window_s` (the fixture's are 20 s; 25 s asked), roc fails
/// naming the setting with its value, the number of calm-following cases and their longest exposure.
#[test]
fn roc_without_a_full_normal_window_names_alarm_window_s_and_the_short_cases() {
    let tmp = tempfile::tempdir().unwrap();
    let events = tmp.path().join("events");
    let t = extract(&repo().join("fixtures/synth/csv"), &events);
    let calm = t
        .events
        .iter()
        .filter(|e| {
            e.kind == ndrisk::events::EventKind::CarFollowing
                && e.label == ndrisk::events::Label::Normal
                && e.onset_t.is_none()
        })
        .count();
    let cfg = tmp.path().join("long.toml");
    std::fs::write(&cfg, "[roc]\nalarm_window_s = 25.0\n").unwrap();
    let o = ndrisk(&["--config", &s(&cfg), "roc", &s(&events), "--out", &s(&tmp.path().join("roc"))]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("[roc] alarm_window_s = 25 s"), "{err}");
    assert!(err.contains(&format!("{calm} calm-following cases are all shorter (longest exposure 20.00 s)")), "{err}");
    assert!(err.contains("4 normal cases with a braking onset"), "{err}");
}
