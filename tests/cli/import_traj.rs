//! `ndrisk import commonroad|highd` end to end: the synthetic fixtures (fixtures/commonroad, fixtures/highd,
//! written by scripts/make_trajectory_fixtures.py from the format descriptions, with the expected crossing times
//! in their expected.toml) imported, extracted and compared; the three NGSIM US-101 CommonRoad windows of the
//! real development data by the `#[ignore]`d `real_data_*` tests, against scripts/commonroad_reference.py.

use crate::{ndrisk, repo, s};
use ndrisk::event_set::read_tables;
use ndrisk::events::{Event, EventKind};
use ndrisk::ingest::Trip;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn expected(dataset: &str) -> toml::Table {
    let p = repo().join("fixtures").join(dataset).join("expected.toml");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    text.parse().unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn num(t: &toml::Table, k: &str) -> f64 {
    t.get(k).and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64))).unwrap_or(f64::NAN)
}

/// `ndrisk import DATASET INPUT --out OUT [--jobs J]`; returns the exit code and stderr.
fn import(dataset: &str, input: &Path, out: &Path, jobs: &str) -> (i32, String) {
    let o = ndrisk(&["import", dataset, &s(input), "--out", &s(out), "--jobs", jobs]);
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn extract(logs: &Path, out: &Path) -> Vec<Event> {
    let o = ndrisk(&["extract", &s(logs), "--out", &s(out)]);
    crate::exit(&o, 0, "extract");
    read_tables(out).unwrap_or_else(|e| panic!("{e}")).events
}

/// Every file under `root` with its bytes, by relative path.
fn tree(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if d != root {
                // The trips' files; the set's marker and warnings.csv sit at the root.
                out.insert(p.strip_prefix(root).unwrap_or(&p).to_path_buf(), std::fs::read(&p).unwrap_or_default());
            }
        }
    }
    out
}

fn read_trip(dir: &Path) -> Trip {
    ndrisk::ingest::csv::read_trip(dir, None).unwrap_or_else(|e| panic!("cannot read trip {}: {e}", dir.display()))
}

/// (dx, dy) of target `id` at time `t`.
fn at(trip: &Trip, id: i64, t: f64) -> (f64, f64) {
    let tg = &trip.targets;
    (0..tg.len())
        .find(|&i| tg.id[i] == id && (tg.t[i] - t).abs() < 1e-6)
        .map_or((f64::NAN, f64::NAN), |i| (tg.dx[i], tg.dy[i]))
}

/// The events of one trip, checked to be one car-following event and one cut-in by `cut_id` crossing at
/// `crossing` (±0.1 s).
fn one_following_one_cut_in(events: &[Event], trip: &str, cut_id: i64, crossing: f64, lead_id: i64) {
    let mine: Vec<&Event> = events.iter().filter(|e| e.trip == trip).collect();
    let kinds: Vec<&str> = mine.iter().map(|e| e.kind.as_str()).collect();
    assert_eq!(kinds, ["car_following", "cut_in"], "{trip}: {mine:#?}");
    let (cf, ci) = (mine[0], mine[1]);
    assert_eq!(cf.lead_id, lead_id, "{trip}");
    // The calm following is cut into one 20 s normal window from the first sample.
    assert!(cf.t_start < 0.2 && (cf.t_end - cf.t_start - 20.0).abs() < 0.2, "{trip}: {cf:?}");
    assert_eq!(ci.lead_id, cut_id, "{trip}");
    let c = ci.crossing_t.unwrap_or(f64::NAN);
    assert!((c - crossing).abs() <= 0.1, "{trip}: crossing {c} s, expected {crossing} s");
}

