//! The ego's own lane changes (docs/events.md §5, "Ego lane changes").
//!
//! Lane lines are measured relative to the ego, and a camera (like the CommonRoad and highD importers, which
//! write the bounds of the lanelet holding the ego's centre) reports the lines of the lane the ego is in. When
//! the ego's centre crosses a line, both lines jump by about one lane width in the same direction while the ego
//! itself moves on continuously, and every car of the new lane is suddenly "inside". Two sources:
//!
//! - **lines** (the trip has measured lane samples): between two consecutive measured samples both lines move
//!   by at least `ego_lane_jump_frac` of the lane width in the same direction. Lines moving up (left) mean the
//!   ego moved into the lane on its left;
//! - **target drift** (no measured lane sample in the trip): the ego moving sideways moves every tracked
//!   target the other way. Over any stretch of `ego_drift_min_s`…`ego_drift_max_s`, when at least
//!   `ego_drift_min_targets` targets are tracked at both ends and *all* of them moved sideways in the same
//!   direction by at least `ego_drift_min_frac` of the default lane width, the ego changed lanes in that
//!   stretch. A single target moving sideways is that target's own lane change.
//!
//! A cut-in needs the ego to keep its lane ([`keeps_lane`]); an ego lane change is never a cut-in.

use super::EventSettings;
use super::align::{Alignment, TIME_EPS};
use super::onset::smooth;
use crate::ingest::TargetChannel;
use std::collections::BTreeMap;

/// How an ego lane change was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LaneChangeSource {
    /// Both measured lane lines jumped by a lane width.
    Lines,
    /// All tracked targets drifted sideways together (no lane lines).
    TargetDrift,
}

impl LaneChangeSource {
    /// Spelling in messages and the summary.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Lines => "lines",
            Self::TargetDrift => "target_drift",
        }
    }
}

/// One lane change of the ego.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoLaneChange {
    /// Start of the stretch in which it happened (lines: the last sample in the old lane), s.
    pub t_start: f64,
    /// End of the stretch (lines: the first sample in the new lane), s.
    pub t_end: f64,
    /// +1 into the lane on the left, −1 into the lane on the right.
    pub direction: i8,
    /// How it was found.
    pub source: LaneChangeSource,
}

/// The ego's lane changes of a trip, in time order (see the module docs).
pub fn detect(t: &[f64], al: &Alignment, targets: &TargetChannel, s: &EventSettings) -> Vec<EgoLaneChange> {
    if al.measured_lane_samples > 0 { from_lines(t, al, s) } else { from_drift(t, al, targets, s) }
}

/// Whether no ego lane change overlaps `[t0, t1]`.
pub fn keeps_lane(changes: &[EgoLaneChange], t0: f64, t1: f64) -> bool {
    !changes.iter().any(|c| c.t_end >= t0 - TIME_EPS && c.t_start <= t1 + TIME_EPS)
}

fn from_lines(t: &[f64], al: &Alignment, s: &EventSettings) -> Vec<EgoLaneChange> {
    let mut out = Vec::new();
    let mut prev: Option<usize> = None;
    for (i, lane) in al.lane.iter().enumerate() {
        if !lane.measured {
            continue;
        }
        if let Some(p) = prev {
            let before = al.lane[p];
            let (dl, dr) = (lane.left - before.left, lane.right - before.right);
            let need = s.ego_lane_jump_frac * before.width().min(lane.width());
            if dl * dr > 0.0 && dl.abs() >= need && dr.abs() >= need {
                let direction = if dl > 0.0 { 1 } else { -1 };
                out.push(EgoLaneChange { t_start: t[p], t_end: t[i], direction, source: LaneChangeSource::Lines });
            }
        }
        prev = Some(i);
    }
    out
}

/// Per track: (time, smoothed dy) at the ego samples it was seen at.
fn lateral_tracks(t: &[f64], al: &Alignment, targets: &TargetChannel, s: &EventSettings) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut by_id: BTreeMap<i64, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for (i, f) in al.frame_of.iter().enumerate() {
        let Some(frame) = f.and_then(|f| al.frames.get(f)) else { continue };
        for r in frame.rows.clone() {
            if targets.dy[r].is_finite() && targets.dx[r].is_finite() {
                let e = by_id.entry(targets.id[r]).or_default();
                if e.0.last().is_none_or(|&last| t[i] > last) {
                    e.0.push(t[i]);
                    e.1.push(targets.dy[r]);
                }
            }
        }
    }
    by_id
        .into_values()
        .map(|(tt, dy)| {
            let sm = smooth(&tt, &dy, s.dy_smoothing_s);
            (tt, sm)
        })
        .collect()
}

/// The smoothed dy of a track at time `x` (its nearest sample within the alignment tolerance of a frame).
fn dy_at(track: &(Vec<f64>, Vec<f64>), x: f64, tol: f64) -> Option<f64> {
    let (tt, dy) = track;
    let k = tt.partition_point(|&v| v < x);
    let cands = [k.checked_sub(1), Some(k)];
    cands
        .into_iter()
        .flatten()
        .filter(|&j| j < tt.len() && (tt[j] - x).abs() <= tol)
        .min_by(|&a, &b| (tt[a] - x).abs().total_cmp(&(tt[b] - x).abs()))
        .map(|j| dy[j])
}

