//! Car-following episodes and the events cut from them (docs/events.md §4; paper 3.2).
//!
//! An **episode** is a debounced lead segment ([`super::lead`]) lasting at least `min_episode_s` (5 s). ADAS-active
//! samples break segments, so no episode contains one. Episodes of real drives last minutes and hold many
//! brakings, so the events are bounded windows inside them ([`windows`]):
//!
//! - a **braking event** per braking phase whose onset lies in the episode: from `pre_onset_s` (15 s) before
//!   the onset — never before the end of the previous braking phase of the trip nor the episode start — to
//!   `post_onset_s` (5 s) after it, ending earlier at the sample before the next braking onset or at the
//!   episode end (the paper's recorder keeps 15 s before and 5 s after its trigger). It is labelled by its own
//!   braking ([`super::label`]);
//! - **normal windows** of `normal_window_s` (20 s), cut one after another from the calm rest of the episode:
//!   samples outside every braking event window and every braking phase, with no smoothed deceleration beyond
//!   `normal_max_decel_g`. A remainder shorter than the window is dropped, so every normal case spans the same
//!   time as a full braking event and TPR and FPR are counted on comparable windows.

use super::EventSettings;
use super::align::TIME_EPS;
use super::lead::LeadSegment;
use super::onset::BrakingPhase;

/// Lead segments long enough to be episodes.
pub fn episodes(t: &[f64], segments: Vec<LeadSegment>, s: &EventSettings) -> Vec<LeadSegment> {
    segments.into_iter().filter(|g| t[g.last] - t[g.first] >= s.min_episode_s - TIME_EPS).collect()
}

/// Braking phases whose onset lies in `[t0, t1]`.
pub fn phases_within(phases: &[BrakingPhase], t0: f64, t1: f64) -> Vec<BrakingPhase> {
    phases.iter().filter(|p| p.onset_t >= t0 - TIME_EPS && p.onset_t <= t1 + TIME_EPS).copied().collect()
}

/// The strongest phase (largest peak; earliest among equals).
pub fn strongest(phases: &[BrakingPhase]) -> Option<BrakingPhase> {
    phases.iter().fold(None, |best: Option<BrakingPhase>, p| match best {
        Some(b) if b.peak_decel >= p.peak_decel => Some(b),
        _ => Some(*p),
    })
}

/// One car-following event inside an episode: ego samples `first..=last` and, for a braking event, its phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// First ego sample.
    pub first: usize,
    /// Last ego sample.
    pub last: usize,
    /// The braking phase of a braking event; `None` for a normal window.
    pub phase: Option<BrakingPhase>,
}

/// The braking events and normal windows of the episode `first..=last` (see the module docs).
///
/// `phases` are all braking phases of the trip in time order, `a_s` the smoothed ego acceleration. The result is
/// in time order; braking events never share an onset, normal windows overlap nothing.
///
/// `busy` are sample ranges of the trip's cut-ins with whether they hold a braking: braking phases with their
/// onset in one of them belong to that cut-in and get no car-following event here; normal windows never overlap
/// a cut-in and keep `normal_guard_s` from one with a braking, as from every braking window.
pub fn windows(
    t: &[f64],
    a_s: &[f64],
    (first, last): (usize, usize),
    phases: &[BrakingPhase],
    busy: &[(usize, usize, bool)],
    s: &EventSettings,
) -> Vec<Window> {
    let mut out = braking_windows(t, first, last, phases, s);
    out.retain(|w| {
        w.phase
            .is_none_or(|p| !busy.iter().any(|&(a, b, _)| p.onset_t >= t[a] - TIME_EPS && p.onset_t <= t[b] + TIME_EPS))
    });
    let mut blocked: Vec<(usize, usize, bool)> = out.iter().map(|w| (w.first, w.last, true)).collect();
    blocked.extend_from_slice(busy);
    out.extend(normal_windows(t, a_s, first, last, phases, &blocked, s));
    out.sort_by_key(|w| w.first);
    out
}

/// First sample index at or after time `x` (within the rounding tolerance).
fn index_at_or_after(t: &[f64], x: f64) -> usize {
    t.partition_point(|&ti| ti < x - TIME_EPS)
}

/// Last sample index at or before time `x` (within the rounding tolerance); `None` before the first sample.
fn index_at_or_before(t: &[f64], x: f64) -> Option<usize> {
    t.partition_point(|&ti| ti <= x + TIME_EPS).checked_sub(1)
}