#[test]
fn commonroad_fixture_imports_deterministically_and_gives_its_cut_in() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let input = repo().join("fixtures/commonroad");
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let (code, err) = import("commonroad", &input, &a, "1");
    // Exit 3: the file reports vehicles entering and leaving and the short motorcycle.
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("SYN_Curve-1_1_T-1.xml: dynamicObstacle: 2 obstacle(s) enter the scenario"), "{err}");
    assert_eq!(import("commonroad", &input, &b, "2").0, 3);
    let (ta, tb) = (tree(&a), tree(&b));
    assert_eq!(ta.len(), 4 * 4, "4 trips × ego, targets, lanes, trip.toml: {:?}", ta.keys().collect::<Vec<_>>());
    assert!(ta == tb, "two imports (--jobs 1, --jobs 2) differ");

    let exp = expected("commonroad");
    let ego = read_trip(&a.join("SYN_Curve-1_1_T-1/1"));
    assert_eq!(ego.meta.id, "SYN_Curve-1_1_T-1/1");
    assert!(ego.meta.notes.contains("CommonRoad scenario (Technical University of Munich"));
    let (dx2, dy2) = at(&ego, 2, 0.0);
    let (dx3, dy3) = at(&ego, 3, 0.0);
    assert!((dx2 - num(&exp, "gap_2_t0")).abs() < 0.01 && dy2.abs() < 0.02, "{dx2} {dy2}");
    assert!((dx3 - num(&exp, "gap_3_t0")).abs() < 0.03 && (dy3 - num(&exp, "dy_3_t0")).abs() < 0.02, "{dx3} {dy3}");

    let events = extract(&a, &tmp.path().join("ev"));
    one_following_one_cut_in(&events, "SYN_Curve-1_1_T-1/1", 3, num(&exp, "cut_in_crossing_t"), 2);
}

#[test]
fn highd_fixture_both_directions_give_following_and_a_cut_in() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let input = repo().join("fixtures/highd");
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let (code, err) = import("highd", &input, &a, "1");
    assert_eq!(code, 0, "{err}");
    assert_eq!(import("highd", &input, &b, "2").0, 0);
    let (ta, tb) = (tree(&a), tree(&b));
    assert_eq!(ta.len(), 6 * 4);
    assert!(ta == tb, "two imports (--jobs 1, --jobs 2) differ");

    let exp = expected("highd");
    let crossing = num(&exp, "cut_in_crossing_t");
    let events = extract(&a, &tmp.path().join("ev"));
    for (ego, lead, cut) in [(1, 2, 3), (11, 12, 13)] {
        let trip = read_trip(&a.join(format!("01/{ego}")));
        assert_eq!(trip.meta.source, "highd");
        assert!(trip.meta.notes.contains("highD dataset (ika, RWTH Aachen University"));
        // First frame (t = 1/25 s): lead 30 m ahead bumper to bumper, the cutter 12 m ahead one lane to the left,
        // whichever way the carriageway runs.
        let (dx, dy) = at(&trip, lead, 0.04);
        assert!((dx - num(&exp, "gap_lead")).abs() < 1e-6 && dy.abs() < 1e-6, "{ego}: {dx} {dy}");
        let (dx, dy) = at(&trip, cut, 0.04);
        assert!(
            (dx - num(&exp, "gap_cut")).abs() < 1e-6 && (dy - num(&exp, "dy_cut")).abs() < 1e-6,
            "{ego}: {dx} {dy}"
        );
        let lanes = trip.lanes.as_ref().unwrap_or_else(|| panic!("no lanes"));
        assert!((lanes.left[0] - 1.875).abs() < 1e-6 && (lanes.right[0] + 1.875).abs() < 1e-6);
        assert!(trip.ego.speed.iter().all(|v| (v - 25.0).abs() < 1e-9));
        one_following_one_cut_in(&events, &format!("01/{ego}"), cut, crossing, lead);
    }
}

#[test]
fn trajectory_importers_refuse_what_they_cannot_read() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let bad = tmp.path().join("bad.xml");
    std::fs::write(&bad, "<html/>").unwrap_or_default();
    let (code, err) = import("commonroad", &bad, &tmp.path().join("o"), "1");
    assert_eq!(code, 1);
    assert!(err.contains("bad.xml") && err.contains("root element is <html>"), "{err}");
    // A folder: the bad file is skipped with a warning, the fixture imported.
    std::fs::copy(repo().join("fixtures/commonroad/SYN_Curve-1_1_T-1.xml"), tmp.path().join("s.xml"))
        .unwrap_or_default();
    let outs = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (code, err) = import("commonroad", tmp.path(), &outs.path().join("o2"), "1");
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("bad.xml") && err.contains("file skipped"), "{err}");
    // highD: a recording without its meta files.
    let hd = tmp.path().join("hd");
    std::fs::create_dir_all(&hd).unwrap_or_default();
    std::fs::copy(repo().join("fixtures/highd/01_tracks.csv"), hd.join("07_tracks.csv")).unwrap_or_default();
    let (code, err) = import("highd", &hd, &tmp.path().join("o3"), "1");
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("recording `07` skipped") && err.contains("07_tracksMeta.csv is missing"), "{err}");
}

