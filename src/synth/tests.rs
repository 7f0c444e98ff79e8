#![allow(clippy::expect_used)] // tests may use expect (workspace lints warn on it elsewhere)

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
    // The long episode lasts minutes behind one lead (its brakings, spaced 30–55 s with 16 s of steady following
    // before each, are light, moderate or hard: this seed's first one is light enough for no pedal at all).
    let w = {
        let mut rng = super::trip_rng(5, 0);
        let eps = super::trip_episodes(&s, Profile::Default, 1, &mut rng, 0);
        world::build_world(&mut rng, &s, &eps)
    };
    let long: Vec<_> = w.events.iter().filter(|e| e.design == world::Design::Mixed).collect();
    assert_eq!(long.len(), m.long_following);
    assert!(long.iter().all(|e| e.t_end - e.t_start >= s.long_following.duration_s[0]), "long episode too short");
    let in_long =
        |e: &truth::TruthEvent| long.iter().any(|l| e.row.onset_t.is_some_and(|t| t > l.t_start && t < l.t_end));
    assert!(truth.events.iter().any(in_long), "no braking event in the long episode");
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
        cut_in_with_lead: 0,
        ego_lane_change: 0,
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
        cut_in_with_lead: 0,
        ego_lane_change: 0,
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

#[test]
fn scene_population_realises_eqs_4_and_6_without_rejection() {
    // Noise-free draws straight from the fitted population: every draw is a valid scene, and the realised
    // slope, intercept percentiles and TM quantiles are the paper's (40 000 draws: bounds ≈ 4 sampling SE).
    let s = SynthSettings::default();
    let dom = world::scene_domain(&s);
    let pop = scene::population(&s.onset, &dom).expect("reachable scenes");
    eprintln!(
        "population fit: error {:.2e} after {} iterations, reachable share {:.3}",
        pop.fit_error, pop.iterations, pop.reachable_share
    );
    assert!(pop.fit_error < 1e-6, "fit error {}", pop.fit_error);
    let mut rng = trip_rng(5, 0);
    let n = 40_000;
    let (mut v, mut ittc, mut tm) = (vec![], vec![], vec![]);
    for _ in 0..n {
        let sc = pop.sample(&mut rng).expect("a scene");
        let (lo, hi) = dom.gap_range(sc.v, sc.ittc).expect("domain");
        assert!(sc.gap >= lo && sc.gap <= hi && sc.v_t >= 0.0, "{sc:?}");
        assert!(((sc.v - sc.v_t) / sc.gap - sc.ittc).abs() < 1e-9, "{sc:?}");
        let tm_check = (sc.gap + sc.v_t * sc.v_t / 14.0 - sc.v * sc.v / 14.0) / sc.v;
        assert!((tm_check - sc.tm).abs() < 1e-9, "{sc:?}");
        v.push(sc.v);
        ittc.push(sc.ittc);
        tm.push(sc.tm);
    }
    let fit = crate::stats::ols(&v, &ittc).expect("fit");
    let fit_tm = crate::stats::ols(&v, &tm).expect("fit");
    let mut c: Vec<f64> = v.iter().zip(&ittc).map(|(v, i)| i - fit.slope * v).collect();
    let (c5, c50, c95) = (q7(&mut c, 0.05), q7(&mut c, 0.5), q7(&mut c, 0.95));
    let (t5, t50, t95) = (q7(&mut tm, 0.05), q7(&mut tm, 0.5), q7(&mut tm, 0.95));
    eprintln!("slope {:.5} ± {:.5}; TM slope {:.5} ± {:.5}", fit.slope, fit.se_slope, fit_tm.slope, fit_tm.se_slope);
    eprintln!("c 5/50/95 %: {c5:.3} {c50:.3} {c95:.3}; TM 5/50/95 %: {t5:.3} {t50:.3} {t95:.3}");
    assert!((fit.slope + 0.0717).abs() < 0.0015, "slope {}", fit.slope);
    assert!(fit_tm.slope.abs() < 0.0015, "TM slope {}", fit_tm.slope);
    for (got, want) in [(c5, 0.49), (c50, 1.18), (c95, 1.73), (t5, 0.0), (t50, 0.5), (t95, 1.4)] {
        assert!((got - want).abs() < 0.015, "{got} vs {want}");
    }
    let v_min = v.iter().copied().fold(f64::INFINITY, f64::min);
    let v_max = v.iter().copied().fold(0.0, f64::max);
    assert!(v_min < 4.01 && v_max > 19.99);
}

