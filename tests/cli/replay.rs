//! `ndrisk replay` end to end (issue 6, "Must show"):
//! - on a `synth` dataset, `distracted` drivers on dangerous events: the system avoids most collisions the driver
//!   alone has; on normal events (`as-recorded`, what the driver really did) it rarely goes beyond RL1 — both rates
//!   read from `replay_summary.json` and checked against fixed bounds (justified in docs/replay.md from the
//!   measured rates, printed here with `--nocapture`);
//! - on the real OpenACC sample (imported), the `as-recorded` system-off replay of the hardest recorded braking
//!   event reproduces the recorded gap within `FAITHFUL_GAP_M` (the figure is printed);
//! - output is byte-identical with `--jobs 1` and `--jobs 2`;
//! - events that cannot be replayed are skipped with a warning naming trip and event (exit code 3; on the synth set
//!   none is, exit 0).

use crate::{exit, ndrisk_reproducible as ndrisk, repo, s};
use ndrisk::event_set::write_tables;
use ndrisk::events::{Event, EventKind, EventSeries, EventTables, Label};
use std::path::{Path, PathBuf};

/// Synth population: trips and seed.
const TRIPS: &str = "30";
const SEED: &str = "606";
/// Bound on the share of driver-alone collisions the system must avoid (distracted, dangerous events).
const MIN_AVOIDED_RATE: f64 = 0.8;
/// Bound on the share of normal events on which the system goes beyond RL1 (as-recorded driver).
const MAX_BEYOND_RL1_RATE: f64 = 0.1;
/// Faithfulness of the as-recorded, system-off replay on real data: max |gap_sim − gap_rec|, m. The lead is
/// anchored on the recorded gap, so what is left is the driver model's tracking of the recorded speed through the
/// plant (measured 0.003 m over the 301 s hardest-braking episode of the sample); 0.05 m is a tenth of the range
/// resolution of a typical automotive radar and would catch a plant/driver/time-base error of a few cm/s.
const FAITHFUL_GAP_M: f64 = 0.05;

