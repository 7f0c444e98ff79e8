#![allow(clippy::expect_used)] // tests may use expect (TEAM.md)

use super::*;
use crate::events::{EventKind, Label};

fn strictly_increasing(t: &[f64]) -> bool {
    t.windows(2).all(|w| w[1] > w[0])
}

/// Type-7 quantile (numpy's default), for the checks below.
fn q7(x: &mut [f64], p: f64) -> f64 {
    x.sort_by(f64::total_cmp);
    let h = (x.len() - 1) as f64 * p;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    x[lo] + (h - lo as f64) * (x[hi] - x[lo])
}

#[test]
fn deterministic_by_seed_and_index() {
    let s = SynthSettings::default();
    let a = generate_trip_full(&s, Profile::Default, 3, 11, 1);
    let b = generate_trip_full(&s, Profile::Default, 3, 11, 1);
    assert_eq!(a.0, b.0);
    assert_eq!(truth::truth_events_csv(&a.1.events), truth::truth_events_csv(&b.1.events));
    assert_eq!(truth::truth_onsets_csv(&a.1.onsets), truth::truth_onsets_csv(&b.1.onsets));
    let c = generate_trip_full(&s, Profile::Default, 3, 11, 2);
    assert_ne!(a.0.ego.speed, c.0.ego.speed);
}

#[test]
fn default_trip_has_the_mix_and_valid_channels() {
    let s = SynthSettings::default();
    let (trip, truth) = generate_trip_full(&s, Profile::Default, 1, 5, 0);
    let rows = truth.rows();
    let count = |k: EventKind, l: Label| rows.iter().filter(|r| r.kind == k && r.label == l).count();
    let m = s.default_mix;
    // Car following: every braking is an event of its own, so the long episode (and light brakings in normal
    // following) add events to the designed episodes; cut-ins are one event each.
    assert!(count(EventKind::CarFollowing, Label::Dangerous) >= m.dangerous_following);
    assert!(count(EventKind::CarFollowing, Label::Normal) >= m.normal_following);
    // (No bound on ambiguous car following: a moderate episode passes its label check in about 1 draw of 200
    // — measured 1 of 40 worlds with 5 redraws each — so it is often skipped after `max_redraws`.)
    assert_eq!(count(EventKind::CutIn, Label::Dangerous), m.dangerous_cut_in);
    assert_eq!(count(EventKind::CutIn, Label::Normal), m.normal_cut_in);
    // The long episode lasts minutes and holds several braking events.
    let long: Vec<&truth::TruthEvent> =
        truth.events.iter().filter(|e| e.row.kind == EventKind::CarFollowing && e.row.onset_t.is_some()).collect();
    let span =
        |a: &truth::TruthEvent, b: &truth::TruthEvent| b.row.onset_t.unwrap_or(0.0) - a.row.onset_t.unwrap_or(0.0);
    let in_long = long.windows(2).filter(|w| span(w[0], w[1]) >= 20.0 && w[0].lead_ids == w[1].lead_ids).count();
    assert!(in_long >= 1, "no two braking events behind the same lead ≥ 20 s apart");
    let dur_trip = trip.ego.t[trip.ego.t.len() - 1] - trip.ego.t[0];
    assert!(dur_trip >= 300.0, "a default trip lasts minutes: {dur_trip} s");
    assert!(strictly_increasing(&trip.ego.t));
    let lanes = trip.lanes.as_ref().expect("lanes");
    assert!(strictly_increasing(&lanes.t));
    assert!(trip.targets.t.windows(2).all(|w| w[1] >= w[0]));
    let dur = trip.ego.t[trip.ego.t.len() - 1] - trip.ego.t[0];
    let ego_hz = trip.ego.t.len() as f64 / dur;
    assert!((19.0..=51.0).contains(&ego_hz), "ego rate {ego_hz}");
    let mut frames = trip.targets.t.clone();
    frames.dedup();
    // Camera rate from the median frame interval (no frame is logged while no target is in view).
    let mut steps: Vec<f64> = frames.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let cam_hz = 1.0 / steps[steps.len() / 2];
    assert!((13.0..=15.5).contains(&cam_hz), "camera rate {cam_hz}");
    // Not aligned: most target frames fall between ego samples.
    let on_grid = frames.iter().filter(|t| trip.ego.t.binary_search_by(|e| e.total_cmp(t)).is_ok()).count();
    assert!(on_grid * 10 < frames.len());
    // ADAS stretches exist and ghosts were made with their own ids.
    let adas = trip.ego.adas.as_ref().expect("adas");
    assert!(adas.iter().any(|&a| a));
    assert!(truth.nonevents.iter().any(|n| n.what == "adas"));
    // The logged flag covers each ADAS stretch of the truth (it once covered only the 2 s before the lead was
    // acquired), and no brake pedal is pressed while the ACC drives.
    let brake = trip.ego.brake.as_ref().expect("brake");
    for w in truth.nonevents.iter().filter(|n| n.what == "adas") {
        let inside: Vec<usize> =
            (0..trip.ego.t.len()).filter(|&k| (w.t_start..=w.t_end).contains(&trip.ego.t[k])).collect();
        let on = inside.iter().filter(|&&k| adas[k]).count();
        assert!(
            on * 100 >= inside.len() * 99,
            "adas on for {on} of {} samples in [{}, {}]",
            inside.len(),
            w.t_start,
            w.t_end
        );
        assert!(inside.iter().all(|&k| !brake[k]), "pedal pressed under ACC in [{}, {}]", w.t_start, w.t_end);
    }
    // Every event id is 1..n in time order; cut-ins have crossings, car following none.
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.event_id as usize, i + 1);
        assert_eq!(r.kind == EventKind::CutIn, r.crossing_t.is_some());
    }
}

