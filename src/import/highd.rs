//! highD-layout recordings (`XX_tracks.csv`, `XX_tracksMeta.csv`, `XX_recordingMeta.csv`) → one [`Trip`] per
//! vehicle, seen from it.
//!
//! Source: the highD dataset, Krajewski, Bock, Kloeker and Eckstein, "The highD Dataset: A Drone Dataset of
//! Naturalistic Vehicle Trajectories on German Highways for Validation of Highly Automated Driving Systems",
//! IEEE ITSC 2018 (ika, RWTH Aachen University; licence-restricted, obtained on request from the authors).
//!
//! Layout (the published format description): `tracks` has one row per vehicle and frame with `frame`, `id`, `x`,
//! `y` (the upper-left corner of the axis-aligned bounding box in image-aligned metres: x to the right, **y
//! down**), `width` (box extent along x = the vehicle's length), `height` (along y = its width), `xVelocity`,
//! `xAcceleration` and the neighbour ids `precedingId`, `followingId`, `leftPrecedingId`, `leftAlongsideId`,
//! `leftFollowingId`, `rightPrecedingId`, `rightAlongsideId`, `rightFollowingId` (0 = none; left and right as
//! the driver sees them); `tracksMeta` one row per vehicle with `id`, `class` (`Car`, `Truck`),
//! `drivingDirection` (1 = upper carriageway, driving towards −x; 2 = lower, towards +x); `recordingMeta` one row
//! with `frameRate` and the lane markings' y, `upperLaneMarkings` and `lowerLaneMarkings` (`;`-separated).
//!
//! Mapping, ego = every vehicle of class car/truck/bus/motorcycle whose track spans ≥ `min_duration_s`, trip
//! id `<XX>/<id>`, with σ = +1 for direction 2 and −1 for direction 1, box centre (x_c, y_c):
//! station s = σ·x_c, lateral d = −σ·y_c (left of the driver positive), heading 0 relative to the lane;
//! ego `t` = frame / frameRate, `speed` = σ·xVelocity, `accel` = σ·xAcceleration; lanes = the two markings of the
//! ego's carriageway around y_c; targets = the eight neighbours of each frame (within the settings' ranges) by
//! [`relative`]. No yaw rate, brake or steer. Nothing is invented: an unreadable row is dropped and reported, a
//! neighbour id without a row at that frame is reported, an ego row outside the markings is dropped.

use super::egocentric::{Pose, TrajectorySettings, relative};
use super::{ImportError, Problem, file_problem, number, run_problem, runs};
use crate::ingest::{EgoChannel, LaneChannel, TargetChannel, TargetClass, Trip, TripMeta};
use rayon::prelude::*;
use std::collections::{BTreeMap, HashMap};

/// The attribution written into every trip's notes.
pub const ATTRIBUTION: &str = "highD dataset (ika, RWTH Aachen University; Krajewski, Bock, Kloeker, Eckstein, \
\"The highD Dataset: A Drone Dataset of Naturalistic Vehicle Trajectories on German Highways for Validation of \
Highly Automated Driving Systems\", IEEE ITSC 2018)";

/// File name suffixes of a recording (`01_tracks.csv` …).
pub const TRACKS_SUFFIX: &str = "_tracks.csv";
/// Track meta suffix.
pub const TRACKS_META_SUFFIX: &str = "_tracksMeta.csv";
/// Recording meta suffix.
pub const RECORDING_META_SUFFIX: &str = "_recordingMeta.csv";

/// The neighbour columns of `tracks`.
pub const NEIGHBOURS: [&str; 8] = [
    "precedingId",
    "followingId",
    "leftPrecedingId",
    "leftAlongsideId",
    "leftFollowingId",
    "rightPrecedingId",
    "rightAlongsideId",
    "rightFollowingId",
];

/// One recording's three files (text and name).
#[derive(Debug, Clone, Copy)]
pub struct HighdFiles<'a> {
    /// The `XX` prefix (used in trip ids).
    pub prefix: &'a str,
    /// `XX_tracks.csv`: (name, text).
    pub tracks: (&'a str, &'a str),
    /// `XX_tracksMeta.csv`.
    pub tracks_meta: (&'a str, &'a str),
    /// `XX_recordingMeta.csv`.
    pub recording_meta: (&'a str, &'a str),
}

/// Result of importing one recording.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HighdImport {
    /// One trip per ego, in id order.
    pub trips: Vec<Trip>,
    /// Everything reported.
    pub warnings: Vec<Problem>,
}

