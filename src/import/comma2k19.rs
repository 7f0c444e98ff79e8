//! comma2k19 CSV exports (comma.ai, MIT licence) → one [`Trip`] per segment.
//!
//! Files of a segment share a prefix (`rav4_seg40`) and are found by suffix: `<prefix>_ego_can.csv` (CAN,
//! ~83 Hz: `t_rel_s`, `speed_mps`, wheel speeds, `steering_angle_deg_interp`), `<prefix>_radar_tracks.csv`
//! (~10 Hz per slot: `t_rel_s`, `track_address`, `d_rel_m`, `y_left_m`, `v_rel_mps`, `new_track`) and optional
//! `<prefix>_imu_accel.csv` (phone frame; not used, see below).
//!
//! Mapping, trip id `<prefix>`:
//! - ego: `t` = t_rel_s, `speed` = speed_mps, `accel` = [`derive_accel`] of that speed (the CAN speed is the
//!   vehicle's own longitudinal speed; the IMU is in the phone's frame with an unknown mounting pitch, so its
//!   "forward" axis carries a gravity share — 1.07 m/s² in the first sample of seg40 at steady speed — and would
//!   need an alignment the data does not give). No `steer` (the steering ratio is not in the data), no `adas`
//!   (whether openpilot was engaged is not in these files), no brake.
//! - targets: one row per radar row; `t` = t_rel_s (the same clock as the CAN file), `dx` = d_rel_m,
//!   `dy` = y_left_m, `vx_rel` = v_rel_mps, class unknown (the radar does not classify). Track ids: radar slots
//!   (`track_address` 528–541) are reused for new objects; `new_track = 1` marks a slot starting a new object, so
//!   id = `track_address · TRACK_ID_STRIDE + k` where k counts the new tracks the slot has started in this
//!   segment (0 for the track it holds at the start). A slot's id therefore changes exactly when its object does.
//!
//! Rows that cannot be used (empty or non-numeric cells, time not increasing) are dropped and reported.

use super::{AccelFilter, ImportError, Problem, derive_accel, file_problem, number, run_problem, runs};
use crate::ingest::{EgoChannel, TargetChannel, TargetClass, Trip, TripMeta};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The attribution written into the trip's notes.
pub const ATTRIBUTION: &str = "comma2k19 dataset, comma.ai (MIT licence)";

/// Track id = slot · stride + the slot's new-track count (so the slot can be read back from the id).
pub const TRACK_ID_STRIDE: i64 = 100_000;

/// File suffix of the CAN file of a segment.
pub const EGO_SUFFIX: &str = "_ego_can.csv";
/// File suffix of the radar file of a segment.
pub const RADAR_SUFFIX: &str = "_radar_tracks.csv";
/// File suffix of the IMU file (recognised, not used).
pub const IMU_SUFFIX: &str = "_imu_accel.csv";

/// Settings of the comma2k19 importer (`[import.comma2k19]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Comma2k19Settings {
    /// Speed-derivative filter for the ego acceleration.
    pub accel: AccelFilter,
    /// Vehicle name written to trip.toml (the files do not name it; the shared data README says Toyota RAV4).
    pub vehicle: String,
}

impl Default for Comma2k19Settings {
    fn default() -> Self {
        Self { accel: AccelFilter::default(), vehicle: "TOYOTA_RAV4".into() }
    }
}

/// Result of importing one segment.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Comma2k19Import {
    /// The trip.
    pub trip: Trip,
    /// Everything dropped.
    pub warnings: Vec<Problem>,
    /// Number of distinct track ids.
    pub tracks: usize,
}

/// The segment prefix of a file name with one of the known suffixes (`rav4_seg40_ego_can.csv` → `rav4_seg40`).
pub fn segment_prefix(file_name: &str) -> Option<&str> {
    [EGO_SUFFIX, RADAR_SUFFIX, IMU_SUFFIX].iter().find_map(|s| file_name.strip_suffix(s)).filter(|p| !p.is_empty())
}

/// A CSV file read into its header and records.
struct Table {
    names: Vec<String>,
    records: Vec<csv::StringRecord>,
    /// The file ended inside a row, which was dropped ([`super::truncated`]).
    truncated: bool,
}