/// Scale of the paper population in the end-to-end test: the must-show's 12 (its dangerous car-following part,
/// 900 episodes, takes ≈ 20 s in a debug build). With a smaller K the bounds are widened by √(12/K).
const E2E_SCALE: usize = 12;

#[test]
fn paper_population_at_scale_comes_back_through_extract_and_calibrate() {
    // `--profile paper --scale K`'s dangerous car-following population (75·K episodes) through the sensor
    // model, `events::extract_trip` and the calibration fit; truth is the paper's numbers. The other episodes do
    // not enter the fit and are cut to a few to keep the debug run short. Bounds (issue 10): slope within 2 SE
    // of −0.0717, c5/c50/c95 within 0.1 of 0.49/1.18/1.73, TM thresholds within 0.12/0.08/0.08 of 1.4/0.5/0 s,
    // widened by √(12/K) (sampling error) when K < 12, except the slope's (its SE already grows as 1/√n).
    // These are ≈ 2–4 sampling SE at K = 12 (c5: SE ≈ 0.045 with the slope's error), so not every seed passes:
    // docs/synth.md lists a sweep over seeds.
    use rayon::prelude::*;
    let k = E2E_SCALE;
    let s = SynthSettings {
        paper_mix: Mix {
            dangerous_following: Mix::paper().scaled(k).dangerous_following,
            normal_following: 8,
            moderate_following: 0,
            dangerous_cut_in: 4,
            normal_cut_in: 4,
            adas: 2,
            long_following: 0,
            cut_in_with_lead: 0,
            ego_lane_change: 0,
        },
        ..SynthSettings::default()
    };
    let trips = 6;
    let seed = 1;
    let per_trip: Vec<_> = (0..trips)
        .into_par_iter()
        .map(|i| {
            let (trip, _) = generate_trip_full(&s, Profile::Paper, trips, seed, i);
            crate::events::extract_trip(&trip, &crate::events::EventSettings::default(), &Default::default())
                .expect("extract")
        })
        .collect();
    let tables = crate::events::merge(per_trip);
    let mut cs = crate::calibrate::CalibrateSettings::default();
    cs.bootstrap.replicates = 200;
    let r = crate::calibrate::calibrate_at(&tables, &cs, "2026-01-01T00:00:00Z").expect("calibrate");
    let (o, p) = (&r.calibration.obvious_risk, &r.calibration.potential_risk);
    let widen = (12.0 / k as f64).sqrt();
    eprintln!(
        "scale {k}: {} onsets used of {} designed; slope {:.5} ± {:.5} (TM slope {:.5}, p {:.3})",
        r.counts.used,
        s.paper_mix.dangerous_following,
        r.fit_ittc.slope,
        r.fit_ittc.se_slope,
        r.fit_tm.slope,
        r.fit_tm.p
    );
    eprintln!(
        "c5/c50/c95 {:.3} {:.3} {:.3}; tm_pr1/2/3 {:.3} {:.3} {:.3}",
        o.intercept_p5, o.intercept_p50, o.intercept_p95, p.tm_pr1, p.tm_pr2, p.tm_pr3
    );
    assert!(r.counts.used * 100 >= s.paper_mix.dangerous_following * 97, "{:?}", r.counts);
    assert!(o.speed_dependent && !p.speed_dependent, "TM slope p = {}, {:?}", r.fit_tm.p, r.calibration.speed_test);
    assert!((r.fit_ittc.slope + 0.0717).abs() <= 2.0 * r.fit_ittc.se_slope, "slope {}", r.fit_ittc.slope);
    for (got, want, tol) in [
        (o.intercept_p5, 0.49, 0.1),
        (o.intercept_p50, 1.18, 0.1),
        (o.intercept_p95, 1.73, 0.1),
        (p.tm_pr1, 1.4, 0.12),
        (p.tm_pr2, 0.5, 0.08),
        (p.tm_pr3, 0.0, 0.08),
    ] {
        assert!((got - want).abs() <= tol * widen, "{got} vs {want} ± {}", tol * widen);
    }
}