/// One usable row of `tracks`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Row {
    frame: i64,
    xc: f64,
    yc: f64,
    length: f64,
    width: f64,
    vx: f64,
    ax: f64,
    neighbours: [i64; 8],
}

/// A vehicle: meta and rows sorted by frame.
#[derive(Debug, Clone, PartialEq)]
struct Track {
    id: i64,
    class: String,
    direction: u8,
    rows: Vec<Row>,
}

/// A CSV table: header names and records; a file that ends inside a row loses that row with a warning in
/// `warnings` ([`super::truncated`]).
fn table(
    name: &str,
    text: &str,
    warnings: &mut Vec<Problem>,
) -> Result<(Vec<String>, Vec<csv::StringRecord>), ImportError> {
    let (text, truncated) = super::truncated::complete_rows(text);
    let mut r = csv::ReaderBuilder::new().flexible(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    let names = r
        .headers()
        .map_err(|e| ImportError::Csv { file: name.into(), row: 0, message: e.to_string() })?
        .iter()
        .map(|h| h.trim_start_matches('\u{feff}').to_string())
        .collect();
    let recs = r
        .records()
        .enumerate()
        .map(|(k, x)| x.map_err(|e| ImportError::Csv { file: name.into(), row: k + 1, message: e.to_string() }))
        .collect::<Result<Vec<_>, _>>()?;
    if truncated {
        let row = Some(recs.len() + 1);
        warnings.push(Problem { file: name.into(), channel: "file".into(), row, message: super::truncated::message() });
    }
    Ok((names, recs))
}

fn columns<const N: usize>(file: &str, names: &[String], want: [&str; N]) -> Result<[usize; N], ImportError> {
    let mut out = [0usize; N];
    for (o, w) in out.iter_mut().zip(want) {
        *o = names
            .iter()
            .position(|n| n == w)
            .ok_or_else(|| ImportError::MissingColumn { file: file.into(), column: w.into() })?;
    }
    Ok(out)
}

/// Frame rate and the sorted marking y of each carriageway (`[upper, lower]`).
fn recording_meta(file: &str, text: &str) -> Result<(f64, [Vec<f64>; 2], String), ImportError> {
    // One data row: cut off, the file has none, and the columns below say so.
    let (names, recs) = table(file, text, &mut Vec::new())?;
    let [fr, up, low] = columns(file, &names, ["frameRate", "upperLaneMarkings", "lowerLaneMarkings"])?;
    let rec = recs.first().ok_or_else(|| ImportError::Format { file: file.into(), message: "no data row".into() })?;
    let bad = |what: &str| ImportError::Format { file: file.into(), message: format!("data row 1: {what}") };
    let rate = number(rec.get(fr))
        .filter(|&r| r > 0.0 && r <= 1e4)
        .ok_or_else(|| bad("frameRate is not a number in (0, 10000]"))?;
    let marks = |j: usize, col: &str| -> Result<Vec<f64>, ImportError> {
        let mut v: Vec<f64> = Vec::new();
        for part in rec.get(j).unwrap_or("").split(';').map(str::trim).filter(|p| !p.is_empty()) {
            v.push(number(Some(part)).ok_or_else(|| bad(&format!("{col}: {part:?} is not a number")))?);
        }
        v.sort_by(f64::total_cmp);
        Ok(v)
    };
    let info: Vec<String> = ["id", "locationId", "speedLimit", "month", "weekDay", "startTime"]
        .iter()
        .filter_map(|c| names.iter().position(|n| n == c).and_then(|j| rec.get(j)).map(|v| format!("{c} {v}")))
        .collect();
    Ok((rate, [marks(up, "upperLaneMarkings")?, marks(low, "lowerLaneMarkings")?], info.join(", ")))
}

/// Vehicles from `tracksMeta` (id → (class, direction)); bad rows are reported and skipped.
fn tracks_meta(
    file: &str,
    text: &str,
    warnings: &mut Vec<Problem>,
) -> Result<BTreeMap<i64, (String, u8)>, ImportError> {
    let (names, recs) = table(file, text, warnings)?;
    let [id, class, dir] = columns(file, &names, ["id", "class", "drivingDirection"])?;
    let mut out = BTreeMap::new();
    for (k, r) in recs.iter().enumerate() {
        let vid = r.get(id).and_then(|s| s.parse::<i64>().ok());
        let d = number(r.get(dir)).filter(|d| *d == 1.0 || *d == 2.0);
        match (vid, d) {
            (Some(v), Some(d)) => {
                if out.insert(v, (r.get(class).unwrap_or("").to_ascii_lowercase(), d as u8)).is_some() {
                    warnings.push(file_problem(
                        file,
                        "id",
                        format!("data row {}: id {v} listed twice: the later row is used", k + 1),
                    ));
                }
            }
            _ => warnings.push(file_problem(
                file,
                "id",
                format!("data row {}: id or drivingDirection (1 or 2) unreadable: vehicle not used", k + 1),
            )),
        }
    }
    Ok(out)
}

/// Rows of `tracks` grouped by vehicle.
fn tracks(
    file: &str,
    text: &str,
    meta: &BTreeMap<i64, (String, u8)>,
    warnings: &mut Vec<Problem>,
) -> Result<Vec<Track>, ImportError> {
    let (names, recs) = table(file, text, warnings)?;
    let cols = columns(file, &names, ["frame", "id", "x", "y", "width", "height", "xVelocity", "xAcceleration"])?;
    let nb = columns(file, &names, NEIGHBOURS)?;
    let mut by_id: BTreeMap<i64, Vec<Row>> = BTreeMap::new();
    let (mut bad, mut unknown) = (Vec::new(), BTreeMap::<i64, usize>::new());
    for (k, r) in recs.iter().enumerate() {
        let n = |j: usize| number(r.get(cols[j]));
        let int = |j: usize| {
            r.get(j)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|x| x.fract() == 0.0 && x.abs() < 1e15)
                .map(|x| x as i64)
        };
        let (Some(frame), Some(id)) = (int(cols[0]), int(cols[1])) else {
            bad.push((k + 1, f64::NAN));
            continue;
        };
        let mut neighbours = [0i64; 8];
        let mut ok = true;
        for (o, &j) in neighbours.iter_mut().zip(&nb) {
            match int(j) {
                Some(v) => *o = v,
                None => ok = false,
            }
        }
        let vals = [n(2), n(3), n(4), n(5), n(6), n(7)];
        let (true, [Some(x), Some(y), Some(w), Some(h), Some(vx), Some(ax)]) = (ok, vals) else {
            bad.push((k + 1, f64::NAN));
            continue;
        };
        if !(w > 0.0 && h > 0.0) {
            bad.push((k + 1, f64::NAN));
            continue;
        }
        if !meta.contains_key(&id) {
            *unknown.entry(id).or_default() += 1;
            continue;
        }
        let row = Row { frame, xc: x + w / 2.0, yc: y + h / 2.0, length: w, width: h, vx, ax, neighbours };
        by_id.entry(id).or_default().push(row);
    }
    for r in runs(&bad) {
        warnings.push(run_problem(
            file,
            "data",
            &r,
            "frame, id, a box, a speed, an acceleration or a neighbour id unreadable (or a box size ≤ 0): rows dropped",
        ));
    }
    for (id, n) in unknown {
        warnings.push(file_problem(
            file,
            "id",
            format!("vehicle {id} is not in the tracks meta file: its {n} row(s) are not used"),
        ));
    }
    let mut out = Vec::new();
    for (id, mut rows) in by_id {
        rows.sort_by_key(|r| r.frame);
        let before = rows.len();
        rows.dedup_by_key(|r| r.frame);
        if rows.len() < before {
            warnings.push(file_problem(
                file,
                "frame",
                format!("vehicle {id}: {} repeated frame(s): the first row kept", before - rows.len()),
            ));
        }
        let (class, direction) = meta.get(&id).cloned().unwrap_or_default();
        out.push(Track { id, class, direction, rows });
    }
    Ok(out)
}

