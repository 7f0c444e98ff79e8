//! `ndrisk calibrate` and `ndrisk roc` end to end (issue 4, "Must show"):
//! - recovery: on a large `--profile paper` synth population (the library generator, more dangerous episodes than
//!   the paper's 75) extract → calibrate recovers the generator's slope and eq. 4 intercepts (and the TM
//!   thresholds) within their 95 % bootstrap CIs; the figures are printed (`--nocapture`) and quoted in the report;
//! - degenerate input is a clear error (exit 1), never a NaN in a TOML: < 3 dangerous onsets, one speed, no normal
//!   events for ROC.

#![allow(clippy::unwrap_used)]

use crate::{exit, ndrisk_reproducible as ndrisk, s};
use ndrisk::event_set::write_tables;
use ndrisk::events::{Event, EventKind, EventSeries, EventTables, Label, Onset};
use ndrisk::synth::{Profile, SynthSettings};
use rayon::prelude::*;

/// Seed of the synth population.
const SEED: u64 = 4_2024;
/// Trips the population is spread over.
const TRIPS: usize = 120;
/// Dangerous car-following episodes (paper: 75).
const DANGEROUS: usize = 1200;

#[test]
fn recovers_generator_percentiles_on_paper_profile() {
    let dir = tempfile::tempdir().unwrap();
    let logs = dir.path().join("logs");
    let mut settings = SynthSettings::default();
    settings.paper_mix.dangerous_following = DANGEROUS;
    settings.paper_mix.normal_following = 200;
    settings.paper_mix.dangerous_cut_in = 20;
    settings.paper_mix.normal_cut_in = 20;
    settings.paper_mix.adas = 0;
    // The generator's own noise-free scenes at onset (v, 1/TTC, TM) of its dangerous car-following episodes.
    let scenes: Vec<(f64, f64, f64)> = (0..TRIPS)
        .into_par_iter()
        .map(|i| {
            let (trip, truth) = ndrisk::synth::generate_trip_full(&settings, Profile::Paper, TRIPS, SEED, i);
            let d = logs.join(&trip.meta.id);
            ndrisk::ingest::csv::write_trip(&d, &trip).unwrap_or_else(|e| panic!("cannot write {}: {e}", d.display()));
            truth
                .events
                .iter()
                .filter(|e| e.row.kind == EventKind::CarFollowing && e.row.label == Label::Dangerous)
                .map(|e| (e.v_host, e.ittc, e.tm))
                .collect::<Vec<_>>()
        })
        .flatten()
        .collect();
    let ev = dir.path().join("events");
    exit(&ndrisk(&["extract", &s(&logs), "--out", &s(&ev)]), 0, "extract");
    let cal = dir.path().join("cal.toml");
    exit(&ndrisk(&["calibrate", &s(&ev), "--out", &s(&cal)]), 0, "calibrate");

    let toml = std::fs::read_to_string(&cal).unwrap();
    let c = takeover::Calibration::from_toml_str(&toml, "cal.toml").unwrap();
    assert_eq!(c.provenance.created, "2023-11-14T22:13:20Z");
    assert!(c.obvious_risk.speed_dependent);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("cal.report.json")).unwrap()).unwrap();
    let n = report["counts"]["used"].as_u64().unwrap();
    eprintln!("recovery: seed {SEED}, {TRIPS} trips, {DANGEROUS} dangerous episodes generated, {n} onsets fitted");
    eprintln!("fit 1/TTC: {}", report["fit_ittc"]);
    eprintln!("fit TM: {}", report["fit_tm"]);
    assert!(n as f64 >= 0.9 * DANGEROUS as f64, "only {n} of {DANGEROUS} dangerous onsets used");
    // What the generator really produced (the nominal eq. 4/6 values reshaped by its rejection step, see
    // docs/synth.md), computed from its noise-free truth with the same estimators (OLS, type-7 quantiles).
    let v: Vec<f64> = scenes.iter().map(|s| s.0).collect();
    let ittc: Vec<f64> = scenes.iter().map(|s| s.1).collect();
    let tm: Vec<f64> = scenes.iter().map(|s| s.2).collect();
    let slope = ndrisk::stats::ols(&v, &ittc).unwrap().slope;
    let resid: Vec<f64> = v.iter().zip(&ittc).map(|(v, y)| y - slope * v).collect();
    let q = |x: &[f64], p: f64| ndrisk::stats::quantile(x, p).unwrap();
    let truth = [
        ("ittc_slope", slope, -0.0717),
        ("intercept_p5", q(&resid, 0.05), 0.49),
        ("intercept_p50", q(&resid, 0.50), 1.18),
        ("intercept_p95", q(&resid, 0.95), 1.73),
        ("tm_pr1", q(&tm, 0.95), 1.4),
        ("tm_pr2", q(&tm, 0.50), 0.5),
        ("tm_pr3", q(&tm, 0.05), 0.0),
    ];
    eprintln!("generator truth: {} dangerous car-following scenes", scenes.len());
    let mut misses = Vec::new();
    for (key, want, nominal) in truth {
        eprintln!("{key:>14}: nominal (paper) {nominal:>8.4}  generator truth {want:>8.4}");
        let ci = &report["confidence"][key];
        let (est, lo, hi) = (ci["estimate"].as_f64().unwrap(), ci["lo"].as_f64().unwrap(), ci["hi"].as_f64().unwrap());
        eprintln!("{key:>14}: truth {want:>8.4}  estimate {est:>8.4}  95% CI [{lo:.4}, {hi:.4}]");
        if !(lo <= want && want <= hi) {
            misses.push(format!("{key}: truth {want} outside [{lo}, {hi}] (estimate {est})"));
        }
    }
    assert!(misses.is_empty(), "not recovered:\n{}", misses.join("\n"));

    // ROC on the same events with that calibration: files exist, rates in range, the algorithm detects most.
    let roc = dir.path().join("roc");
    exit(&ndrisk(&["roc", &s(&ev), "--calibration", &s(&cal), "--out", &s(&roc)]), 0, "roc");
    let csv = std::fs::read_to_string(roc.join("roc.csv")).unwrap();
    assert!(csv.starts_with("detector,threshold,tpr,fpr\n"));
    let sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(roc.join("roc_summary.json")).unwrap()).unwrap();
    for d in sum["detectors"].as_array().unwrap() {
        eprintln!("AUC {:>10}: {:.4} CI {}", d["detector"].as_str().unwrap(), d["auc"].as_f64().unwrap(), d["auc_ci"]);
    }
    for o in sum["operating_points"].as_array().unwrap() {
        eprintln!("{}: TPR {} FPR {} lead {}", o["name"], o["tpr"], o["fpr"], o["lead_time"]);
    }
    assert!(sum["operating_points"][0]["tpr"].as_f64().unwrap() > 0.5);
    // DeLong (issue 10): both risk sweeps against TTC, THW and TM on the same events, each with AUCs, a CI that
    // holds the difference and a p in [0, 1], and a plain-words answer to the paper's claim.
    let dl = &sum["delong"];
    let comps = dl["comparisons"].as_array().unwrap();
    assert_eq!(comps.len(), 6, "{dl}");
    for c in comps {
        eprintln!("DeLong {} vs {}: diff {} p {} — {}", c["a"], c["b"], c["diff"], c["p"], c["verdict"]);
        assert_eq!(c["status"], "ok", "{c}");
        let (diff, p) = (c["diff"].as_f64().unwrap(), c["p"].as_f64().unwrap());
        let (lo, hi) = (c["ci95"][0].as_f64().unwrap(), c["ci95"][1].as_f64().unwrap());
        assert!((0.0..=1.0).contains(&p) && lo <= diff && diff <= hi, "{c}");
        let (a, b) = (c["auc_a"].as_f64().unwrap(), c["auc_b"].as_f64().unwrap());
        assert!((a - b - diff).abs() < 1e-12, "{c}");
    }
    let answer = dl["risk_vs_ttc"].as_str().unwrap();
    eprintln!("risk algorithm vs TTC: {answer}");
    assert!(
        ["supported", "partly supported", "mixed", "not supported", "contradicted", "not testable"]
            .iter()
            .any(|w| answer.starts_with(w)),
        "{answer}"
    );
}

