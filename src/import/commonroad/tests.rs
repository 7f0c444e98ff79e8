//! Unit tests of the CommonRoad importer on small scenarios with hand-computed gaps and offsets: the committed
//! curved fixture (fixtures/commonroad, written by scripts/make_trajectory_fixtures.py) and inline straight
//! scenarios for the ego's lane change and for what is reported.

use super::*;
use crate::ingest::Trip;

const CURVE: &str = include_str!("../../../fixtures/commonroad/SYN_Curve-1_1_T-1.xml");

fn import(text: &str) -> CommonroadImport {
    import_commonroad(text.as_bytes(), "s.xml", &TrajectorySettings::default())
        .unwrap_or_else(|e| panic!("import failed: {e}"))
}

fn trip<'a>(imp: &'a CommonroadImport, id: &str) -> &'a Trip {
    imp.trips.iter().find(|t| t.meta.id == id).unwrap_or_else(|| panic!("no trip {id}"))
}

/// The target rows of `id` at time `t` (±1 ms): (dx, dy, vx_rel, width).
fn target(trip: &Trip, id: i64, t: f64) -> Option<(f64, f64, f64, f64)> {
    let tg = &trip.targets;
    (0..tg.len())
        .find(|&i| tg.id[i] == id && (tg.t[i] - t).abs() < 1e-3)
        .map(|i| (tg.dx[i], tg.dy[i], tg.vx_rel[i], tg.width.as_ref().map_or(f64::NAN, |w| w[i])))
}

fn lanes_at(trip: &Trip, t: f64) -> (f64, f64) {
    let l = trip.lanes.as_ref().unwrap_or_else(|| panic!("no lanes"));
    let i = l.t.iter().position(|x| (x - t).abs() < 1e-3).unwrap_or_else(|| panic!("no lane row at {t}"));
    (l.left[i], l.right[i])
}

#[test]
fn curved_lanelets_give_gaps_along_the_lane() {
    let imp = import(CURVE);
    // Vehicles 1–4 span ≥ 5 s; 5 (the motorcycle, 3 s) is a target only.
    let ids: Vec<&str> = imp.trips.iter().map(|t| t.meta.id.as_str()).collect();
    assert_eq!(ids, ["SYN_Curve-1_1_T-1/1", "SYN_Curve-1_1_T-1/2", "SYN_Curve-1_1_T-1/3", "SYN_Curve-1_1_T-1/4"]);
    let ego = trip(&imp, "SYN_Curve-1_1_T-1/1");
    assert_eq!(ego.meta.source, "commonroad");
    assert!(ego.meta.notes.contains("Technical University of Munich") && ego.meta.notes.contains("synthetic"));
    assert_eq!(ego.ego.t.len(), 361);
    // Radius 1000 m, lane 3.5 m wide (bounds at 998.25 and 1001.75 m): the ego on the centre line.
    let (l, r) = lanes_at(ego, 0.0);
    assert!((l - 1.75).abs() < 0.01 && (r + 1.75).abs() < 0.01, "{l} {r}");
    // Hand computation (fixtures/commonroad/expected.toml): 2 is 34.5 m ahead centre to centre along the arc,
    // gap 34.5 − 4.5/2 − 4.8/2 = 29.85 m; 3 is 17 m ahead and 3.5 m left, gap 17 − 2.25 − 2.1 = 12.65 m. The
    // polygon of 0.5° chords shortens arcs by a relative 3e-6 (0.1 mm here) and moves the centre line inwards by
    // at most the sagitta 1000 (1 − cos 0.25°) = 9.5 mm; a chord's normal is off the radius by up to 0.25°, which
    // moves the station of a point d to the side by up to d sin 0.25° (15 mm for 3 at 3.5 m), and the chord's
    // heading turns the ego's rectangle by up to 0.25° (4 mm in its half extent): 0.01 m for 2, 0.03 m for 3.
    for t in [0.0, 12.0, 20.0] {
        let (dx, dy, dv, _) = target(ego, 2, t).unwrap_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN));
        assert!((dx - 29.85).abs() < 0.01 && dy.abs() < 0.02 && dv.abs() < 1e-3, "t {t}: {dx} {dy} {dv}");
        let (dx, dy, dv, w) = target(ego, 3, t).unwrap_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN));
        assert!((dx - 12.65).abs() < 0.03 && (dy - 3.5).abs() < 0.02, "t {t}: {dx} {dy}");
        // 3 drives the inner lane at the ego's angular speed: 25 · 996.5 / 1000 = 24.9125 m/s.
        assert!((dv + 0.0875).abs() < 1e-3 && (w - 1.8).abs() < 1e-3, "t {t}: {dv} {w}");
    }
    // Yaw rate = angular speed 25 / 1000 rad/s; accel derived from constant speed = 0.
    let yaw = ego.ego.yaw_rate.as_deref().unwrap_or(&[]);
    assert!(yaw.iter().all(|w| (w - 0.025).abs() < 1e-4), "{:?}", &yaw[..3]);
    assert!(ego.ego.accel.as_deref().unwrap_or(&[1.0]).iter().all(|a| a.abs() < 1e-3));
}

