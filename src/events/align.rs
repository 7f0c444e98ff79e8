//! Multi-rate alignment (docs/data-format.md: channels run at different rates and are aligned to the
//! nearest sample within a tolerance, default 0.15 s).
//!
//! The ego channel is the time base. For every ego sample we look up the nearest target *frame* (all target
//! rows sharing one time stamp) and the nearest lane sample, each only when within `align_tolerance_s`.
//! Without a lane sample (no lanes at all, none near in time, or an implausible one) the lane is the default
//! lane centred on the ego with `default_lane_width_m`.

use std::ops::Range;

/// Slack for comparing times that went through decimal text (0.65 − 0.5 is not exactly 0.15), s.
pub const TIME_EPS: f64 = 1e-9;

/// All target rows with one time stamp.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Time stamp, s.
    pub t: f64,
    /// Rows of the target channel.
    pub rows: Range<usize>,
}

/// Where a channel's time is not usable (row index into that channel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeProblem {
    /// Row (0-based data row) where the problem is.
    pub row: usize,
    /// Time of the previous row (NaN when the problem is a non-finite time).
    pub t_prev: f64,
    /// Time of this row.
    pub t: f64,
}

/// Check that `t` is finite and strictly increasing (`strict`) or non-decreasing.
pub fn check_time(t: &[f64], strict: bool) -> Result<(), TimeProblem> {
    let mut prev = f64::NEG_INFINITY;
    for (row, &x) in t.iter().enumerate() {
        if !x.is_finite() {
            return Err(TimeProblem { row, t_prev: prev, t: x });
        }
        if x < prev || (strict && x == prev) {
            return Err(TimeProblem { row, t_prev: prev, t: x });
        }
        prev = x;
    }
    Ok(())
}

/// Group rows of a non-decreasing time column into frames.
pub fn frames(t: &[f64]) -> Vec<Frame> {
    let mut out: Vec<Frame> = Vec::new();
    let mut start = 0;
    for i in 1..=t.len() {
        if i == t.len() || t[i] != t[start] {
            out.push(Frame { t: t[start], rows: start..i });
            start = i;
        }
    }
    out
}

/// For each query time (non-decreasing), the index of the nearest base time (non-decreasing) when it is within
/// `tol`; ties go to the earlier base sample. O(n + m).
pub fn nearest_within(query: &[f64], base: &[f64], tol: f64) -> Vec<Option<usize>> {
    let mut out = Vec::with_capacity(query.len());
    let mut j = 0usize;
    for &q in query {
        while j + 1 < base.len() && (base[j + 1] - q).abs() < (base[j] - q).abs() {
            j += 1;
        }
        // Base times behind q that are farther than the next one were skipped; the nearest is j.
        let hit = base.get(j).filter(|&&b| (b - q).abs() <= tol + TIME_EPS).map(|_| j);
        out.push(hit);
    }
    out
}

/// The ego lane at one ego sample: lateral offsets of its lines from the ego centre, left positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lane {
    /// Left line, m.
    pub left: f64,
    /// Right line, m.
    pub right: f64,
    /// Whether it came from the log (false: default lane).
    pub measured: bool,
}

impl Lane {
    /// The default lane centred on the ego.
    pub fn default_centred(width: f64) -> Self {
        Self { left: width / 2.0, right: -width / 2.0, measured: false }
    }
    /// Lane width, m.
    pub fn width(&self) -> f64 {
        self.left - self.right
    }
    /// Whether a lateral position is strictly inside the lane.
    pub fn contains(&self, y: f64) -> bool {
        y > self.right && y < self.left
    }
}

/// Result of aligning one trip to the ego time base.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Alignment {
    /// Target frames.
    pub frames: Vec<Frame>,
    /// Per ego sample: the index into `frames`, when one is within tolerance.
    pub frame_of: Vec<Option<usize>>,
    /// Per ego sample: the ego lane.
    pub lane: Vec<Lane>,
    /// Ego samples whose lane came from the log.
    pub measured_lane_samples: usize,
}

