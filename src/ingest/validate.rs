//! Checks of a [`Trip`] against the canonical format (docs/data-format.md "What `validate` checks"): column lengths,
//! empty channels,
//! NaN/infinite values, time order, gaps ≤ 0, and units that are obviously wrong (speed in km/h, angles in
//! degrees). Every finding is a [`Problem`] with channel and 1-based row; long runs of one finding are
//! listed up to [`ValidateSettings::max_listed_rows`] rows and then summarised.

use super::channels::Channel;
use super::discover::TripSource;
use super::error::Problem;
use super::mapping::Mapping;
use super::trip::Trip;
use crate::error::Num;
use serde::{Deserialize, Serialize};

/// Thresholds of the plausibility checks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ValidateSettings {
    /// Rows listed per finding before the rest is summarised.
    pub max_listed_rows: usize,
    /// Ego speed above this (m/s, 252 km/h) …
    pub max_speed_mps: f64,
    /// … for at least this long (s) means the speed is not in m/s.
    pub max_speed_sustained_s: f64,
    /// Ego speed below this (m/s) is implausible (small negative values are sensor noise).
    pub min_speed_mps: f64,
    /// Lag (s) of the speed difference compared with `accel`.
    pub accel_check_lag_s: f64,
    /// Samples needed (with |accel| ≥ `accel_check_min_abs`) before the accel/speed consistency is judged.
    pub accel_check_min_samples: usize,
    /// Only samples with |accel| at least this (m/s²) enter the consistency check.
    pub accel_check_min_abs: f64,
    /// d(speed)/dt ÷ accel in [lo, hi] means speed is in km/h while accel is in m/s² (ratio 3.6).
    pub kmh_ratio_range: [f64; 2],
    /// |yaw_rate| above this (rad/s) means degrees/s.
    pub max_abs_yaw_rate: f64,
    /// |steer| above this (rad, front-wheel angle) means degrees or a steering-wheel angle.
    pub max_abs_steer: f64,
    /// A target whose gap `dx` is at most this (m) and more than −(ego length + target length), laterally
    /// overlapping the ego, overlaps the ego (a collision or a sensor fault) and is reported. Targets further
    /// behind (dx ≤ −(lengths)) are ordinary targets: the canonical format allows them (docs/data-format.md).
    pub min_gap_m: f64,
    /// Ego length for the overlap check (m).
    pub ego_length_m: f64,
    /// Ego width for the overlap check (m).
    pub ego_width_m: f64,
    /// Target length when the targets have no `length` column, or it is not a positive number (m).
    pub target_length_m: f64,
    /// Target width when the targets have no `width` column, or it is not a positive number (m).
    pub target_width_m: f64,
    /// |ego acceleration| above this (m/s²) is not a car on a road: the `accel` column, and the speed's change
    /// between two samples, are flagged beyond it. Road tyres on dry asphalt reach a peak friction coefficient of
    /// about 0.8–0.9 (Gillespie, *Fundamentals of Vehicle Dynamics*, SAE 1992, ch. 3), i.e. about 8–9 m/s² of
    /// braking; 15 m/s² (1.5 g) leaves room for sensor noise and still catches a unit or a cut-off number.
    pub max_abs_accel_mps2: f64,
    /// A median ego time step above this (in the file's time unit) is not seconds: no logger samples a car's
    /// speed less than once a second, while 10–100 Hz in milliseconds gives steps of 10–100.
    pub max_time_step_s: f64,
}

impl Default for ValidateSettings {
    fn default() -> Self {
        Self {
            max_listed_rows: 20,
            max_speed_mps: 70.0,
            max_speed_sustained_s: 5.0,
            min_speed_mps: -0.5,
            accel_check_lag_s: 0.5,
            accel_check_min_samples: 20,
            accel_check_min_abs: 0.5,
            kmh_ratio_range: [2.5, 5.0],
            max_abs_yaw_rate: 2.0,
            max_abs_steer: 1.0,
            min_gap_m: 0.0,
            ego_length_m: 4.5,
            ego_width_m: 1.8,
            target_length_m: 4.5,
            target_width_m: 1.8,
            max_abs_accel_mps2: 15.0,
            max_time_step_s: 1.0,
        }
    }
}