fn braking_windows(t: &[f64], first: usize, last: usize, phases: &[BrakingPhase], s: &EventSettings) -> Vec<Window> {
    let (t0, t1) = (t[first], t[last]);
    let mut out = Vec::new();
    for (k, p) in phases.iter().enumerate() {
        if p.onset_t < t0 - TIME_EPS || p.onset_t > t1 + TIME_EPS {
            continue;
        }
        // Start: pre_onset_s before the onset, after the previous phase's last sample, not before the episode.
        let mut lo = index_at_or_after(t, p.onset_t - s.pre_onset_s).max(first);
        if let Some(prev) = k.checked_sub(1).map(|j| phases[j]) {
            lo = lo.max(prev.end_idx + 1);
        }
        // End: post_onset_s after the onset, before the next onset, not after the episode.
        let mut hi = index_at_or_before(t, p.onset_t + s.post_onset_s).unwrap_or(first).min(last);
        if let Some(next) = phases.get(k + 1) {
            if let Some(before_next) = t.partition_point(|&ti| ti < next.onset_t - TIME_EPS).checked_sub(1) {
                hi = hi.min(before_next);
            }
        }
        let lo = lo.min(p.onset_idx.min(last));
        if hi < lo {
            continue;
        }
        out.push(Window { first: lo, last: hi, phase: Some(*p) });
    }
    out
}

