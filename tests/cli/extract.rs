//! `ndrisk extract` end to end on a generated synth dataset, scored against its ground truth (issue 3,
//! and 10 "Must show"): on 200 continuous-drive trips ≥ 95 % of true braking onsets found within ±0.15 s, label
//! agreement ≥ 95 % on them, cut-in crossing within ±0.2 s for ≥ 90 %, no car-following event longer than
//! `pre_onset_s + post_onset_s`, no event from ADAS stretches, no ghost-target event.
//! Plus: byte-identical output for `--jobs 1` and `--jobs 2`, and the bad-input matrix.
//!
//! The dataset is written with the library generator (`ndrisk::synth`) and the canonical CSV writer, with
//! `truth.csv`, `truth_events.csv` (event windows) and `truth_nonevents.csv` (ADAS stretches, ghosts) rendered
//! by `ndrisk::synth::truth`; the figures are computed from those files.

use crate::{ndrisk, s};
use ndrisk::event_set::read_tables;
use ndrisk::events::{Event, EventKind};
use ndrisk::synth::{Profile, SynthSettings, truth};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const TRIPS: usize = 200;
const SEED: u64 = 20_260_213;

/// Write `n` synth trips under `dir/logs` and the truth files under `dir`.
fn generate(dir: &Path, n: usize, seed: u64) -> PathBuf {
    let logs = dir.join("logs");
    let settings = SynthSettings::default();
    let truths: Vec<truth::TripTruth> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (trip, t) = ndrisk::synth::generate_trip_full(&settings, Profile::Default, n, seed, i);
            let d = logs.join(&trip.meta.id);
            ndrisk::ingest::csv::write_trip(&d, &trip).unwrap_or_else(|e| panic!("cannot write {}: {e}", d.display()));
            t
        })
        .collect();
    let rows: Vec<truth::TruthRow> = truths.iter().flat_map(|t| t.rows()).collect();
    let events: Vec<truth::TruthEvent> = truths.iter().flat_map(|t| t.events.clone()).collect();
    let non: Vec<truth::TruthNonEvent> = truths.iter().flat_map(|t| t.nonevents.clone()).collect();
    let w = |name: &str, text: String| {
        std::fs::write(dir.join(name), text).unwrap_or_else(|e| panic!("cannot write {name}: {e}"));
    };
    w("truth.csv", truth::truth_csv(&rows));
    w("truth_events.csv", truth::truth_events_csv(&events));
    w("truth_nonevents.csv", truth::truth_nonevents_csv(&non));
    logs
}

/// A CSV file as rows of (column → text).
fn read_csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let h = r.headers().unwrap_or_else(|e| panic!("{e}")).clone();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap_or_else(|e| panic!("{e}"));
            h.iter().zip(rec.iter()).map(|(k, v)| (k.to_string(), v.to_string())).collect()
        })
        .collect()
}

fn num(row: &BTreeMap<String, String>, col: &str) -> Option<f64> {
    row.get(col).and_then(|v| v.parse().ok())
}

#[derive(Debug)]
struct TruthEv {
    trip: String,
    kind: String,
    label: String,
    t_start: f64,
    t_end: f64,
    onset_t: Option<f64>,
    crossing_t: Option<f64>,
}

fn overlap(a0: f64, a1: f64, b0: f64, b1: f64) -> f64 {
    (a1.min(b1) - a0.max(b0)).max(0.0)
}

/// The extracted event of the same trip and kind overlapping the truth event most.
fn matched<'a>(t: &TruthEv, by_trip: &'a BTreeMap<&str, Vec<&'a Event>>) -> Option<&'a Event> {
    by_trip
        .get(t.trip.as_str())?
        .iter()
        .filter(|e| e.kind.as_str() == t.kind && overlap(e.t_start, e.t_end, t.t_start, t.t_end) > 0.0)
        .max_by(|a, b| {
            overlap(a.t_start, a.t_end, t.t_start, t.t_end).total_cmp(&overlap(b.t_start, b.t_end, t.t_start, t.t_end))
        })
        .copied()
}

