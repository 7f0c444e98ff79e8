//! Tests of the ROC stage on constructed events.

use super::*;
use crate::calibrate::CalibrateSettings;
use crate::events::{Event, EventKind, EventSeries};
use crate::stats::ClusterBy;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use takeover::RiskAssessor;
use takeover::risk;
use takeover::risk::{Lead, Level};

/// An event with constant speeds and a linearly changing gap, sampled at 10 Hz over [0, t_end].
#[allow(clippy::too_many_arguments)]
fn ev(
    trip: &str,
    id: u32,
    label: Label,
    onset: Option<f64>,
    v_h: f64,
    v_t: f64,
    gap0: f64,
    t_end: f64,
) -> (Event, EventSeries) {
    let n = (t_end * 10.0).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / 10.0).collect();
    let gap: Vec<f64> = t.iter().map(|&t| (gap0 - (v_h - v_t) * t).max(0.5)).collect();
    let e = Event {
        trip: trip.into(),
        event_id: id,
        kind: EventKind::CarFollowing,
        label,
        t_start: 0.0,
        t_end,
        lead_id: 1,
        onset_t: onset,
        peak_decel: if label == Label::Dangerous { 5.0 } else { 1.0 },
        min_ttc: 0.0,
        min_tm: 0.0,
        min_thw: 0.0,
        crossing_t: None,
        section_at_onset: None,
        entry_t: None,
        truncated: None,
        alarm_start_t: 0.0,
        exposure_s: 15.0,
        driver: None,
    };
    let s = EventSeries {
        trip: trip.into(),
        event_id: id,
        v_host: vec![v_h; n],
        a_host: vec![0.0; n],
        v_target: vec![v_t; n],
        ittc: gap.iter().map(|g| (v_h - v_t) / g).collect(),
        tm: vec![f64::NAN; n],
        thw: gap.iter().map(|g| g / v_h).collect(),
        dy: vec![0.0; n],
        gap,
        t,
    };
    (e, s)
}

fn tables(list: Vec<(Event, EventSeries)>) -> EventTables {
    let (events, series) = list.into_iter().unzip();
    EventTables { events, onsets: vec![], series }
}

/// Alarm window of the test cases (their series are 10 s long, onsets from 3 s on).
const WINDOW_S: f64 = 3.0;

fn quick() -> RocSettings {
    RocSettings {
        bootstrap: BootstrapSettings { replicates: 200, ..Default::default() },
        alarm_window_s: WINDOW_S,
        // The tests below predate the lead rule and check the window up to the onset; `min_lead_…` tests it.
        min_lead_s: 0.0,
        ..Default::default()
    }
}

/// Whether sample `i` of `s` lies in the alarm window of `e` (brute force for comparisons).
fn in_window(e: &Event, s: &EventSeries, i: usize) -> bool {
    let w = alarm_window(e, s, WINDOW_S, 0.0, quick().fold_seed);
    s.t[i] >= w.start - 1e-6 && s.t[i] <= w.end + 1e-6
}

/// Random population: dangerous events close in on a slower lead, normal ones follow at a random headway; one
/// trip per event, 10 recordings `r0`…`r9` each holding both labels.
fn population(seed: u64, nd: usize, nn: usize) -> EventTables {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut list = Vec::new();
    for i in 0..nd {
        let v_h: f64 = rng.random_range(8.0..25.0);
        let dv: f64 = rng.random_range(0.5..6.0);
        let gap0: f64 = rng.random_range(20.0..60.0);
        let onset: f64 = rng.random_range(3.0..9.0);
        list.push(ev(&format!("r{}/d{i}", i % 10), i as u32, Label::Dangerous, Some(onset), v_h, v_h - dv, gap0, 10.0));
    }
    for i in 0..nn {
        let v_h: f64 = rng.random_range(8.0..30.0);
        let dv: f64 = rng.random_range(-1.0..1.5);
        let thw: f64 = rng.random_range(0.8..3.0);
        list.push(ev(&format!("r{}/n{i}", i % 10), i as u32, Label::Normal, None, v_h, v_h - dv, thw * v_h, 10.0));
    }
    tables(list)
}