/// Physical plausibility of the ego's motion: a time column not in seconds (its step), an `accel` beyond
/// `max_abs_accel_mps2`, and a speed that changes between two samples faster than that (a spike, or a number cut
/// off by a truncated copy). Each flagged sample is listed (file, channel, row).
fn check_plausible(out: &mut Vec<Problem>, f: &str, trip: &Trip, s: &ValidateSettings) {
    let e = &trip.ego;
    let mut steps: Vec<f64> =
        e.t.windows(2).take(1000).map(|w| w[1] - w[0]).filter(|d| d.is_finite() && *d > 0.0).collect();
    steps.sort_by(f64::total_cmp);
    let step = steps.get(steps.len() / 2).copied().unwrap_or(f64::NAN);
    if step > s.max_time_step_s {
        let unit = if step >= 1e6 {
            "nanoseconds"
        } else if step >= 1e3 {
            "microseconds"
        } else {
            "milliseconds"
        };
        out.push(Problem {
            file: f.into(),
            channel: "ego".into(),
            row: None,
            message: format!(
                "the median time step is {} (more than {} s): `t` looks like {unit}, not seconds (a mapping with \
                 [ego.units] t = \"{}\" converts it)",
                Num(step),
                Num(s.max_time_step_s),
                match unit {
                    "nanoseconds" => "ns",
                    "microseconds" => "us",
                    _ => "ms",
                }
            ),
        });
        return; // accelerations in per-millisecond units say nothing more
    }
    let max = s.max_abs_accel_mps2;
    if let Some(a) = &e.accel {
        let mut r = Rows::new(out, f, Channel::Ego, format!("|accel| > {} m/s²", Num(max)), s.max_listed_rows);
        for (i, x) in a.iter().enumerate() {
            if x.abs() > max {
                r.add(i, || format!("accel = {} m/s² exceeds {} m/s² (1.5 g): not a car on a road", Num(*x), Num(max)));
            }
        }
    }
    let mut r =
        Rows::new(out, f, Channel::Ego, format!("speed jumps faster than {} m/s²", Num(max)), s.max_listed_rows);
    for i in 1..e.t.len() {
        let dt = e.t[i] - e.t[i - 1];
        let dv = e.speed[i] - e.speed[i - 1];
        if dt > 0.0 && (dv / dt).abs() > max && dv.abs() > 0.5 {
            r.add(i, || {
                format!(
                    "speed jumps from {} to {} m/s in {} s ({} m/s²): a spike, or a number cut off?",
                    Num(e.speed[i - 1]),
                    Num(e.speed[i]),
                    Num((dt * 1e4).round() / 1e4),
                    Num((dv / dt * 10.0).round() / 10.0)
                )
            });
        }
    }
}

/// Reports every target row that overlaps the ego physically: `−(L_ego + L_target) < dx ≤ min_gap_m` and
/// `|dy| < (W_ego + W_target) / 2` (in the ego's lane, on top of it: a collision or a sensor fault). Targets
/// behind the ego are ordinary targets and not reported.
fn check_overlap(out: &mut Vec<Problem>, f: &str, tg: &super::trip::TargetChannel, s: &ValidateSettings) {
    let size = |col: &Option<Vec<f64>>, i: usize, default: f64| {
        col.as_ref().and_then(|c| c.get(i)).copied().filter(|v| v.is_finite() && *v > 0.0).unwrap_or(default)
    };
    let what = format!("target overlapping the ego (-(ego + target length) < dx <= {} m)", Num(s.min_gap_m));
    let mut r = Rows::new(out, f, Channel::Targets, what, s.max_listed_rows);
    for (i, &dx) in tg.dx.iter().enumerate() {
        let (len, width) = (size(&tg.length, i, s.target_length_m), size(&tg.width, i, s.target_width_m));
        let dy = tg.dy.get(i).copied().unwrap_or(0.0);
        let behind = -(s.ego_length_m + len);
        if dx <= s.min_gap_m && dx > behind && dy.abs() < (s.ego_width_m + width) / 2.0 {
            r.add(i, || {
                format!(
                    "target id {} overlaps the ego: gap dx = {:.2} m, dy = {:.2} m (a collision or a sensor fault; \
                     a target behind has dx <= {:.2} m)",
                    tg.id.get(i).unwrap_or(&-1),
                    dx,
                    dy,
                    behind
                )
            });
        }
    }
}

/// Collects rows of one finding, listing the first few.
struct Rows<'a> {
    out: &'a mut Vec<Problem>,
    file: &'a str,
    channel: &'static str,
    what: String,
    listed: usize,
    more: usize,
    max: usize,
}

