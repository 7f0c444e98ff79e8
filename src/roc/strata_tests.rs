//! Tests of the negative strata, the calm-following offsets and the overlap rule (a child of `roc::tests`).

use super::*;
use crate::roc::cases::{effective_leads, prepare};

/// One case of each kind, in 3 recordings r0…r2 × 4: a dangerous closing-in with an onset, a calm-following
/// window, a light braking (normal, onset, 0.1 g), a moderate braking (ambiguous, onset, 0.31 g), and three
/// ambiguous events no stratum takes (0.1 g with an onset: ADAS-like; 0.5 g: a demoted braking; 0.31 g without
/// onset).
fn strata_population() -> EventTables {
    let mut list = Vec::new();
    for i in 0..12u32 {
        let trip = format!("r{}/t{i}", i % 3);
        let x = f64::from(i);
        list.push(ev(&trip, 10 * i, Label::Dangerous, Some(8.0), 15.0, 10.0 - 0.3 * x, 45.0, 10.0));
        list.push(ev(&trip, 10 * i + 1, Label::Normal, None, 20.0, 20.0 - 0.05 * x, 25.0 + x, 10.0));
        let mut light = ev(&trip, 10 * i + 2, Label::Normal, Some(8.0), 15.0, 14.0 - 0.2 * x, 30.0, 10.0);
        light.0.peak_decel = 1.0;
        list.push(light);
        let mut moderate = ev(&trip, 10 * i + 3, Label::Ambiguous, Some(8.0), 15.0, 12.0 - 0.2 * x, 35.0, 10.0);
        moderate.0.peak_decel = 3.0;
        list.push(moderate);
        for (k, (peak, onset)) in [(1.0, Some(8.0)), (5.0, Some(8.0)), (3.0, None)].into_iter().enumerate() {
            let mut e = ev(&trip, 10 * i + 4 + k as u32, Label::Ambiguous, onset, 15.0, 12.0, 35.0, 10.0);
            e.0.peak_decel = peak;
            list.push(e);
        }
    }
    tables(list)
}

