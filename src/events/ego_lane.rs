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
//!   stretch. A single target moving sideways is that target's own lane change;
//! - **across a lane-line dropout** (two measured samples with unmeasured ego samples between): the lines at the
//!   two ends are compared after adding the ego's own lateral displacement over the dropout ([`EgoMotion`]: from
//!   its yaw rate, or from the drift of at least `ego_drift_min_targets` targets). The ego changed lanes when the
//!   lane centre, so corrected, moved by at least `ego_lane_jump_frac` of the lane width. Without the correction a
//!   dropout covering half of the ego's lane change hides it: the lines drift with the ego before the dropout and
//!   jump by less than half a lane width across it.
//!
//! A cut-in needs the ego to keep its lane ([`keeps_lane`]); an ego lane change is never a cut-in. Where a cut-in
//! candidate's crossing lies in a stretch without measured lines, [`super::cut_in`] also asks [`EgoMotion`]
//! how far the ego itself moved sideways.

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
    /// The lines across a lane-line dropout, corrected by the ego's own lateral displacement over it.
    LinesAcrossDropout,
}

impl LaneChangeSource {
    /// Spelling in messages and the summary.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Lines => "lines",
            Self::TargetDrift => "target_drift",
            Self::LinesAcrossDropout => "lines_across_dropout",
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
pub fn detect(
    t: &[f64],
    al: &Alignment,
    targets: &TargetChannel,
    motion: &EgoMotion,
    s: &EventSettings,
) -> Vec<EgoLaneChange> {
    if al.measured_lane_samples > 0 { from_lines(t, al, motion, s) } else { from_drift(t, al, targets, s) }
}

/// Wheelbase used to turn a front-wheel angle `steer` into a yaw rate (kinematic bicycle, r = v·tan δ / L) when
/// the log has no `yaw_rate`, m: a mid-size passenger car (2.6–2.9 m).
pub const NOMINAL_WHEELBASE_M: f64 = 2.7;

/// The ego's own lateral signals and the targets' lateral tracks: how far the ego moved sideways over a stretch
/// (left positive), independent of lane lines.
#[derive(Debug, Clone, Default)]
pub struct EgoMotion {
    /// Ego time, speed and yaw rate (rad/s, left positive) where all three are finite; empty without `yaw_rate`
    /// and `steer`.
    yaw: Vec<(f64, f64, f64)>,
    /// Per target id: (time, smoothed dy).
    tracks: Vec<(i64, Vec<f64>, Vec<f64>)>,
    /// Tolerance for a track sample at a stretch's end, s.
    tol: f64,
}

/// How an [`EgoMotion::shift`] was measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShiftSource {
    /// Integrated from the ego's yaw rate (or its steering angle).
    Yaw,
    /// Minus the common lateral drift of the other targets.
    TargetDrift,
}

impl EgoMotion {
    /// From the ego channel (`yaw_rate`, else `steer` with [`NOMINAL_WHEELBASE_M`]) and the aligned targets.
    pub fn new(ego: &crate::ingest::EgoChannel, al: &Alignment, targets: &TargetChannel, s: &EventSettings) -> Self {
        let t = ego.t.as_slice();
        let yaw_of = |i: usize| -> Option<f64> {
            let v = *ego.speed.get(i)?;
            match (&ego.yaw_rate, &ego.steer) {
                (Some(r), _) => r.get(i).copied(),
                (None, Some(d)) => d.get(i).map(|d| v * d.tan() / NOMINAL_WHEELBASE_M),
                _ => None,
            }
        };
        let yaw = (0..t.len())
            .filter_map(|i| {
                let (v, r) = (ego.speed[i], yaw_of(i)?);
                (t[i].is_finite() && v.is_finite() && r.is_finite()).then_some((t[i], v, r))
            })
            .collect();
        Self { yaw, tracks: lateral_tracks_by_id(t, al, targets, s), tol: 0.2 }
    }

