//! Lead selection (docs/events.md §2, §4): the nearest target with dx > 0 whose centre is inside the ego
//! lane, debounced.
//!
//! 1. Per ego sample the *candidate* is the in-lane target with the smallest dx in the aligned frame (ties: the
//!    smaller track id). ADAS-active samples have no candidate and are hard breaks.
//! 2. *Runs* are consecutive samples with a candidate of one id.
//! 3. Runs are chained into *lead segments*: a run continues the current segment when the lead was missing for
//!    less than `bridge_s` (dropout) and it is the same track id, or a different id that continues the old
//!    track (gap within `id_switch_max_gap_jump_m` of the old gap extrapolated with its relative speed, relative
//!    speed within `id_switch_max_speed_jump_mps`, lateral offset within `id_switch_max_lateral_jump_m`) — an id
//!    switch. A nearer target (ghost, flicker of a neighbour) interrupting the lead for less than `ghost_max_s`
//!    while the lead stays in the frame is absorbed: what counts as a dropout is the time neither track was
//!    seen at all.
//!
//! Inside a segment the lead's row at each sample is the candidate's, or in a bridged stretch the row of the
//! segment's current track in the frame (a ghost may have been nearer while the lead was still seen), else none.

use super::EventSettings;
use super::align::{Alignment, TIME_EPS};
use crate::ingest::TargetChannel;

/// One lead segment: ego samples `first..=last` following one (debounced) lead.
#[derive(Debug, Clone, PartialEq)]
pub struct LeadSegment {
    /// First ego sample.
    pub first: usize,
    /// Last ego sample.
    pub last: usize,
    /// Track id at the start.
    pub first_id: i64,
    /// Per ego sample `first..=last`: the lead's target row, none where it was not seen.
    pub rows: Vec<Option<usize>>,
    /// Number of id switches bridged.
    pub id_switches: usize,
}

#[derive(Debug, Clone)]
struct Run {
    first: usize,
    last: usize,
    id: i64,
    rows: Vec<usize>,
}

/// Whether row `r` is ahead of the ego or overlapping it: dx > −(L_ego + L_target) (a gap ≤ 0 down to that is
/// an overlap and stays a lead; farther back the target is behind the ego, never a lead).
pub fn in_lead_zone(targets: &TargetChannel, r: usize, s: &EventSettings) -> bool {
    let len = targets
        .length
        .as_ref()
        .and_then(|l| l.get(r).copied())
        .filter(|l| l.is_finite() && *l > 0.0)
        .unwrap_or(s.default_target_length_m);
    let dx = targets.dx[r];
    dx.is_finite() && dx > -(s.ego_length_m + len)
}

/// The candidate row per ego sample (see module docs).
pub fn candidates(al: &Alignment, targets: &TargetChannel, adas: &[bool], s: &EventSettings) -> Vec<Option<usize>> {
    al.frame_of
        .iter()
        .enumerate()
        .map(|(i, f)| {
            if adas.get(i).copied().unwrap_or(false) {
                return None;
            }
            let frame = al.frames.get((*f)?)?;
            let lane = al.lane.get(i)?;
            let mut best: Option<usize> = None;
            for r in frame.rows.clone() {
                let (dx, dy) = (targets.dx[r], targets.dy[r]);
                if !(in_lead_zone(targets, r, s) && dy.is_finite() && targets.vx_rel[r].is_finite()) {
                    continue;
                }
                if !lane.contains(dy) {
                    continue;
                }
                best = match best {
                    Some(b) if (targets.dx[b], targets.id[b]) <= (dx, targets.id[r]) => Some(b),
                    _ => Some(r),
                };
            }
            best
        })
        .collect()
}

fn runs(cand: &[Option<usize>], targets: &TargetChannel) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    for (i, c) in cand.iter().enumerate() {
        let Some(r) = *c else { continue };
        let id = targets.id[r];
        match out.last_mut() {
            Some(run) if run.id == id && run.last + 1 == i => {
                run.last = i;
                run.rows.push(r);
            }
            _ => out.push(Run { first: i, last: i, id, rows: vec![r] }),
        }
    }
    out
}

