//! Tests of `calibrate`: paper fixture, recovery of known distributions, degenerate input.

use super::*;
use crate::events::{Event, Onset};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Split normal with the given 5/50/95 % points (each half a half-normal with its own σ).
pub(crate) fn split_normal(rng: &mut ChaCha8Rng, q05: f64, q50: f64, q95: f64) -> f64 {
    const Z95: f64 = 1.644_853_626_951_472_2;
    let z: f64 = rng.sample(StandardNormal);
    if z < 0.0 { q50 + z * (q50 - q05) / Z95 } else { q50 + z * (q95 - q50) / Z95 }
}

fn event(trip: &str, id: u32, kind: EventKind, label: Label, onset_t: Option<f64>) -> Event {
    Event {
        trip: trip.into(),
        event_id: id,
        kind,
        label,
        t_start: 0.0,
        t_end: 20.0,
        lead_id: 1,
        onset_t,
        peak_decel: 5.0,
        min_ttc: 2.0,
        min_tm: 0.1,
        min_thw: 0.8,
        crossing_t: None,
        section_at_onset: None,
        entry_t: None,
        truncated: None,
        alarm_start_t: 0.0,
        exposure_s: 15.0,
        driver: None,
    }
}

fn onset(trip: &str, id: u32, t: f64, v: f64, ittc: f64, tm: f64) -> Onset {
    Onset {
        trip: trip.into(),
        event_id: id,
        label: Label::Dangerous,
        onset_t: t,
        v_host: v,
        v_target: v - 3.0,
        gap: 10.0,
        ittc,
        tm,
        thw: 1.0,
        driver: None,
    }
}

/// Dangerous car-following onsets drawn like `synth --profile paper` (docs/synth.md "Dangerous car following: the scene at onset"):
/// v ~ U(4, 25) m/s, 1/TTC = −0.0717·v + c with c split normal 0.49/1.18/1.73, TM split normal 0/0.5/1.4 s.
pub(crate) fn drawn_tables(n: usize, seed: u64) -> EventTables {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = EventTables::default();
    for i in 0..n {
        let trip = format!("trip{:03}", i / 10);
        let id = (i % 10) as u32;
        let v: f64 = rng.random_range(4.0..25.0);
        let ittc = -0.0717 * v + split_normal(&mut rng, 0.49, 1.18, 1.73);
        let tm = split_normal(&mut rng, 0.0, 0.5, 1.4);
        let ot = 10.0 + id as f64;
        t.events.push(event(&trip, id, EventKind::CarFollowing, Label::Dangerous, Some(ot)));
        t.onsets.push(onset(&trip, id, ot, v, ittc, tm));
    }
    // Distractors that must not enter the fit: a dangerous cut-in and a normal event with an onset row.
    t.events.push(event("zz", 1, EventKind::CutIn, Label::Dangerous, Some(1.0)));
    t.onsets.push(onset("zz", 1, 1.0, 10.0, 99.0, -99.0));
    t.events.push(event("zz", 2, EventKind::CarFollowing, Label::Normal, Some(1.0)));
    t.onsets.push(onset("zz", 2, 1.0, 10.0, 99.0, -99.0));
    t
}

fn quick() -> CalibrateSettings {
    CalibrateSettings { bootstrap: BootstrapSettings { replicates: 400, ..Default::default() }, ..Default::default() }
}

#[test]
fn paper_fixture_is_paper() {
    let text = include_str!("../../fixtures/calibration/paper.toml");
    let cal = Calibration::from_toml_str(text, "fixtures/calibration/paper.toml").unwrap();
    assert_eq!(cal, Calibration::paper());
    assert_eq!(text, Calibration::paper().to_toml_string().unwrap());
}

#[test]
fn selects_only_dangerous_car_following_and_orders_by_time() {
    let t = drawn_tables(30, 1);
    let (pts, counts, _) = dangerous_onsets(&t);
    assert_eq!(counts.dangerous_car_following, 30);
    assert_eq!(counts.used, 30);
    assert!(pts.iter().all(|p| p.trip != "zz"));
    assert!(pts.windows(2).all(|w| (&w[0].trip, w[0].onset_t) <= (&w[1].trip, w[1].onset_t)));
}

