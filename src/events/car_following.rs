//! Car-following episodes (SPEC "Car-following episode"; paper 3.2): a debounced lead segment ([`super::lead`])
//! lasting at least `min_episode_s` (5 s). ADAS-active samples break segments, so no episode contains one.
//!
//! The episode's braking onset is the onset of its strongest braking phase (largest peak deceleration; the
//! earliest among equals) whose onset lies inside the episode: for a dangerous episode that is the driver's
//! reaction to the danger, not an earlier light touch of the pedal.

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

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(first: usize, last: usize) -> LeadSegment {
        LeadSegment { first, last, first_id: 1, rows: vec![None; last - first + 1], id_switches: 0 }
    }

    fn phase(t: f64, peak: f64) -> BrakingPhase {
        BrakingPhase { onset_t: t, onset_idx: 0, end_idx: 0, peak_decel: peak }
    }

    #[test]
    fn five_second_minimum() {
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.1).collect();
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
}