/// Only dangerous car-following episodes, `n` per trip.
fn dangerous_only(n: usize) -> Mix {
    Mix {
        dangerous_following: n,
        normal_following: 0,
        moderate_following: 0,
        dangerous_cut_in: 0,
        normal_cut_in: 0,
        adas: 0,
        long_following: 0,
        cut_in_with_lead: 0,
        ego_lane_change: 0,
    }
}

#[test]
fn drivers_without_effect_change_only_the_driver_key() {
    // --drivers N with both SDs 0 draws nothing more on the trip's stream: the same trip, plus its driver.
    let mut s = SynthSettings { default_mix: dangerous_only(2), ..SynthSettings::default() };
    let (plain, t0) = generate_trip_full(&s, Profile::Default, 3, 4, 2);
    s.drivers = DriversSettings { count: 2, sd_ittc: 0.0, sd_tm: 0.0 };
    let (driven, t1) = generate_trip_full(&s, Profile::Default, 3, 4, 2);
    assert_eq!(plain.meta.driver, None);
    assert_eq!(driven.meta.driver.as_deref(), Some("d01"), "trip 2 of 2 drivers is driver 2 mod 2 = d01");
    assert_eq!((&plain.ego, &plain.targets, &plain.lanes), (&driven.ego, &driven.targets, &driven.lanes));
    assert_eq!(t0, t1);
    // With an effect the dangerous onsets move (the tilt re-weights the scene draw).
    s.drivers.sd_ittc = 0.2;
    let (_, t2) = generate_trip_full(&s, Profile::Default, 3, 4, 2);
    assert_ne!(t0.events, t2.events);
}

/// Drivers, dangerous onsets per driver and driver SDs of the recovery test.
const DRIVER_TEST: (usize, usize, f64, f64) = (40, 32, 0.2, 0.2);