fn normal_windows(
    t: &[f64],
    a_s: &[f64],
    first: usize,
    last: usize,
    phases: &[BrakingPhase],
    braking: &[(usize, usize, bool)],
    s: &EventSettings,
) -> Vec<Window> {
    if s.normal_window_s <= 0.0 || last < first {
        return Vec::new();
    }
    let mut calm = vec![true; last - first + 1];
    // Samples lo..=hi (and, when guarded, `normal_guard_s` on either side) are not calm.
    let mut block = |lo: usize, hi: usize, guarded: bool| {
        let guard = if guarded { s.normal_guard_s.max(0.0) } else { 0.0 };
        let lo = index_at_or_after(t, t[lo.min(t.len() - 1)] - guard);
        let hi = index_at_or_before(t, t[hi.min(t.len() - 1)] + guard).unwrap_or(0);
        if hi < first || lo > last {
            return;
        }
        for c in calm.iter_mut().take(hi.min(last) - first + 1).skip(lo.saturating_sub(first)) {
            *c = false;
        }
    };
    for &(lo, hi, guarded) in braking {
        block(lo, hi, guarded);
    }
    for p in phases {
        block(p.onset_idx, p.end_idx.max(p.onset_idx), true);
    }
    let limit = s.normal_max_decel_mps2();
    for (i, c) in calm.iter_mut().enumerate() {
        if a_s.get(first + i).is_some_and(|&a| a < -limit) {
            *c = false;
        }
    }
    let mut out = Vec::new();
    let mut i = 0;
    while i < calm.len() {
        if !calm[i] {
            i += 1;
            continue;
        }
        let start = first + i;
        let end_t = t[start] + s.normal_window_s;
        // Walk forward while calm and inside the window length.
        let mut j = start;
        while j < last && calm[j + 1 - first] && t[j + 1] <= end_t + TIME_EPS {
            j += 1;
        }
        // A full window reached its length: the loop stopped at the length, not at a calm break or the end.
        let full = t[j] >= end_t - TIME_EPS || (j < last && calm[j + 1 - first]);
        if full {
            out.push(Window { first: start, last: j, phase: None });
        }
        i = j + 1 - first;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(first: usize, last: usize) -> LeadSegment {
        LeadSegment { first, last, first_id: 1, rows: vec![None; last - first + 1], id_switches: 0 }
    }

    fn phase(t: f64, peak: f64) -> BrakingPhase {
        BrakingPhase { onset_t: t, onset_idx: 0, end_idx: 0, peak_decel: peak }
    }

    /// A phase on the 0.1 s grid from `t0` to `t1`.
    fn phase_on_grid(t0: f64, t1: f64, peak: f64) -> BrakingPhase {
        BrakingPhase {
            onset_t: t0,
            onset_idx: (t0 * 10.0).round() as usize,
            end_idx: (t1 * 10.0).round() as usize,
            peak_decel: peak,
        }
    }

    fn grid(n: usize) -> Vec<f64> {
        (0..n).map(|i| i as f64 * 0.1).collect()
    }

    #[test]
    fn five_second_minimum() {
        let t = grid(200);
        // 0..49 spans 4.9 s, 60..110 spans exactly 5.0 s.
        let e = episodes(&t, vec![seg(0, 49), seg(60, 110)], &EventSettings::default());
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].first, 60);
    }

    #[test]
    fn strongest_onset_inside() {
        let p = [phase(1.0, 1.5), phase(5.0, 6.0), phase(7.0, 6.0), phase(30.0, 9.0)];
        let inside = phases_within(&p, 0.0, 20.0);
        assert_eq!(inside.len(), 3);
        assert_eq!(strongest(&inside).map(|p| p.onset_t), Some(5.0));
        assert_eq!(strongest(&[]), None);
    }

    /// A 200 s episode on a 10 Hz grid with brakings at 30 s (to 32 s), 40 s (to 41 s) and 150 s (to 153 s).
    #[test]
    fn every_braking_is_a_bounded_event_and_the_calm_rest_is_cut_into_normal_windows() {
        let s = EventSettings::default();
        let t = grid(2001);
        let mut a = vec![0.0; t.len()];
        let ph = [phase_on_grid(30.0, 32.0, 2.0), phase_on_grid(40.0, 41.0, 5.0), phase_on_grid(150.0, 153.0, 1.5)];
        for p in &ph {
            for x in &mut a[p.onset_idx..=p.end_idx] {
                *x = -p.peak_decel;
            }
        }
        let w = windows(&t, &a, (0, 2000), &ph, &[], &s);
        let braking: Vec<_> = w.iter().filter(|w| w.phase.is_some()).collect();
        assert_eq!(braking.len(), 3);
        let span = |w: &Window| (t[w.first], t[w.last]);
        // 30 s: 15 s back; forward 5 s (the next onset at 40 s is later).
        assert_eq!(span(braking[0]), (15.0, 35.0));
        // 40 s: starts after the previous phase's last sample (32.0 s), ends 5 s after.
        let (a0, a1) = span(braking[1]);
        assert!((a0 - 32.1).abs() < 1e-9 && (a1 - 45.0).abs() < 1e-9, "{a0} {a1}");
        assert_eq!(span(braking[2]), (135.0, 155.0));
        for b in &braking {
            assert!(t[b.last] - t[b.first] <= s.pre_onset_s + s.post_onset_s + 1e-9);
        }
        // Normal windows keep normal_guard_s = 5 s from every braking window: calm 0–9.9 s (too short),
        // 50.1–129.9 s (three windows of 20 s), 160.1–200 s (one; 39.9 s hold no second).
        let normal: Vec<_> = w.iter().filter(|w| w.phase.is_none()).map(span).collect();
        assert_eq!(normal.len(), 4, "{normal:?}");
        for (lo, hi) in &normal {
            assert!((hi - lo - 20.0).abs() < 1e-9, "{lo} {hi}");
        }
        assert!((normal[0].0 - 50.1).abs() < 1e-9);
        assert!((normal[3].0 - 160.1).abs() < 1e-9);
        // A cut-in window (busy) owns the phase with its onset inside: no braking event for it, and normal
        // windows keep the guard from the cut-in as well.
        let w = windows(&t, &a, (0, 2000), &ph, &[(1400, 1520, true)], &s);
        let onsets: Vec<f64> = w.iter().filter_map(|w| w.phase.map(|p| p.onset_t)).collect();
        assert_eq!(onsets, vec![30.0, 40.0]);
        let normal: Vec<_> = w.iter().filter(|w| w.phase.is_none()).map(span).collect();
        assert!(normal.iter().all(|(lo, hi)| *hi < 135.0 - 1e-9 || *lo > 157.0 + 1e-9), "{normal:?}");
        // Nothing overlaps a braking phase, and windows are in time order.
        for w in w.windows(2) {
            assert!(w[0].first <= w[1].first);
        }
    }

    /// The drawing of docs/events.md §4, on a 10 Hz grid.
    #[test]
    fn the_drawing_in_docs_events() {
        let s = EventSettings::default();
        let t = grid(1000); // 0.0 … 99.9 s
        let ph = [
            phase_on_grid(6.0, 9.0, 5.0),
            phase_on_grid(60.0, 65.0, 5.0),
            phase_on_grid(72.0, 74.0, 2.0),
            phase_on_grid(96.0, 98.0, 3.0),
        ];
        let mut a = vec![0.0; t.len()];
        for p in &ph {
            a[p.onset_idx..=p.end_idx].iter_mut().for_each(|x| *x = -p.peak_decel);
        }
        let w = windows(&t, &a, (0, 999), &ph, &[], &s);
        let got: Vec<(f64, f64, bool)> = w.iter().map(|w| (t[w.first], t[w.last], w.phase.is_some())).collect();
        let want = [
            (0.0, 11.0, true),   // E1
            (16.1, 36.1, false), // N1 (the calm 11.1–44.9 s less 5 s guards: 16.1–39.9 s holds one 20 s window)
            (45.0, 65.0, true),  // E2
            (65.1, 77.0, true),  // E3: after P2's last sample
            (81.0, 99.9, true),  // E4: to the episode end
        ];
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(&want) {
            assert!((g.0 - w.0).abs() < 1e-9 && (g.1 - w.1).abs() < 1e-9 && g.2 == w.2, "{got:?}");
        }
    }

    #[test]
    fn a_deceleration_beyond_the_normal_limit_breaks_calm_following() {
        let s = EventSettings::default();
        let t = grid(501);
        let mut a = vec![0.0; t.len()];
        a[250] = -3.0; // a spike beyond 0.25 g that is no braking phase (e.g. a bump)
        let w = windows(&t, &a, (0, 500), &[], &[], &s);
        let spans: Vec<_> = w.iter().map(|w| (t[w.first], t[w.last])).collect();
        assert_eq!(spans.len(), 2, "{spans:?}");
        assert!(spans[0].1 < 25.0 && spans[1].0 > 25.0);
    }
}
