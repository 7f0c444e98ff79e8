//! Braking phases and the driver's braking onset (docs/events.md §3; paper 3.2: "the moment when the vehicle
//! starts to decelerate … is defined as the break starting time", 3.3: "the moment when the driver … steps the
//! brake pedal").
//!
//! - With a `brake` signal: a phase is a pedal-on stretch (pedal-on samples ≤ `brake_debounce_s` apart merged); the
//!   onset is its rising edge. Its peak deceleration is the largest smoothed deceleration from the onset until
//!   `brake_peak_tail_s` after release.
//! - Without: acceleration (derived from speed when absent) is smoothed with a centred moving average of
//!   `accel_smoothing_s`; a phase is a stretch with a_s ≤ `phase_accel_mps2` (−0.5) lasting ≥ `phase_min_s`
//!   (0.5 s) whose minimum is ≤ `phase_peak_mps2` (−1.0). Its onset is the −0.5 m/s² crossing (linearly
//!   interpolated), moved back along the monotone descent of a_s to where it was above
//!   `onset_start_accel_mps2`, by at most `onset_backtrack_max_s` (the deceleration ramps up from the pedal
//!   press; the threshold crossing alone lags the onset by the ramp).

use super::EventSettings;
use super::align::TIME_EPS;

/// One braking phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakingPhase {
    /// Onset time, s.
    pub onset_t: f64,
    /// Ego sample nearest the onset (at or after it).
    pub onset_idx: usize,
    /// Last ego sample of the phase.
    pub end_idx: usize,
    /// Peak deceleration, m/s² (positive).
    pub peak_decel: f64,
}

/// Acceleration derived from speed by central differences (one-sided at the ends); NaN where undefined.
pub fn derive_accel(t: &[f64], v: &[f64]) -> Vec<f64> {
    let n = t.len().min(v.len());
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let dt = t[b] - t[a];
            if b > a && dt > 0.0 { (v[b] - v[a]) / dt } else { f64::NAN }
        })
        .collect()
}

/// Centred moving average over a time window of `width` s (NaN samples ignored; NaN where the window holds
/// none). O(n) with prefix sums.
pub fn smooth(t: &[f64], x: &[f64], width: f64) -> Vec<f64> {
    let n = t.len().min(x.len());
    if width <= 0.0 {
        return x[..n].to_vec();
    }
    let mut sum = vec![0.0; n + 1];
    let mut cnt = vec![0usize; n + 1];
    for i in 0..n {
        let ok = x[i].is_finite();
        sum[i + 1] = sum[i] + if ok { x[i] } else { 0.0 };
        cnt[i + 1] = cnt[i] + usize::from(ok);
    }
    let half = width / 2.0 + TIME_EPS;
    let (mut lo, mut hi) = (0usize, 0usize);
    (0..n)
        .map(|i| {
            while t[i] - t[lo] > half {
                lo += 1;
            }
            while hi < n && t[hi] - t[i] <= half {
                hi += 1;
            }
            let c = cnt[hi] - cnt[lo];
            if c == 0 { f64::NAN } else { (sum[hi] - sum[lo]) / c as f64 }
        })
        .collect()
}

fn peak(a_s: &[f64], from: usize, to: usize) -> f64 {
    a_s.get(from..=to.min(a_s.len().saturating_sub(1)))
        .unwrap_or(&[])
        .iter()
        .filter(|x| x.is_finite())
        .fold(0.0_f64, |m, &x| m.max(-x))
}

/// Braking phases from the brake pedal (see module docs). `a_s` is the smoothed acceleration.
pub fn phases_from_brake(t: &[f64], brake: &[bool], a_s: &[f64], s: &EventSettings) -> Vec<BrakingPhase> {
    let n = t.len().min(brake.len());
    // Pedal-on runs (first, last) that start with a rising edge.
    let mut runs: Vec<(usize, usize, bool)> = Vec::new();
    for i in 0..n {
        if !brake[i] {
            continue;
        }
        match runs.last_mut() {
            Some(r) if r.1 + 1 == i => r.1 = i,
            Some(r) if t[i] - t[r.1] <= s.brake_debounce_s + TIME_EPS => r.1 = i,
            _ => runs.push((i, i, i > 0)),
        }
    }
    runs.into_iter()
        .filter(|r| r.2)
        .map(|(first, last, _)| {
            let tail_end = (last..n).take_while(|&j| t[j] - t[last] <= s.brake_peak_tail_s + TIME_EPS).last();
            BrakingPhase {
                onset_t: t[first],
                onset_idx: first,
                end_idx: last,
                peak_decel: peak(a_s, first, tail_end.unwrap_or(last)),
            }
        })
        .collect()
}