/// The real development data (the NGSIM US-101 CommonRoad windows); missing data fails the test.
fn real_windows() -> Vec<PathBuf> {
    let dir = crate::real_data_root().join("commonroad");
    assert!(dir.is_dir(), "real development data not found at {} (set NDRISK_REAL_DATA)", dir.display());
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "xml"))
        .collect();
    v.sort();
    assert_eq!(v.len(), 3, "{v:?}");
    v
}

/// Rows (header dropped, split at commas) of the independent reference tables of `scripts/commonroad_reference.py`
/// for the three windows: `samples.csv` (per ego step) or, with `crossings`, `crossings.csv`. The Rust tests never
/// run Python: `scripts/commonroad_reference.sh` writes the tables into `target/commonroad-reference/` (or
/// `$NDRISK_COMMONROAD_REFERENCE`) and `.ci/run` runs it before the real-data tests; a missing table fails the test.
fn reference(files: &[PathBuf], crossings: bool) -> Vec<Vec<String>> {
    let dir = std::env::var_os("NDRISK_COMMONROAD_REFERENCE")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("target/commonroad-reference"));
    let p = dir.join(if crossings { "crossings.csv" } else { "samples.csv" });
    let text = std::fs::read_to_string(&p)
        .unwrap_or_else(|e| panic!("{}: {e}; run scripts/commonroad_reference.sh first (.ci/run does)", p.display()));
    let rows: Vec<Vec<String>> = text.lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect();
    // The tables must be of these windows.
    for f in files {
        let bench = f.file_stem().and_then(|x| x.to_str()).unwrap_or("");
        assert!(rows.iter().any(|r| r[0].starts_with(&format!("{bench}/"))), "{}: no rows of {bench}", p.display());
    }
    rows
}

/// The times of `Ego lane changes: 0.7 s (lanelet 50 → 48), 4.5 s (…)` in a trip's notes.
fn ego_lane_changes(notes: &str) -> Vec<f64> {
    let Some(rest) = notes.split("Ego lane changes: ").nth(1) else { return Vec::new() };
    rest.split(" s (lanelet ").filter_map(|p| p.rsplit(", ").next().and_then(|x| x.trim().parse().ok())).collect()
}

fn f(x: &str) -> f64 {
    x.parse().unwrap_or(f64::NAN)
}

/// The ego's own lane changes the extractor found in the lines' jumps (summary.json) are the importer's (the
/// trips' notes name every change of lanelet chain).
fn ego_lane_changes_match_the_notes(files: &[PathBuf], logs: &Path, ev: &Path) {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ev.join("summary.json")).unwrap_or_default())
            .unwrap_or_else(|e| panic!("summary.json: {e}"));
    let mut in_notes = 0;
    for bench in files.iter().filter_map(|f| f.file_stem().and_then(|x| x.to_str())) {
        for e in std::fs::read_dir(logs.join(bench)).into_iter().flatten().flatten() {
            let id = format!("{bench}/{}", e.file_name().to_string_lossy());
            in_notes += ego_lane_changes(&read_trip(&logs.join(&id)).meta.notes).len();
        }
    }
    println!("ego lane changes: {} found by extract, {in_notes} in the trips' notes", summary["ego_lane_changes"]);
    assert_eq!(summary["ego_lane_changes"].as_u64(), Some(in_notes as u64), "ego lane changes found vs notes");
}

