//! Cut-ins (docs/events.md §5; paper 3.3, Figs. 14–16).
//!
//! A target cuts in when, ahead of the ego, it moves from an adjacent lane (centre outside the ego lane, less
//! than one lane width beyond its line) into the ego lane. Per track, on its lateral offset smoothed with a
//! centred moving average of `dy_smoothing_s`:
//!
//! - *penetration* p = how far the target's near edge is past the ego-lane line on its side
//!   (left: p = left − (dy − w/2); right: p = (dy + w/2) − right; w = target width or
//!   `default_target_width_m`); p < 0 outside, p = 0 touching the line;
//! - *entry*: the centre goes from outside to inside the lane; it must stay inside ≥ `cut_in_min_in_lane_s`
//!   (dropouts < `bridge_s` bridged) and the target must have been in the adjacent lane within
//!   `cut_in_lookback_s` before the crossing;
//! - *crossing time*: the last time before the entry at which p rose through 0 (linear interpolation between
//!   samples), no more than `cut_in_enter_within_s` before the entry, with 0 < dx ≤ `cut_in_max_dx_m` there.
//!   The search goes back no further than the track's previous entry: a target that enters, drifts back with
//!   its near edge still over the line and enters again has crossed once (the re-entry is no second cut-in);
//! - *the ego keeps its lane* from the crossing to `cut_in_min_in_lane_s` after the entry ([`keeps_lane`]);
//!   where that stretch has ego samples without measured lane lines, the ego's own lateral displacement
//!   ([`EgoMotion::shift`]: yaw rate / steer, else the other targets' drift) must explain less than half of the
//!   target's lateral move, and a candidate for which nothing measures it (no lines, no ego lateral signal, no
//!   other target) is refused with a warning ([`Refused`]);
//! - *the record's edges*: a target whose near edge is already over the line when the record begins (first
//!   sample at the record's start, no rise before the entry) has its crossing at its first sample and is kept
//!   flagged `crossing_before_record`; one whose record ends less than `cut_in_min_in_lane_s` after the entry
//!   (still inside) is kept flagged `entry_near_record_end`. Flagged cut-ins are not used for Fig. 16
//!   ([`super::extract`] leaves their `section_at_onset` empty).
//!
//! The event runs from `cut_in_pre_s` before the crossing (not before the first sighting) until the target
//! leaves the lane or is lost; when the target then becomes the lead, [`super::extract`] extends the cut-in to
//! the end of that lead segment (across id switches and dropouts) instead of making it a car-following
//! episode. Events overlapping ADAS are dropped.
//!
//! Section at onset (Fig. 14): quarter-lane lines y0…y4 across the line on the target's side, spacing W/4 with
//! W the lane width; y2 = the lane line, y0/y1 outside (W/2, W/4 beyond it), y3/y4 inside (W/4, W/2 into the
//! lane). The reported section is the line nearest to the near edge, clamped to y0…y4.

use super::EventSettings;
use super::align::{Alignment, Lane, TIME_EPS};
use super::ego_lane::{EgoLaneChange, EgoMotion, keeps_lane};
use super::onset::smooth;
use crate::ingest::TargetChannel;
use std::collections::BTreeMap;

/// A detected cut-in.
#[derive(Debug, Clone, PartialEq)]
pub struct CutIn {
    /// Track id of the cutting target.
    pub id: i64,
    /// First ego sample of the event window.
    pub first: usize,
    /// Last ego sample.
    pub last: usize,
    /// Crossing time, s.
    pub crossing_t: f64,
    /// Per ego sample `first..=last`: the target's row.
    pub rows: Vec<Option<usize>>,
    /// When its centre entered the ego lane, s.
    pub entry_t: f64,
    /// The track was lost inside the lane before `cut_in_min_in_lane_s` (e.g. an id switch): the cut-in only
    /// counts when the lead segment continuing it lasts long enough (checked in [`super::extract`]).
    pub provisional: bool,
    /// Cut by the record's edge: `crossing_before_record` or `entry_near_record_end` (module docs).
    pub truncated: Option<&'static str>,
}