impl Table {
    fn read(text: &str, file: &str) -> Result<Self, ImportError> {
        let (text, truncated) = super::truncated::complete_rows(text);
        let mut r = csv::ReaderBuilder::new().flexible(true).trim(csv::Trim::All).from_reader(text.as_bytes());
        let names = r
            .headers()
            .map_err(|e| ImportError::Csv { file: file.into(), row: 0, message: e.to_string() })?
            .iter()
            .map(str::to_string)
            .collect();
        let records = r
            .records()
            .enumerate()
            .map(|(k, rec)| rec.map_err(|e| ImportError::Csv { file: file.into(), row: k + 1, message: e.to_string() }))
            .collect::<Result<_, _>>()?;
        Ok(Self { names, records, truncated })
    }
    /// The warning of a truncated file (its cut row named), when it was.
    fn note_truncated(&self, file: &str, warnings: &mut Vec<Problem>) {
        if self.truncated {
            let row = Some(self.records.len() + 1);
            warnings.push(Problem {
                file: file.into(),
                channel: "file".into(),
                row,
                message: super::truncated::message(),
            });
        }
    }
    fn col(&self, name: &str, file: &str) -> Result<usize, ImportError> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| ImportError::MissingColumn { file: file.into(), column: name.into() })
    }
}

/// The ego channel from the CAN file: rows with an increasing time, a speed ≥ 0 and a derivable acceleration;
/// the others are dropped and reported. No usable row is an error.
fn ego_channel(
    ego_text: &str,
    ego_file: &str,
    settings: &Comma2k19Settings,
    warnings: &mut Vec<Problem>,
) -> Result<EgoChannel, ImportError> {
    let can = Table::read(ego_text, ego_file)?;
    can.note_truncated(ego_file, warnings);
    let (ct, cv) = (can.col("t_rel_s", ego_file)?, can.col("speed_mps", ego_file)?);
    let (mut t, mut v) = (Vec::new(), Vec::new());
    let (mut bad_t, mut back_t, mut bad_v) = (Vec::new(), Vec::new(), Vec::new());
    let mut last = f64::NEG_INFINITY;
    for (k, rec) in can.records.iter().enumerate() {
        let row = k + 1;
        let Some(tk) = number(rec.get(ct)) else {
            bad_t.push((row, f64::NAN));
            continue;
        };
        if tk <= last {
            back_t.push((row, tk));
            continue;
        }
        match number(rec.get(cv)).filter(|x| *x >= 0.0) {
            Some(x) => {
                last = tk;
                t.push(tk);
                v.push(x);
            }
            None => bad_v.push((row, tk)),
        }
    }
    for r in runs(&bad_t) {
        warnings.push(run_problem(ego_file, "t_rel_s", &r, "time empty or not a number: ego rows dropped"));
    }
    for r in runs(&back_t) {
        warnings.push(run_problem(ego_file, "t_rel_s", &r, "time not after the previous row's: ego rows dropped"));
    }
    for r in runs(&bad_v) {
        warnings.push(run_problem(
            ego_file,
            "speed_mps",
            &r,
            "speed empty, not a number or negative: ego rows dropped",
        ));
    }
    let acc = derive_accel(&t, &v, &settings.accel);
    let mut ego = EgoChannel::default();
    let mut accel = Vec::new();
    let mut isolated = Vec::new();
    for (n, a) in acc.iter().enumerate() {
        match a {
            Some(a) => {
                ego.t.push(t[n]);
                ego.speed.push(v[n]);
                accel.push(*a);
            }
            None => isolated.push(t[n]),
        }
    }
    if !isolated.is_empty() {
        warnings.push(file_problem(
            ego_file,
            "speed_mps",
            format!(
                "{} ego rows (first at t = {} s) have fewer than {} speed samples within ±{} s: no acceleration \
             derivable, dropped",
                isolated.len(),
                isolated[0],
                settings.accel.min_points,
                settings.accel.half_window_s
            ),
        ));
    }
    if ego.t.is_empty() {
        return Err(ImportError::Format { file: ego_file.into(), message: "no usable ego rows".into() });
    }
    ego.accel = Some(accel);
    Ok(ego)
}