/// Braking phases from smoothed acceleration `a_s` (see module docs).
pub fn phases_from_accel(t: &[f64], a_s: &[f64], s: &EventSettings) -> Vec<BrakingPhase> {
    let n = t.len().min(a_s.len());
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        if a_s[i].is_nan() || a_s[i] > s.phase_accel_mps2 {
            i += 1;
            continue;
        }
        let first = i;
        while i < n && a_s[i] <= s.phase_accel_mps2 {
            i += 1;
        }
        let last = i - 1;
        let min = a_s[first..=last].iter().fold(f64::INFINITY, |m, &x| m.min(x));
        // A phase that starts at the first sample has no observed start: not an onset.
        if first == 0 || t[last] - t[first] < s.phase_min_s - TIME_EPS || min > s.phase_peak_mps2 {
            continue;
        }
        // Interpolated threshold crossing between first−1 and first.
        let (a0, a1) = (a_s[first - 1], a_s[first]);
        let mut onset_t = if a0.is_finite() && a0 > a1 {
            t[first - 1] + (a0 - s.phase_accel_mps2) / (a0 - a1) * (t[first] - t[first - 1])
        } else {
            t[first]
        };
        let mut onset_idx = first;
        if s.onset_backtrack_max_s > 0.0 {
            let mut j = first;
            while j > 0
                && a_s[j - 1].is_finite()
                && a_s[j - 1] > a_s[j]
                && a_s[j] < s.onset_start_accel_mps2
                && t[first] - t[j - 1] <= s.onset_backtrack_max_s + TIME_EPS
            {
                j -= 1;
            }
            if j < first {
                // j is the first sample back at/above the start level (crossing between j and j+1), or where the
                // descent began, or the look-back limit.
                let start = s.onset_start_accel_mps2;
                let (aj, an) = (a_s[j], a_s[j + 1]);
                if aj >= start && aj > an {
                    onset_t = t[j] + (aj - start) / (aj - an) * (t[j + 1] - t[j]);
                    onset_idx = j + 1;
                } else {
                    onset_t = t[j];
                    onset_idx = j;
                }
            }
        }
        out.push(BrakingPhase { onset_t, onset_idx, end_idx: last, peak_decel: -min });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 100 Hz, cruise, then the driver brakes at `t_on` with a jerk-limited ramp (jerk `j`) to `a_min`, held.
    fn ramp(t_on: f64, j: f64, a_min: f64, hold_s: f64) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        let ramp_s = -a_min / j;
        let a = t
            .iter()
            .map(|&x| if x < t_on || x > t_on + ramp_s + hold_s { 0.0 } else { (-j * (x - t_on)).max(a_min) })
            .collect();
        (t, a)
    }

    #[test]
    fn accel_onset_within_a_few_centiseconds() {
        // Jerk 8 m/s³ to −4 m/s²: the −0.5 crossing alone lags the true onset (3.0 s) by 0.0625 s plus smoothing;
        // the backtrack recovers most of it.
        let s = EventSettings::default();
        let (t, a) = ramp(3.0, 8.0, -4.0, 1.0);
        let a_s = smooth(&t, &a, s.accel_smoothing_s);
        let p = phases_from_accel(&t, &a_s, &s);
        assert_eq!(p.len(), 1);
        assert!((p[0].onset_t - 3.0).abs() < 0.05, "{p:?}");
        assert!((p[0].peak_decel - 4.0).abs() < 1e-9);
    }

    #[test]
    fn short_or_weak_phases_are_not_onsets() {
        let s = EventSettings::default();
        // 0.3 s of −2 m/s²: too short.
        let t: Vec<f64> = (0..500).map(|i| i as f64 * 0.01).collect();
        let a: Vec<f64> = t.iter().map(|&x| if (2.0..2.3).contains(&x) { -2.0 } else { 0.0 }).collect();
        assert!(phases_from_accel(&t, &a, &s).is_empty());
        // 2 s at −0.8 m/s²: long, but the peak never reaches −1.0.
        let a: Vec<f64> = t.iter().map(|&x| if (1.0..3.0).contains(&x) { -0.8 } else { 0.0 }).collect();
        assert!(phases_from_accel(&t, &a, &s).is_empty());
    }

    #[test]
    fn brake_rising_edge_with_debounce_and_peak_tail() {
        let s = EventSettings::default();
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
        // pedal on 2.0–3.0, bounce off 3.1, on 3.2–4.0; on from the first sample (no rising edge) 0.0–0.5.
        let brake: Vec<bool> =
            t.iter().enumerate().map(|(i, _)| i <= 5 || (20..=30).contains(&i) || (32..=40).contains(&i)).collect();
        let a: Vec<f64> = (0..100)
            .map(|i| {
                if i == 43 {
                    -5.0
                } else if (20..=40).contains(&i) {
                    -2.0
                } else {
                    0.0
                }
            })
            .collect();
        let p = phases_from_brake(&t, &brake, &a, &s);
        assert_eq!(p.len(), 1, "{p:?}");
        assert_eq!((p[0].onset_idx, p[0].end_idx), (20, 40));
        assert!((p[0].onset_t - 2.0).abs() < 1e-12);
        assert_eq!(p[0].peak_decel, 5.0); // 0.3 s after release, inside the 0.5 s tail
    }

    #[test]
    fn derived_accel_and_smoothing() {
        let t = [0.0, 0.1, 0.2, 0.3];
        let v = [10.0, 9.9, 9.7, 9.4];
        let a = derive_accel(&t, &v);
        assert!((a[0] + 1.0).abs() < 1e-9 && (a[1] + 1.5).abs() < 1e-9 && (a[3] + 3.0).abs() < 1e-9);
        let sm = smooth(&t, &[1.0, f64::NAN, 3.0, 5.0], 0.2);
        assert_eq!(sm, vec![1.0, 2.0, 4.0, 4.0]);
    }
}