#[test]
fn driver_offsets_come_back_through_the_random_intercept_fit() {
    // 40 drivers × 32 dangerous car-following episodes (one trip each), driver SDs 0.2 s⁻¹ (1/TTC intercept)
    // and 0.2 s (TM); the noise-free truth onsets of those episodes. The REML random-intercept fit recovers τ
    // within 3 SE (SE from its 95 % CI) and BLUPs that correlate ≥ 0.9 with the true offsets (reliability
    // τ²/(τ² + σ²/32) ≈ 0.92 for 1/TTC, so ≈ 0.96 is expected); pooled over drivers the population keeps the
    // paper's numbers within the bounds of `paper_population_at_scale_comes_back_through_extract_and_calibrate`.
    use rayon::prelude::*;
    let (n_drivers, per, sd_ittc, sd_tm) = DRIVER_TEST;
    let s = SynthSettings {
        default_mix: dangerous_only(per),
        drivers: DriversSettings { count: n_drivers, sd_ittc, sd_tm },
        ..SynthSettings::default()
    };
    let seed = 3;
    let t0 = std::time::Instant::now();
    let all = drivers::drivers(&s, seed);
    let truths: Vec<(usize, Vec<f64>, TripTruth)> = (0..n_drivers)
        .into_par_iter()
        .map(|i| {
            let driver = &all[drivers::driver_of_trip(i, n_drivers)];
            let mut rng = trip_rng(seed, i);
            let eps = trip_episodes(&s, Profile::Default, n_drivers, &mut rng, i);
            let w = world::build_world_for(&mut rng, &s, &eps, Some(&driver.tilt));
            let ids: Vec<Vec<(f64, i64)>> = (0..w.actors.len()).map(|k| vec![(0.0, k as i64)]).collect();
            let designed: Vec<f64> = w.events.iter().filter_map(|d| Some(d.onset_k? as f64 * s.dt_s)).collect();
            (i, designed, truth::compute_truth(&trip_id(i), &w, &ids, &[], &s))
        })
        .collect();
    let (mut v, mut ittc, mut tm, mut g) = (vec![], vec![], vec![], vec![]);
    for (i, designed, t) in &truths {
        // The designed onsets only (a hard braking after one, near standstill, can be a dangerous event too).
        let is_designed =
            |e: &&truth::TruthEvent| e.row.onset_t.is_some_and(|on| designed.iter().any(|d| (d - on).abs() < 1e-9));
        for e in t
            .events
            .iter()
            .filter(|e| e.row.kind == EventKind::CarFollowing && e.row.label == Label::Dangerous)
            .filter(is_designed)
        {
            v.push(e.v_host);
            ittc.push(e.ittc);
            tm.push(e.tm);
            g.push(*i);
        }
    }
    eprintln!("{} dangerous onsets of {n_drivers} drivers in {:.1} s", v.len(), t0.elapsed().as_secs_f64());
    assert!((0..n_drivers).all(|i| g.iter().filter(|&&x| x == i).count() >= 30), "fewer than 30 onsets a driver");
    let corr = |a: &[f64], b: &[f64]| {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
        let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
        cov / (va * vb).sqrt()
    };
    // The 1/TTC offsets have SD `sd_ittc` by construction; the TM offsets also carry the part of each driver's
    // c shift (docs/synth.md, "Drivers"), so τ of TM is compared with the SD of the true TM offsets.
    let tm_truth: Vec<f64> = all.iter().map(|d| d.tm_offset).collect();
    let n = tm_truth.len() as f64;
    let tm_sd = (tm_truth.iter().map(|x| x * x).sum::<f64>() / n - (tm_truth.iter().sum::<f64>() / n).powi(2)).sqrt();
    eprintln!("TM offsets: SD {tm_sd:.4} (own score's part {sd_tm})");
    for (what, y, sd, truth) in [
        ("1/TTC", &ittc, sd_ittc, all.iter().map(|d| d.ittc_offset).collect::<Vec<_>>()),
        ("TM", &tm, tm_sd, tm_truth.clone()),
    ] {
        let f = crate::stats::mixed::fit_random_intercept(&v, y, &g).expect("mixed fit");
        let se = (f.tau_ci.1 - f.tau_ci.0) / (2.0 * 1.96);
        let blup: Vec<f64> = f.effects.iter().map(|e| e.blup).collect();
        let r = corr(&blup, &truth);
        let n = truth.len() as f64;
        let sample_sd = (truth.iter().map(|x| x * x).sum::<f64>() / n - (truth.iter().sum::<f64>() / n).powi(2)).sqrt();
        eprintln!(
            "{what}: τ {:.4} (CI {:.4}–{:.4}, SE {se:.4}) vs {sd} (sample SD of the true offsets {sample_sd:.4}); σ \
             {:.4}; slope {:.5} ± {:.5}; BLUP–truth r = {r:.3}",
            f.tau, f.tau_ci.0, f.tau_ci.1, f.sigma, f.b, f.se_b
        );
        assert!((f.tau - sd).abs() <= 3.0 * se, "{what}: τ {} vs {sd} ± 3·{se}", f.tau);
        // 1/TTC: the bound asked for (≥ 0.9). TM: ≥ 0.85 — its true offsets come from the cells (to the grid).
        assert!(r >= if what == "TM" { 0.85 } else { 0.9 }, "{what}: BLUP–truth correlation {r}");
    }
    // Pooled over the drivers: the population's numbers (eq. 4 by OLS as calibrate fits it, eq. 6 quantiles).
    let fit = crate::stats::ols(&v, &ittc).expect("fit");
    let mut c: Vec<f64> = v.iter().zip(&ittc).map(|(v, i)| i - fit.slope * v).collect();
    let (c5, c50, c95) = (q7(&mut c, 0.05), q7(&mut c, 0.5), q7(&mut c, 0.95));
    let (t5, t50, t95) = (q7(&mut tm, 0.05), q7(&mut tm, 0.5), q7(&mut tm, 0.95));
    eprintln!(
        "pooled: slope {:.5} ± {:.5}; c 5/50/95 % {c5:.3} {c50:.3} {c95:.3}; TM 5/50/95 % {t5:.3} {t50:.3} {t95:.3}",
        fit.slope, fit.se_slope
    );
    assert!((fit.slope + 0.0717).abs() <= 2.0 * fit.se_slope, "slope {}", fit.slope);
    for (got, want, tol) in
        [(c5, 0.49, 0.1), (c50, 1.18, 0.1), (c95, 1.73, 0.1), (t95, 1.4, 0.12), (t50, 0.5, 0.08), (t5, 0.0, 0.08)]
    {
        assert!((got - want).abs() <= tol, "{got} vs {want} ± {tol}");
    }
}