/// Canonical class of a highD class name (lowercased).
fn class_of(c: &str) -> TargetClass {
    match c {
        "car" | "van" => TargetClass::Car,
        "truck" | "bus" | "trailer" => TargetClass::Truck,
        "motorcycle" => TargetClass::Motorcycle,
        _ => TargetClass::Unknown,
    }
}

/// What the egos of a recording share.
#[derive(Debug)]
struct Recording<'a> {
    files: HighdFiles<'a>,
    rate: f64,
    markings: [Vec<f64>; 2],
    info: String,
    tracks: Vec<Track>,
    index: HashMap<i64, usize>,
    settings: &'a TrajectorySettings,
}

impl Recording<'_> {
    fn sigma(direction: u8) -> f64 {
        if direction == 1 { -1.0 } else { 1.0 }
    }

    fn pose(row: &Row, sigma: f64) -> Pose {
        Pose {
            s: sigma * row.xc,
            d: -sigma * row.yc,
            psi: 0.0,
            length: row.length,
            width: row.width,
            speed: sigma * row.vx,
        }
    }

    /// The row of vehicle `id` at `frame`.
    fn row_at(&self, id: i64, frame: i64) -> Option<(&Track, &Row)> {
        let tr = &self.tracks[*self.index.get(&id)?];
        let i = tr.rows.binary_search_by_key(&frame, |r| r.frame).ok()?;
        Some((tr, &tr.rows[i]))
    }

    /// Lane lines (left, right) of the carriageway's markings around `yc`, relative to `d_e`.
    fn lane(&self, direction: u8, yc: f64, d_e: f64) -> Option<(f64, f64)> {
        let m = &self.markings[usize::from(direction == 2)];
        let i = m.windows(2).position(|w| w[0] <= yc && yc < w[1])?;
        let sigma = Self::sigma(direction);
        let (a, b) = (-sigma * m[i], -sigma * m[i + 1]);
        Some((a.max(b) - d_e, a.min(b) - d_e))
    }

    fn trip(&self, tr: &Track) -> (Option<Trip>, Vec<Problem>) {
        let file = self.files.tracks.0;
        let sigma = Self::sigma(tr.direction);
        let set = self.settings;
        let mut warnings = Vec::new();
        let (mut ego, mut lanes, mut targets) =
            (EgoChannel::default(), LaneChannel::default(), TargetChannel::default());
        let mut accel = Vec::new();
        let (mut outside, mut missing) = (Vec::new(), 0usize);
        for (k, row) in tr.rows.iter().enumerate() {
            let t = row.frame as f64 / self.rate;
            let e = Self::pose(row, sigma);
            let Some((left, right)) = self.lane(tr.direction, row.yc, e.d).filter(|_| e.speed >= 0.0) else {
                outside.push((k + 1, t));
                continue;
            };
            ego.t.push(t);
            ego.speed.push(e.speed);
            accel.push(sigma * row.ax);
            lanes.t.push(t);
            lanes.left.push(left);
            lanes.right.push(right);
            let mut ids: Vec<i64> = row.neighbours.iter().copied().filter(|&i| i > 0 && i != tr.id).collect();
            ids.sort_unstable();
            ids.dedup();
            for id in ids {
                let Some((ot, orow)) = self.row_at(id, row.frame) else {
                    missing += 1;
                    continue;
                };
                let tp = Self::pose(orow, sigma);
                let ds = tp.s - e.s;
                if ds > set.max_ahead_m || ds < -set.max_behind_m || (tp.d - e.d).abs() > set.max_lateral_m {
                    continue;
                }
                let r = relative(&e, &tp);
                targets.t.push(t);
                targets.id.push(id);
                targets.class.push(class_of(&ot.class));
                targets.dx.push(r.dx);
                targets.dy.push(r.dy);
                targets.vx_rel.push(r.vx_rel);
                targets.width.get_or_insert_with(Vec::new).push(r.width);
                targets.length.get_or_insert_with(Vec::new).push(r.length);
            }
        }
        let channel = format!("vehicle {}", tr.id);
        for r in runs(&outside) {
            warnings.push(run_problem(file, &channel, &r, "ego outside its carriageway's lane markings or driving backwards: ego rows dropped (row = the vehicle's n-th frame)"));
        }
        if missing > 0 {
            warnings.push(file_problem(
                file,
                &channel,
                format!("{missing} neighbour id(s) without a row at that frame: not seen"),
            ));
        }
        if ego.t.is_empty() {
            warnings.push(file_problem(file, &channel, "no usable ego row: not imported".into()));
            return (None, warnings);
        }
        ego.accel = Some(accel);
        let notes = format!(
            "{ATTRIBUTION}. Recording {prefix} ({info}), files {tf}, {mf}, {rf}. Ego = vehicle {id} ({class}, driving \
             direction {dir}); targets = its neighbours ({nb}) within {ahead} m ahead, {behind} m behind, {lat} m to \
             the side, ids = highD ids. Imported by `ndrisk import highd`: t = frame / {rate} Hz, speed and accel = \
             xVelocity and xAcceleration along the driving direction, gaps from the bounding boxes.",
            prefix = self.files.prefix,
            info = self.info,
            tf = self.files.tracks.0.rsplit(['/', '\\']).next().unwrap_or(""),
            mf = self.files.tracks_meta.0.rsplit(['/', '\\']).next().unwrap_or(""),
            rf = self.files.recording_meta.0.rsplit(['/', '\\']).next().unwrap_or(""),
            id = tr.id,
            class = tr.class,
            dir = tr.direction,
            nb = NEIGHBOURS.join(", "),
            ahead = set.max_ahead_m,
            behind = set.max_behind_m,
            lat = set.max_lateral_m,
            rate = self.rate,
        );
        let trip = Trip {
            meta: TripMeta {
                id: format!("{}/{}", self.files.prefix, tr.id),
                vehicle: format!("{} {}", tr.class, tr.id),
                source: "highd".into(),
                notes,
                // A recorded vehicle is its own driver (docs/import.md "Drivers").
                driver: Some(format!("{}/{}", self.files.prefix, tr.id)),
            },
            ego,
            targets,
            lanes: Some(lanes),
        };
        (Some(trip), warnings)
    }
}