fn event(trip: &str, id: u32, label: Label, onset: Option<f64>) -> Event {
    Event {
        trip: trip.into(),
        event_id: id,
        kind: EventKind::CarFollowing,
        label,
        t_start: 0.0,
        t_end: 10.0,
        lead_id: 1,
        onset_t: onset,
        peak_decel: if label == Label::Dangerous { 5.0 } else { 1.0 },
        min_ttc: 3.0,
        min_tm: 0.5,
        min_thw: 1.0,
        crossing_t: None,
        section_at_onset: None,
        entry_t: None,
        truncated: None,
        alarm_start_t: 0.0,
        exposure_s: 15.0,
        driver: None,
    }
}

fn series(trip: &str, id: u32, v: f64, dv: f64, gap0: f64) -> EventSeries {
    let t: Vec<f64> = (0..=100).map(|i| i as f64 / 10.0).collect();
    let gap: Vec<f64> = t.iter().map(|&t| (gap0 - dv * t).max(1.0)).collect();
    let k = takeover::calibration::Kinematics { a_host: 7.0, a_target: 7.0 };
    EventSeries {
        trip: trip.into(),
        event_id: id,
        v_host: vec![v; t.len()],
        a_host: vec![0.0; t.len()],
        v_target: vec![v - dv; t.len()],
        ittc: gap.iter().map(|&g| takeover::risk::inverse_ttc(g, v, v - dv)).collect(),
        tm: gap.iter().map(|&g| takeover::risk::time_margin(g, v, v - dv, &k)).collect(),
        thw: gap.iter().map(|&g| takeover::risk::thw(g, v)).collect(),
        dy: vec![0.0; t.len()],
        gap,
        t,
    }
}