#[test]
fn dangerous_onsets_follow_five_seconds_and_sit_on_the_brake_edge() {
    let s = SynthSettings::default();
    let (trip, truth) = generate_trip_full(&s, Profile::Default, 1, 9, 0);
    let brake = trip.ego.brake.as_ref().expect("brake");
    for e in truth.events.iter().filter(|e| e.row.label == Label::Dangerous) {
        let on = e.row.onset_t.expect("dangerous events have an onset");
        if e.row.kind == EventKind::CarFollowing {
            assert!(on - e.t_start >= 5.0, "only {} s of following", on - e.t_start);
            assert!(e.peak_decel >= 0.4 * s.g_mps2 + s.label_margin_mps2 - 1e-9);
        }
        // The logged switch rises at the first ego sample at/after the true onset.
        let i = trip.ego.t.partition_point(|&t| t < on);
        assert!(brake[i] && (i == 0 || !brake[i - 1]), "no rising edge at {on}");
        assert!(trip.ego.t[i] - on < 0.06);
    }
}

#[test]
fn onset_scene_matches_the_draw_and_percentiles_follow_eqs_4_and_6() {
    // Many dangerous episodes in one world; the realised 1/TTC intercepts and TMs at the truth onsets.
    let s = SynthSettings::default();
    let mix = Mix {
        dangerous_following: 400,
        normal_following: 0,
        moderate_following: 0,
        dangerous_cut_in: 0,
        normal_cut_in: 0,
        adas: 0,
        long_following: 0,
    };
    let mut rng = trip_rng(2024, 0);
    let eps = mix.episodes();
    let w = world::build_world(&mut rng, &s, &eps);
    let ids: Vec<Vec<(f64, i64)>> = (0..w.actors.len()).map(|i| vec![(0.0, i as i64)]).collect();
    let t = truth::compute_truth("t", &w, &ids, &[], &s);
    // Each episode's designed onset is one truth braking event (lighter brakings in the same episode are events
    // of their own, docs/events.md §4).
    let designed: Vec<(&truth::TruthEvent, &world::EventDraft)> = w
        .events
        .iter()
        .filter_map(|d| {
            let on = d.onset_k? as f64 * s.dt_s;
            t.events.iter().find(|e| e.row.onset_t.is_some_and(|x| (x - on).abs() < 1e-9)).map(|e| (e, d))
        })
        .collect();
    assert_eq!(designed.len(), 400);
    let mut c = vec![];
    let mut tm = vec![];
    for (e, d) in designed {
        let sc = d.scene.expect("designed scene");
        // The logged world passes exactly through the solved scene at onset.
        assert!((e.v_host - sc.v).abs() < 1e-6 && (e.gap - sc.gap).abs() < 1e-6 && (e.v_target - sc.v_t).abs() < 1e-6);
        assert!((e.ittc - sc.ittc).abs() < 1e-6 && (e.tm - sc.tm).abs() < 1e-6);
        c.push(e.ittc - s.onset.ittc_slope * e.v_host);
        tm.push(e.tm);
    }
    let (c5, c50, c95) = (q7(&mut c, 0.05), q7(&mut c, 0.5), q7(&mut c, 0.95));
    let (t5, t50, t95) = (q7(&mut tm, 0.05), q7(&mut tm, 0.5), q7(&mut tm, 0.95));
    eprintln!("realised 1/TTC intercepts 5/50/95 %: {c5:.3} {c50:.3} {c95:.3} (eq. 4: 0.49 1.18 1.73)");
    eprintln!("realised TM quantiles 5/50/95 %: {t5:.3} {t50:.3} {t95:.3} (eq. 6: 0 0.5 1.4)");
    eprintln!("rejected draws: {} for 400 accepted", w.rejected_draws);
    // Rejection of invalid scenes reshapes the marginals slightly (docs/synth.md): tolerances say how much.
    assert!((c5 - 0.49).abs() < 0.15 && (c50 - 1.18).abs() < 0.1 && (c95 - 1.73).abs() < 0.15, "{c5} {c50} {c95}");
    assert!((t5 - 0.0).abs() < 0.3 && (t50 - 0.5).abs() < 0.15 && (t95 - 1.4).abs() < 0.2, "{t5} {t50} {t95}");
}