/// Import one recording.
pub fn import_highd(files: HighdFiles<'_>, settings: &TrajectorySettings) -> Result<HighdImport, ImportError> {
    settings.check()?;
    let mut warnings = Vec::new();
    let (rate, markings, info) = recording_meta(files.recording_meta.0, files.recording_meta.1)?;
    let meta = tracks_meta(files.tracks_meta.0, files.tracks_meta.1, &mut warnings)?;
    let tracks = tracks(files.tracks.0, files.tracks.1, &meta, &mut warnings)?;
    let index = tracks.iter().enumerate().map(|(k, t)| (t.id, k)).collect();
    let rec = Recording { files, rate, markings, info, tracks, index, settings };
    let mut short = Vec::new();
    let egos: Vec<&Track> = rec
        .tracks
        .iter()
        .filter(|t| ["car", "truck", "bus", "motorcycle"].contains(&t.class.as_str()))
        .filter(|t| {
            let span = match (t.rows.first(), t.rows.last()) {
                (Some(a), Some(b)) => (b.frame - a.frame) as f64 / rate,
                _ => 0.0,
            };
            let ok = span + 1e-9 >= settings.min_duration_s;
            if !ok {
                short.push(t.id.to_string());
            }
            ok
        })
        .collect();
    if !short.is_empty() {
        warnings.push(file_problem(
            files.tracks.0,
            "id",
            format!(
                "{} vehicle(s) tracked for less than {} s are targets only: {}",
                short.len(),
                settings.min_duration_s,
                short.join(", ")
            ),
        ));
    }
    let results: Vec<(Option<Trip>, Vec<Problem>)> = egos.par_iter().map(|t| rec.trip(t)).collect();
    let mut trips = Vec::new();
    for (trip, w) in results {
        warnings.extend(w);
        trips.extend(trip);
    }
    Ok(HighdImport { trips, warnings })
}