#[test]
fn fit_and_thresholds_match_direct_computation() {
    let t = drawn_tables(75, 11);
    let r = calibrate_at(&t, &quick(), "2000-01-01T00:00:00Z").unwrap();
    let (pts, _, _) = dangerous_onsets(&t);
    let v: Vec<f64> = pts.iter().map(|p| p.v).collect();
    let y: Vec<f64> = pts.iter().map(|p| p.ittc).collect();
    let tm: Vec<f64> = pts.iter().map(|p| p.tm).collect();
    let f = stats::ols(&v, &y).unwrap();
    assert_eq!(r.fit_ittc, f);
    let o = r.calibration.obvious_risk;
    assert!(o.speed_dependent, "slope p = {}", f.p);
    assert_eq!(o.slope, f.slope);
    let resid: Vec<f64> = v.iter().zip(&y).map(|(v, y)| y - f.slope * v).collect();
    assert_eq!(o.intercept_p50, stats::quantile(&resid, 0.5).unwrap());
    // TM is drawn independent of speed: not speed dependent at 5 % for this seed, thresholds are the plain
    // (1 − p)-quantiles and the TOML slope is 0.
    let p = r.calibration.potential_risk;
    assert!(!p.speed_dependent, "TM p = {}", r.fit_tm.p);
    assert_eq!(p.slope, 0.0);
    assert_eq!(p.tm_pr1, stats::quantile(&tm, 0.95).unwrap());
    assert_eq!(p.tm_pr3, stats::quantile(&tm, 0.05).unwrap());
    assert_eq!(r.calibration.provenance.created, "2000-01-01T00:00:00Z");
    assert_eq!(r.calibration.provenance.n_dangerous_onsets, 75);
    assert_eq!(r.calibration.provenance.n_events, 77);
    // The TOML round-trips through takeover and carries Table 1.
    let text = r.calibration.to_toml_string().unwrap();
    let back = Calibration::from_toml_str(&text, "<test>").unwrap();
    assert_eq!(back, r.calibration);
    assert!(!text.contains("= nan") && !text.contains("inf\n"), "{text}");
}

/// Recovery on onsets drawn directly from the generator's distributions (unit-test fallback of the CLI
/// recovery test): seed 20240607, n = 3000, B = 400; every generator value lies inside its 95 % bootstrap CI.
/// Measured (estimate [CI]): slope −0.0724 [−0.0743, −0.0703] (truth −0.0717); c5 0.501 [0.451, 0.541] (0.49);
/// c50 1.183 [1.148, 1.216] (1.18); c95 1.728 [1.695, 1.770] (1.73); tm_pr1 1.383 [1.347, 1.420] (1.4);
/// tm_pr2 0.495 [0.483, 0.517] (0.5); tm_pr3 −0.007 [−0.031, 0.015] (0).
#[test]
fn recovers_generating_distribution_within_bootstrap_ci() {
    let t = drawn_tables(3000, 20240607);
    let r = calibrate_at(&t, &quick(), "1970-01-01T00:00:00Z").unwrap();
    let c = r.confidence;
    let truth = [
        ("slope", c.ittc_slope, -0.0717),
        ("c5", c.intercept_p5, 0.49),
        ("c50", c.intercept_p50, 1.18),
        ("c95", c.intercept_p95, 1.73),
        ("tm_pr1", c.tm_pr1, 1.4),
        ("tm_pr2", c.tm_pr2, 0.5),
        ("tm_pr3", c.tm_pr3, 0.0),
    ];
    for (name, ci, want) in truth {
        let ci = ci.unwrap();
        assert!(ci.contains(want), "{name}: truth {want} outside [{}, {}] (estimate {})", ci.lo, ci.hi, ci.estimate);
        assert!(ci.hi - ci.lo < 0.2, "{name}: CI too wide {ci:?}");
    }
}

#[test]
fn bootstrap_is_deterministic_across_threads() {
    let t = drawn_tables(60, 5);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
    let a = one.install(|| calibrate_at(&t, &quick(), "x").unwrap());
    let b = three.install(|| calibrate_at(&t, &quick(), "x").unwrap());
    assert_eq!(a, b);
}