impl<'a> Rows<'a> {
    fn new(out: &'a mut Vec<Problem>, file: &'a str, ch: Channel, what: impl Into<String>, max: usize) -> Self {
        Self { out, file, channel: ch.name(), what: what.into(), listed: 0, more: 0, max }
    }
    /// Row `i` (0-based index) has the finding, described by `msg`.
    fn add(&mut self, i: usize, msg: impl FnOnce() -> String) {
        if self.listed < self.max {
            self.out.push(Problem {
                file: self.file.to_string(),
                channel: self.channel.to_string(),
                row: Some(i + 1),
                message: msg(),
            });
            self.listed += 1;
        } else {
            self.more += 1;
        }
    }
}

impl Drop for Rows<'_> {
    fn drop(&mut self) {
        if self.more > 0 {
            self.out.push(Problem {
                file: self.file.to_string(),
                channel: self.channel.to_string(),
                row: None,
                message: format!("{} more rows: {}", self.more, self.what),
            });
        }
    }
}

fn problem(out: &mut Vec<Problem>, file: &str, ch: Channel, message: String) {
    out.push(Problem { file: file.to_string(), channel: ch.name().to_string(), row: None, message });
}

/// Checks a trip with the default settings; `origin` becomes the `file` of every problem.
pub fn validate_trip(trip: &Trip, origin: &str) -> Vec<Problem> {
    validate_trip_with(trip, origin, &ValidateSettings::default())
}

/// Checks a trip; `origin` becomes the `file` of every problem.
pub fn validate_trip_with(trip: &Trip, origin: &str, s: &ValidateSettings) -> Vec<Problem> {
    let mut out = Vec::new();
    let f = origin;
    // --- ego
    let e = &trip.ego;
    let mut f64_cols: Vec<(&str, &[f64])> = vec![("speed", &e.speed)];
    for (name, c) in [("accel", &e.accel), ("brake_pressure", &e.brake_pressure), ("yaw_rate", &e.yaw_rate)] {
        if let Some(v) = c {
            f64_cols.push((name, v));
        }
    }
    if let Some(v) = &e.steer {
        f64_cols.push(("steer", v));
    }
    let mut lens: Vec<(&str, usize)> = f64_cols.iter().map(|(n, v)| (*n, v.len())).collect();
    for (name, c) in [("brake", &e.brake), ("adas", &e.adas)] {
        if let Some(v) = c {
            lens.push((name, v.len()));
        }
    }
    let ego_ok = check_lengths(&mut out, f, Channel::Ego, e.t.len(), &lens);
    if e.t.is_empty() {
        problem(&mut out, f, Channel::Ego, "channel is empty (no rows)".into());
    }
    check_time(&mut out, f, Channel::Ego, &e.t, true, s);
    check_finite(&mut out, f, Channel::Ego, &f64_cols, s);
    if ego_ok {
        check_speed(&mut out, f, trip, s);
        check_plausible(&mut out, f, trip, s);
    }
    // --- targets
    let tg = &trip.targets;
    let mut tcols: Vec<(&str, &[f64])> = vec![("dx", &tg.dx), ("dy", &tg.dy), ("vx_rel", &tg.vx_rel)];
    for (name, c) in [("ax_rel", &tg.ax_rel), ("width", &tg.width), ("length", &tg.length)] {
        if let Some(v) = c {
            tcols.push((name, v));
        }
    }
    let mut tlens: Vec<(&str, usize)> = tcols.iter().map(|(n, v)| (*n, v.len())).collect();
    tlens.push(("id", tg.id.len()));
    tlens.push(("class", tg.class.len()));
    let tg_ok = check_lengths(&mut out, f, Channel::Targets, tg.t.len(), &tlens);
    if tg.t.is_empty() {
        problem(&mut out, f, Channel::Targets, "channel is empty (no target rows)".into());
    }
    check_time(&mut out, f, Channel::Targets, &tg.t, false, s);
    check_finite(&mut out, f, Channel::Targets, &tcols, s);
    check_overlap(&mut out, f, tg, s);
    if tg_ok {
        let mut r = Rows::new(&mut out, f, Channel::Targets, "duplicate target id in one frame", s.max_listed_rows);
        let mut start = 0;
        for i in 1..=tg.t.len() {
            if i == tg.t.len() || tg.t[i].to_bits() != tg.t[start].to_bits() {
                let mut ids: Vec<(i64, usize)> = (start..i).map(|k| (tg.id[k], k)).collect();
                ids.sort_unstable();
                for w in ids.windows(2) {
                    if w[0].0 == w[1].0 {
                        r.add(w[1].1, || format!("target id {} appears twice at t = {}", w[1].0, Num(tg.t[w[1].1])));
                    }
                }
                start = i;
            }
        }
    }
    // --- lanes
    if let Some(l) = &trip.lanes {
        let mut lcols: Vec<(&str, &[f64])> = vec![("left", &l.left), ("right", &l.right)];
        if let Some(q) = &l.quality {
            lcols.push(("quality", q));
        }
        let lens: Vec<(&str, usize)> = lcols.iter().map(|(n, v)| (*n, v.len())).collect();
        let ok = check_lengths(&mut out, f, Channel::Lanes, l.t.len(), &lens);
        if l.t.is_empty() {
            problem(&mut out, f, Channel::Lanes, "channel is empty (no rows)".into());
        }
        check_time(&mut out, f, Channel::Lanes, &l.t, true, s);
        check_finite(&mut out, f, Channel::Lanes, &lcols, s);
        if ok {
            let mut r =
                Rows::new(&mut out, f, Channel::Lanes, "left line not left of the right line", s.max_listed_rows);
            for i in 0..l.t.len() {
                if l.left[i] <= l.right[i] {
                    r.add(i, || {
                        format!("left line {} m is not left of right line {} m", Num(l.left[i]), Num(l.right[i]))
                    });
                }
            }
        }
    }
    out
}