/// Every car-following braking that is an ROC case (dangerous, or light and labelled normal) has the full
/// `[synth.episodes] history_s` = 16 s of following before it — its truth window reaches the full 15 s
/// `pre_onset_s` back — in default trips (several brakings in the long episode, light brakings in normal
/// following) and in trips of the paper profile (measured: every one of them, so the bound is all).
#[test]
fn every_case_braking_has_the_full_history_before_it() {
    let s = SynthSettings::default();
    let mut checked = [0usize; 2];
    for (profile, n_trips, trips) in [(Profile::Default, 4, 0..4), (Profile::Paper, 60, 0..3)] {
        for i in trips {
            let (_, truth) = generate_trip_full(&s, profile, n_trips, 21, i);
            for e in truth.events.iter().filter(|e| e.row.kind == EventKind::CarFollowing) {
                let Some(onset) = e.row.onset_t else { continue };
                if e.row.label == Label::Ambiguous {
                    continue;
                }
                checked[usize::from(e.row.label == Label::Dangerous)] += 1;
                assert!(
                    (onset - e.t_start - 15.0).abs() < 1e-6,
                    "{profile:?} trip {i} event {}: {:?} onset {onset} only {} s after the window start",
                    e.row.event_id,
                    e.row.label,
                    onset - e.t_start
                );
            }
        }
    }
    eprintln!("brakings with a full history: {} normal, {} dangerous", checked[0], checked[1]);
    assert!(checked[1] >= 15 && checked[0] >= 3, "too few brakings checked: {checked:?}");
}

/// `hard_cases`: every slow cut-in (paused with its near edge over the line, crossing → entry ≥ 4.5 s) is found
/// by extraction, and no cut-in is reported during an ego lane change whose lane lines drop out for 3 s over its
/// middle; the lines are missing there and the truth files mark both. Off, nothing of it shows in the output.
#[test]
fn hard_cases_slow_cut_ins_found_and_no_cut_in_from_ego_lane_changes_under_line_dropouts() {
    let s = fixture_settings("fixtures/synth_hard_cases.toml");
    assert!(s.hard_cases && s.default_mix.normal_cut_in == 4 && s.default_mix.ego_lane_change == 4);
    assert!(toml::to_string(&s).expect("serialise").contains("hard_cases = true"));
    assert!(!toml::to_string(&SynthSettings::default()).expect("serialise").contains("hard_cases"));
    let trips = 5;
    let (mut slow, mut slow_found, mut drops, mut lc_found, mut false_cut_ins) = (0, 0, 0, 0, 0);
    let mut min_gap: f64 = f64::INFINITY;
    for i in 0..trips {
        let (trip, truth) = generate_trip_full(&s, Profile::Default, trips, 5, i);
        let r = crate::events::extract_trip(&trip, &crate::events::EventSettings::default(), &Default::default())
            .expect("extract");
        let cuts: Vec<_> = r.events.iter().filter(|e| e.kind == crate::events::EventKind::CutIn).collect();
        let csv = truth::truth_events_csv(&truth.events);
        assert!(csv.lines().next().expect("header").ends_with(",entry_t,hard_case"), "{csv}");
        for e in truth.events.iter().filter(|e| e.row.kind == crate::events::EventKind::CutIn) {
            let (tx, te) = (e.row.crossing_t.expect("crossing"), e.entry_t.expect("entry"));
            if e.hard_case != Some("slow_cut_in") {
                continue;
            }
            slow += 1;
            assert!(csv.contains(",slow_cut_in"), "{csv}");
            min_gap = min_gap.min(te - tx);
            assert!(te - tx >= 4.5, "slow cut-in crossing {tx} entry {te}");
            let hit = cuts.iter().any(|c| c.crossing_t.is_some_and(|x| (x - tx).abs() < 0.5));
            assert!(
                hit,
                "{}: slow cut-in {e:?} not found: {cuts:?}; truth {:?}; ego lane changes {:?}; warnings {:?}",
                trip.meta.id,
                truth.nonevents.iter().filter(|n| n.what != "ghost").collect::<Vec<_>>(),
                r.ego_lane_changes,
                r.warnings
            );
            slow_found += 1;
            // The old 3 s enter-within window misses it (what the case is for).
            let s3 = crate::events::EventSettings { cut_in_enter_within_s: 3.0, ..Default::default() };
            let r3 = crate::events::extract_trip(&trip, &s3, &Default::default()).expect("extract");
            let old = r3.events.iter().any(|c| {
                c.kind == crate::events::EventKind::CutIn && c.crossing_t.is_some_and(|x| (x - tx).abs() < 0.5)
            });
            assert!(!old, "{}: slow cut-in at {tx:.2} found with a 3 s window", trip.meta.id);
        }
        let lanes = trip.lanes.as_ref().expect("lanes");
        for ne in truth.nonevents.iter().filter(|n| n.what == "ego_lane_change_line_dropout") {
            drops += 1;
            assert!(!lanes.t.iter().any(|&t| t >= ne.t_start && t <= ne.t_end), "lines inside the dropout");
            assert!((ne.t_end - ne.t_start - 3.0).abs() < 1e-9);
            let lc = truth
                .nonevents
                .iter()
                .find(|n| n.what == "ego_lane_change" && n.t_start <= ne.t_start && n.t_end >= ne.t_end - 3.0)
                .expect("its lane change");
            let near = |t: f64| t >= lc.t_start - 1.0 && t <= lc.t_end + 3.0;
            let bad: Vec<_> =
                cuts.iter().filter(|c| c.crossing_t.is_some_and(near) || c.entry_t.is_some_and(near)).collect();
            false_cut_ins += bad.len();
            assert!(bad.is_empty(), "{}: cut-in during ego lane change {lc:?}: {bad:?}", trip.meta.id);
            if r.ego_lane_changes.iter().any(|x| x.t_end >= lc.t_start - 1.0 && x.t_start <= lc.t_end + 1.0) {
                lc_found += 1;
            }
        }
    }
    eprintln!(
        "hard cases: {slow} slow cut-ins, {slow_found} found (crossing -> entry >= {min_gap:.2} s); {drops} ego lane \
         changes with a 3 s line dropout, {lc_found} seen as ego lane changes, {false_cut_ins} cut-ins during them"
    );
    assert!(slow >= 10 && drops >= 10, "{slow} slow cut-ins, {drops} dropouts");
    assert_eq!(lc_found, drops, "every ego lane change under a dropout is seen as one");
}