#[test]
fn a_vehicle_entering_mid_window_appears_from_its_first_state() {
    let imp = import(CURVE);
    let ego = trip(&imp, "SYN_Curve-1_1_T-1/1");
    // The truck (4) enters at step 50 (t = 5 s), 25 m behind centre to centre in the left lane.
    let first = (0..ego.targets.len()).filter(|&i| ego.targets.id[i] == 4).map(|i| ego.targets.t[i]).next();
    assert_eq!(first, Some(5.0));
    let (dx, dy, _, _) = target(ego, 4, 5.0).unwrap_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN));
    assert!((dx - (-25.0 - 2.25 - 6.0)).abs() < 0.03 && (dy - 3.5).abs() < 0.02, "{dx} {dy}");
    let w: Vec<String> = imp.warnings.iter().map(ToString::to_string).collect();
    let has = |n: &str| w.iter().any(|s| s.contains(n));
    assert!(
        has("enter the scenario after its first time step (first/last state): 4 (t = 5 s), 5 (t = 10 s)"),
        "{w:#?}"
    );
    assert!(has("leave it before its last time step (first/last state): 5 (t = 13 s)"), "{w:#?}");
    assert!(has("1 vehicle(s) with less than 5 s of trajectory are targets only, not egos: 5 (3 s)"), "{w:#?}");
}

/// A straight two-lane road along +x (lanelet 1: y 0..4, lanelet 2: y 4..8, x 0..300) and obstacles given as
/// `(id, first step, states (x, y, orientation, velocity))`.
fn straight(obstacles: &[(i64, i64, Vec<[f64; 4]>)]) -> String {
    let mut s = String::from(
        r#"<commonRoad benchmarkID="T_Straight-1" commonRoadVersion="2020a" timeStepSize="0.1">
  <lanelet id="1"><leftBound><point><x>0</x><y>4</y></point><point><x>300</x><y>4</y></point></leftBound>
    <rightBound><point><x>0</x><y>0</y></point><point><x>300</x><y>0</y></point></rightBound>
    <adjacentLeft ref="2" drivingDir="same"/></lanelet>
  <lanelet id="2"><leftBound><point><x>0</x><y>8</y></point><point><x>300</x><y>8</y></point></leftBound>
    <rightBound><point><x>0</x><y>4</y></point><point><x>300</x><y>4</y></point></rightBound>
    <adjacentRight ref="1" drivingDir="same"/></lanelet>
"#,
    );
    for (id, first, states) in obstacles {
        s.push_str(&format!(
            "<dynamicObstacle id=\"{id}\"><type>car</type><shape><rectangle><length>4.5</length><width>1.8</width>\
             </rectangle></shape>"
        ));
        for (k, [x, y, th, v]) in states.iter().enumerate() {
            let tag = if k == 0 { "initialState" } else { "state" };
            if k == 1 {
                s.push_str("<trajectory>");
            }
            if v.is_nan() {
                continue; // a missing state
            }
            s.push_str(&format!(
                "<{tag}><position><point><x>{x}</x><y>{y}</y></point></position><orientation><exact>{th}</exact>\
                 </orientation><time><exact>{}</exact></time><velocity><exact>{v}</exact></velocity></{tag}>",
                first + k as i64
            ));
        }
        s.push_str("</trajectory></dynamicObstacle>\n");
    }
    s.push_str("</commonRoad>\n");
    s
}