/// truth.csv rows joined with the windows of truth_events.csv (same trip, event_id), and the car-following
/// episodes of the truth (every braking event names the episode holding it).
#[allow(clippy::type_complexity)]
fn read_truth(dir: &Path) -> (Vec<TruthEv>, Vec<(String, f64, f64)>) {
    let truth_events = read_csv(&dir.join("truth_events.csv"));
    let windows: BTreeMap<(String, String), (f64, f64)> = truth_events
        .iter()
        .map(|r| {
            (
                (r["trip"].clone(), r["event_id"].clone()),
                (num(r, "t_start").unwrap_or(0.0), num(r, "t_end").unwrap_or(0.0)),
            )
        })
        .collect();
    let episodes: Vec<(String, f64, f64)> = truth_events
        .iter()
        .filter(|r| r["kind"] == "car_following")
        .map(|r| (r["trip"].clone(), num(r, "episode_start").unwrap_or(0.0), num(r, "episode_end").unwrap_or(0.0)))
        .collect();
    let truth: Vec<TruthEv> = read_csv(&dir.join("truth.csv"))
        .iter()
        .map(|r| {
            let (t_start, t_end) = windows[&(r["trip"].clone(), r["event_id"].clone())];
            TruthEv {
                trip: r["trip"].clone(),
                kind: r["kind"].clone(),
                label: r["label"].clone(),
                t_start,
                t_end,
                onset_t: num(r, "onset_t"),
                crossing_t: num(r, "crossing_t"),
            }
        })
        .collect();
    (truth, episodes)
}