/// The recording prefix of a highD file name (`01_tracks.csv` → `01`), `None` for other names.
pub fn recording_prefix(name: &str) -> Option<&str> {
    [TRACKS_META_SUFFIX, RECORDING_META_SUFFIX, TRACKS_SUFFIX]
        .iter()
        .find_map(|s| name.strip_suffix(s))
        .filter(|p| !p.is_empty() && !p.starts_with('.'))
}

#[cfg(test)]
mod tests {
    use super::*;

    const META: &str = "id,width,height,initialFrame,finalFrame,numFrames,class,drivingDirection\n\
                        1,4,2,1,200,200,Car,1\n2,5,2,1,200,200,Truck,1\n3,4,2,1,10,10,Car,2\n";
    const REC: &str = "id,frameRate,upperLaneMarkings,lowerLaneMarkings\n4,25,10;14;18,22;26\n";

    /// Vehicles 1 and 2 on the upper carriageway (towards −x): 1 in the lane 14..18 m, 2 ahead of it (smaller x)
    /// one lane further down the image (y 10..14 is the lane to 1's right, since driving towards −x the left
    /// is +y); 3 a short car on the lower carriageway; one row with a bad cell.
    fn tracks() -> String {
        let mut s = String::from(
            "frame,id,x,y,width,height,xVelocity,xAcceleration,precedingId,followingId,leftPrecedingId,\
             leftAlongsideId,leftFollowingId,rightPrecedingId,rightAlongsideId,rightFollowingId\n",
        );
        for f in 1..=200 {
            let t = f as f64 / 25.0;
            s.push_str(&format!("{f},1,{},15,4,2,-20,-0.5,0,0,0,0,0,2,0,0\n", 500.0 - 20.0 * t));
            s.push_str(&format!("{f},2,{},11,5,2,-22,0,0,0,0,0,1,0,0,0\n", 470.0 - 22.0 * t));
            if f <= 10 {
                s.push_str(&format!("{f},3,{},23,4,2,30,0,0,0,0,0,0,0,0,0\n", 10.0 + 30.0 * t));
            }
        }
        s.push_str("201,1,x,15,4,2,-20,0,0,0,0,0,0,0,0,0\n");
        s
    }