#[test]
fn the_frame_follows_the_ego_through_its_lane_change() {
    // Ego 1: x = 10 + 20 t, y = 2 until step 20, then 1.2 m/s to the left (y = 2 + 1.2 (t − 2)) to y ≈ 6.
    let ego: Vec<[f64; 4]> = (0..=80)
        .map(|k| {
            let t = k as f64 * 0.1;
            let (y, vy) = match k {
                ..=20 => (2.0, 0.0),
                21..=53 => (2.0 + 1.2 * (t - 2.0), 1.2),
                _ => (6.0, 0.0),
            };
            [10.0 + 20.0 * t, y, f64::atan2(vy, 20.0), 20.0f64.hypot(vy)]
        })
        .collect();
    // Target 2 on the left lane's centre, 40 m ahead centre to centre, 20 m/s.
    let tgt: Vec<[f64; 4]> = (0..=80).map(|k| [50.0 + 2.0 * k as f64, 6.0, 0.0, 20.0]).collect();
    let imp = import(&straight(&[(1, 0, ego), (2, 0, tgt)]));
    let trip = trip(&imp, "T_Straight-1/1");
    // Step 10: lanelet 1, ego centred; the target 4 m left, gap 40 − 2.25 − 2.25.
    assert_eq!(lanes_at(trip, 1.0), (2.0, -2.0));
    let (dx, dy, dv, _) = target(trip, 2, 1.0).unwrap_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN));
    assert!((dx - 35.5).abs() < 1e-9 && (dy - 4.0).abs() < 1e-9 && dv.abs() < 1e-9, "{dx} {dy} {dv}");
    // Step 30 (t = 3 s): y = 3.2, still lanelet 1: lines 0.8 left, −3.2 right. Heading ψ = atan(1.2 / 20) =
    // 0.059928: half extent 2.25 cos ψ + 0.9 sin ψ = 2.245961 + 0.053903 = 2.299864, so the gap is
    // 40 − 2.299864 − 2.25 = 35.450136; speed along the lane v cos ψ = 20, so vx_rel = 0.
    let (l, r) = lanes_at(trip, 3.0);
    assert!((l - 0.8).abs() < 1e-9 && (r + 3.2).abs() < 1e-9, "{l} {r}");
    let (dx, dy, dv, _) = target(trip, 2, 3.0).unwrap_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN));
    assert!((dx - 35.450_136).abs() < 1e-6 && (dy - 2.8).abs() < 1e-9 && dv.abs() < 1e-9, "{dx} {dy} {dv}");
    // Step 40 (t = 4 s): y = 4.4, the centre is in lanelet 2: lines 3.6 left, −0.4 right.
    let (l, r) = lanes_at(trip, 4.0);
    assert!((l - 3.6).abs() < 1e-9 && (r + 0.4).abs() < 1e-9, "{l} {r}");
    // The lane change is named in the notes, at the first step in lanelet 2 (y = 4 at t = 3.667 s).
    assert!(trip.meta.notes.contains("Ego lane changes: 3.7 s (lanelet 1 → 2)"), "{}", trip.meta.notes);
    assert!(imp.warnings.is_empty(), "{:#?}", imp.warnings);
}

#[test]
fn holes_and_leaving_the_lanelets_are_reported_not_filled() {
    // Ego 1: 20 m/s along lanelet 1 from x = 161, a missing state at step 30, leaves the network (x > 300) at
    // step 70; target 2 enters at step 40 in the left lane 30 m ahead and passes the lane's end at step 55.
    let ego: Vec<[f64; 4]> = (0..=70)
        .map(|k| if k == 30 { [0.0, 0.0, 0.0, f64::NAN] } else { [161.0 + 2.0 * k as f64, 2.0, 0.0, 20.0] })
        .collect();
    let tgt: Vec<[f64; 4]> = (40..=70).map(|k| [191.0 + 2.0 * k as f64, 6.0, 0.0, 20.0]).collect();
    let imp = import(&straight(&[(1, 0, ego), (2, 40, tgt)]));
    let trip = trip(&imp, "T_Straight-1/1");
    let w: Vec<String> = imp.warnings.iter().map(ToString::to_string).collect();
    let has = |n: &str| w.iter().any(|s| s.contains(n));
    assert!(has("s.xml: dynamicObstacle 1: no state at time step 30 (t = 3 s): a hole, not interpolated"), "{w:#?}");
    assert!(has("dynamicObstacle 1: ego outside every usable lanelet at time step 70 (t = 7 s)"), "{w:#?}");
    assert!(has("obstacle(s) enter the scenario after its first time step (first/last state): 2 (t = 4 s)"), "{w:#?}");
    // Steps 55–69: x = 301…329 is past the end of lanelet 1 (the ego's lane), never extrapolated.
    assert!(has("dynamicObstacle 1: 15 target state(s) beyond the ends of the ego's lane: not seen"), "{w:#?}");
    // 71 states − the hole − the step outside.
    assert!(!trip.ego.t.iter().any(|&t| (t - 3.0).abs() < 1e-9) && trip.ego.t.len() == 69, "{:?}", trip.ego.t);
    assert!(trip.targets.t.first().is_some_and(|&t| (t - 4.0).abs() < 1e-9));
    assert_eq!(trip.targets.len(), 15);
    // Target 2 at step 40: centre 30 m ahead, 4 m left: gap 30 − 2.25 − 2.25.
    let (dx, dy, _, _) = target(trip, 2, 4.0).unwrap_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN));
    assert!((dx - 25.5).abs() < 1e-9 && (dy - 4.0).abs() < 1e-9);
}

#[test]
fn bad_settings_and_empty_networks_are_errors() {
    let bad = TrajectorySettings { max_ahead_m: f64::NAN, ..TrajectorySettings::default() };
    assert!(import_commonroad(CURVE.as_bytes(), "s.xml", &bad).is_err());
    let empty = r#"<commonRoad benchmarkID="a" commonRoadVersion="2020a" timeStepSize="0.1"></commonRoad>"#;
    let e = import_commonroad(empty.as_bytes(), "e.xml", &TrajectorySettings::default()).map(|_| ()).unwrap_err();
    assert!(e.to_string().starts_with("e.xml: no lanelet"), "{e}");
}