#[test]
fn extract_on_synth_meets_accuracy_bounds() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let logs = generate(tmp.path(), TRIPS, SEED);
    let out = tmp.path().join("events");
    let o = ndrisk(&["extract", &s(&logs), "--out", &s(&out), "--jobs", "2"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "extract: {stdout}\n{stderr}");
    println!("{stdout}");
    let tables = read_tables(&out).unwrap_or_else(|e| panic!("{e}"));
    let mut by_trip: BTreeMap<&str, Vec<&Event>> = BTreeMap::new();
    for e in &tables.events {
        by_trip.entry(e.trip.as_str()).or_default().push(e);
    }

    let (truth, episodes) = read_truth(tmp.path());
    assert!(truth.len() >= 10 * TRIPS, "expected ≥ 10 truth events per trip, got {}", truth.len());

    // 1. Braking onsets within ±0.15 s: an extracted event of the same trip and kind has its onset there.
    let by_onset = |t: &TruthEv| -> Option<&Event> {
        let on = t.onset_t?;
        by_trip
            .get(t.trip.as_str())?
            .iter()
            .filter(|e| e.kind.as_str() == t.kind && e.onset_t.is_some_and(|x| (x - on).abs() <= 0.15))
            .min_by(|a, b| {
                let d = |e: &Event| e.onset_t.map_or(f64::INFINITY, |x| (x - on).abs());
                d(a).total_cmp(&d(b))
            })
            .copied()
    };
    let with_onset: Vec<&TruthEv> = truth.iter().filter(|t| t.onset_t.is_some()).collect();
    let onset_matched: Vec<(&TruthEv, &Event)> =
        with_onset.iter().filter_map(|t| by_onset(t).map(|e| (*t, e))).collect();
    let found = onset_matched.len();
    let onset_rate = found as f64 / with_onset.len().max(1) as f64;

    // 2. Label agreement on the matched braking events (every braking is its own event, labelled by its own
    // peak), and car-following events never longer than pre_onset_s + post_onset_s (braking events) or
    // normal_window_s (normal windows). Truth car-following rows without an onset are calm episodes: the
    // extractor cuts normal windows from them (counted, and every normal window lies in a truth episode).
    let settings = ndrisk::events::EventSettings::default();
    let agree = onset_matched.iter().filter(|(t, e)| e.label.as_str() == t.label).count();
    let label_rate = agree as f64 / onset_matched.len().max(1) as f64;
    let cf: Vec<&TruthEv> = truth.iter().filter(|t| t.kind == "car_following").collect();
    let braking_truth = cf.iter().filter(|t| t.onset_t.is_some()).count();
    let cf_events: Vec<&Event> = tables.events.iter().filter(|e| e.kind == EventKind::CarFollowing).collect();
    let longest_cf = cf_events.iter().map(|e| e.t_end - e.t_start).fold(0.0_f64, f64::max);
    let max_len = (settings.pre_onset_s + settings.post_onset_s).max(settings.normal_window_s);
    let normal_windows: Vec<&&Event> = cf_events.iter().filter(|e| e.onset_t.is_none()).collect();
    let windows_in_truth = normal_windows
        .iter()
        .filter(|e| episodes.iter().any(|(trip, a, b)| *trip == e.trip && overlap(e.t_start, e.t_end, *a, *b) > 0.0))
        .count();
    // … and holds no true braking that is not light (a dangerous or ambiguous onset inside a normal window).
    let unclean_windows = normal_windows
        .iter()
        .filter(|e| {
            truth.iter().any(|t| {
                t.trip == e.trip
                    && t.label != "normal"
                    && t.onset_t.is_some_and(|x| x >= e.t_start - 0.15 && x <= e.t_end + 0.15)
            })
        })
        .count();
    let cf_found =
        onset_matched.iter().filter(|(t, _)| t.kind == "car_following").count() as f64 / braking_truth.max(1) as f64;
    // 3. Cut-in crossing within ±0.2 s (unmatched cut-ins count as misses).
    let ci: Vec<&TruthEv> = truth.iter().filter(|t| t.kind == "cut_in").collect();
    let cross_ok = ci
        .iter()
        .filter(|t| {
            let Some(c) = t.crossing_t else { return false };
            matched(t, &by_trip).and_then(|e| e.crossing_t).is_some_and(|x| (x - c).abs() <= 0.2)
        })
        .count();
    let cross_rate = cross_ok as f64 / ci.len().max(1) as f64;

    // 4. No event contains a sample with the logged `adas` flag on (what the extractor sees). The overlap with
    // truth_nonevents.csv's ADAS windows is reported too: at the time of writing the synth logs `adas` = 1 only
    // for the first ≈ 2 s of a window that truth says lasts 30–40 s (a disagreement to settle in synth).
    let mut adas_logged = 0;
    for (trip, evs) in &by_trip {
        let tr = ndrisk::ingest::csv::read_trip(&logs.join(trip), None).unwrap_or_else(|err| panic!("{err}"));
        let on: Vec<f64> =
            tr.ego.t.iter().zip(tr.ego.adas.unwrap_or_default()).filter(|(_, a)| *a).map(|(t, _)| *t).collect();
        adas_logged += evs.iter().filter(|e| on.iter().any(|t| *t >= e.t_start && *t <= e.t_end)).count();
    }
    // 5. None following a ghost.
    let non = read_csv(&tmp.path().join("truth_nonevents.csv"));
    let mut adas_events = 0;
    let mut ghost_events = 0;
    for r in &non {
        let (a, b) = (num(r, "t_start").unwrap_or(0.0), num(r, "t_end").unwrap_or(0.0));
        let evs = by_trip.get(r["trip"].as_str()).map(Vec::as_slice).unwrap_or(&[]);
        match r["what"].as_str() {
            "adas" => adas_events += evs.iter().filter(|e| overlap(e.t_start, e.t_end, a, b) > 0.0).count(),
            "ghost" => {
                let id: i64 = r["id"].parse().unwrap_or(i64::MIN);
                ghost_events += evs.iter().filter(|e| e.lead_id == id).count();
            }
            _ => {}
        }
    }
    println!(
        "synth accuracy over {TRIPS} trips (seed {SEED}): onsets within ±0.15 s {found}/{} = {:.3} \
         (car-following braking events {cf_found:.3} of {braking_truth}); label agreement {agree}/{found} = {:.3}; \
         cut-in crossing within ±0.2 s {cross_ok}/{} = {:.3}; longest car-following event {longest_cf:.2} s; \
         normal windows {} ({windows_in_truth} inside truth episodes, {unclean_windows} holding a harder true braking); events with logged adas {adas_logged}; \
         events overlapping truth ADAS windows {adas_events}; ghost events {ghost_events}",
        with_onset.len(),
        onset_rate,
        label_rate,
        ci.len(),
        cross_rate,
        normal_windows.len(),
    );
    assert!(onset_rate >= 0.95, "onsets within ±0.15 s: {onset_rate:.3}");
    assert!(label_rate >= 0.95, "car-following label agreement: {label_rate:.3}");
    assert!(cf_found >= 0.95, "car-following braking events found: {cf_found:.3}");
    assert!(longest_cf <= max_len + 1e-9, "a car-following event lasts {longest_cf} s > {max_len} s");
    assert_eq!(windows_in_truth, normal_windows.len(), "normal windows outside every truth episode");
    assert_eq!(unclean_windows, 0, "normal windows holding a true dangerous or ambiguous onset");
    assert!(normal_windows.len() >= TRIPS, "expected ≥ 1 normal window per trip, got {}", normal_windows.len());
    assert_eq!(adas_events, 0, "events overlapping truth ADAS stretches");
    assert!(cross_rate >= 0.9, "cut-in crossing within ±0.2 s: {cross_rate:.3}");
    assert_eq!(adas_logged, 0, "events containing ADAS-active samples");
    assert_eq!(ghost_events, 0, "events following a ghost target");
    assert!(non.iter().any(|r| r["what"] == "adas"), "the dataset has ADAS stretches");
}