fn paper_cal() -> String {
    s(&repo().join("fixtures/calibration/paper.toml"))
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("replay_summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn variant<'a>(sum: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    sum["variants"].as_array().unwrap().iter().find(|v| v["variant"] == name).unwrap()
}

/// synth → extract, once per test binary run.
fn synth_events(root: &Path) -> PathBuf {
    let logs = root.join("logs");
    exit(&ndrisk(&["synth", "--out", &s(&logs), "--trips", TRIPS, "--seed", SEED, "--format", "csv"]), 0, "synth");
    let ev = root.join("events");
    exit(&ndrisk(&["extract", &s(&logs), "--out", &s(&ev)]), 0, "extract");
    ev
}

#[test]
fn synth_system_avoids_distracted_collisions_and_rarely_escalates_on_normal_events() {
    let dir = tempfile::tempdir().unwrap();
    let ev = synth_events(dir.path());
    let out1 = dir.path().join("replay1");
    let out2 = dir.path().join("replay2");
    let cal = paper_cal();
    let r1 = ndrisk(&["--jobs", "1", "replay", &s(&ev), "--calibration", &cal, "--out", &s(&out1)]);
    // Every event of the synth set replays: the lead-reconstruction tolerance grows with range and synth's lead
    // dropouts stay below the bridged 0.3 s, so nothing is skipped (exit 0); skipping is tested in
    // `unreplayable_events_are_skipped_with_trip_and_event`.
    exit(&r1, 0, "replay --jobs 1");
    let r2 = ndrisk(&["--jobs", "2", "replay", &s(&ev), "--calibration", &cal, "--out", &s(&out2), "--no-plots"]);
    exit(&r2, 0, "replay --jobs 2");

    // Determinism across --jobs.
    for f in ["replay.csv", "replay_summary.json"] {
        let a = std::fs::read(out1.join(f)).unwrap();
        let b = std::fs::read(out2.join(f)).unwrap();
        assert!(a == b, "{f} differs between --jobs 1 and --jobs 2");
    }
    for f in ["replay_event_1.svg", "replay_event_1.png", "replay_impact_reduction.svg", "replay_impact_reduction.png"]
    {
        assert!(out1.join(f).exists(), "missing figure {f}");
    }

    let sum = summary(&out1);
    let dis = &variant(&sum, "distracted")["dangerous"];
    let rec_normal = &variant(&sum, "as-recorded")["normal"];
    eprintln!(
        "replay synth (seed {SEED}, {TRIPS} trips): {} events replayed, {} skipped",
        sum["events_replayed"], sum["events_skipped"]
    );
    for v in ["as-recorded", "late", "distracted"] {
        let x = variant(&sum, v);
        eprintln!("  {v} dangerous: {}", x["dangerous"]);
        eprintln!("  {v} normal:    {}", x["normal"]);
    }
    let off = dis["collisions_off"].as_u64().unwrap();
    assert!(off >= 5, "too few distracted collisions ({off}) to measure a benefit");
    let avoided = dis["avoided_rate"].as_f64().unwrap();
    assert!(avoided >= MIN_AVOIDED_RATE, "distracted: system avoided only {avoided:.3} of {off} collisions");
    let n_normal = rec_normal["events"].as_u64().unwrap();
    assert!(n_normal >= 10, "too few normal events ({n_normal})");
    let beyond = rec_normal["beyond_rl1_rate"].as_f64().unwrap();
    assert!(beyond <= MAX_BEYOND_RL1_RATE, "normal events: system beyond RL1 on {beyond:.3} of {n_normal}");
    // Nor does it brake there on its own authority (u_A braking while κ₂ > 0): same bound, measured 1 of 216.
    let braked = rec_normal["system_braked_rate"].as_f64().unwrap();
    assert!(braked <= MAX_BEYOND_RL1_RATE, "normal events: system intervened on {braked:.3} of {n_normal}");
    // The system never turns a clear normal event into a collision.
    assert_eq!(rec_normal["new_collisions"].as_u64(), Some(0));
}

/// The hardest braking event of the imported OpenACC sample: as-recorded, system off, replays the recorded gap.
#[test]
#[ignore = "needs the real development data (../shared/data/real or NDRISK_REAL_DATA); .ci/run runs it"]
fn real_data_openacc_hardest_braking_event_replays_faithfully() {
    let src = crate::real_data_root().join("openacc");
    assert!(src.is_dir(), "real development data not found at {} (set NDRISK_REAL_DATA)", src.display());
    let dir = tempfile::tempdir().unwrap();
    let logs = dir.path().join("logs");
    // The recorded files have gaps (empty cells): the import drops those rows and says so (exit 3).
    exit(&ndrisk(&["import", "openacc", &s(&src), "--out", &s(&logs)]), 3, "import openacc");
    let ev = dir.path().join("events");
    exit(&ndrisk(&["extract", &s(&logs), "--out", &s(&ev)]), 0, "extract");
    let out = dir.path().join("replay");
    let r = ndrisk(&["replay", &s(&ev), "--calibration", &paper_cal(), "--out", &s(&out), "--variants", "as-recorded"]);
    // A few recorded events are skipped with their reason (the lead's gap and speed disagree, a hole in time):
    // finished with warnings.
    exit(&r, 3, "replay");
    let tables = ndrisk::event_set::read_tables(&ev).unwrap();
    // Hardest recorded braking among the replayed events.
    let csv = std::fs::read_to_string(out.join("replay.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<String>> = csv.lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect();
    let offs: Vec<&Vec<String>> = rows.iter().filter(|r| r[col("system")] == "off").collect();
    assert!(!offs.is_empty(), "no OpenACC event replayed:\n{}", String::from_utf8_lossy(&r.stderr));
    let hardest = offs
        .iter()
        .max_by(|a, b| {
            let pd = |r: &Vec<String>| {
                let e = tables
                    .events
                    .iter()
                    .find(|e| e.trip == r[col("trip")] && e.event_id.to_string() == r[col("event_id")]);
                e.map(|e| e.peak_decel).unwrap_or(0.0)
            };
            pd(a).total_cmp(&pd(b))
        })
        .unwrap();
    let err: f64 = hardest[col("gap_err_max_m")].parse().unwrap();
    let recon: f64 = hardest[col("lead_recon_err_m")].parse().unwrap();
    let ev_row = tables
        .events
        .iter()
        .find(|e| e.trip == hardest[col("trip")] && e.event_id.to_string() == hardest[col("event_id")])
        .unwrap();
    eprintln!(
        "openacc: {} events replayed of {}; hardest braking: trip {} event {} (peak decel {:.2} m/s², {:.1} s): \
         max |gap_sim − gap_rec| = {err:.4} m (gap vs lead speed disagree by at most {recon:.3} m within 5 s)",
        offs.len(),
        tables.events.len(),
        ev_row.trip,
        ev_row.event_id,
        ev_row.peak_decel,
        ev_row.t_end - ev_row.t_start
    );
    assert!(err <= FAITHFUL_GAP_M, "as-recorded replay off the recorded gap by {err} m");
    // It is the hardest braking of the whole sample, not only of what happened to be replayable.
    let hardest_overall = tables.events.iter().map(|e| e.peak_decel).fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(ev_row.peak_decel, hardest_overall, "the hardest-braking event was skipped");
}

fn series_event(trip: &str, id: u32, dur: f64, lose_lead: bool) -> (Event, EventSeries) {
    let dt = 0.1;
    let n = (dur / dt).round() as usize + 1;
    let mut s = EventSeries { trip: trip.into(), event_id: id, ..Default::default() };
    for i in 0..n {
        let t = i as f64 * dt;
        s.t.push(t);
        s.v_host.push(15.0);
        s.a_host.push(0.0);
        let lost = lose_lead && (20..40).contains(&i);
        s.v_target.push(if lost { f64::NAN } else { 15.0 });
        s.gap.push(if lost { f64::NAN } else { 30.0 });
        s.ittc.push(0.0);
        s.tm.push(1.0);
        s.thw.push(2.0);
        s.dy.push(0.0);
    }
    let e = Event {
        trip: trip.into(),
        event_id: id,
        kind: EventKind::CarFollowing,
        label: Label::Normal,
        t_start: 0.0,
        t_end: (n - 1) as f64 * dt,
        lead_id: 1,
        onset_t: None,
        peak_decel: 0.0,
        min_ttc: f64::INFINITY,
        min_tm: 1.0,
        min_thw: 2.0,
        crossing_t: None,
        section_at_onset: None,
        entry_t: None,
        truncated: None,
        alarm_start_t: 0.0,
        exposure_s: 15.0,
        driver: None,
    };
    (e, s)
}

#[test]
fn unreplayable_events_are_skipped_with_trip_and_event() {
    let dir = tempfile::tempdir().unwrap();
    let mut t = EventTables::default();
    for (id, dur, lose) in [(1, 8.0, false), (2, 1.0, false), (3, 8.0, true)] {
        let (e, s) = series_event("trip_a", id, dur, lose);
        t.events.push(e);
        t.series.push(s);
    }
    let ev = dir.path().join("events");
    write_tables(&ev, &t).unwrap();
    let out = dir.path().join("out");
    // 2 of 3 skipped is more than the default `[outcome] max_skipped_share` (0.5): allowed here.
    let cfg = dir.path().join("share.toml");
    std::fs::write(&cfg, "[outcome]\nmax_skipped_share = 0.7\n").unwrap();
    let r = ndrisk(&[
        "--config",
        &s(&cfg),
        "replay",
        &s(&ev),
        "--calibration",
        &paper_cal(),
        "--out",
        &s(&out),
        "--no-plots",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(3), "{err}");
    assert!(err.contains("trip trip_a event 2 skipped: too short"), "{err}");
    assert!(err.contains("trip trip_a event 3 skipped: lead lost mid-event at t = 2.00 s"), "{err}");
    let sum = summary(&out);
    assert_eq!(sum["events_replayed"], 1);
    assert_eq!(sum["events_skipped"], 2);
    // --strict stops at the first.
    let r = ndrisk(&["--strict", "replay", &s(&ev), "--calibration", &paper_cal(), "--out", &s(&out), "--no-plots"]);
    assert_eq!(r.status.code(), Some(1));
}

/// README "Exit codes" row 1 (issue 33): a replay that replays 0 of N events, or skips more than `[outcome]
/// max_skipped_share`, fails (exit 1) and publishes nothing: the previous replay stays byte for byte.
#[test]
fn replay_of_0_of_n_events_exits_1_and_keeps_the_old_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good");
    let mut t = EventTables::default();
    let (e, sr) = series_event("trip_a", 1, 8.0, false);
    t.events.push(e);
    t.series.push(sr);
    write_tables(&good, &t).unwrap();
    let out = dir.path().join("out");
    exit(&ndrisk(&["replay", &s(&good), "--calibration", &paper_cal(), "--out", &s(&out), "--no-plots"]), 0, "good");
    let before = crate::snap(&out);
    // Every event too short or with the lead lost: 0 of 2 replayed.
    let bad = dir.path().join("bad");
    let mut t = EventTables::default();
    for (id, dur, lose) in [(1, 1.0, false), (2, 8.0, true)] {
        let (e, sr) = series_event("trip_b", id, dur, lose);
        t.events.push(e);
        t.series.push(sr);
    }
    write_tables(&bad, &t).unwrap();
    let r = ndrisk(&["replay", &s(&bad), "--calibration", &paper_cal(), "--out", &s(&out), "--no-plots"]);
    exit(&r, 1, "replay of 0 of 2 events");
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("replayed 0 of 2 event(s)"), "{err}");
    let after = crate::snap(&out);
    assert_eq!(after, before, "the previous replay is byte-identical");
}

/// The controller a vehicle team embeds is the one replay validated: `controller.toml` (written by replay) and
/// the calibration, loaded with `takeover`'s own API and driven with the observations of one fixture event's
/// system-on replay, give every command of replay's run, step by step, bit for bit (docs/replay.md "The validated
/// controller").
#[test]
fn controller_file_reproduces_the_replayed_trajectory() {
    use ndrisk::replay::sim::{Command, Controller, Observation};
    use ndrisk::replay::{Variant, stage::SummaryFile};

    /// Only the takeover crate's API: what an embedded controller does with the vehicle's signals.
    struct Embedded {
        ctl: takeover::LongitudinalController,
    }
    impl Controller for Embedded {
        fn step(&mut self, obs: &Observation<'_>) -> Result<Command, String> {
            let input = takeover::LongitudinalInput {
                lead: takeover::Lead::from_gap(obs.gap),
                v_host: obs.v_host,
                v_target: obs.v_target,
                driver_speed: obs.driver.v_at(obs.k),
                driver_accel: obs.driver.a_ff(obs.k),
                driver_intent: obs.intent,
            };
            let o = self.ctl.step(&input).map_err(|e| e.to_string())?;
            Ok(Command { u_d: o.u_d, u_a: o.u_a, u: o.u, kappa1: o.kappa1, kappa2: o.kappa2, rl: o.rl })
        }
        fn reset(&mut self) {
            self.ctl.reset();
        }
        fn use_thresholds(&mut self, cal: &takeover::Calibration) {
            self.ctl.set_thresholds(cal);
        }
    }

    let dir = tempfile::tempdir().unwrap();
    let ev = dir.path().join("events");
    exit(&ndrisk(&["extract", &s(&repo().join("fixtures/synth/csv")), "--out", &s(&ev)]), 0, "extract");
    let out = dir.path().join("replay");
    let cal_path = paper_cal();
    let r = ndrisk(&[
        "replay",
        &s(&ev),
        "--calibration",
        &cal_path,
        "--out",
        &s(&out),
        "--variants",
        "distracted",
        "--no-plots",
    ]);
    exit(&r, 0, "replay");

    // The file loads with the crate's API and holds the settings replay recorded as used (replay's −9 … +4 limits).
    let loaded = takeover::LongitudinalSettings::load(&out.join("controller.toml")).unwrap();
    let used: SummaryFile =
        serde_json::from_str(&std::fs::read_to_string(out.join("replay_summary.json")).unwrap()).unwrap();
    assert_eq!(loaded, used.settings.controller);
    assert_eq!((loaded.limits.min_accel, loaded.limits.max_accel), (-9.0, 4.0));
    let cal = takeover::Calibration::load(Path::new(&cal_path)).unwrap();

    // The first dangerous car-following event replayed with the system on.
    let tables = ndrisk::event_set::read_tables(&ev).unwrap();
    let csv = std::fs::read_to_string(out.join("replay.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let row: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .find(|r| {
            r[col("system")] == "on"
                && tables.events.iter().any(|e| {
                    e.trip == r[col("trip")]
                        && e.event_id.to_string() == r[col("event_id")]
                        && e.label == Label::Dangerous
                        && e.kind == EventKind::CarFollowing
                })
        })
        .expect("a dangerous car-following event replayed with the system on");
    let (trip, event_id) = (row[col("trip")], row[col("event_id")].parse::<u32>().unwrap());

    let standard = ndrisk::replay::system::factory(&cal, &used.settings).unwrap();
    let (_, _, on) =
        ndrisk::replay::trace_event(&tables, trip, event_id, Variant::Distracted, &cal, &used.settings, &standard)
            .unwrap()
            .unwrap();
    let embedded = || {
        Box::new(Embedded { ctl: takeover::LongitudinalController::new(&cal, loaded).unwrap() }) as Box<dyn Controller>
    };
    let (_, _, again) =
        ndrisk::replay::trace_event(&tables, trip, event_id, Variant::Distracted, &cal, &used.settings, &embedded)
            .unwrap()
            .unwrap();
    assert!(on.len() > 100, "trip {trip} event {event_id}: only {} steps replayed", on.len());
    assert!(on.iter().any(|x| x.kappa2 > 0.0), "trip {trip} event {event_id}: the system never took privilege");
    assert_eq!(on.len(), again.len());
    for (k, (a, b)) in on.iter().zip(&again).enumerate() {
        assert_eq!(a, b, "trip {trip} event {event_id}: step {k} differs");
    }
    // The trace is the run replay.csv reports: its smallest gap, to the CSV's 4 decimals.
    let min_gap = on.iter().map(|x| x.gap).fold(f64::INFINITY, f64::min);
    let reported: f64 = row[col("min_gap")].parse().unwrap();
    assert!((min_gap - reported).abs() <= 5e-5, "min gap {min_gap} vs replay.csv {reported}");
}