/// Align targets (`target_t`, non-decreasing) and lanes (`lanes` = (t, left, right), strictly increasing) to
/// `ego_t`. Implausible lane samples (non-finite, left ≤ right, or not containing the ego centre) fall back to
/// the default lane.
pub fn align(
    ego_t: &[f64],
    target_t: &[f64],
    lanes: Option<(&[f64], &[f64], &[f64])>,
    tol: f64,
    default_lane_width: f64,
) -> Alignment {
    let frames = frames(target_t);
    let frame_t: Vec<f64> = frames.iter().map(|f| f.t).collect();
    let frame_of = nearest_within(ego_t, &frame_t, tol);
    let default = Lane::default_centred(default_lane_width);
    let mut measured_lane_samples = 0;
    let lane = match lanes {
        Some((lt, left, right)) if !lt.is_empty() => nearest_within(ego_t, lt, tol)
            .into_iter()
            .map(|k| match k {
                Some(k) => {
                    let (l, r) = (left.get(k).copied().unwrap_or(f64::NAN), right.get(k).copied().unwrap_or(f64::NAN));
                    if l.is_finite() && r.is_finite() && l > 0.0 && r < 0.0 {
                        measured_lane_samples += 1;
                        Lane { left: l, right: r, measured: true }
                    } else {
                        default
                    }
                }
                None => default,
            })
            .collect(),
        _ => vec![default; ego_t.len()],
    };
    Alignment { frames, frame_of, lane, measured_lane_samples }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_within_tolerance_multi_rate() {
        // Ego at 20 Hz, targets at 10 Hz with a gap between 0.3 and 0.8 s.
        let ego: Vec<f64> = (0..20).map(|i| i as f64 * 0.05).collect();
        let base = [0.0, 0.1, 0.2, 0.3, 0.8, 0.9];
        let near = nearest_within(&ego, &base, 0.15);
        assert_eq!(near[0], Some(0));
        assert_eq!(near[2], Some(1)); // 0.10
        assert_eq!(near[8], Some(3)); // 0.40 → 0.3 (0.1 away)
        assert_eq!(near[10], None); // 0.50 is 0.2 from 0.3 and 0.3 from 0.8
        assert_eq!(near[13], Some(4)); // 0.65 → 0.8 (0.15 away, within)
        assert_eq!(near[19], Some(5));
    }

    #[test]
    fn frames_group_equal_times() {
        let t = [0.0, 0.0, 0.1, 0.2, 0.2, 0.2];
        let f = frames(&t);
        assert_eq!(f.len(), 3);
        assert_eq!(f[2].rows, 3..6);
        assert!(frames(&[]).is_empty());
    }

    #[test]
    fn time_going_backwards_is_located() {
        let p = check_time(&[0.0, 0.1, 0.2, 0.15, 0.3], true);
        assert_eq!(p, Err(TimeProblem { row: 3, t_prev: 0.2, t: 0.15 }));
        assert!(check_time(&[0.0, 0.0, 0.1], false).is_ok());
        assert!(check_time(&[0.0, 0.0, 0.1], true).is_err());
        assert!(check_time(&[0.0, f64::NAN], false).is_err());
    }

    #[test]
    fn default_lane_when_missing_or_implausible() {
        let ego = [0.0, 0.1, 0.2, 1.0];
        let lt = [0.0, 0.1, 0.2];
        let left = [1.8, f64::NAN, 1.7];
        let right = [-1.6, -1.6, 0.2];
        let a = align(&ego, &[], Some((&lt, &left, &right)), 0.15, 3.5);
        assert_eq!(a.lane[0], Lane { left: 1.8, right: -1.6, measured: true });
        assert_eq!(a.lane[1], Lane::default_centred(3.5));
        assert_eq!(a.lane[2], Lane::default_centred(3.5)); // right line on the wrong side
        assert_eq!(a.lane[3], Lane::default_centred(3.5)); // no lane sample within 0.15 s
        assert_eq!(a.measured_lane_samples, 1);
        assert!(a.frame_of.iter().all(Option::is_none));
    }
}