/// Event tables with `n` dangerous events (speeds from `speed(i)`) and `normal` normal ones.
fn tables(n: usize, speed: impl Fn(usize) -> f64, normal: usize) -> EventTables {
    let mut t = EventTables::default();
    for i in 0..n {
        let v = speed(i);
        let trip = format!("d{i:02}");
        t.events.push(event(&trip, 1, Label::Dangerous, Some(6.0)));
        let s = series(&trip, 1, v, 4.0, 40.0);
        let g = s.gap[60];
        let k = takeover::calibration::Kinematics { a_host: 7.0, a_target: 7.0 };
        t.onsets.push(Onset {
            trip: trip.clone(),
            event_id: 1,
            label: Label::Dangerous,
            onset_t: 6.0,
            v_host: v,
            v_target: v - 4.0,
            gap: g,
            ittc: 4.0 / g + 0.01 * i as f64,
            tm: takeover::risk::time_margin(g, v, v - 4.0, &k) - 0.02 * (i % 3) as f64,
            thw: g / v,
            driver: None,
        });
        t.series.push(s);
    }
    for i in 0..normal {
        let trip = format!("n{i:02}");
        t.events.push(event(&trip, 1, Label::Normal, None));
        t.series.push(series(&trip, 1, 20.0, 0.0, 30.0 + i as f64));
    }
    t
}

fn fails_with(args: &[&str], needle: &str) {
    let out = ndrisk(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?} should fail with exit 1: {err}");
    assert!(err.contains(needle), "{args:?}: stderr lacks {needle:?}:\n{err}");
}