#[test]
fn output_is_byte_identical_for_any_jobs() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let logs = generate(tmp.path(), 6, 7);
    let (a, b) = (tmp.path().join("j1"), tmp.path().join("j2"));
    for (dir, jobs) in [(&a, "1"), (&b, "2")] {
        let o = ndrisk(&["extract", &s(&logs), "--out", &s(dir), "--jobs", jobs]);
        crate::exit(&o, 0, "extract");
    }
    for f in ["events.parquet", "events.csv", "onsets.csv", "series.parquet", "summary.json"] {
        let (x, y) = (std::fs::read(a.join(f)), std::fs::read(b.join(f)));
        assert!(x.is_ok(), "{f} missing");
        assert_eq!(x.ok(), y.ok(), "{f} differs between --jobs 1 and 2");
    }
}

#[test]
fn bad_input_is_reported_and_nothing_else_is_lost() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let logs = generate(tmp.path(), 5, 11);
    let trip = |i: usize| logs.join(ndrisk::synth::trip_id(i));
    let header_only = |p: &Path| {
        let text = std::fs::read_to_string(p).unwrap_or_default();
        let first = text.lines().next().unwrap_or("").to_string();
        std::fs::write(p, format!("{first}\n")).unwrap_or_else(|e| panic!("{e}"));
    };
    // trip 0: no targets (header only); trip 1: no lanes file; trip 2: empty lanes channel;
    // trip 3: time going backwards mid-file in ego.csv; trip 4 untouched.
    header_only(&trip(0).join("targets.csv"));
    let _ = std::fs::remove_file(trip(1).join("lanes.csv"));
    header_only(&trip(2).join("lanes.csv"));
    let ego = trip(3).join("ego.csv");
    let text = std::fs::read_to_string(&ego).unwrap_or_default();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mid = lines.len() / 2;
    lines.swap(mid, mid + 1);
    std::fs::write(&ego, lines.join("\n") + "\n").unwrap_or_else(|e| panic!("{e}"));

    let out = tmp.path().join("events");
    let o = ndrisk(&["extract", &s(&logs), "--out", &s(&out)]);
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(3), "{stdout}\n{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap_or_default())
            .unwrap_or_else(|e| panic!("summary.json: {e}"));
    println!("{stdout}\n{stderr}");
    // Trip 3 is skipped with a reason naming the file and the row; the other four are read.
    let skipped = summary["skipped"].as_array().cloned().unwrap_or_default();
    assert_eq!(skipped.len(), 1, "{summary:#}");
    let reason = skipped[0]["reason"].as_str().unwrap_or("");
    assert!(reason.contains("trip_0003") && reason.contains("ego") && reason.contains("row"), "{reason}");
    assert_eq!(summary["trips_read"], 4);
    let tables = read_tables(&out).unwrap_or_else(|e| panic!("{e}"));
    let count = |t: &str| tables.events.iter().filter(|e| e.trip == t).count();
    assert_eq!(count("trip_0000"), 0);
    assert!(count("trip_0001") >= 5, "trip without lanes still has its events (default lane)");
    assert!(count("trip_0002") >= 5, "trip with an empty lanes channel still has its events");
    assert!(count("trip_0004") >= 5);
    let warnings = summary["warnings"].to_string();
    assert!(warnings.contains("targets"), "{warnings}");
    // --strict stops at the first problem.
    let o = ndrisk(&["extract", &s(&logs), "--out", &s(&tmp.path().join("strict")), "--strict"]);
    assert_eq!(o.status.code(), Some(1));
}