fn from_drift(t: &[f64], al: &Alignment, targets: &TargetChannel, s: &EventSettings) -> Vec<EgoLaneChange> {
    let (Some(&t_first), Some(&t_last)) = (t.first(), t.last()) else { return Vec::new() };
    let tracks = lateral_tracks(t, al, targets, s);
    let width = al.lane.first().map_or(3.5, |l| l.width());
    let need = s.ego_drift_min_frac * width;
    let step = 0.25;
    let tol = 0.2;
    let lengths: Vec<f64> = {
        let (a, b) = (s.ego_drift_min_s, s.ego_drift_max_s.max(s.ego_drift_min_s));
        let n = ((b - a) / 1.0).ceil().max(0.0) as usize;
        (0..=n).map(|k| (a + k as f64).min(b)).collect()
    };
    let mut found: Vec<EgoLaneChange> = Vec::new();
    let mut t0 = t_first;
    while t0 < t_last {
        for &len in &lengths {
            let t1 = t0 + len;
            if t1 > t_last + TIME_EPS {
                break;
            }
            let shifts: Vec<f64> =
                tracks.iter().filter_map(|tr| Some(dy_at(tr, t1, tol)? - dy_at(tr, t0, tol)?)).collect();
            if shifts.len() < s.ego_drift_min_targets.max(1) {
                continue;
            }
            let all_right = shifts.iter().all(|&d| d <= -need);
            let all_left = shifts.iter().all(|&d| d >= need);
            if all_right || all_left {
                // Targets moving right (dy down) mean the ego moved left.
                let direction = if all_right { 1 } else { -1 };
                match found.last_mut() {
                    Some(c) if c.direction == direction && t0 <= c.t_end + TIME_EPS => c.t_end = c.t_end.max(t1),
                    _ => found.push(EgoLaneChange {
                        t_start: t0,
                        t_end: t1,
                        direction,
                        source: LaneChangeSource::TargetDrift,
                    }),
                }
                break;
            }
        }
        t0 += step;
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::align::align;
    use crate::events::lead::tests::targets;

    fn grid(n: usize) -> Vec<f64> {
        (0..n).map(|i| i as f64 * 0.1).collect()
    }

    #[test]
    fn both_lines_jumping_by_a_lane_width_is_an_ego_lane_change() {
        // The ego drifts left at 1 m/s from 3 s; at 4.7 s its centre crosses the left line and the camera reports
        // the lines of the left lane from then on.
        let t = grid(100);
        let y = |x: f64| (x - 3.0).clamp(0.0, 3.5);
        let (mut left, mut right) = (Vec::new(), Vec::new());
        for &x in &t {
            let centre = if y(x) > 1.75 { 3.5 } else { 0.0 };
            left.push(centre + 1.75 - y(x));
            right.push(centre - 1.75 - y(x));
        }
        let al = align(&t, &[], Some((&t, &left, &right)), 0.15, 3.5);
        let s = EventSettings::default();
        let c = detect(&t, &al, &targets(&[]), &s);
        assert_eq!(c.len(), 1, "{c:?}");
        assert_eq!((c[0].direction, c[0].source), (1, LaneChangeSource::Lines));
        assert!((c[0].t_start - 4.7).abs() < 0.051 && (c[0].t_end - c[0].t_start - 0.1).abs() < 1e-9, "{c:?}");
        assert!(!keeps_lane(&c, 2.0, 4.8) && keeps_lane(&c, 5.0, 9.0) && keeps_lane(&c, 0.0, 4.5));
        // Lines that only drift with the ego (no crossing) or one line jumping alone are no lane change.
        let left2: Vec<f64> = t.iter().map(|&x| 1.75 - 0.3 * (x / 3.0).sin()).collect();
        let mut right2: Vec<f64> = t.iter().map(|&x| -1.75 - 0.3 * (x / 3.0).sin()).collect();
        right2[50] = -0.2; // a misdetected right line
        let al = align(&t, &[], Some((&t, &left2, &right2)), 0.15, 3.5);
        assert!(detect(&t, &al, &targets(&[]), &s).is_empty());
    }

    #[test]
    fn all_targets_drifting_together_without_lines_is_the_ego_moving() {
        // Three cars; the ego moves 3.5 m to the right over 3–7 s: every dy rises by 3.5 m.
        let t = grid(120);
        let y = |x: f64| -3.5 * ((x - 3.0) / 4.0).clamp(0.0, 1.0);
        let mut rows = Vec::new();
        for &x in &t {
            rows.push((x, 1, 30.0, 0.0 - y(x), 0.0));
            rows.push((x, 2, 50.0, 3.5 - y(x), 0.0));
            rows.push((x, 3, 20.0, -3.5 - y(x), 0.0));
        }
        let tg = targets(&rows);
        let al = align(&t, &tg.t, None, 0.15, 3.5);
        let s = EventSettings::default();
        let c = detect(&t, &al, &tg, &s);
        assert_eq!(c.len(), 1, "{c:?}");
        assert_eq!((c[0].direction, c[0].source), (-1, LaneChangeSource::TargetDrift));
        // The stretch holds the whole move (3–7 s) and at most one window length (5 s) of steady driving.
        assert!(c[0].t_start >= 0.0 && c[0].t_start <= 3.5 && c[0].t_end >= 6.5 && c[0].t_end <= 10.0, "{c:?}");
        // One car changing lanes while another keeps its lane: no ego lane change.
        let mut rows = Vec::new();
        for &x in &t {
            rows.push((x, 1, 30.0, 3.5 + y(x), 0.0));
            rows.push((x, 2, 50.0, -3.5, 0.0));
        }
        let tg = targets(&rows);
        let al = align(&t, &tg.t, None, 0.15, 3.5);
        assert!(detect(&t, &al, &tg, &s).is_empty());
    }
}