/// With `hard_cases` off (the default) the committed fixture (`fixtures/synth.toml`, 2 trips, seed 7) comes
/// out byte for byte: its trips' CSV files and its truth files (the CLI test `tests/cli/synth.rs` checks the
/// whole set; this one runs with the library's tests).
#[test]
fn hard_cases_off_reproduces_the_committed_fixture() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let s = fixture_settings("fixtures/synth.toml");
    assert!(!s.hard_cases);
    let fx = root.join("fixtures/synth");
    let tmp = tempfile::tempdir().expect("tempdir");
    let mut truths = vec![];
    for i in 0..2 {
        let (trip, truth) = generate_trip_full(&s, Profile::Default, 2, 7, i);
        let d = tmp.path().join(&trip.meta.id);
        crate::ingest::csv::write_trip(&d, &trip).expect("write");
        for f in ["ego.csv", "targets.csv", "lanes.csv", "trip.toml"] {
            let got = std::fs::read(d.join(f)).expect("written");
            let want = std::fs::read(fx.join("csv").join(&trip.meta.id).join(f)).expect("fixture");
            assert!(got == want, "{}/{f} differs from the fixture", trip.meta.id);
        }
        truths.push(truth);
    }
    let events: Vec<_> = truths.iter().flat_map(|t| t.events.iter().cloned()).collect();
    let non: Vec<_> = truths.iter().flat_map(|t| t.nonevents.iter().cloned()).collect();
    let rows: Vec<_> = events.iter().map(|e| e.row.clone()).collect();
    let read = |f: &str| std::fs::read_to_string(fx.join(f)).expect("fixture");
    assert_eq!(truth::truth_events_csv(&events), read("truth_events.csv"));
    assert_eq!(truth::truth_nonevents_csv(&non), read("truth_nonevents.csv"));
    assert_eq!(truth::truth_csv(&rows), read("truth.csv"));
    assert!(!read("synth_settings.toml").contains("hard_cases"));
}

/// The `[synth]` section of a config file of the repository.
fn fixture_settings(rel: &str) -> SynthSettings {
    #[derive(serde::Deserialize)]
    struct Cfg {
        synth: SynthSettings,
    }
    let text = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)).expect(rel);
    toml::from_str::<Cfg>(&text).expect("parse").synth
}