/// The targets from the radar file: one row per usable radar row, track ids from the slots and their new-track
/// counts ([`TRACK_ID_STRIDE`]); unusable rows are dropped and reported.
fn radar_targets(
    radar_text: &str,
    radar_file: &str,
    warnings: &mut Vec<Problem>,
) -> Result<TargetChannel, ImportError> {
    let radar = Table::read(radar_text, radar_file)?;
    radar.note_truncated(radar_file, warnings);
    let cols = ["t_rel_s", "track_address", "d_rel_m", "y_left_m", "v_rel_mps", "new_track"]
        .iter()
        .map(|c| radar.col(c, radar_file))
        .collect::<Result<Vec<_>, _>>()?;
    let (rt, ra, rd, ry, rv, rn) = (cols[0], cols[1], cols[2], cols[3], cols[4], cols[5]);
    let mut targets = TargetChannel::default();
    let mut slot_count: BTreeMap<i64, i64> = BTreeMap::new();
    let (mut bad_rt, mut back_rt, mut bad_slot, mut bad_val) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut last = f64::NEG_INFINITY;
    for (k, rec) in radar.records.iter().enumerate() {
        let row = k + 1;
        let Some(tk) = number(rec.get(rt)) else {
            bad_rt.push((row, f64::NAN));
            continue;
        };
        if tk < last {
            back_rt.push((row, tk));
            continue;
        }
        let slot = rec.get(ra).and_then(|s| s.trim().parse::<i64>().ok()).filter(|s| *s >= 0);
        let new = match rec.get(rn).map(str::trim) {
            Some("0") => Some(false),
            Some("1") => Some(true),
            _ => None,
        };
        let (Some(slot), Some(new)) = (slot, new) else {
            bad_slot.push((row, tk));
            continue;
        };
        // The id changes with the slot's object even when this row's measurements are unusable.
        let count = slot_count.entry(slot).and_modify(|c| *c += i64::from(new)).or_insert(0);
        if *count >= TRACK_ID_STRIDE {
            return Err(ImportError::Format {
                file: radar_file.into(),
                message: format!("slot {slot} started more than {} tracks: ids would collide", TRACK_ID_STRIDE - 1),
            });
        }
        // Overflow-safe: an absurd track_address (near i64::MAX) drops the row instead of wrapping or panicking.
        let Some(id) = slot.checked_mul(TRACK_ID_STRIDE).and_then(|x| x.checked_add(*count)) else {
            bad_slot.push((row, tk));
            continue;
        };
        let (Some(d), Some(y), Some(vr)) = (number(rec.get(rd)), number(rec.get(ry)), number(rec.get(rv))) else {
            bad_val.push((row, tk));
            continue;
        };
        last = tk;
        targets.t.push(tk);
        targets.id.push(id);
        targets.class.push(TargetClass::Unknown);
        targets.dx.push(d);
        targets.dy.push(y);
        targets.vx_rel.push(vr);
    }
    for r in runs(&bad_rt) {
        warnings.push(run_problem(radar_file, "t_rel_s", &r, "time empty or not a number: radar rows dropped"));
    }
    for r in runs(&back_rt) {
        warnings.push(run_problem(radar_file, "t_rel_s", &r, "time before the previous row's: radar rows dropped"));
    }
    for r in runs(&bad_slot) {
        warnings.push(run_problem(
            radar_file,
            "track_address",
            &r,
            &format!(
                "track_address not an integer in [0, {}] or new_track not 0/1: radar rows dropped",
                i64::MAX / TRACK_ID_STRIDE - 1
            ),
        ));
    }
    for r in runs(&bad_val) {
        warnings.push(run_problem(
            radar_file,
            "d_rel_m",
            &r,
            "d_rel_m, y_left_m or v_rel_mps empty or not a number: radar rows dropped",
        ));
    }
    Ok(targets)
}

/// Import one segment from the text of its CAN and radar files (`name` = trip id, usually the prefix).
/// Phases: the ego channel from the CAN file ([`ego_channel`]), the targets from the radar file
/// ([`radar_targets`]), the trip with its notes.
pub fn parse_comma2k19(
    ego_text: &str,
    ego_file: &str,
    radar_text: &str,
    radar_file: &str,
    name: &str,
    settings: &Comma2k19Settings,
) -> Result<Comma2k19Import, ImportError> {
    settings.accel.check()?;
    let mut warnings = Vec::new();
    let ego = ego_channel(ego_text, ego_file, settings, &mut warnings)?;
    let targets = radar_targets(radar_text, radar_file, &mut warnings)?;
    let mut ids = targets.id.clone();
    ids.sort_unstable();
    ids.dedup();
    let notes = format!(
        "{ATTRIBUTION}. Segment {name}: ego = CAN speed ({ego_file}), targets = radar tracks ({radar_file}), \
         track id = track_address · {TRACK_ID_STRIDE} + new tracks started by that slot. Imported by `ndrisk import \
         comma2k19`: accel = local least-squares slope of speed_mps over ±{h} s; no lanes, steer or adas.",
        h = settings.accel.half_window_s,
    );
    let trip = Trip {
        // comma2k19 does not say who drove (docs/import.md "Drivers").
        meta: TripMeta {
            id: name.into(),
            vehicle: settings.vehicle.clone(),
            source: "comma2k19".into(),
            notes,
            driver: None,
        },
        ego,
        targets,
        lanes: None,
    };
    Ok(Comma2k19Import { trip, warnings, tracks: ids.len() })
}

#[cfg(test)]
mod tests {
    use super::*;