#[test]
fn degenerate_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let few = dir.path().join("few");
    write_tables(&few, &tables(2, |i| 10.0 + i as f64, 3)).unwrap();
    let cal = dir.path().join("out/cal.toml");
    fails_with(&["calibrate", &s(&few), "--out", &s(&cal)], "at least 3 dangerous car-following braking onsets");
    assert!(!cal.exists(), "no TOML is written on error");

    let flat = dir.path().join("flat");
    write_tables(&flat, &tables(8, |_| 12.5, 3)).unwrap();
    fails_with(&["calibrate", &s(&flat), "--out", &s(&cal)], "same ego speed 12.5 m/s");
    assert!(!cal.exists());

    let no_normal = dir.path().join("no_normal");
    write_tables(&no_normal, &tables(8, |i| 8.0 + i as f64, 0)).unwrap();
    fails_with(&["roc", &s(&no_normal), "--out", &s(&dir.path().join("roc"))], "normal car-following windows");
    // The same tables calibrate fine, and the TOML has no NaN.
    let good = ndrisk(&["calibrate", &s(&no_normal), "--out", &s(&cal)]);
    exit(&good, 0, "calibrate");
    let text = std::fs::read_to_string(&cal).unwrap();
    // TOML spells non-finite floats `nan`, `+nan`, `-nan`, `inf`, `+inf`, `-inf`; no value may be one of them
    // (a substring test would trip over the word "provenance").
    let non_finite = ["nan", "+nan", "-nan", "inf", "+inf", "-inf"];
    assert!(!text.lines().filter_map(|l| l.split_once('=')).any(|(_, v)| non_finite.contains(&v.trim())), "{text}");
    takeover::Calibration::from_toml_str(&text, "cal.toml").unwrap();
}

/// `calibrate` and `roc` print what they wrote and the headline: Table 1, the thresholds, the AUCs, the verdict.
#[test]
fn calibrate_and_roc_print_their_final_blocks() {
    let d = tempfile::tempdir().unwrap();
    let (ev, cal, roc) = (d.path().join("ev"), d.path().join("cal.toml"), d.path().join("roc"));
    exit(&ndrisk(&["extract", &s(&crate::repo().join("fixtures/synth/csv")), "--out", &s(&ev)]), 0, "extract");
    let o = ndrisk(&["calibrate", &s(&ev), "--out", &s(&cal)]);
    exit(&o, 0, "calibrate");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("cal.report.json")).unwrap()).unwrap();
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let fit = |k: &str| {
        let x = &rep[k];
        format!(
            "{:.3} + {:.4}·v (p = {:.3}, R² = {:.2}, n = {})",
            f(&x["intercept"]),
            f(&x["slope"]),
            f(&x["p"]),
            f(&x["r2"]),
            x["n"]
        )
    };
    let o_r = &rep["calibration"]["obvious_risk"];
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines,
        [
            format!(
                "calibrated from {}: {} braking onsets used of {} dangerous car-following events",
                s(&ev),
                rep["counts"]["used"],
                rep["counts"]["dangerous_car_following"]
            ),
            format!("  Table 1: 1/TTC = {} 1/s; TM = {} s", fit("fit_ittc"), fit("fit_tm")),
            // The fixture's 1/TTC slope is significant (p = 0.001 on its 21 onsets, the fit printed above), so the
            // thresholds are printed with their speed term.
            format!(
                "  obvious risk (1/TTC, 1/s): c5 / c50 / c95 = {:.3} / {:.3} / {:.3} + {:.4}·v",
                f(&o_r["intercept_p5"]),
                f(&o_r["intercept_p50"]),
                f(&o_r["intercept_p95"]),
                f(&o_r["slope"])
            ),
            format!(
                "  potential risk (TM, s): PR1 / PR2 / PR3 = {:.2} / {:.2} / {:.2}",
                f(&rep["calibration"]["potential_risk"]["tm_pr1"]),
                f(&rep["calibration"]["potential_risk"]["tm_pr2"]),
                f(&rep["calibration"]["potential_risk"]["tm_pr3"])
            ),
            // 2 recordings: the naive test decides (CR1 shown, not used), and the intervals are an onset bootstrap.
            "  speed dependence (naive OLS t-test: 2 recordings, fewer than 5 for the cluster-robust test): 1/TTC slope \
             SE 0.0141 naive (p = 0.001; CR1 0.0128, p = 0.140, not used); TM slope SE 0.0171 naive (p = 0.786; CR1 \
             0.0006, p = 0.075, not used)"
                .to_string(),
            "  intervals: onset bootstrap, 2 recordings: clusters ignored (a cluster bootstrap needs 5)".to_string(),
            format!("wrote {} and {}", s(&cal), s(&d.path().join("cal.report.json"))),
        ]
    );
    let o = ndrisk(&["roc", &s(&ev), "--calibration", &s(&cal), "--out", &s(&roc)]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(roc.join("roc_summary.json")).unwrap()).unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let lines: Vec<&str> = stdout.lines().collect();
    let ends: Vec<String> = summary["detectors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| format!("{} {:.3}", d["detector"].as_str().unwrap(), f(&d["support"]["fpr_max"])))
        .collect();
    // The calibration was fitted on these events and no folds ran: every line says "in sample".
    assert_eq!(
        lines[0],
        format!(
            "ROC of {}: {} dangerous and {} normal car-following events, calibration {} (in sample); windows end \
             1.25 s before the onset",
            s(&ev),
            summary["counts"]["dangerous"],
            summary["counts"]["normal"],
            s(&cal)
        )
    );
    assert_eq!(lines[1], format!("  curves end at FPR: {}", ends.join(", ")));
    assert!(lines[2].starts_with("  primary comparison (in sample, "), "{stdout}");
    assert!(lines[3].starts_with("  operating points (in sample): rl>=1: TPR "), "{stdout}");
    assert_eq!(lines[4], format!("  verdict (in sample): {}", summary["delong"]["risk_vs_ttc"].as_str().unwrap()));
    // One line per stratum of negatives, with its count and the claim's word.
    let strata = summary["strata"]["strata"].as_array().unwrap();
    for (k, st) in strata.iter().enumerate() {
        let head =
            format!("  negatives {} ({}, in sample): TPR at FPR ", st["stratum"].as_str().unwrap(), st["negatives"]);
        assert!(lines[5 + k].starts_with(&head) && lines[5 + k].ends_with("; not testable"), "{stdout}");
    }
    assert_eq!(strata.len(), 4);
    assert_eq!(lines[9], format!("wrote {} and {}", s(&roc.join("roc.csv")), s(&roc.join("roc_summary.json"))));
}

