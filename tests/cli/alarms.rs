//! `ndrisk alarms` on a constructed drive whose car-following time and alarm moments are known by construction
//! (not computed by the code under test), and on the bundled fixture.

use crate::{exit, ndrisk, repo, s};
use std::fmt::Write as _;
use std::path::Path;

/// A 300 s drive at 10 Hz, ego at a constant 30 m/s (no braking: no dangerous event), one car 20 m ahead in the
/// ego's lane throughout. Its relative speed is +8 m/s (opening: 1/TTC < 0, TM = (20 + 38²/14 − 30²/14)/30 =
/// 1.96 s > every PR1 threshold of the paper, so RL0) except in the windows `alarm`, where it is −10 m/s
/// (TM = (20 + 20²/14 − 30²/14)/30 = −0.52 s < PR3 = 0: RL3 whatever the 1/TTC thresholds, eq. 7). ADAS is on in
/// `adas` (not following time for the driver). Returns the trip folder.
fn drive(dir: &Path, alarm: &[(f64, f64)], adas: (f64, f64)) -> std::path::PathBuf {
    let trip = dir.join("logs/drive");
    std::fs::create_dir_all(&trip).unwrap();
    let (mut ego, mut tg) = (String::from("t,speed,adas\n"), String::from("t,id,class,dx,dy,vx_rel\n"));
    for i in 0..3000 {
        let t = f64::from(i) * 0.1;
        let on = u8::from(t >= adas.0 - 1e-9 && t < adas.1 - 1e-9);
        writeln!(ego, "{t:.1},30.0,{on}").unwrap();
        let closing = alarm.iter().any(|&(a, b)| t >= a - 1e-9 && t < b - 1e-9);
        writeln!(tg, "{t:.1},7,car,20.0,0.0,{}", if closing { -10.0 } else { 8.0 }).unwrap();
    }
    std::fs::write(trip.join("ego.csv"), ego).unwrap();
    std::fs::write(trip.join("targets.csv"), tg).unwrap();
    trip
}

#[test]
fn alarms_finds_exactly_the_constructed_alarms_and_the_following_time() {
    let d = tempfile::tempdir().unwrap();
    // Two alarm windows in following time, one inside the ADAS stretch 200–220 s (not counted).
    let alarm = [(100.0, 103.0), (150.0, 152.5), (210.0, 212.0)];
    let logs = drive(d.path(), &alarm, (200.0, 220.0)).parent().unwrap().to_path_buf();
    let out = d.path().join("al");
    let o = ndrisk(&["alarms", &s(&logs), "--out", &s(&out)]);
    exit(&o, 0, "alarms");
    let csv = std::fs::read_to_string(out.join("alarms.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    // Level k: the two windows outside ADAS, from their first to their last sample (0.1 s before the end).
    let mut want = Vec::new();
    for k in 1..=3 {
        for (a, b) in &alarm[..2] {
            want.push((k.to_string(), *a, b - 0.1));
        }
    }
    let got: Vec<(String, f64, f64)> =
        rows.iter().map(|r| (r[4].to_string(), r[6].parse().unwrap(), r[7].parse().unwrap())).collect();
    assert_eq!(got.len(), want.len(), "{csv}");
    for (g, w) in got.iter().zip(&want) {
        assert_eq!(g.0, w.0, "{csv}");
        assert!((g.1 - w.1).abs() < 1e-6 && (g.2 - w.2).abs() < 1e-6, "{g:?} vs {w:?}\n{csv}");
    }
    assert!(rows.iter().all(|r| r[5] == "3" && r[0] == "paper"), "{csv}");
    // Following time: two lead segments around the ADAS stretch (0–199.9 s and 220–299.9 s), each sample 0.1 s.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("alarms_summary.json")).unwrap()).unwrap();
    let c = &summary["calibrations"][0];
    let hours = c["exposure_h"].as_f64().unwrap();
    let expected_s = 2000.0 * 0.1 + 800.0 * 0.1;
    assert!((hours * 3600.0 - expected_s).abs() < 0.25, "exposure {} s, expected {expected_s} s", hours * 3600.0);
    assert!((c["distance_km"].as_f64().unwrap() - expected_s * 30.0 / 1000.0).abs() < 0.01);
    assert_eq!(c["levels"][0]["alarms"], 2);
    assert!((c["levels"][0]["per_hour"].as_f64().unwrap() - 2.0 / hours).abs() < 1e-9);
    // One trip: no interval, and the summary says why.
    assert!(c["levels"][0]["per_hour_ci"].is_null());
    assert!(summary["interval_note"].as_str().unwrap().contains("1 trip"), "{summary}");
    // The ≥ 30 m/s band holds all of it.
    assert_eq!(c["bands"][3]["alarms"][0], 2);
    assert!(out.join("alarms_rates.svg").is_file() && out.join("alarms_rates.png").is_file());
}

#[test]
fn two_calibrations_are_counted_side_by_side_on_the_fixture() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("al");
    let paper = s(&repo().join("fixtures/calibration/paper.toml"));
    let fitted = s(&repo().join("fixtures/expected/calibration.toml"));
    let logs = s(&repo().join("fixtures/synth/csv"));
    let o = ndrisk(&["alarms", &logs, "--calibration", &paper, "--calibration", &fitted, "--out", &s(&out)]);
    exit(&o, 0, "alarms");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains(&format!("  {paper}: ")) && stdout.contains(&format!("  {fitted}: ")), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("alarms_summary.json")).unwrap()).unwrap();
    assert_eq!(summary["calibrations"].as_array().unwrap().len(), 2);
    // Same logs, same following time under both.
    assert_eq!(summary["calibrations"][0]["exposure_h"], summary["calibrations"][1]["exposure_h"]);
    assert!(summary["calibrations"][0]["exposure_h"].as_f64().unwrap() > 0.0);
}