    /// Whether the log has a usable ego lateral signal (`yaw_rate` or `steer`).
    pub fn has_yaw(&self) -> bool {
        self.yaw.len() >= 2
    }

    /// The ego's lateral displacement over `[ta, tb]`, m, left positive; `None` when nothing measures it.
    ///
    /// - **yaw** (preferred): heading to the road ψ(t) = ∫ (r − r̄) from `ego_drift_max_s` before `ta`, with r̄
    ///   the mean yaw rate over `[ta − ego_drift_max_s, tb + ego_drift_max_s]` (clipped to the record) — the
    ///   road's own curvature; a lane change's S-shaped yaw adds nothing to it when the manoeuvre lies inside
    ///   that window — and the displacement ∫ v·sin ψ over `[ta, tb]`;
    /// - **target drift**: minus the median dy change of the targets other than `exclude` tracked at both ends
    ///   (within 0.2 s), when there are at least `min_targets` (never fewer than 1) and all changes lie within a
    ///   quarter of `lane_width` of their median (one of them changing lanes makes it unknown).
    pub fn shift(
        &self,
        ta: f64,
        tb: f64,
        exclude: Option<i64>,
        min_targets: usize,
        lane_width: f64,
        s: &EventSettings,
    ) -> Option<(f64, ShiftSource)> {
        if self.has_yaw() {
            return Some((self.yaw_shift(ta, tb, s.ego_drift_max_s), ShiftSource::Yaw));
        }
        let mut shifts: Vec<f64> = self
            .tracks
            .iter()
            .filter(|(id, _, _)| Some(*id) != exclude)
            .filter_map(|(_, tt, dy)| Some(dy_near(tt, dy, tb, self.tol)? - dy_near(tt, dy, ta, self.tol)?))
            .collect();
        if shifts.len() < min_targets.max(1) {
            return None;
        }
        shifts.sort_by(f64::total_cmp);
        let m = shifts.len();
        let median = if m % 2 == 1 { shifts[m / 2] } else { (shifts[m / 2 - 1] + shifts[m / 2]) / 2.0 };
        if shifts.iter().any(|d| (d - median).abs() > lane_width / 4.0) {
            return None;
        }
        Some((-median, ShiftSource::TargetDrift))
    }

    fn yaw_shift(&self, ta: f64, tb: f64, pad: f64) -> f64 {
        let y = &self.yaw;
        let (w0, w1) = (ta - pad, tb + pad);
        let win: Vec<&(f64, f64, f64)> = y.iter().filter(|p| p.0 >= w0 - TIME_EPS && p.0 <= w1 + TIME_EPS).collect();
        if win.len() < 2 {
            return 0.0;
        }
        // Mean yaw rate over the window, time-weighted.
        let (mut area, mut span) = (0.0, 0.0);
        for p in win.windows(2) {
            let h = p[1].0 - p[0].0;
            area += h * (p[0].2 + p[1].2) / 2.0;
            span += h;
        }
        let road = if span > 0.0 { area / span } else { 0.0 };
        let (mut psi, mut d) = (0.0_f64, 0.0_f64);
        for p in win.windows(2) {
            let h = p[1].0 - p[0].0;
            let psi_next = psi + h * ((p[0].2 + p[1].2) / 2.0 - road);
            // The part of [p0, p1] inside [ta, tb].
            let lo = p[0].0.max(ta);
            let hi = p[1].0.min(tb);
            if hi > lo {
                let v = (p[0].1 + p[1].1) / 2.0;
                d += (hi - lo) * v * ((psi + psi_next) / 2.0).sin();
            }
            psi = psi_next;
        }
        d
    }
}