#[test]
#[ignore = "needs the real development data (../shared/data/real or NDRISK_REAL_DATA); .ci/run runs it"]
fn real_data_commonroad_windows_give_real_cut_ins_matching_the_reference() {
    let files = real_windows();
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (logs, ev) = (tmp.path().join("logs"), tmp.path().join("ev"));
    let (code, err) = import("commonroad", files[0].parent().unwrap_or(Path::new(".")), &logs, "2");
    assert_eq!(code, 3, "{err}");
    let o = ndrisk(&["extract", &s(&logs), "--out", &s(&ev)]);
    crate::exit(&o, 0, "extract");
    let tables = read_tables(&ev).unwrap_or_else(|e| panic!("{e}"));

    // 1. Lane-line crossings of the reference (near edge reaching an ego lane line from outside, 0 < gap ≤ 60 m;
    // `lane_change` = 1 when the centre then enters the lane for ≥ 1 s; `target_lane_change` = 1 when the
    // scenario's own lanelet assignment puts the vehicle outside the ego's lane before and inside after;
    // `ego_keeps_lane` = 1 when the ego's lanelet chain stays one from 3 s before the crossing to 1 s after the
    // entry). Every cut-in is such a crossing of a vehicle changing lanes while the ego keeps its lane (same ego,
    // same vehicle, ±0.1 s) — none is the ego's own lane change — and ≥ 90 % of the reference lane changes into
    // the ego's lane are found.
    let crossings = reference(&files, true);
    assert!(
        crossings.iter().all(|r| r.len() == 7),
        "crossings.csv has 7 columns; rerun scripts/commonroad_reference.sh"
    );
    let is_target_change = |r: &Vec<String>| r[4] == "1" && r[5] == "1" && r[6] == "1";
    println!(
        "window | trips | car-following events | cut-ins | reference: target lane changes into the ego's lane ahead \
         within 60 m, ego keeping its lane (of them found as cut-ins ±0.1 s) | other edge crossings | ego lane changes \
         in the trips' notes"
    );
    let (mut all_changes, mut all_found) = (0usize, 0usize);
    for file in &files {
        let bench = file.file_stem().and_then(|x| x.to_str()).unwrap_or("").to_string();
        let mine = |e: &&Event| e.trip.starts_with(&format!("{bench}/"));
        let trips = std::fs::read_dir(logs.join(&bench)).map(|d| d.count()).unwrap_or(0);
        let cf = tables.events.iter().filter(mine).filter(|e| e.kind == EventKind::CarFollowing).count();
        let cut: Vec<&Event> = tables.events.iter().filter(mine).filter(|e| e.kind == EventKind::CutIn).collect();
        let refs: Vec<&Vec<String>> = crossings.iter().filter(|r| r[0].starts_with(&format!("{bench}/"))).collect();
        let changes: Vec<&&Vec<String>> = refs.iter().filter(|r| is_target_change(r)).collect();
        let matches = |c: &Event, r: &Vec<String>| {
            c.trip == r[0] && c.lead_id.to_string() == r[1] && c.crossing_t.is_some_and(|t| (t - f(&r[3])).abs() <= 0.1)
        };
        let found = changes.iter().filter(|r| cut.iter().any(|c| matches(c, r))).count();
        let mut ego_changes = 0;
        for e in std::fs::read_dir(logs.join(&bench)).into_iter().flatten().flatten() {
            let id = format!("{bench}/{}", e.file_name().to_string_lossy());
            ego_changes += ego_lane_changes(&read_trip(&logs.join(&id)).meta.notes).len();
        }
        println!(
            "{bench} | {trips} | {cf} | {} | {} ({found}) | {} | {ego_changes}",
            cut.len(),
            changes.len(),
            refs.len() - changes.len()
        );
        assert!(trips >= 10 && cf >= 1, "{bench}: {trips} trips, {cf} car-following events");
        // A cut-in flagged at the record's edge (its crossing before the record starts, or its entry too close to
        // the end; docs/events.md §5) has no measured crossing to compare: kept, flagged, and not checked here.
        for c in cut.iter().filter(|c| c.truncated.is_none()) {
            assert!(
                changes.iter().any(|r| matches(c, r)),
                "{} cut-in by {} at {:?} s is no reference lane change of the target with the ego keeping its lane: \
                 reference rows {:?}; ego lane changes {:?}",
                c.trip,
                c.lead_id,
                c.crossing_t,
                refs.iter().filter(|r| r[0] == c.trip && r[1] == c.lead_id.to_string()).collect::<Vec<_>>(),
                ego_lane_changes(&read_trip(&logs.join(&c.trip)).meta.notes)
            );
        }
        all_changes += changes.len();
        all_found += found;
        // Fig. 16 table of the window.
        let owned: Vec<Event> = cut.iter().map(|e| (*e).clone()).collect();
        let st = ndrisk::roc::cut_in::cut_in_stats(&owned);
        println!(
            "  Fig. 16 sections y0..y4 at onset: normal {:?} (no onset {}), dangerous {:?} (no onset {}), ambiguous {:?} (no onset {})",
            st.normal.by_section,
            st.normal.no_section,
            st.dangerous.by_section,
            st.dangerous.no_section,
            st.ambiguous.by_section,
            st.ambiguous.no_section
        );
    }

    // 2. Lead gap and relative speed of the reference against the imported targets, and THW / TTC against the
    // extracted series where the series follows that target.
    let rows = reference(&files, false);
    let mut trips: BTreeMap<String, Trip> = BTreeMap::new();
    let (mut compared, mut with_series, mut worst) = (0usize, 0usize, [0.0f64; 4]);
    for r in &rows {
        let (trip_id, t, lead) = (&r[0], f(&r[1]), r[2].parse::<i64>().unwrap_or(-1));
        let (gap, vrel, thw, ttc) = (f(&r[3]), f(&r[4]), f(&r[5]), f(&r[6]));
        let trip = trips.entry(trip_id.clone()).or_insert_with(|| read_trip(&logs.join(trip_id)));
        let tg = &trip.targets;
        let Some(i) = (0..tg.len()).find(|&i| tg.id[i] == lead && (tg.t[i] - t).abs() < 1e-6) else {
            panic!("{trip_id} t {t}: the reference lead {lead} is not among the imported targets");
        };
        worst[0] = worst[0].max((tg.dx[i] - gap).abs());
        worst[1] = worst[1].max((tg.vx_rel[i] - vrel).abs());
        compared += 1;
        let series = tables.series.iter().filter(|s| &s.trip == trip_id);
        for sr in series {
            for k in 0..sr.t.len() {
                if (sr.t[k] - t).abs() < 1e-6 && (sr.gap[k] - tg.dx[i]).abs() < 1e-9 {
                    worst[2] = worst[2].max((sr.thw[k] - thw).abs());
                    if ttc.is_finite() && ttc < 60.0 {
                        // The TTC change that 0.05 m of gap and 0.05 m/s of relative speed allow.
                        let tol = ttc * (0.05 / gap + 0.05 / vrel.abs());
                        worst[3] = worst[3].max((1.0 / sr.ittc[k] - ttc).abs() / tol);
                    }
                    with_series += 1;
                }
            }
        }
    }
    println!(
        "reference: {compared} ego/lead samples; largest differences: gap {:.4} m, relative speed {:.4} m/s; \
         {with_series} series samples: THW {:.4} s, TTC {:.3} of what 0.05 m / 0.05 m/s allow (TTC < 60 s)",
        worst[0], worst[1], worst[2], worst[3]
    );
    assert!(compared >= 20 && with_series >= 20, "{compared} / {with_series} samples");
    let all_cut_ins = tables.events.iter().filter(|e| e.kind == EventKind::CutIn).count();
    assert!(all_cut_ins >= 2, "{all_cut_ins} cut-ins in the three windows");
    println!("reference target lane changes found as cut-ins: {all_found} of {all_changes}");
    ego_lane_changes_match_the_notes(&files, &logs, &ev);
    assert!(all_changes >= 10 && all_found * 10 >= all_changes * 9, "{all_found} of {all_changes} found (< 90 %)");
    assert!(worst[0] <= 0.05 && worst[1] <= 0.05, "{worst:?}");
    // THW = gap / v: 0.05 m at ≥ 5 m/s is 0.01 s; TTC within what the gap and speed tolerances allow.
    assert!(worst[2] <= 0.01 && worst[3] <= 1.0, "{worst:?}");
    let corners = rows.iter().map(|r| (f(&r[3]) - f(&r[7])).abs()).fold(0.0, f64::max);
    println!("reference gap from the rectangles' corners instead: largest difference {corners:.4} m (polyline kinks)");
}