    const EGO: &str = "t_boot_s,t_rel_s,speed_mps,wheel_fl_mps\n\
        0,0.00,10.0,0\n0,0.10,10.1,0\n0,0.20,10.2,0\n0,0.30,,0\n0,0.40,10.4,0\n0,0.35,1,0\n0,0.50,10.5,0\n";
    const RADAR: &str = "t_boot_s,t_rel_s,track_address,d_rel_m,y_left_m,v_rel_mps,new_track\n\
        0,0.00,530,40.0,0.1,-1.0,0\n0,0.00,531,80.0,-3.0,2.0,0\n\
        0,0.10,530,39.9,0.1,-1.0,0\n0,0.10,531,20.0,3.0,0.5,1\n\
        0,0.20,530,x,0.1,-1.0,0\n0,0.20,531,20.1,3.0,0.5,0\n\
        0,0.30,530,50.0,0.0,0.0,1\n0,0.30,530,51.0,0.0,0.0,1\n";

    #[test]
    fn new_track_gives_new_ids() {
        let imp = parse_comma2k19(EGO, "e.csv", RADAR, "r.csv", "seg", &Comma2k19Settings::default());
        let imp = imp.unwrap_or_default();
        let tr = &imp.trip.targets;
        let s = TRACK_ID_STRIDE;
        // 530: k = 0 for three rows (one unusable), then two restarts; 531: k = 0, then restart at 0.1 s.
        assert_eq!(tr.id, [530 * s, 531 * s, 530 * s, 531 * s + 1, 531 * s + 1, 530 * s + 1, 530 * s + 2]);
        assert_eq!(imp.tracks, 5);
        assert_eq!(tr.dx[1], 80.0);
        assert_eq!(tr.dy[3], 3.0);
        assert_eq!(tr.vx_rel[0], -1.0);
        assert!(imp.warnings.iter().any(|p| p.file == "r.csv" && p.row == Some(5)), "{:#?}", imp.warnings);
    }

    #[test]
    fn ego_rows_dropped_and_reported() {
        let imp = parse_comma2k19(EGO, "e.csv", RADAR, "r.csv", "seg", &Comma2k19Settings::default());
        let imp = imp.unwrap_or_default();
        let e = &imp.trip.ego;
        assert_eq!(e.t, [0.0, 0.1, 0.2, 0.4, 0.5]);
        // speed = 10 + t exactly: accel 1 m/s² everywhere.
        assert!(e.accel.as_deref().unwrap_or(&[]).iter().all(|a| (a - 1.0).abs() < 1e-9));
        let w: Vec<String> = imp.warnings.iter().map(|p| p.to_string()).collect();
        assert!(w.iter().any(|s| s.starts_with("e.csv: speed_mps row 4:")), "{w:#?}");
        assert!(w.iter().any(|s| s.starts_with("e.csv: t_rel_s row 6:")), "{w:#?}");
        assert_eq!(imp.trip.meta.source, "comma2k19");
        assert!(imp.trip.meta.notes.contains("MIT"));
    }

    #[test]
    fn missing_columns_are_errors() {
        let r = parse_comma2k19("t_rel_s\n1\n", "e.csv", RADAR, "r.csv", "s", &Comma2k19Settings::default());
        assert!(matches!(r, Err(ImportError::MissingColumn { .. })));
        let r = parse_comma2k19(EGO, "e.csv", "t_rel_s,d_rel_m\n", "r.csv", "s", &Comma2k19Settings::default());
        assert!(matches!(r, Err(ImportError::MissingColumn { .. })));
    }

    #[test]
    fn prefixes() {
        assert_eq!(segment_prefix("rav4_seg40_ego_can.csv"), Some("rav4_seg40"));
        assert_eq!(segment_prefix("rav4_seg40_radar_tracks.csv"), Some("rav4_seg40"));
        assert_eq!(segment_prefix("_ego_can.csv"), None);
        assert_eq!(segment_prefix("x.csv"), None);
    }

    #[test]
    fn track_address_near_i64_max_is_a_dropped_row_not_an_overflow() {
        let radar = "t_rel_s,track_address,d_rel_m,y_left_m,v_rel_mps,new_track\n\
                     0.1,9223372036854775807,10,0,0,0\n0.2,9223372036854775000,10,0,0,1\n0.3,530,10,0,0,0\n";
        let imp = parse_comma2k19(EGO, "e.csv", radar, "r.csv", "seg", &Comma2k19Settings::default()).unwrap();
        assert_eq!(imp.trip.targets.id, [530 * TRACK_ID_STRIDE]);
        assert!(imp.warnings.iter().any(|w| w.to_string().contains("r.csv") && w.to_string().contains("rows 1")));
    }
}