/// A cut-in candidate refused because nothing tells the target's lateral motion from the ego's.
#[derive(Debug, Clone, PartialEq)]
pub struct Refused {
    /// Track id.
    pub id: i64,
    /// Crossing and entry time, s.
    pub crossing_t: f64,
    /// Entry time, s.
    pub entry_t: f64,
}

impl Refused {
    /// The warning (without the trip).
    pub fn message(&self) -> String {
        format!(
            "target {}: possible cut-in (crossing {:.2} s, entry {:.2} s) not counted: no lane lines then, no ego \
             yaw_rate or steer, and no other target tracked, so its sideways motion cannot be told from the ego's",
            self.id, self.crossing_t, self.entry_t
        )
    }
}

/// Flag of a cut-in whose crossing was before the record began.
pub const CROSSING_BEFORE_RECORD: &str = "crossing_before_record";
/// Flag of a cut-in whose record ends less than `cut_in_min_in_lane_s` after the entry.
pub const ENTRY_NEAR_RECORD_END: &str = "entry_near_record_end";

/// Near-edge penetration past the lane line on the target's side (see module docs), m.
pub fn penetration(dy: f64, width: f64, lane: &Lane) -> f64 {
    let centre = (lane.left + lane.right) / 2.0;
    if dy >= centre { lane.left - (dy - width / 2.0) } else { (dy + width / 2.0) - lane.right }
}

/// The quarter-lane section `y0`…`y4` of a penetration p in a lane of width `lane_width`.
pub fn section(p: f64, lane_width: f64) -> &'static str {
    const NAMES: [&str; 5] = ["y0", "y1", "y2", "y3", "y4"];
    let q = (p / (lane_width / 4.0)).round() + 2.0;
    let k = if q.is_nan() { 2 } else { q.clamp(0.0, 4.0) as usize };
    NAMES[k]
}

/// Time base over which the lateral speed of a crossing is measured, s: long enough to span a few camera frames
/// (the ego samples between two frames repeat one frame), short against a lane change (2–5 s).
const LATERAL_BASELINE_S: f64 = 0.2;

/// One track's samples, aligned to the ego: (ego sample, target row).
type Track = Vec<(usize, usize)>;

fn tracks(al: &Alignment, targets: &TargetChannel) -> BTreeMap<i64, Track> {
    let mut out: BTreeMap<i64, Track> = BTreeMap::new();
    for (i, f) in al.frame_of.iter().enumerate() {
        let Some(frame) = f.and_then(|f| al.frames.get(f)) else { continue };
        for r in frame.rows.clone() {
            if targets.dx[r].is_finite() && targets.dy[r].is_finite() && targets.vx_rel[r].is_finite() {
                out.entry(targets.id[r]).or_default().push((i, r));
            }
        }
    }
    // A frame may be aligned to two ego samples; a track keeps each ego sample once (rows are per frame).
    for v in out.values_mut() {
        v.dedup_by_key(|x| x.0);
    }
    out
}

/// The ego's side of a trip: its lane changes ([`super::ego_lane::detect`]) and lateral motion.
#[derive(Debug, Clone, Copy)]
pub struct Ego<'a> {
    /// Lane changes.
    pub changes: &'a [EgoLaneChange],
    /// Lateral motion.
    pub motion: &'a EgoMotion,
}