/// The dy of a track nearest `x` within `tol`.
fn dy_near(tt: &[f64], dy: &[f64], x: f64, tol: f64) -> Option<f64> {
    let k = tt.partition_point(|&v| v < x);
    [k.checked_sub(1), Some(k)]
        .into_iter()
        .flatten()
        .filter(|&j| j < tt.len() && (tt[j] - x).abs() <= tol && dy[j].is_finite())
        .min_by(|&a, &b| (tt[a] - x).abs().total_cmp(&(tt[b] - x).abs()))
        .map(|j| dy[j])
}

/// Whether no ego lane change overlaps `[t0, t1]`.
pub fn keeps_lane(changes: &[EgoLaneChange], t0: f64, t1: f64) -> bool {
    !changes.iter().any(|c| c.t_end >= t0 - TIME_EPS && c.t_start <= t1 + TIME_EPS)
}

fn from_lines(t: &[f64], al: &Alignment, motion: &EgoMotion, s: &EventSettings) -> Vec<EgoLaneChange> {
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
            } else if i > p + 1 {
                // A dropout: the lane centre moved by (centre after − centre before) relative to the ego, and the
                // ego itself by `d`; a lane change moves the corrected centre by a lane width.
                let w = before.width().min(lane.width());
                let centre = |l: &super::align::Lane| (l.left + l.right) / 2.0;
                if let Some((d, _)) = motion.shift(t[p], t[i], None, s.ego_drift_min_targets, w, s) {
                    let moved = d + centre(lane) - centre(&before);
                    if moved.abs() >= need {
                        let direction = if moved > 0.0 { 1 } else { -1 };
                        let source = LaneChangeSource::LinesAcrossDropout;
                        out.push(EgoLaneChange { t_start: t[p], t_end: t[i], direction, source });
                    }
                }
            }
        }
        prev = Some(i);
    }
    out
}

/// Per track: (time, smoothed dy) at the ego samples it was seen at.
fn lateral_tracks(t: &[f64], al: &Alignment, targets: &TargetChannel, s: &EventSettings) -> Vec<(Vec<f64>, Vec<f64>)> {
    lateral_tracks_by_id(t, al, targets, s).into_iter().map(|(_, tt, dy)| (tt, dy)).collect()
}

/// [`lateral_tracks`] with the track ids, in id order.
fn lateral_tracks_by_id(
    t: &[f64],
    al: &Alignment,
    targets: &TargetChannel,
    s: &EventSettings,
) -> Vec<(i64, Vec<f64>, Vec<f64>)> {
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
        .into_iter()
        .map(|(id, (tt, dy))| {
            let sm = smooth(&tt, &dy, s.dy_smoothing_s);
            (id, tt, sm)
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
        let c = detect(&t, &al, &targets(&[]), &EgoMotion::default(), &s);
        assert_eq!(c.len(), 1, "{c:?}");
        assert_eq!((c[0].direction, c[0].source), (1, LaneChangeSource::Lines));
        assert!((c[0].t_start - 4.7).abs() < 0.051 && (c[0].t_end - c[0].t_start - 0.1).abs() < 1e-9, "{c:?}");
        assert!(!keeps_lane(&c, 2.0, 4.8) && keeps_lane(&c, 5.0, 9.0) && keeps_lane(&c, 0.0, 4.5));
        // Lines that only drift with the ego (no crossing) or one line jumping alone are no lane change.
        let left2: Vec<f64> = t.iter().map(|&x| 1.75 - 0.3 * (x / 3.0).sin()).collect();
        let mut right2: Vec<f64> = t.iter().map(|&x| -1.75 - 0.3 * (x / 3.0).sin()).collect();
        right2[50] = -0.2; // a misdetected right line
        let al = align(&t, &[], Some((&t, &left2, &right2)), 0.15, 3.5);
        assert!(detect(&t, &al, &targets(&[]), &EgoMotion::default(), &s).is_empty());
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
        let c = detect(&t, &al, &tg, &EgoMotion::default(), &s);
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
        assert!(detect(&t, &al, &tg, &EgoMotion::default(), &s).is_empty());
    }
}