#[test]
fn cut_in_crossing_is_the_near_edge_on_the_line() {
    let s = SynthSettings::default();
    let mix = Mix {
        dangerous_following: 0,
        normal_following: 0,
        moderate_following: 0,
        dangerous_cut_in: 6,
        normal_cut_in: 6,
        adas: 0,
        long_following: 0,
    };
    let mut rng = trip_rng(77, 0);
    let w = world::build_world(&mut rng, &s, &mix.episodes());
    let mut sides = (0, 0);
    for ev in &w.events {
        let a = &w.actors[ev.actor];
        let tx = ev.crossing_t.expect("crossing");
        let k = (tx / w.dt).floor() as usize;
        let j = a.trace.idx(k).expect("actor alive at crossing");
        let f = (tx - k as f64 * w.dt) / w.dt;
        let y = a.trace.y[j] + f * (a.trace.y[j + 1] - a.trace.y[j]);
        assert!((y.abs() - a.width / 2.0 - s.lane_width_m / 2.0).abs() < 0.01, "near edge {y}");
        if a.trace.y[0] > 0.0 { sides.0 += 1 } else { sides.1 += 1 }
    }
    assert!(sides.0 > 0 && sides.1 > 0, "cut-ins from both sides: {sides:?}");
}

#[test]
fn paper_profile_shares_add_up() {
    let p = Mix::paper();
    let n = 7;
    let tot = (0..n).map(|i| p.share(n, i)).fold((0, 0, 0, 0), |a, m| {
        (a.0 + m.dangerous_following, a.1 + m.normal_following, a.2 + m.dangerous_cut_in, a.3 + m.normal_cut_in)
    });
    assert_eq!(tot, (75, 822, 77, 249));
}

#[test]
fn settings_round_trip_through_toml() {
    let s = SynthSettings::default();
    let text = toml::to_string(&s).expect("serialise");
    let back: SynthSettings = toml::from_str(&text).expect("parse");
    assert_eq!(s, back);
}