/// Cut-ins of a trip (see module docs) and the candidates refused. `t` ego time, `dt` its nominal step, `adas`
/// per-sample flag.
pub fn detect(
    t: &[f64],
    dt: f64,
    al: &Alignment,
    targets: &TargetChannel,
    adas: &[bool],
    ego: Ego<'_>,
    s: &EventSettings,
) -> (Vec<CutIn>, Vec<Refused>) {
    let (Some(&t_first), Some(&t_last)) = (t.first(), t.last()) else { return (Vec::new(), Vec::new()) };
    let mut refused = Vec::new();
    let mut adas_before = vec![0usize; t.len() + 1];
    for i in 0..t.len() {
        adas_before[i + 1] = adas_before[i] + usize::from(adas.get(i).copied().unwrap_or(false));
    }
    let mut out = Vec::new();
    for (&id, tr) in &tracks(al, targets) {
        let tt: Vec<f64> = tr.iter().map(|&(i, _)| t[i]).collect();
        let dy_raw: Vec<f64> = tr.iter().map(|&(_, r)| targets.dy[r]).collect();
        let dy = smooth(&tt, &dy_raw, s.dy_smoothing_s);
        let lane: Vec<Lane> = tr.iter().map(|&(i, _)| al.lane[i]).collect();
        let width = |r: usize| {
            targets
                .width
                .as_ref()
                .and_then(|w| w.get(r).copied())
                .filter(|w| w.is_finite() && *w > 0.0)
                .unwrap_or(s.default_target_width_m)
        };
        let pen: Vec<f64> = tr.iter().enumerate().map(|(k, &(_, r))| penetration(dy[k], width(r), &lane[k])).collect();
        let inside = |k: usize| lane[k].contains(dy[k]);
        let adjacent = |k: usize| {
            let (l, w) = (&lane[k], lane[k].width());
            (dy[k] >= l.left && dy[k] < l.left + w) || (dy[k] <= l.right && dy[k] > l.right - w)
        };
        let mut k = 1;
        let mut prev_entry: Option<usize> = None;
        while k < tr.len() {
            if !inside(k) || inside(k - 1) {
                k += 1;
                continue;
            }
            let entry = k;
            // The crossing of this entry lies after the previous entry (a re-entry has no crossing of its own).
            let search_from = prev_entry.map_or(1, |p| p + 1);
            prev_entry = Some(entry);
            // Stay inside (gaps < bridge_s tolerated) for cut_in_min_in_lane_s; find where it leaves / is lost.
            let mut end = entry;
            while end + 1 < tr.len() && inside(end + 1) && tt[end + 1] - tt[end] < s.bridge_s + dt {
                end += 1;
            }
            k = end + 1;
            let left_lane = end + 1 < tr.len() && !inside(end + 1);
            let provisional = tt[end] - tt[entry] < s.cut_in_min_in_lane_s - TIME_EPS;
            if provisional && left_lane {
                continue;
            }
            // Still inside when the record ends (the track's last sample within a bridge of the record's end).
            let at_record_end = !left_lane && t_last - tt[end] < s.bridge_s + dt - TIME_EPS;
            // Crossing: last rise of the penetration through 0 at or before the entry, after the previous entry.
            let rise = (search_from..=entry).rev().find(|&c| pen[c - 1] < 0.0 && pen[c] >= 0.0);
            let (c, crossing_t, before_record) = match rise {
                Some(c) => {
                    // Faster than a car moves sideways: the frame jumped (the ego's lane change), not a crossing.
                    // The speed is taken over LATERAL_BASELINE_S (several ego samples share one camera frame).
                    let j = tt[..c]
                        .partition_point(|&x| x <= tt[c] - LATERAL_BASELINE_S + TIME_EPS)
                        .saturating_sub(1)
                        .min(c - 1);
                    if pen[c] - pen[j] > s.max_lateral_speed_mps * (tt[c] - tt[j]) + TIME_EPS {
                        continue;
                    }
                    (c, tt[c - 1] + (0.0 - pen[c - 1]) / (pen[c] - pen[c - 1]) * (tt[c] - tt[c - 1]), false)
                }
                // Over the line since the record began (no rise, never below 0 before the entry).
                None if search_from == 1 && pen[0] >= 0.0 && tt[0] - t_first < s.bridge_s + dt - TIME_EPS => {
                    (0, tt[0], true)
                }
                None => continue,
            };
            if tt[entry] - crossing_t > s.cut_in_enter_within_s + TIME_EPS {
                continue;
            }
            // The target changes lanes into the ego's lane, not the ego into the target's: no ego lane change from
            // the crossing until the target has been in the lane cut_in_min_in_lane_s.
            if !keeps_lane(ego.changes, crossing_t, tt[entry] + s.cut_in_min_in_lane_s) {
                continue;
            }
            let dx_c = targets.dx[tr[c].1];
            if !(dx_c > 0.0 && dx_c <= s.cut_in_max_dx_m) {
                continue;
            }
            let upto = if before_record { 1 } else { c };
            let came_from_adjacent =
                (0..upto).any(|j| adjacent(j) && crossing_t - tt[j] <= s.cut_in_lookback_s + TIME_EPS);
            if !came_from_adjacent {
                continue;
            }
            // Without measured lines somewhere between crossing and entry, the lines cannot show the ego moving:
            // the ego's own lateral displacement must explain less than half of the target's move.
            let (ia, ib) = (tr[c].0, tr[entry].0);
            if al.lane[ia..=ib].iter().any(|l| !l.measured) {
                let moved = dy[entry] - dy[c];
                let min_others = s.ego_drift_min_targets.saturating_sub(1);
                match ego.motion.shift(tt[c], tt[entry], Some(id), min_others, lane[c].width(), s) {
                    None => {
                        refused.push(Refused { id, crossing_t, entry_t: tt[entry] });
                        continue;
                    }
                    // A target keeping its lane moves by −d when the ego moves by d.
                    Some((d, _)) if -d * moved.signum() >= 0.5 * moved.abs() => continue,
                    Some(_) => {}
                }
            }
            let truncated = if before_record {
                Some(CROSSING_BEFORE_RECORD)
            } else if provisional && at_record_end {
                Some(ENTRY_NEAR_RECORD_END)
            } else {
                None
            };
            // Event window in ego samples.
            let t0 = (crossing_t - s.cut_in_pre_s).max(tt[0]);
            let t1 = tt[end];
            let first = t.partition_point(|&x| x < t0 - TIME_EPS);
            let last = t.partition_point(|&x| x <= t1 + TIME_EPS).saturating_sub(1);
            if last < first || adas_before[last + 1] - adas_before[first] > 0 {
                continue;
            }
            let mut rows = vec![None; last - first + 1];
            for &(i, r) in tr {
                if (first..=last).contains(&i) {
                    rows[i - first] = Some(r);
                }
            }
            out.push(CutIn { id, first, last, crossing_t, rows, entry_t: tt[entry], provisional, truncated });
        }
    }
    (out, refused)
}