#[test]
fn too_few_onsets_is_a_clear_error() {
    let t = drawn_tables(2, 3);
    let e = calibrate_at(&t, &quick(), "x").unwrap_err();
    assert!(matches!(e, CalibrateError::TooFewOnsets { found: 2, min: 3, .. }), "{e}");
    assert!(e.to_string().contains("at least 3"), "{e}");
    let empty = calibrate_at(&EventTables::default(), &quick(), "x").unwrap_err();
    assert!(matches!(empty, CalibrateError::TooFewOnsets { found: 0, .. }));
}

#[test]
fn one_speed_is_a_clear_error() {
    let mut t = drawn_tables(10, 3);
    for o in &mut t.onsets {
        o.v_host = 12.5;
    }
    let e = calibrate_at(&t, &quick(), "x").unwrap_err();
    assert!(matches!(e, CalibrateError::ZeroSpeedVariance { n: 10, .. }), "{e}");
    assert!(e.to_string().contains("12.5"), "{e}");
}

#[test]
fn non_finite_onsets_are_dropped_and_counted() {
    let mut t = drawn_tables(10, 4);
    t.onsets[0].tm = f64::INFINITY;
    t.onsets[1].ittc = f64::NAN;
    t.events[2].event_id = 99; // event 2's onset now has no event; event 99 has none.
    let r = calibrate_at(&t, &quick(), "x").unwrap();
    assert_eq!(r.counts.dropped_non_finite, 2);
    assert_eq!(r.counts.dangerous_without_onset, 1);
    assert_eq!(r.counts.used, 7);
    // The three input remarks; one recording (naive speed test) and 7 < 20 onsets (not estimable) are notes.
    assert_eq!(r.warnings.len(), 3, "{:?}", r.warnings);
    assert!(r.notes[0].contains("naive OLS t-test (onsets treated as independent): 1 recording,"), "{:?}", r.notes);
    assert!(
        r.notes[1].starts_with("not estimable: the 5th/95th percentile thresholds (7 dangerous onsets < 20"),
        "{}",
        r.notes[1]
    );
}

#[test]
fn bad_settings_are_errors() {
    let t = drawn_tables(10, 4);
    let s = CalibrateSettings { alpha: 0.0, ..quick() };
    assert!(matches!(calibrate_at(&t, &s, "x"), Err(CalibrateError::Setting { name: "alpha", .. })));
    let s = CalibrateSettings { kinematics: Kinematics { a_host: -1.0, a_target: 7.0 }, ..quick() };
    assert!(matches!(calibrate_at(&t, &s, "x"), Err(CalibrateError::Invalid(_))));
}

#[test]
fn settings_toml_defaults_and_unknown_keys() {
    let s: CalibrateSettings = toml::from_str("alpha = 0.01\n[bootstrap]\nreplicates = 10\n").unwrap();
    assert_eq!(s.alpha, 0.01);
    assert_eq!(s.bootstrap.replicates, 10);
    assert_eq!(s.bootstrap.level, 0.95);
    assert_eq!(s.floors, [0.33, 0.66, 1.0]);
    assert!(toml::from_str::<CalibrateSettings>("alpah = 0.01").is_err());
}

/// Fewer than 20 onsets: the 5th/95th percentile thresholds are absent from the TOML, listed in
/// `[not_estimable]`, have no interval, and the file read back holds the same fallbacks; from 20 on they are
/// estimated.
#[test]
fn percentiles_of_fewer_than_20_onsets_are_not_estimable() {
    let r = calibrate_at(&drawn_tables(12, 8), &quick(), "x").unwrap();
    let cal = &r.calibration;
    let ne = cal.not_estimable.as_ref().unwrap();
    assert_eq!((ne.min_onsets, ne.onsets), (20, 12));
    assert_eq!(ne.obvious_risk, ["intercept_p5", "intercept_p95"]);
    assert_eq!(ne.potential_risk, ["tm_pr1", "tm_pr3"]);
    let c = r.confidence;
    assert!(c.intercept_p5.is_none() && c.intercept_p95.is_none() && c.tm_pr1.is_none() && c.tm_pr3.is_none());
    assert!(c.intercept_p50.is_some() && c.tm_pr2.is_some());
    let text = cal.to_toml_string().unwrap();
    assert!(!text.contains("intercept_p5 =") && !text.contains("tm_pr3 ="), "{text}");
    let back = Calibration::from_toml_str(&text, "<test>").unwrap();
    assert_eq!(&back, cal);
    assert_eq!(back.fallbacks().len(), 4);
    assert!(back.require_estimable("<test>").is_err());
    // 20 onsets: estimated, no section.
    let r = calibrate_at(&drawn_tables(20, 8), &quick(), "x").unwrap();
    assert!(r.calibration.not_estimable.is_none() && r.confidence.intercept_p5.is_some());
}