fn check_lengths(out: &mut Vec<Problem>, f: &str, ch: Channel, n: usize, cols: &[(&str, usize)]) -> bool {
    let mut ok = true;
    for (name, len) in cols {
        if *len != n {
            problem(out, f, ch, format!("column `{name}` has {len} rows but `t` has {n}"));
            ok = false;
        }
    }
    ok
}

fn check_time(out: &mut Vec<Problem>, f: &str, ch: Channel, t: &[f64], strict: bool, s: &ValidateSettings) {
    // The common case first, in branch-free passes the compiler vectorises: every time finite and in order.
    let finite = t.iter().fold(true, |a, x| a & x.is_finite());
    let pairs = t.iter().zip(t.iter().skip(1));
    let ordered =
        if strict { pairs.fold(true, |a, (p, q)| a & (q > p)) } else { pairs.fold(true, |a, (p, q)| a & (q >= p)) };
    if finite && ordered {
        return;
    }
    let what = if strict { "time not strictly increasing" } else { "time goes backwards" };
    let mut r = Rows::new(out, f, ch, what, s.max_listed_rows);
    for i in 0..t.len() {
        if !t[i].is_finite() {
            r.add(i, || format!("time t = {} is not a finite number", Num(t[i])));
        } else if i > 0 && t[i - 1].is_finite() && (t[i] < t[i - 1] || (strict && t[i] == t[i - 1])) {
            r.add(i, || format!("{what}: t = {} after t = {}", Num(t[i]), Num(t[i - 1])));
        }
    }
}

fn check_finite(out: &mut Vec<Problem>, f: &str, ch: Channel, cols: &[(&str, &[f64])], s: &ValidateSettings) {
    for (name, v) in cols {
        if v.iter().fold(true, |a, x| a & x.is_finite()) {
            continue; // the common case, in one vectorised pass
        }
        let mut r = Rows::new(out, f, ch, format!("`{name}` is NaN or infinite"), s.max_listed_rows);
        for (i, x) in v.iter().enumerate() {
            if !x.is_finite() {
                r.add(i, || format!("`{name}` is {} (missing or not a number)", Num(*x)));
            }
        }
    }
}