#[test]
fn strata_split_the_negatives_and_count_them() {
    let t = strata_population();
    let c = prepare(&t, &quick(), &CaseRules::default());
    let n = |v: &[cases::Prepared]| v.len();
    assert_eq!((n(&c.dangerous), n(&c.normal), n(&c.light), n(&c.moderate)), (12, 12, 12, 12));
    assert_eq!(c.ambiguous, 48);
    assert!(c.light.iter().all(|p| p.event.label == Label::Normal && p.event.onset_t.is_some()));
    assert!(c.moderate.iter().all(|p| p.event.event_id % 10 == 3));
    // A case with an onset is scored like a dangerous one: the window ends at the onset (min_lead_s = 0 here).
    assert!(c.moderate.iter().chain(&c.light).all(|p| (p.window.end - 8.0).abs() < 1e-9));
    let r = roc(&t, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap();
    let s = &r.summary;
    let got: Vec<(&str, usize, usize)> =
        s.strata.strata.iter().map(|x| (x.stratum.name(), x.negatives, x.dangerous)).collect();
    assert_eq!(
        got,
        vec![
            ("calm_following", 12, 12),
            ("light_braking", 12, 12),
            ("moderate_braking", 12, 12),
            ("all_non_dangerous", 36, 12)
        ]
    );
    // The main ROC's negatives are the calm following: its stratum is the main analysis.
    assert_eq!(s.counts.normal, 12);
    assert_eq!(s.strata.strata[0].primary.as_ref(), Some(&s.delong.primary));
    // Every stratum has its own RL >= 1 FPR; the union's is the case-weighted mean of the three.
    let fpr: Vec<f64> = s.strata.strata.iter().map(|x| x.primary.as_ref().unwrap().algorithm_fpr).collect();
    assert!((fpr[3] - (fpr[0] + fpr[1] + fpr[2]) / 3.0).abs() < 1e-12, "{fpr:?}");
    // The light brakings close in (TTC 5 s and less), the calm following does not: the strata differ.
    assert!(fpr[1] > fpr[0] || fpr[2] > fpr[0], "{fpr:?}");
    assert_eq!(s.strata.moderate_band_g, [0.25, 0.4]);
    // 3 clusters: no significance verdict in any stratum, and the overall verdict names all four.
    assert!(s.strata.strata.iter().all(|x| claim_word(&x.verdict) == "not testable"), "{:?}", s.strata);
    for name in ["calm_following", "light_braking", "moderate_braking", "all_non_dangerous"] {
        assert!(s.strata.verdict.contains(name) && s.verdict.contains(name), "{}", s.verdict);
    }
}

#[test]
fn a_stratum_without_negatives_is_not_evaluable() {
    let mut t = strata_population();
    t.events.retain(|e| e.event_id % 10 != 3);
    let r = roc(&t, &Calibration::paper(), "paper", &quick(), &CalibrateSettings::default()).unwrap();
    let m = &r.summary.strata.strata[2];
    assert_eq!((m.stratum, m.negatives, m.primary.is_none()), (Stratum::ModerateBraking, 0, true));
    assert_eq!(claim_word(&m.verdict), "not evaluable");
    assert_eq!(r.summary.strata.strata[3].negatives, 24);
}

#[test]
fn calm_following_offsets_are_seeded_per_case_within_the_window_and_independent_of_order() {
    let t = population(3, 10, 40);
    let windows = |t: &EventTables, seed: u64| -> Vec<((String, u32), (f64, f64))> {
        let s = RocSettings { fold_seed: seed, ..quick() };
        let c = prepare(t, &s, &CaseRules::default());
        let mut w: Vec<_> = c
            .normal
            .iter()
            .map(|p| ((p.event.trip.clone(), p.event.event_id), (p.window.start, p.window.end)))
            .collect();
        w.sort_by(|a, b| a.0.cmp(&b.0));
        w
    };
    let a = windows(&t, 7);
    let mut reversed = t.clone();
    reversed.events.reverse();
    reversed.series.reverse();
    assert_eq!(a, windows(&reversed, 7));
    // Within the 10 s window: start in [0, 10 − w], every stretch w long; spread over the room.
    for (_, (start, end)) in &a {
        assert!(*start >= 0.0 && *start <= 10.0 - WINDOW_S + 1e-9 && (end - start - WINDOW_S).abs() < 1e-9);
    }
    let mean = a.iter().map(|(_, (s, _))| s).sum::<f64>() / a.len() as f64;
    assert!((mean - 3.5).abs() < 1.2, "mean offset {mean}");
    // Another seed, other offsets; the fraction is a pure function of (trip, event, seed).
    assert_ne!(a, windows(&t, 8));
    assert_eq!(offset_fraction("r1/n3", 3, 7), offset_fraction("r1/n3", 3, 7));
    assert_ne!(offset_fraction("r1/n3", 3, 7), offset_fraction("r1/n3", 4, 7));
    assert!((0..1000).map(|i| offset_fraction("t", i, 1)).all(|u| (0.0..1.0).contains(&u)));
}

/// A series at 10 Hz, both at 10 m/s, whose gap is 30 m except at `overlap` samples, where it is −0.3 m.
fn overlap_series(overlap: std::ops::Range<usize>) -> EventSeries {
    let (_, mut s) = ev("o", 1, Label::Dangerous, Some(9.0), 10.0, 10.0, 30.0, 10.0);
    for i in overlap {
        s.gap[i] = -0.3;
    }
    s
}

#[test]
fn an_overlap_counts_only_after_overlap_confirm_s_as_in_the_controller() {
    let confirm = takeover::longitudinal::DEFAULT_OVERLAP_CONFIRM_S;
    assert_eq!(CaseRules::default().overlap_confirm_s, confirm);
    // 0.1 s of overlap readings (samples 50, 51) < 0.2 s: the last gap reading is held, never an overlap.
    let s = overlap_series(50..52);
    let l = effective_leads(&s, s.t.len(), confirm);
    assert!(l.iter().all(|(x, _)| *x != Lead::Overlap), "{:?}", &l[48..54]);
    assert_eq!(l[51], (Lead::Gap(30.0), 10.0));
    // 0.3 s (samples 50–53): an overlap from the reading 0.2 s after the first, sample 52.
    let s = overlap_series(50..54);
    let l = effective_leads(&s, s.t.len(), confirm);
    let first = l.iter().position(|(x, _)| *x == Lead::Overlap);
    assert_eq!(first, Some(52));
    // With overlap_confirm_s = 0 the first reading counts (the ROC's old rule).
    assert_eq!(effective_leads(&s, s.t.len(), 0.0).iter().position(|(x, _)| *x == Lead::Overlap), Some(50));
    // Through the detectors: the short overlap does not fire RL >= 1 or TTC = 0 on an otherwise calm case.
    let (e, _) = ev("o", 1, Label::Dangerous, Some(9.0), 10.0, 10.0, 30.0, 10.0);
    let score = |s: EventSeries| {
        let mut t = tables(vec![(e.clone(), s), ev("n", 1, Label::Normal, None, 20.0, 20.0, 40.0, 10.0)]);
        t.events[1].t_start = 0.0;
        let settings = RocSettings { alarm_window_s: 8.0, ..quick() };
        let r = roc(&t, &Calibration::paper(), "paper", &settings, &CalibrateSettings::default()).unwrap();
        let rl1 = r.summary.operating_points[0].tp;
        let ttc_min = r.rows.iter().filter(|x| x.detector == "ttc").map(|x| x.threshold).fold(f64::INFINITY, f64::min);
        (rl1, ttc_min)
    };
    let (tp_short, ttc_short) = score(overlap_series(50..52));
    let (tp_long, ttc_long) = score(overlap_series(50..54));
    assert_eq!((tp_short, tp_long), (0, 1));
    assert!(ttc_short.is_infinite() || ttc_short > 0.0, "{ttc_short}");
    assert_eq!(ttc_long, 0.0);
}