/// Lead segments of a trip. `t` = ego time, `dt` = nominal ego sample period, `adas` = per-sample flag.
pub fn segments(
    t: &[f64],
    dt: f64,
    al: &Alignment,
    targets: &TargetChannel,
    adas: &[bool],
    s: &EventSettings,
) -> Vec<LeadSegment> {
    let cand = candidates(al, targets, adas, s);
    let runs = runs(&cand, targets);
    // Prefix count of ADAS samples, so "any ADAS between" is O(1).
    let mut adas_before = vec![0usize; t.len() + 1];
    for i in 0..t.len() {
        adas_before[i + 1] = adas_before[i] + usize::from(adas.get(i).copied().unwrap_or(false));
    }
    let gap = |end: usize, start: usize| t[start] - t[end] - dt;
    // Time in the stretch between two runs where neither track was in the frame at all (a real dropout, as
    // opposed to being hidden behind a nearer ghost).
    let unseen = |prev: &Run, next: &Run| -> f64 {
        let hidden = (prev.last + 1..next.first)
            .filter(|&i| row_of(al, targets, i, prev.id, s).is_none() && row_of(al, targets, i, next.id, s).is_none())
            .count();
        hidden as f64 * dt
    };
    let window = s.bridge_s.max(s.ghost_max_s);
    let continues = |prev: &Run, next: &Run| -> bool {
        let (e, st) = (prev.last, next.first);
        if adas_before[st] - adas_before[e + 1] > 0 || gap(e, st) >= window - TIME_EPS {
            return false;
        }
        if unseen(prev, next) >= s.bridge_s - TIME_EPS {
            return false;
        }
        if prev.id == next.id {
            return true;
        }
        let (Some(&re), Some(&rs)) = (prev.rows.last(), next.rows.first()) else { return false };
        let elapsed = t[st] - t[e];
        let predicted = targets.dx[re] + targets.vx_rel[re] * elapsed;
        (targets.dx[rs] - predicted).abs() <= s.id_switch_max_gap_jump_m
            && (targets.vx_rel[rs] - targets.vx_rel[re]).abs() <= s.id_switch_max_speed_jump_mps
            && (targets.dy[rs] - targets.dy[re]).abs() <= s.id_switch_max_lateral_jump_m
    };

    // Chains of run indices.
    let mut chains: Vec<Vec<usize>> = Vec::new();
    let mut i = 0;
    while i < runs.len() {
        if let Some(chain) = chains.last_mut() {
            let Some(&li) = chain.last() else { break };
            let last = &runs[li];
            // The next run, or one shortly after it (runs in between are ghosts / flicker), continues the lead.
            let next = (i..runs.len())
                .take_while(|&j| gap(last.last, runs[j].first) < window - TIME_EPS)
                .find(|&j| continues(last, &runs[j]));
            if let Some(j) = next {
                chain.push(j);
                i = j + 1;
                continue;
            }
        }
        chains.push(vec![i]);
        i += 1;
    }

    chains
        .into_iter()
        .filter_map(|chain| {
            let (&a, &b) = (chain.first()?, chain.last()?);
            let (first, last) = (runs[a].first, runs[b].last);
            let mut rows = vec![None; last - first + 1];
            let mut id_switches = 0;
            for (k, &ri) in chain.iter().enumerate() {
                let run = &runs[ri];
                for (off, &r) in run.rows.iter().enumerate() {
                    rows[run.first + off - first] = Some(r);
                }
                if let Some(&next) = chain.get(k + 1) {
                    let nrun = &runs[next];
                    if nrun.id != run.id {
                        id_switches += 1;
                    }
                    // Bridged stretch: the old track if still in the frame, else the new one.
                    for i in run.last + 1..nrun.first {
                        rows[i - first] =
                            row_of(al, targets, i, run.id, s).or_else(|| row_of(al, targets, i, nrun.id, s));
                    }
                }
            }
            Some(LeadSegment { first, last, first_id: runs[a].id, rows, id_switches })
        })
        .collect()
}