fn check_speed(out: &mut Vec<Problem>, f: &str, trip: &Trip, s: &ValidateSettings) {
    let e = &trip.ego;
    {
        let mut r = Rows::new(out, f, Channel::Ego, "negative speed", s.max_listed_rows);
        for (i, &v) in e.speed.iter().enumerate() {
            if v < s.min_speed_mps {
                r.add(i, || format!("speed {} m/s is below {} m/s", Num(v), Num(s.min_speed_mps)));
            }
        }
    }
    // Sustained speed above the limit.
    let mut run_start: Option<usize> = None;
    let mut reported = false;
    for i in 0..=e.t.len() {
        let high = i < e.t.len() && e.speed[i] > s.max_speed_mps;
        match (high, run_start) {
            (true, None) => run_start = Some(i),
            (false, Some(a)) => {
                let dur = e.t[i - 1] - e.t[a];
                if dur >= s.max_speed_sustained_s && !reported {
                    let vmax = e.speed[a..i].iter().copied().fold(f64::MIN, f64::max);
                    out.push(Problem {
                        file: f.into(),
                        channel: "ego".into(),
                        row: Some(a + 1),
                        message: format!(
                            "speed above {} m/s for {dur:.1} s from t = {} (max {vmax}): looks like km/h, not m/s \
                             (a mapping with [ego.units] speed = \"km/h\" converts it)",
                            s.max_speed_mps, e.t[a]
                        ),
                    });
                    reported = true;
                }
                run_start = None;
            }
            _ => {}
        }
    }
    // Speed derivative vs accel: ratio 3.6 means speed in km/h.
    if let Some(a) = &e.accel {
        let (mut num, mut den, mut n) = (0.0, 0.0, 0usize);
        let mut j = 0;
        for i in 0..e.t.len() {
            while j < e.t.len() && e.t[j] - e.t[i] < s.accel_check_lag_s {
                j += 1;
            }
            if j >= e.t.len() {
                break;
            }
            let dt = e.t[j] - e.t[i];
            let am = 0.5 * (a[i] + a[j]);
            let dv = (e.speed[j] - e.speed[i]) / dt;
            if dt > 0.0 && am.abs() >= s.accel_check_min_abs && dv.is_finite() && am.is_finite() {
                num += dv * am;
                den += am * am;
                n += 1;
            }
        }
        if n >= s.accel_check_min_samples && den > 0.0 {
            let k = num / den;
            let [lo, hi] = s.kmh_ratio_range;
            if k >= lo && k <= hi {
                out.push(Problem {
                    file: f.into(),
                    channel: "ego".into(),
                    row: None,
                    message: format!(
                        "d(speed)/dt is {k:.2} x accel over {n} samples: speed looks like km/h while accel is m/s² \
                         (a mapping with [ego.units] speed = \"km/h\" converts it)"
                    ),
                });
            }
        }
    }
    for (name, col, max, unit) in
        [("yaw_rate", &e.yaw_rate, s.max_abs_yaw_rate, "rad/s"), ("steer", &e.steer, s.max_abs_steer, "rad")]
    {
        if let Some(v) = col {
            let mut r = Rows::new(out, f, Channel::Ego, format!("|{name}| > {max} {unit}"), s.max_listed_rows);
            for (i, x) in v.iter().enumerate() {
                if x.abs() > max {
                    r.add(i, || format!("{name} = {} exceeds {max} {unit}: degrees instead of radians?", Num(*x)));
                }
            }
        }
    }
}

/// Reads and checks one trip: read errors and validation findings alike become problems. For a CSV folder
/// each problem names the channel's file (`dir/ego.csv`, …).
pub fn check_source(
    src: &TripSource,
    mapping: Option<&Mapping>,
    s: &ValidateSettings,
    limits: &super::IngestLimits,
) -> Vec<Problem> {
    check_source_noted(src, mapping, s, limits).0
}