/// Section of the cutting target at ego sample `i` (its row `r`), using the raw lateral offset.
pub fn section_at(al: &Alignment, targets: &TargetChannel, i: usize, r: usize, s: &EventSettings) -> &'static str {
    let lane = al.lane.get(i).copied().unwrap_or(Lane::default_centred(3.5));
    let w = targets.width.as_ref().and_then(|w| w.get(r).copied()).filter(|w| w.is_finite() && *w > 0.0);
    section(penetration(targets.dy[r], w.unwrap_or(s.default_target_width_m), &lane), lane.width())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::align::align;
    use crate::events::lead::tests::targets;
    use crate::ingest::EgoChannel;

    /// The ego driving straight at 20 m/s, yaw rate logged (0): its lateral motion is known.
    fn still(t: &[f64], al: &Alignment, tg: &TargetChannel) -> Ego<'static> {
        let ego = EgoChannel {
            t: t.to_vec(),
            speed: vec![20.0; t.len()],
            yaw_rate: Some(vec![0.0; t.len()]),
            ..Default::default()
        };
        let motion = Box::leak(Box::new(EgoMotion::new(&ego, al, tg, &EventSettings::default())));
        Ego { changes: &[], motion }
    }

    #[test]
    fn sections_of_the_lane() {
        // Lane 3.6 m: quarter = 0.9 m. Near edge exactly on the line → y2; 0.9 m inside → y3; 1.8 m → y4;
        // 0.9 m outside → y1; far outside → y0.
        assert_eq!(section(0.0, 3.6), "y2");
        assert_eq!(section(0.9, 3.6), "y3");
        assert_eq!(section(2.5, 3.6), "y4");
        assert_eq!(section(-0.8, 3.6), "y1");
        assert_eq!(section(-5.0, 3.6), "y0");
        // Left target at dy = 2.65 m, width 1.8: near edge at 1.75 = the default lane's left line.
        let lane = Lane::default_centred(3.5);
        assert!(penetration(2.65, 1.8, &lane).abs() < 1e-12);
        assert!((penetration(-2.0, 1.8, &lane) - 0.65).abs() < 1e-12);
    }

    /// A car 25 m ahead moving from dy = 3.5 m (left lane) to 0 at 1 m/s lateral speed starting at 4.0 s, 10 Hz.
    fn scene(speed_lat: f64) -> (Vec<f64>, crate::ingest::TargetChannel) {
        let t: Vec<f64> = (0..150).map(|i| i as f64 * 0.1).collect();
        let rows: Vec<_> =
            t.iter().map(|&x| (x, 4, 25.0, (3.5 - speed_lat * (x - 4.0).max(0.0)).max(0.0), 0.0)).collect();
        (t, targets(&rows))
    }

    #[test]
    fn crossing_time_is_near_edge_on_line() {
        // Near edge reaches the default line 1.75 when dy − 0.9 = 1.75 → dy = 2.65 → t = 4.0 + 0.85 = 4.85 s.
        let (t, tg) = scene(1.0);
        let al = align(&t, &tg.t, None, 0.15, 3.5);
        let s = EventSettings::default();
        let c = detect(&t, 0.1, &al, &tg, &[false; 150], still(&t, &al, &tg), &s).0;
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0].crossing_t - 4.85).abs() < 0.05, "{}", c[0].crossing_t);
        assert_eq!(c[0].id, 4);
        // Window: 3 s before the crossing to the last sample (target stays in lane until 14.9 s < 4.85 + 8).
        assert!((t[c[0].first] - 1.85).abs() < 0.051 && t[c[0].last] > 12.8);
        // Half a second after crossing the near edge is 0.5 m inside: nearest quarter line y3 (0.875).
        let i = c[0].first + 35;
        assert_eq!(section_at(&al, &tg, i, c[0].rows[35].unwrap_or(0), &s), "y3");
        // With ADAS active anywhere in the window: no event.
        let mut adas = vec![false; 150];
        adas[60] = true;
        assert!(detect(&t, 0.1, &al, &tg, &adas, still(&t, &al, &tg), &s).0.is_empty());
    }

    #[test]
    fn aborted_or_far_lane_changes_are_not_cut_ins() {
        let s = EventSettings::default();
        // Enters, then back out after 0.5 s.
        let t: Vec<f64> = (0..150).map(|i| i as f64 * 0.1).collect();
        let rows: Vec<_> =
            t.iter().map(|&x| (x, 4, 25.0, if (6.0..6.5).contains(&x) { 1.0 } else { 3.5 }, 0.0)).collect();
        let tg = targets(&rows);
        let al = align(&t, &tg.t, None, 0.15, 3.5);
        assert!(detect(&t, 0.1, &al, &tg, &[false; 150], still(&t, &al, &tg), &s).0.is_empty());
        // A proper lane change but 80 m ahead.
        let rows: Vec<_> = t.iter().map(|&x| (x, 4, 80.0, (3.5 - (x - 4.0).max(0.0)).max(0.0), 0.0)).collect();
        let tg = targets(&rows);
        assert!(detect(&t, 0.1, &al, &tg, &[false; 150], still(&t, &al, &tg), &s).0.is_empty());
    }
}