#[test]
fn alarm_after_onset_does_not_count() {
    // Dangerous: 15 vs 10 m/s from 40 m; gap 15 m at t = 5 (TTC 3 s), 5 m at t = 7 (TTC 1 s). Onset at 5 s.
    // Normal: 20 vs 20 m/s at 30 m (TTC ∞, THW 1.5 s).
    let t = tables(vec![
        ev("a", 1, Label::Dangerous, Some(5.0), 15.0, 10.0, 40.0, 10.0),
        ev("b", 1, Label::Normal, None, 20.0, 20.0, 30.0, 10.0),
        ev("c", 1, Label::Ambiguous, None, 20.0, 20.0, 1.0, 10.0),
    ]);
    let r = roc(&t, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap();
    let ttc: Vec<&RocRow> = r.rows.iter().filter(|x| x.detector == "ttc").collect();
    // The only finite TTC minimum is the dangerous one, 15/5 = 3 s at the onset (not the later 1 s).
    assert_eq!(ttc.len(), 1);
    assert!((ttc[0].threshold - 3.0).abs() < 1e-9, "{:?}", ttc[0]);
    assert_eq!((ttc[0].tpr, ttc[0].fpr), (1.0, 0.0));
    assert_eq!(r.summary.counts.ambiguous_excluded, 1);
    assert_eq!((r.summary.counts.dangerous, r.summary.counts.normal), (1, 1));
    // TTC separates perfectly: AUC 1.
    assert_eq!(r.summary.detectors[0].auc, 1.0);
    // Calibrated algorithm: at 15 m/s the OR1 threshold is max(0.49 − 1.0755, 0.33) = 0.33 s⁻¹, reached when
    // the gap is 5/0.33 = 15.15 m, i.e. t = 4.97 s; TM ≤ 1.4 s earlier. So RL1 first at t = 5.0 − lead.
    let op = &r.summary.operating_points[0];
    assert_eq!((op.tp, op.fp), (1, 0));
    let lead = op.lead_time.median.unwrap();
    let a = RiskAssessor::new(&Calibration::paper());
    let first = (0..=50)
        .map(|i| i as f64 / 10.0)
        .find(|&t| a.assess(Lead::from_gap(40.0 - 5.0 * t), 15.0, 10.0).rl >= Level::L1)
        .unwrap();
    assert!((lead - (5.0 - first)).abs() < 1e-9, "lead {lead}, first alarm {first}");
    // One event of each label: DeLong has no variance estimate and says so.
    let d = &r.summary.delong;
    assert_eq!(d.comparisons.len(), 6);
    assert!(d.comparisons.iter().all(|c| c.status == delong::DelongStatus::TooFewEvents && c.p.is_none()));
    assert!(d.risk_vs_ttc.starts_with("not testable: 2 clusters"), "{}", d.risk_vs_ttc);
}

#[test]
fn delong_aucs_are_the_trapezoid_aucs_and_index_scores_equal_raw_minima() {
    let t = population(5, 40, 60);
    let r = roc(&t, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap();
    let d = &r.summary.delong;
    let pairs: Vec<(&str, &str)> = d.comparisons.iter().map(|c| (c.a.as_str(), c.b.as_str())).collect();
    assert_eq!(
        pairs,
        [
            ("risk_thr1", "ttc"),
            ("risk_thr1", "thw"),
            ("risk_thr1", "tm"),
            ("risk_pr1", "ttc"),
            ("risk_pr1", "thw"),
            ("risk_pr1", "tm")
        ]
    );
    let auc = |name: &str| r.summary.detectors.iter().find(|x| x.detector == name).unwrap().auc;
    for c in &d.comparisons {
        // The Mann–Whitney AUC of the first-index scores is the trapezoid AUC of the swept curve, risk sweeps
        // included (their grid ties events whose critical threshold falls between the same two grid values).
        assert!((c.auc_a - auc(&c.a)).abs() < 1e-12, "{}: {} vs {}", c.a, c.auc_a, auc(&c.a));
        assert!((c.auc_b - auc(&c.b)).abs() < 1e-12, "{}: {} vs {}", c.b, c.auc_b, auc(&c.b));
        assert_eq!((c.m, c.n, c.status), (40, 60, delong::DelongStatus::Ok));
        let (se, ci) = (c.se.unwrap(), c.ci95.unwrap());
        assert!((c.z.unwrap() - c.diff / se).abs() < 1e-12);
        assert!(ci[0] < c.diff && c.diff < ci[1] && (ci[1] - ci[0] - 2.0 * 1.959963984540054 * se).abs() < 1e-12);
        assert!(!c.verdict.is_empty());
    }
    assert!(
        ["supported", "partly supported", "contradicted", "not supported"].iter().any(|w| d.risk_vs_ttc.starts_with(w)),
        "{}",
        d.risk_vs_ttc
    );

    // For the threshold detectors the index score is a monotone transform of minus the raw window minimum, so
    // DeLong on the raw minima gives the identical result.
    let (mut md, mut mn) = ([vec![], vec![]], [vec![], vec![]]);
    for (e, s) in t.events.iter().zip(&t.series) {
        let min = |f: &dyn Fn(usize) -> f64| {
            (0..s.t.len()).filter(|&i| in_window(e, s, i)).map(f).filter(|x| !x.is_nan()).fold(f64::INFINITY, f64::min)
        };
        let v = [min(&|i| risk::ttc(s.gap[i], s.v_host[i], s.v_target[i])), min(&|i| risk::thw(s.gap[i], s.v_host[i]))];
        for j in 0..2 {
            if e.label == Label::Dangerous { md[j].push(v[j]) } else { mn[j].push(v[j]) }
        }
    }
    assert!(md[0].iter().chain(&mn[0]).any(|x| x.is_infinite()), "some windows never close in (TTC = inf)");
    let neg = |v: &[f64]| v.iter().map(|x| -x).collect::<Vec<f64>>();
    let raw = delong::delong_paired(&neg(&md[0]), &neg(&mn[0]), &neg(&md[1]), &neg(&mn[1]), 0.95).unwrap();
    let ttc = curves::score_curve("ttc", "", &md[0], &mn[0]).scores();
    let thw = curves::score_curve("thw", "", &md[1], &mn[1]).scores();
    let idx = delong::delong_paired(&ttc.0, &ttc.1, &thw.0, &thw.1, 0.95).unwrap();
    assert_eq!(raw, idx);
    assert!((raw.auc_a - auc("ttc")).abs() < 1e-12 && (raw.auc_b - auc("thw")).abs() < 1e-12);
}

#[test]
fn score_auc_equals_mann_whitney_and_rates_match_brute_force() {
    let t = population(3, 40, 60);
    let r = roc(&t, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap();
    // Brute-force THW minima in the windows.
    let min_thw = |e: &Event, s: &EventSeries| {
        (0..s.t.len())
            .filter(|&i| in_window(e, s, i))
            .map(|i| risk::thw(s.gap[i], s.v_host[i]))
            .fold(f64::INFINITY, f64::min)
    };
    let (mut d, mut n) = (vec![], vec![]);
    for (e, s) in t.events.iter().zip(&t.series) {
        if e.label == Label::Dangerous { d.push(min_thw(e, s)) } else { n.push(min_thw(e, s)) }
    }
    let mut u = 0.0;
    for &a in &d {
        for &b in &n {
            u += if a < b {
                1.0
            } else if a == b {
                0.5
            } else {
                0.0
            };
        }
    }
    let mw = u / (d.len() * n.len()) as f64;
    let thw = &r.summary.detectors[1];
    assert_eq!(thw.detector, "thw");
    assert!((thw.auc - mw).abs() < 1e-12, "{} vs {mw}", thw.auc);
    let ci = thw.auc_ci.unwrap();
    assert!(ci.lo <= thw.auc && thw.auc <= ci.hi, "{ci:?}");

    // risk_thr1 at thr1 = 0.5: recount directly with a modified calibration.
    let mut cal = Calibration::paper();
    cal.obvious_risk.floor_or1 = 0.5;
    let a = RiskAssessor::new(&cal);
    let fires = |e: &Event, s: &EventSeries| {
        (0..s.t.len()).any(|i| {
            in_window(e, s, i) && a.assess(Lead::from_gap(s.gap[i]), s.v_host[i], s.v_target[i]).rl >= Level::L1
        })
    };
    let tp = t.events.iter().zip(&t.series).filter(|(e, s)| e.label == Label::Dangerous && fires(e, s)).count();
    let fp = t.events.iter().zip(&t.series).filter(|(e, s)| e.label == Label::Normal && fires(e, s)).count();
    let row = r.rows.iter().find(|x| x.detector == "risk_thr1" && (x.threshold - 0.5).abs() < 1e-12).unwrap();
    assert_eq!(row.tpr, tp as f64 / 40.0);
    assert_eq!(row.fpr, fp as f64 / 60.0);
    assert_eq!(r.summary.counts.non_monotone, 0);
}

#[test]
fn binary_search_sweep_equals_brute_force_at_every_threshold() {
    let t = population(8, 25, 35);
    let r = roc(&t, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap();
    let check = |detector: &str, set: &dyn Fn(&mut Calibration, f64)| {
        for row in r.rows.iter().filter(|x| x.detector == detector) {
            let mut cal = Calibration::paper();
            set(&mut cal, row.threshold);
            let a = RiskAssessor::new(&cal);
            let fires = |e: &Event, s: &EventSeries| {
                (0..s.t.len()).any(|i| {
                    in_window(e, s, i) && a.assess(Lead::from_gap(s.gap[i]), s.v_host[i], s.v_target[i]).rl >= Level::L1
                })
            };
            let rate = |label: Label| {
                let all: Vec<bool> = t
                    .events
                    .iter()
                    .zip(&t.series)
                    .filter(|(e, _)| e.label == label)
                    .map(|(e, s)| fires(e, s))
                    .collect();
                all.iter().filter(|&&x| x).count() as f64 / all.len() as f64
            };
            assert_eq!(
                (row.tpr, row.fpr),
                (rate(Label::Dangerous), rate(Label::Normal)),
                "{detector} at {}",
                row.threshold
            );
        }
    };
    check("risk_thr1", &|c, v| {
        c.obvious_risk.floor_or1 = v;
        c.potential_risk.tm_pr1 = 1.4;
    });
    check("risk_pr1", &|c, v| {
        c.obvious_risk.floor_or1 = 0.33;
        c.potential_risk.tm_pr1 = v;
    });
    assert_eq!(r.summary.counts.non_monotone, 0);
}

#[test]
fn deterministic_across_threads_and_csv_format() {
    let t = population(4, 20, 30);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let a = one.install(|| roc(&t, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap());
    let b = two.install(|| roc(&t, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap());
    assert_eq!(a, b);
    let csv = to_csv(&a.rows);
    assert!(csv.starts_with("detector,threshold,tpr,fpr\n"));
    assert!(csv.contains("\nrisk_thr1,0.02,"), "sweep values print cleanly");
    assert!(csv.contains("\nrisk_pr1,1.4,"));
    let n_pr1 = a.rows.iter().filter(|r| r.detector == "risk_pr1").count();
    assert_eq!(n_pr1, 101);
    // Rows: detector order fixed, thresholds ascending within each detector.
    let order: Vec<&str> = a.summary.detectors.iter().map(|d| d.detector.as_str()).collect();
    assert_eq!(order, ["ttc", "thw", "tm", "risk_thr1", "risk_pr1"]);
    assert!(a.rows.windows(2).all(|w| w[0].detector != w[1].detector || w[0].threshold < w[1].threshold));
    // Rates are monotone along each curve.
    for d in order {
        let r: Vec<&RocRow> = a.rows.iter().filter(|r| r.detector == d).collect();
        let up = r.windows(2).all(|w| w[0].tpr <= w[1].tpr && w[0].fpr <= w[1].fpr);
        let down = r.windows(2).all(|w| w[0].tpr >= w[1].tpr && w[0].fpr >= w[1].fpr);
        assert!(up || down, "{d} not monotone");
    }
}

#[test]
fn degenerate_inputs_are_clear_errors() {
    let only_dangerous = tables(vec![ev("a", 1, Label::Dangerous, Some(5.0), 15.0, 10.0, 40.0, 10.0)]);
    let e = roc(&only_dangerous, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap_err();
    assert!(matches!(e, RocError::NoNormalEvents { events: 1, .. }), "{e}");
    assert!(e.to_string().contains("normal car-following windows"), "{e}");
    // Normal windows all shorter than the alarm window: the message names the setting, their number and their
    // longest exposure.
    let short = tables(vec![
        ev("a", 1, Label::Dangerous, Some(5.0), 15.0, 10.0, 40.0, 10.0),
        ev("b", 1, Label::Normal, None, 20.0, 20.0, 30.0, 2.0),
        ev("c", 1, Label::Normal, None, 20.0, 20.0, 30.0, 1.5),
    ]);
    let e = roc(&short, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap_err();
    let m = e.to_string();
    assert!(m.contains("[roc] alarm_window_s = 3 s") && m.contains("2 calm-following cases are all shorter"), "{m}");
    assert!(m.contains("longest exposure 2.00 s"), "{m}");
    let only_normal = tables(vec![
        ev("b", 1, Label::Normal, None, 20.0, 20.0, 30.0, 10.0),
        ev("a", 1, Label::Dangerous, None, 15.0, 10.0, 40.0, 10.0),
    ]);
    let e = roc(&only_normal, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap_err();
    assert!(matches!(e, RocError::NoDangerousEvents { without_onset: 1, .. }), "{e}");
    let e = roc(&EventTables::default(), &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default())
        .unwrap_err();
    assert!(matches!(e, RocError::NoNormalEvents { events: 0, .. }));
    let mut bad = quick();
    bad.thr1_sweep.count = 0;
    assert!(matches!(
        roc(&only_dangerous, &Calibration::paper(), "paper", &bad, &CalibrateSettings::default()),
        Err(RocError::Setting { .. })
    ));
}

#[test]
fn sweep_values_are_clean() {
    let s = Sweep { from: 0.0, step: 0.05, count: 101 };
    let v = s.values();
    assert_eq!(v[28], 1.4);
    assert_eq!(v[100], 5.0);
    assert_eq!(format!("{}", v[3]), "0.15");
}

/// The population with one onset row per dangerous event (its values at the onset sample), so that it can be
/// calibrated (folds).
fn population_with_onsets(seed: u64, nd: usize, nn: usize) -> EventTables {
    let mut t = population(seed, nd, nn);
    let k = Calibration::paper().kinematics;
    for (e, s) in t.events.iter().zip(&t.series) {
        let Some(onset) = e.onset_t else { continue };
        let i = s.t.partition_point(|&x| x < onset - 1e-9);
        let (g, vh, vt) = (s.gap[i], s.v_host[i], s.v_target[i]);
        t.onsets.push(crate::events::Onset {
            trip: e.trip.clone(),
            event_id: e.event_id,
            label: e.label,
            onset_t: onset,
            v_host: vh,
            v_target: vt,
            gap: g,
            ittc: risk::inverse_ttc(g, vh, vt),
            tm: risk::time_margin(g, vh, vt, &k),
            thw: risk::thw(g, vh),
            driver: None,
        });
    }
    t
}

#[test]
fn every_scored_case_has_the_same_alarm_window_and_short_ones_are_listed() {
    let mut t = population(12, 30, 30);
    // Two dangerous cases whose window starts late (clipped by a previous braking): 1.5 s of exposure.
    for (e, _) in t.events.iter_mut().zip(&t.series).filter(|(e, _)| e.label == Label::Dangerous).take(2) {
        e.t_start = e.onset_t.unwrap() - 1.5;
    }
    let r = roc(&t, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap();
    let c = cases::prepare(&t, &quick(), &CaseRules::default());
    assert_eq!((c.dangerous.len(), c.short_dangerous.len(), c.normal.len()), (28, 2, 30));
    for p in c.dangerous.iter().chain(&c.normal) {
        assert!((p.window.end - p.window.start - WINDOW_S).abs() < 1e-9, "{:?}", p.window);
        // The onsets here are off the 10 Hz grid, so the samples span the window up to one sample period.
        let span = p.sample_span_s();
        assert!(
            span <= WINDOW_S + 1e-9 && span > WINDOW_S - 0.1 - 1e-9,
            "{} {}: {span}",
            p.event.trip,
            p.event.event_id
        );
    }
    let s = &r.summary;
    assert_eq!((s.counts.dangerous, s.counts.dangerous_short_exposure, s.counts.normal), (28, 2, 30));
    assert_eq!(s.exposure.short_cases.len(), 2);
    assert!(s.exposure.short_cases.iter().all(|x| (x.exposure_s - 1.5).abs() < 1e-9 && x.label == Label::Dangerous));
    assert_eq!((s.exposure.all_cases_dangerous, s.exposure.all_cases_normal), (30, 30));
    assert_eq!(s.exposure.all_cases.len(), 5);
    // A normal window without onset (10 s here) is scored over an alarm_window_s stretch at the offset its hash
    // gives: u·(10 − 3) s into the window.
    for n in &c.normal {
        let u = offset_fraction(&n.event.trip, n.event.event_id, quick().fold_seed);
        assert!((n.window.start - u * (10.0 - WINDOW_S)).abs() < 1e-9, "{:?}", n.window);
        assert!((n.window.end - n.window.start - WINDOW_S).abs() < 1e-9);
    }
    let starts: Vec<f64> = c.normal.iter().map(|n| n.window.start).collect();
    assert!(starts.iter().any(|&x| x > 3.5) && starts.iter().any(|&x| x < 3.5), "{starts:?}");
}

#[test]
fn clustered_tests_bootstrap_and_bands_are_consistent() {
    let t = population(21, 40, 60);
    let r = roc(&t, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap();
    let d = &r.summary.delong;
    assert_eq!((d.cluster_by, d.clusters), (ClusterBy::Recording, 10));
    for c in &d.comparisons {
        assert_eq!(c.clustered.clusters, 10);
        assert!((c.clustered.diff - c.diff).abs() < 1e-15);
        let b = c.bootstrap_ci95.unwrap();
        assert!(b.lo <= b.hi && (b.estimate - c.diff).abs() < 1e-12, "{b:?}");
        assert!(c.verdict.contains("chord"), "{}", c.verdict);
    }
    assert_eq!(d.bands.len(), 2);
    let end = |name: &str| r.summary.detectors.iter().find(|x| x.detector == name).unwrap().support.fpr_max;
    for b in &d.bands {
        // The band's grid stops at the common support of the two curves.
        let s = end(&b.a).min(end("ttc")).min(0.5);
        assert!(b.fpr.last().is_none_or(|&f| f <= s + 1e-12) && b.fpr.len() == (s / 0.005 + 1e-9) as usize + 1);
        assert!(b.critical.unwrap() >= 0.0);
        for g in 0..b.fpr.len() {
            assert!(b.lower[g] <= b.diff[g] + 1e-12 && b.diff[g] <= b.upper[g] + 1e-12);
        }
        assert_eq!(b.contains, b.lower.iter().all(|&l| l >= 0.0));
    }
    for x in &r.summary.detectors {
        assert!(x.partial_auc >= 0.0 && x.partial_auc <= 0.2 + 1e-12, "{x:?}");
    }
    // The paper's calibration was fitted elsewhere: external.
    assert!(r.summary.verdict.starts_with("external calibration"), "{}", r.summary.verdict);
    // Trips as clusters: 100 clusters.
    let s = RocSettings { cluster_by: ClusterBy::Trip, ..quick() };
    let r = roc(&t, &Calibration::paper(), "paper", &s, &CalibrateSettings::default()).unwrap();
    assert_eq!(r.summary.delong.clusters, 100);
    let s = RocSettings { cluster_by: ClusterBy::Driver, ..quick() };
    let e = roc(&t, &Calibration::paper(), "paper", &s, &CalibrateSettings::default()).unwrap_err();
    assert!(e.to_string().contains("roc.cluster_by = \"driver\""), "{e}");
}

#[test]
fn folds_are_deterministic_for_a_seed_and_refused_above_the_clusters() {
    let t = population_with_onsets(31, 40, 40);
    let cal = CalibrateSettings {
        bootstrap: BootstrapSettings { replicates: 0, ..Default::default() },
        ..Default::default()
    };
    let s = RocSettings { folds: 5, fold_seed: 7, ..quick() };
    let a = roc(&t, &Calibration::paper(), "paper", &s, &cal).unwrap();
    let b = roc(&t, &Calibration::paper(), "paper", &s, &cal).unwrap();
    assert_eq!(a, b);
    let o = a.summary.out_of_sample.as_ref().unwrap();
    assert_eq!((o.folds, o.seed, o.fold_calibrations.len()), (5, 7, 5));
    // Every cluster is held out exactly once; 10 clusters in 5 folds of 2.
    let mut held: Vec<&String> = o.fold_calibrations.iter().flat_map(|f| &f.held_out_clusters).collect();
    held.sort();
    assert_eq!(held.len(), 10);
    held.dedup();
    assert_eq!(held.len(), 10);
    assert!(o.fold_calibrations.iter().all(|f| f.held_out_clusters.len() == 2 && f.onsets_used == 32));
    // The threshold detectors are not fitted: the same AUCs out of sample.
    for j in 0..3 {
        assert_eq!(o.detectors[j].auc, a.summary.detectors[j].auc);
    }
    assert!(a.summary.verdict.starts_with("out of sample (5 folds"), "{}", a.summary.verdict);
    // Another seed deals other folds.
    let c = roc(&t, &Calibration::paper(), "paper", &RocSettings { fold_seed: 8, ..s.clone() }, &cal).unwrap();
    let oc = c.summary.out_of_sample.unwrap();
    assert_ne!(o.fold_calibrations[0].held_out_clusters, oc.fold_calibrations[0].held_out_clusters);
    // K above the number of clusters is refused, naming both.
    let e = roc(&t, &Calibration::paper(), "paper", &RocSettings { folds: 11, ..s }, &cal).unwrap_err();
    assert!(matches!(e, RocError::Folds { folds: 11, clusters: 10, .. }), "{e}");
    assert!(e.to_string().contains("roc.folds = 11") && e.to_string().contains("10 clusters"), "{e}");
}

/// `by = "driver"`: 12 drivers of 2 trips each; each dangerous case has its onset row (the measures of its series
/// at the onset). The comparison scores every named case in both arms on folds stratified by driver, pairs them,
/// tests with one cluster per driver, and is deterministic for a seed; cases without a driver are counted, not
/// scored.
#[test]
fn personalisation_pairs_both_arms_on_driver_stratified_folds() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let k = Calibration::paper().kinematics;
    let mut t = EventTables::default();
    for drv in 0..12 {
        // Drivers differ in how close they let it get before braking (their own onset 1/TTC).
        let own_gap: f64 = 10.0 + 2.0 * drv as f64;
        for trip in 0..2 {
            let name = format!("r{drv}/t{trip}");
            for i in 0..4u32 {
                let v_h: f64 = rng.random_range(10.0..20.0);
                let dv: f64 = rng.random_range(2.0..5.0);
                let onset = 6.0 + rng.random_range(0.0..3.0);
                let gap0 = own_gap + dv * onset;
                let (mut e, s) = ev(&name, i, Label::Dangerous, Some(onset), v_h, v_h - dv, gap0, 10.0);
                e.driver = Some(format!("d{drv:02}"));
                let j = s.t.iter().position(|&x| x >= onset - 1e-9).unwrap();
                t.onsets.push(crate::events::Onset {
                    trip: name.clone(),
                    event_id: i,
                    label: Label::Dangerous,
                    onset_t: onset,
                    v_host: v_h,
                    v_target: v_h - dv,
                    gap: s.gap[j],
                    ittc: s.ittc[j],
                    tm: risk::time_margin(s.gap[j], v_h, v_h - dv, &k),
                    thw: s.thw[j],
                    driver: e.driver.clone(),
                });
                t.events.push(e);
                t.series.push(s);
            }
            for i in 10..14u32 {
                let v_h: f64 = rng.random_range(10.0..25.0);
                let thw: f64 = rng.random_range(0.8..3.0);
                let (mut e, s) = ev(&name, i, Label::Normal, None, v_h, v_h - 0.5, thw * v_h, 10.0);
                e.driver = Some(format!("d{drv:02}"));
                t.events.push(e);
                t.series.push(s);
            }
        }
    }
    // One case of a trip without a driver: left out of the comparison, counted.
    let (e, s) = ev("solo", 1, Label::Normal, None, 15.0, 15.0, 30.0, 10.0);
    t.events.push(e);
    t.series.push(s);
    let settings = RocSettings { by: crate::calibrate::CalibrateBy::Driver, folds: 4, ..quick() };
    let r = roc(&t, &Calibration::paper(), "paper", &settings, &CalibrateSettings::default()).unwrap();
    let p = r.summary.personalisation.clone().unwrap();
    assert_eq!((p.dangerous, p.normal, p.without_driver, p.drivers, p.folds), (96, 96, 1, 12, 4));
    assert_eq!(p.delong.clusters, 12);
    assert!((0.0..=1.0).contains(&p.auc_population) && (0.0..=1.0).contains(&p.auc_driver), "{p:?}");
    // The trapezoid AUC of each arm is its Mann–Whitney AUC of the DeLong test (to rounding).
    assert!((p.delong.auc_a - p.auc_driver).abs() < 1e-12 && (p.delong.auc_b - p.auc_population).abs() < 1e-12);
    assert_eq!(p.tpr_at_fpr.len(), 3);
    assert!(!p.verdict.is_empty());
    let again = roc(&t, &Calibration::paper(), "paper", &settings, &CalibrateSettings::default()).unwrap();
    assert_eq!(again.summary.personalisation, Some(p));
    assert_eq!(again.summary.personalisation.as_ref().unwrap().fallback_cases, 0);
    // One trip per driver (4 dangerous onsets each, 4 folds): dealing whole trips left every held-out case
    // without its driver's onsets (all 192 fell back); the stratified folds keep 3 of each driver's 4 onsets in
    // training, so none falls back.
    let mut solo = t.clone();
    for e in solo.events.iter_mut().filter(|e| e.driver.is_some()) {
        e.driver = Some(e.trip.clone());
    }
    for o in &mut solo.onsets {
        o.driver = Some(o.trip.clone());
    }
    let r = roc(&solo, &Calibration::paper(), "paper", &settings, &CalibrateSettings::default()).unwrap();
    let p = r.summary.personalisation.unwrap();
    assert_eq!((p.fallback_cases, p.drivers), (0, 24));
    // Too few named dangerous cases for the (default 5) folds: an error that says so.
    for e in &mut t.events {
        if e.trip != "r0/t0" {
            e.driver = None;
        }
    }
    let few = RocSettings { folds: 0, ..settings };
    let r = roc(&t, &Calibration::paper(), "paper", &few, &CalibrateSettings::default()).unwrap();
    let e = r.summary.personalisation_not_made.unwrap();
    assert!(r.summary.personalisation.is_none());
    assert!(
        e.contains("roc --by driver: ") && e.contains("deals the cases into 5 folds and has 4 dangerous cases"),
        "{e}"
    );
}

#[path = "strata_tests.rs"]
mod strata_tests;