/// Two recordings: no cluster bootstrap (an onset bootstrap, labelled); five: clustered.
#[test]
fn few_recordings_get_a_labelled_onset_bootstrap() {
    let r = calibrate_at(&drawn_tables(20, 9), &quick(), "x").unwrap();
    let m = &r.bootstrap_method;
    assert_eq!((m.clustered, m.clusters), (false, 2));
    assert_eq!(m.label, "onset bootstrap, 2 recordings: clusters ignored (a cluster bootstrap needs 5)");
    assert!(r.confidence.intercept_p50.is_some());
    let r = calibrate_at(&drawn_tables(50, 9), &quick(), "x").unwrap();
    assert_eq!(r.bootstrap_method.label, "cluster bootstrap over 5 recordings");
}

/// Speed dependence is decided by the cluster-robust p: a recording effect correlated with speed makes the naive
/// OLS slope significant while the CR1 test over 5 recordings (t(4)) is not; with 4 recordings (fewer than
/// MIN_CLUSTERS) the naive test decides, labelled.
#[test]
fn speed_dependence_is_decided_by_the_cluster_robust_test() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut t = EventTables::default();
    for (k, (centre, offset)) in [(6.0, 0.4), (10.0, -0.3), (14.0, 0.2), (18.0, -0.5), (22.0, 0.1)].iter().enumerate() {
        for id in 0..15u32 {
            let trip = format!("rec{k}/trip");
            let v = centre + rng.random_range(-1.0..1.0);
            let ittc = 1.0 + offset + 0.1 * rng.sample::<f64, _>(StandardNormal);
            let ot = 10.0 + f64::from(id);
            t.events.push(event(&trip, id, EventKind::CarFollowing, Label::Dangerous, Some(ot)));
            t.onsets.push(onset(&trip, id, ot, v, ittc, 0.5 + 0.3 * rng.sample::<f64, _>(StandardNormal)));
        }
    }
    let r = calibrate_at(&t, &quick(), "x").unwrap();
    let st = r.calibration.speed_test.as_ref().unwrap();
    let cr = st.ittc.unwrap();
    assert_eq!((st.clusters, st.cluster_by.as_str()), (5, "recording"));
    assert!(r.fit_ittc.p < 0.05, "naive p {}", r.fit_ittc.p);
    assert!(
        cr.p >= 0.05 && cr.p_decision == cr.p && cr.se_slope > r.fit_ittc.se_slope,
        "CR1 {cr:?} vs naive {:?}",
        r.fit_ittc
    );
    assert!(!r.calibration.obvious_risk.speed_dependent);
    let direct = stats::cluster_robust_slope(
        &r.points.iter().map(|p| p.v).collect::<Vec<_>>(),
        &r.points.iter().map(|p| p.ittc).collect::<Vec<_>>(),
        &r.points.iter().map(|p| p.trip[3..4].parse::<usize>().unwrap()).collect::<Vec<_>>(),
    )
    .unwrap()
    .unwrap();
    assert_eq!(direct.se_slope, cr.se_slope);
    // Four recordings: the naive test decides (speed dependent), and says so.
    let mut four = t.clone();
    four.events.retain(|e| !e.trip.starts_with("rec4"));
    four.onsets.retain(|o| !o.trip.starts_with("rec4"));
    let r = calibrate_at(&four, &quick(), "x").unwrap();
    let st = r.calibration.speed_test.as_ref().unwrap();
    assert!(st.method.starts_with("naive OLS t-test: 4 recordings"), "{}", st.method);
    assert_eq!(r.calibration.obvious_risk.speed_dependent, r.fit_ittc.p < 0.05);
    assert!(r.notes.iter().any(|w| w.contains("4 recordings, fewer than the 5")), "{:?}", r.notes);
}