    fn run(t: &str, m: &str, r: &str) -> Result<HighdImport, ImportError> {
        let f = HighdFiles {
            prefix: "04",
            tracks: ("04_tracks.csv", t),
            tracks_meta: ("04_tracksMeta.csv", m),
            recording_meta: ("04_recordingMeta.csv", r),
        };
        import_highd(f, &TrajectorySettings::default())
    }

    #[test]
    fn driving_towards_minus_x_is_mirrored() {
        let imp = run(&tracks(), META, REC).unwrap_or_default();
        let ids: Vec<&str> = imp.trips.iter().map(|t| t.meta.id.as_str()).collect();
        assert_eq!(ids, ["04/1", "04/2"]);
        let trip = &imp.trips[0];
        // Frame 1 (t = 0.04 s): ego centre x = 499.2 + 2 = 501.2, y = 16; vehicle 2 centre x = 469.12 + 2.5 =
        // 471.62, y = 12. Driving towards −x: 2 is ahead by 501.2 − 471.62 = 29.58 m centre to centre, gap
        // 29.58 − 2 − 2.5 = 25.08 m; 4 m to the right (y smaller = right when driving towards −x): dy = −4.
        assert!((trip.ego.t[0] - 0.04).abs() < 1e-12);
        assert!((trip.targets.dx[0] - 25.08).abs() < 1e-9, "{}", trip.targets.dx[0]);
        assert!((trip.targets.dy[0] + 4.0).abs() < 1e-9);
        // Speeds along the driving direction: ego 20, vx_rel = 22 − 20; accel −(−0.5)·… = σ·xAcceleration = 0.5.
        assert!((trip.ego.speed[0] - 20.0).abs() < 1e-12 && (trip.targets.vx_rel[0] - 2.0).abs() < 1e-12);
        assert!((trip.ego.accel.as_deref().unwrap_or(&[0.0])[0] - 0.5).abs() < 1e-12);
        // Lane 14..18 m with the ego at y 16: left line (+y side) 2 m, right −2 m.
        let l = trip.lanes.as_ref().map(|l| (l.left[0], l.right[0]));
        assert_eq!(l, Some((2.0, -2.0)));
        assert_eq!(trip.targets.class[0], TargetClass::Truck);
        let w: Vec<String> = imp.warnings.iter().map(ToString::to_string).collect();
        assert!(
            w.iter()
                .any(|s| s.starts_with("04_tracks.csv: data row 411: row 411: frame, id") && s.contains("unreadable")),
            "{w:#?}"
        );
        assert!(w.iter().any(|s| s.contains("tracked for less than 5 s are targets only: 3")), "{w:#?}");
    }

    #[test]
    fn missing_columns_and_bad_meta_are_errors_naming_the_file() {
        let e = run(&tracks().replacen("precedingId", "preceding", 1), META, REC).map(|_| ()).unwrap_err();
        assert_eq!(e.to_string(), "04_tracks.csv: missing column `precedingId`");
        let e = run(&tracks(), META, "id,frameRate,upperLaneMarkings,lowerLaneMarkings\n4,0,1;2,3;4\n");
        assert!(e.map(|_| ()).unwrap_err().to_string().starts_with("04_recordingMeta.csv: data row 1: frameRate"));
        let e = run(&tracks(), META, "id,frameRate,upperLaneMarkings,lowerLaneMarkings\n4,25,1;x,3;4\n");
        assert!(e.map(|_| ()).unwrap_err().to_string().contains("upperLaneMarkings: \"x\" is not a number"));
        assert_eq!(recording_prefix("01_tracksMeta.csv"), Some("01"));
        assert_eq!(recording_prefix("_tracks.csv"), None);
    }
}