/// The row of track `id` in the frame aligned to ego sample `i`.
fn row_of(al: &Alignment, targets: &TargetChannel, i: usize, id: i64, s: &EventSettings) -> Option<usize> {
    let frame = al.frames.get((*al.frame_of.get(i)?)?)?;
    frame.rows.clone().find(|&r| targets.id[r] == id && in_lead_zone(targets, r, s))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::events::align::align;
    use crate::ingest::TargetClass;

    /// A target channel from (t, id, dx, dy, vx_rel) rows.
    pub(crate) fn targets(rows: &[(f64, i64, f64, f64, f64)]) -> TargetChannel {
        TargetChannel {
            t: rows.iter().map(|r| r.0).collect(),
            id: rows.iter().map(|r| r.1).collect(),
            class: vec![TargetClass::Car; rows.len()],
            dx: rows.iter().map(|r| r.2).collect(),
            dy: rows.iter().map(|r| r.3).collect(),
            vx_rel: rows.iter().map(|r| r.4).collect(),
            ax_rel: None,
            width: None,
            length: None,
        }
    }

    fn run_segments(ego_t: &[f64], tg: &TargetChannel, adas: &[bool]) -> Vec<LeadSegment> {
        let al = align(ego_t, &tg.t, None, 0.15, 3.5);
        segments(ego_t, 0.1, &al, tg, adas, &EventSettings::default())
    }

    fn time(n: usize) -> Vec<f64> {
        (0..n).map(|i| i as f64 * 0.1).collect()
    }

    #[test]
    fn nearest_in_lane_wins() {
        let tg = targets(&[(0.0, 1, 30.0, 0.2, 0.0), (0.0, 2, 20.0, 3.0, 0.0), (0.0, 3, 25.0, -1.0, 0.0)]);
        let al = align(&[0.0], &tg.t, None, 0.15, 3.5);
        // id 2 is nearer but in the left lane (dy 3 > 1.75); id 3 is the nearest in lane.
        assert_eq!(candidates(&al, &tg, &[false], &EventSettings::default()), vec![Some(2)]);
        assert_eq!(candidates(&al, &tg, &[true], &EventSettings::default()), vec![None]);
    }

    #[test]
    fn an_overlapped_lead_stays_the_lead_and_a_car_behind_never_is() {
        // id 1 closes from 10 m to an overlap of −3 m (its rear level with the ego's middle); id 2 is 12 m behind
        // the ego's front in the lane (dx ≤ −(4.5 + 4.5)): never a lead.
        let ego = time(50);
        let mut rows = Vec::new();
        for &t in &ego {
            rows.push((t, 1, 10.0 - 2.6 * t, 0.1, -2.6));
            rows.push((t, 2, -12.0, 0.0, 0.0));
        }
        let tg = targets(&rows);
        let segs = run_segments(&ego, &tg, &[false; 50]);
        assert_eq!(segs.len(), 1, "{segs:?}");
        assert_eq!((segs[0].first, segs[0].last, segs[0].first_id), (0, 49, 1));
        assert!(segs[0].rows.iter().all(|r| r.is_some_and(|r| tg.id[r] == 1)));
        // The measures of an overlap say danger: TTC 0, TM −∞.
        let m = crate::events::measures::measures(-0.5, 10.0, -2.6, &EventSettings::default().kinematics());
        assert_eq!((m.ttc, m.ittc, m.tm, m.thw), (0.0, f64::INFINITY, f64::NEG_INFINITY, 0.0));
    }

    #[test]
    fn id_switch_and_short_dropout_are_bridged() {
        // 10 s at 10 Hz, lead at 20 m closing at 0.5 m/s; id 7 → 8 at 4.0 s; no target 6.0–6.2 s (0.2 s missing).
        let ego = time(100);
        let mut rows = Vec::new();
        for (i, &t) in ego.iter().enumerate() {
            rows.push((t, 50, 40.0, 3.5, 0.0)); // a neighbour keeps the frames present
            if (61..=62).contains(&i) {
                continue;
            }
            let id = if t < 4.0 - 1e-9 { 7 } else { 8 };
            rows.push((t, id, 20.0 - 0.5 * t, 0.1, -0.5));
        }
        let segs = run_segments(&ego, &targets(&rows), &[false; 100]);
        assert_eq!(segs.len(), 1, "{segs:?}");
        assert_eq!((segs[0].first, segs[0].last, segs[0].first_id, segs[0].id_switches), (0, 99, 7, 1));
        assert_eq!(segs[0].rows[61], None);
    }

    #[test]
    fn long_dropout_splits_and_jump_is_a_new_lead() {
        let ego = time(100);
        let mut rows = Vec::new();
        for (i, &t) in ego.iter().enumerate() {
            rows.push((t, 50, 40.0, 3.5, 0.0));
            if (30..=33).contains(&i) {
                continue; // 0.4 s missing: not bridged
            }
            // at 7.0 s a different car 15 m farther replaces the lead: not an id switch
            let (id, dx) = if i < 70 { (1, 20.0) } else { (2, 35.0) };
            rows.push((t, id, dx, 0.0, 0.0));
        }
        let segs = run_segments(&ego, &targets(&rows), &[false; 100]);
        let spans: Vec<_> = segs.iter().map(|s| (s.first, s.last)).collect();
        assert_eq!(spans, vec![(0, 29), (34, 69), (70, 99)]);
    }

    #[test]
    fn ghost_nearer_than_lead_is_absorbed() {
        // A ghost at 5 m for 0.2 s (two samples) while the lead at 25 m stays in the frame.
        let ego = time(80);
        let mut rows = Vec::new();
        for (i, &t) in ego.iter().enumerate() {
            rows.push((t, 3, 25.0, 0.0, 0.0));
            if i == 40 || i == 41 {
                rows.push((t, 99, 5.0, 0.3, -10.0));
            }
        }
        let segs = run_segments(&ego, &targets(&rows), &[false; 80]);
        assert_eq!(segs.len(), 1);
        assert_eq!(segs[0].first_id, 3);
        // In the bridged stretch the series shows the lead, not the ghost.
        let tg = targets(&rows);
        let r = segs[0].rows[40].map(|r| tg.id[r]);
        assert_eq!(r, Some(3));
    }

    #[test]
    fn ghost_longer_than_bridge_but_lead_still_seen() {
        // A synth-like ghost of 5 camera frames (0.4 s at 10 Hz here) nearer than the lead: the lead was seen all
        // along, so this is no dropout and the episode is not split.
        let ego = time(80);
        let mut rows = Vec::new();
        for (i, &t) in ego.iter().enumerate() {
            if (40..44).contains(&i) {
                rows.push((t, 99, 8.0, -0.5, 2.0));
            }
            rows.push((t, 3, 25.0, 0.0, 0.0));
        }
        let segs = run_segments(&ego, &targets(&rows), &[false; 80]);
        assert_eq!(segs.len(), 1, "{segs:?}");
        // Gone for 0.4 s instead (not seen at all): split.
        let mut rows = Vec::new();
        for (i, &t) in ego.iter().enumerate() {
            if !(40..44).contains(&i) {
                rows.push((t, 3, 25.0, 0.0, 0.0));
            }
            rows.push((t, 50, 40.0, 3.5, 0.0)); // keeps the frames present
        }
        assert_eq!(run_segments(&ego, &targets(&rows), &[false; 80]).len(), 2);
    }

    #[test]
    fn adas_is_a_hard_break() {
        let ego = time(100);
        let rows: Vec<_> = ego.iter().map(|&t| (t, 1, 20.0, 0.0, 0.0)).collect();
        let mut adas = vec![false; 100];
        adas[50] = true; // even one sample is never bridged
        let segs = run_segments(&ego, &targets(&rows), &adas);
        let spans: Vec<_> = segs.iter().map(|s| (s.first, s.last)).collect();
        assert_eq!(spans, vec![(0, 49), (51, 99)]);
    }
}