/// No dangerous event: `extract` says why (the peak decelerations against the setting) and `calibrate`'s error
/// names the setting, its value and the docs section.
#[test]
fn no_dangerous_event_is_explained_and_calibrate_names_the_setting() {
    let d = tempfile::tempdir().unwrap();
    let cfg = d.path().join("strict.toml");
    std::fs::write(&cfg, "[events]\ndangerous_decel_g = 2.5\n").unwrap();
    let ev = d.path().join("ev");
    let logs = s(&crate::repo().join("fixtures/synth/csv"));
    let o = ndrisk(&["--config", &s(&cfg), "extract", &logs, "--out", &s(&ev)]);
    exit(&o, 0, "extract");
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out.lines().find(|l| l.starts_with("  no dangerous event: ")).unwrap_or_else(|| panic!("{out}"));
    assert!(
        line.starts_with(
            "  no dangerous event: ADAS engaged in 3 % of the ego samples with an adas column; the peak \
             decelerations of the 56 events are median "
        ),
        "{line}"
    );
    assert!(line.contains("below [events] dangerous_decel_g = 2.5 g (docs/events.md)"), "{line}");
    let o = ndrisk(&["--config", &s(&cfg), "calibrate", &s(&ev), "--out", &s(&d.path().join("cal.toml"))]);
    exit(&o, 1, "calibrate");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.trim_end().ends_with(
            "; an event is dangerous when its peak deceleration reaches [events] dangerous_decel_g = 2.5 g \
             (docs/events.md \"6. Labels\"); [calibrate] min_onsets = 3"
        ),
        "{err}"
    );
}