/// [`check_source`], and the trip's [`Trip::epoch_time_note`](super::Trip::epoch_time_note) when it was read.
pub fn check_source_noted(
    src: &TripSource,
    mapping: Option<&Mapping>,
    s: &ValidateSettings,
    limits: &super::IngestLimits,
) -> (Vec<Problem>, Option<String>) {
    match super::read_trip_noted(src, mapping, limits) {
        Err(e) => (vec![e.to_problem()], None),
        Ok((trip, read)) => {
            let note = trip.epoch_time_note();
            let origin = src.display_name();
            let mut ps = validate_trip_with(&trip, &origin, s);
            if let TripSource::CsvDir(dir) = src {
                for p in &mut ps {
                    if let Some(ch) = Channel::ALL.iter().find(|c| c.name() == p.channel) {
                        let name = mapping
                            .and_then(|m| m.channel(*ch).file.clone())
                            .unwrap_or_else(|| ch.csv_file().to_string());
                        p.file = dir.join(name).display().to_string();
                    }
                }
            }
            // The reader's warnings (already naming the channel's file) come first: they are about the file.
            let mut all = read;
            all.extend(ps);
            (all, note)
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::ingest::test_util::sample_trip;

    fn clean() -> Trip {
        let mut t = sample_trip();
        t.ego.accel = Some(vec![0.1; t.ego.t.len()]);
        t
    }

    #[test]
    fn clean_trip_has_no_problems() {
        assert_eq!(validate_trip(&clean(), "x"), vec![]);
    }

    #[test]
    fn nan_and_time_order_are_reported_with_rows() {
        let mut t = clean();
        t.ego.speed[4] = f64::NAN;
        t.ego.t[6] = t.ego.t[5];
        let ps = validate_trip(&t, "x");
        let s: Vec<String> = ps.iter().map(|p| p.to_string()).collect();
        assert!(s.iter().any(|p| p.starts_with("x: ego row 5:") && p.contains("NaN")), "{s:?}");
        assert!(s.iter().any(|p| p.starts_with("x: ego row 7:") && p.contains("strictly increasing")), "{s:?}");
    }

    #[test]
    fn gap_and_lane_problems() {
        let mut t = clean();
        t.targets.dx[2] = -1.5;
        t.targets.dy[2] = 0.3;
        // Behind the ego (beyond the two lengths) or beside it: ordinary targets.
        t.targets.dx[4] = -9.5;
        t.targets.dy[4] = 0.0;
        t.targets.dx[5] = -2.0;
        t.targets.dy[5] = 3.5;
        if let Some(l) = &mut t.lanes {
            l.left[3] = -2.0;
        }
        let s: Vec<String> = validate_trip(&t, "x").iter().map(|p| p.to_string()).collect();
        let overlap: Vec<&String> = s.iter().filter(|p| p.contains("overlaps the ego")).collect();
        assert_eq!(overlap.len(), 1, "{s:?}");
        assert!(overlap[0].starts_with("x: targets row 3: target id "), "{s:?}");
        assert!(
            overlap[0].ends_with(
                "overlaps the ego: gap dx = -1.50 m, dy = 0.30 m (a collision or a sensor fault; a target behind has \
                 dx <= -9.00 m)"
            ),
            "{s:?}"
        );
        assert!(s.iter().any(|p| p.starts_with("x: lanes row 4:")), "{s:?}");
    }

    #[test]
    fn kmh_speed_is_detected_both_ways() {
        // 60 s at 20 Hz, accelerating at 0.8 m/s² from 20 m/s, speed written in km/h.
        let n = 1200;
        let mut t = clean();
        t.ego.t = (0..n).map(|i| i as f64 * 0.05).collect();
        t.ego.speed = t.ego.t.iter().map(|x| (20.0 + 0.8 * x) * 3.6).collect();
        t.ego.accel = Some(vec![0.8; n]);
        t.ego.brake = None;
        t.ego.brake_pressure = None;
        t.ego.yaw_rate = None;
        t.ego.steer = None;
        t.ego.adas = None;
        t.lanes = None;
        let s: Vec<String> = validate_trip(&t, "x").iter().map(|p| p.to_string()).collect();
        assert!(s.iter().any(|p| p.contains("above 70 m/s") && p.contains("km/h")), "{s:?}");
        assert!(s.iter().any(|p| p.contains("3.60 x accel")), "{s:?}");
        // The same in m/s is clean.
        t.ego.speed.iter_mut().for_each(|v| *v /= 3.6);
        assert_eq!(validate_trip(&t, "x"), vec![]);
    }

    #[test]
    fn long_runs_are_summarised() {
        let mut t = clean();
        t.targets.dx.iter_mut().for_each(|x| *x = -1.0);
        t.targets.dy.iter_mut().for_each(|y| *y = 0.2);
        let s = ValidateSettings { max_listed_rows: 3, ..Default::default() };
        let ps = validate_trip_with(&t, "x", &s);
        assert_eq!(ps.iter().filter(|p| p.row.is_some()).count(), 3);
        assert!(ps.iter().any(|p| p.row.is_none() && p.message.starts_with("5 more rows")), "{ps:?}");
    }

    #[test]
    fn ragged_columns_do_not_panic() {
        let mut t = clean();
        t.ego.speed.pop();
        t.targets.id.clear();
        if let Some(l) = &mut t.lanes {
            l.left.clear();
        }
        let ps = validate_trip(&t, "x");
        assert!(ps.iter().any(|p| p.message.contains("`speed` has 9 rows")), "{ps:?}");
    }
}