/// synth with ego lane changes (a car of the new lane then ahead in the lane: what a detector reading the
/// frame's jump takes for a cut-in), cut-ins, and cut-ins in front of an existing lead, with and without lane
/// lines: cut-in precision and recall ≥ 95 % against truth (crossing within ±0.3 s), no cut-in during an ego
/// lane change, no braking both a cut-in's onset and a car-following event's, and every cut-in's onset the
/// first true braking from `cut_in_pre_s` (3 s) before its crossing on.
#[test]
fn extract_on_synth_with_ego_lane_changes_and_cut_ins_in_front_of_a_lead() {
    for lane_lines in [true, false] {
        let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let cfg = tmp.path().join("cfg.toml");
        let mix = "dangerous_following = 0\nnormal_following = 0\nmoderate_following = 0\nadas = 0\n\
                   long_following = 0\ndangerous_cut_in = 1\nnormal_cut_in = 2\ncut_in_with_lead = 3\nego_lane_change = 4\n";
        let text = format!("[synth.default_mix]\n{mix}\n[synth.sensor]\nlane_lines = {lane_lines}\n");
        std::fs::write(&cfg, text).unwrap_or_else(|e| panic!("{e}"));
        let logs = tmp.path().join("logs");
        let o = ndrisk(&[
            "--config",
            &s(&cfg),
            "synth",
            "--out",
            &s(&logs),
            "--trips",
            "12",
            "--seed",
            "11",
            "--format",
            "csv",
        ]);
        crate::exit(&o, 0, "synth");
        let ev = tmp.path().join("ev");
        let o = ndrisk(&["extract", &s(&logs.join("csv")), "--out", &s(&ev)]);
        crate::exit(&o, 0, "extract");
        let tables = read_tables(&ev).unwrap_or_else(|e| panic!("{e}"));
        let truth = read_csv(&logs.join("truth.csv"));
        let true_cuts: Vec<(String, f64)> = truth
            .iter()
            .filter(|r| r["kind"] == "cut_in")
            .filter_map(|r| Some((r["trip"].clone(), num(r, "crossing_t")?)))
            .collect();
        let cuts: Vec<&Event> = tables.events.iter().filter(|e| e.kind == EventKind::CutIn).collect();
        let near = |trip: &str, x: f64, y: Option<f64>| y.is_some_and(|y| (x - y).abs() <= 0.3) && !trip.is_empty();
        let tp =
            cuts.iter().filter(|c| true_cuts.iter().any(|(tr, x)| *tr == c.trip && near(tr, *x, c.crossing_t))).count();
        let found =
            true_cuts.iter().filter(|(tr, x)| cuts.iter().any(|c| c.trip == *tr && near(tr, *x, c.crossing_t))).count();
        let non = read_csv(&logs.join("truth_nonevents.csv"));
        let lane_changes: Vec<(String, f64, f64)> = non
            .iter()
            .filter(|r| r["what"] == "ego_lane_change")
            .map(|r| (r["trip"].clone(), num(r, "t_start").unwrap_or(0.0), num(r, "t_end").unwrap_or(0.0)))
            .collect();
        let during_change = cuts
            .iter()
            .filter(|c| {
                let x = c.crossing_t.unwrap_or(f64::NAN);
                lane_changes.iter().any(|(tr, a, b)| *tr == c.trip && x >= a - 1.0 && x <= b + 1.0)
            })
            .count();
        // Brakings: no car-following event has a cut-in's onset, and every cut-in's onset is the first true
        // braking at or after crossing − 3 s (truth_onsets.csv: every rising edge of the pedal).
        let onsets = read_csv(&logs.join("truth_onsets.csv"));
        let both = cuts
            .iter()
            .filter(|c| {
                tables.events.iter().any(|e| {
                    e.kind == EventKind::CarFollowing
                        && e.trip == c.trip
                        && e.onset_t.is_some()
                        && e.onset_t.zip(c.onset_t).is_some_and(|(a, b)| (a - b).abs() < 1e-9)
                })
            })
            .count();
        let (mut with_onset, mut first_ok) = (0, 0);
        for c in cuts.iter().filter(|c| c.onset_t.is_some()) {
            let from = c.crossing_t.unwrap_or(f64::NAN) - 3.0;
            let first = onsets
                .iter()
                .filter(|r| r["trip"] == c.trip)
                .filter_map(|r| num(r, "t"))
                .filter(|&t| t >= from - 0.15)
                .fold(f64::INFINITY, f64::min);
            with_onset += 1;
            first_ok += usize::from(c.onset_t.is_some_and(|o| (o - first).abs() <= 0.15));
        }
        let with_lead_cf =
            tables.events.iter().filter(|e| e.kind == EventKind::CarFollowing && e.onset_t.is_some()).count();
        println!(
            "lane lines {lane_lines}: {} true cut-ins, {} extracted, {tp} of them true (precision {:.3}), {found} found \
             (recall {:.3}); {} ego lane changes, {during_change} cut-ins during one; {both} brakings both a cut-in \
             onset and a car-following event ({with_lead_cf} car-following braking events); cut-in onset = first \
             braking {first_ok}/{with_onset}",
            true_cuts.len(),
            cuts.len(),
            tp as f64 / cuts.len().max(1) as f64,
            found as f64 / true_cuts.len().max(1) as f64,
            lane_changes.len(),
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(ev.join("summary.json")).unwrap_or_default())
                .unwrap_or_else(|e| panic!("summary.json: {e}"));
        let counted = summary["ego_lane_changes"].as_u64().unwrap_or(0) as usize;
        println!("  ego lane changes counted in the extract summary: {counted} of {}", lane_changes.len());
        assert_eq!(counted, lane_changes.len(), "ego lane changes in summary.json");
        assert!(lane_changes.len() >= 40 && true_cuts.len() >= 60, "{} / {}", lane_changes.len(), true_cuts.len());
        assert!(tp * 100 >= cuts.len() * 95, "precision {tp} of {}", cuts.len());
        assert!(found * 100 >= true_cuts.len() * 95, "recall {found} of {}", true_cuts.len());
        assert_eq!(during_change, 0, "cut-ins during an ego lane change");
        assert_eq!(both, 0, "brakings that are both a cut-in onset and a car-following event");
        assert!(with_onset >= 30 && first_ok == with_onset, "cut-in onset = first braking: {first_ok}/{with_onset}");
    }
}
