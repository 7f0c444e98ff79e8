//! Counting alarms over car-following time (pure: series in, alarms and exposure out).
//!
//! **Exposure.** A sample of a car-following series ([`crate::events::following`]) counts when its gap, ego speed
//! and lead speed are measured (finite), the ego is moving (`v ≥` [`MIN_SPEED_MPS`]), it lies in no excluded span
//! (a dangerous event's window: the driver's own hard braking is what the thresholds are meant to warn of, not a
//! false alarm) and it is not ADAS time (the series never hold ADAS samples: they end a lead segment). Each
//! counted sample stands for the series' nominal sample period `dt` (median step): exposure time = counted × dt,
//! distance = Σ v·dt.
//!
//! **Alarms.** With a calibration's [`RiskAssessor`] every counted sample gets its risk level RL (eqs. 5–7; an
//! overlap is RL3). An *RL ≥ k alarm* (k = 1, 2, 3) is a maximal run of counted samples at RL ≥ k; two runs
//! separated by less than `bridge_s` (the dropout bridge of event extraction, `[events] bridge_s`) of samples
//! below k or not counted are one alarm, as one warning would not be issued twice within a sensor dropout. An
//! alarm's speed band is that of its first sample; every value listed with it is at its first sample.

use crate::events::EventSeries;
use takeover::Calibration;
use takeover::risk::{Lead, Level, RiskAssessor};

/// Below this ego speed a sample is not counted, m/s: standstill queues would otherwise fill the exposure with
/// time in which no forward-collision warning is meant to act (the paper's car-following events are at speed).
pub const MIN_SPEED_MPS: f64 = 1.0;

/// One alarm: a run of RL ≥ `level` (see the module docs).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Alarm {
    /// Trip id.
    pub trip: String,
    /// The car-following episode (1-based, in time order).
    pub episode: u32,
    /// k of RL ≥ k.
    pub level: usize,
    /// Highest level reached in the alarm.
    pub peak_level: usize,
    /// Time of the first sample at RL ≥ k, s.
    pub t_start: f64,
    /// Time of the last, s.
    pub t_end: f64,
    /// Ego speed at the start, m/s.
    pub v: f64,
    /// Gap at the start, m.
    pub gap: f64,
    /// TTC at the start, s (+∞ when opening).
    pub ttc: f64,
    /// Time margin at the start, s.
    pub tm: f64,
}

/// Exposure and alarms of one series set (one trip) under one calibration.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TripCount {
    /// Counted samples' time, s.
    pub exposure_s: f64,
    /// Counted distance, m.
    pub distance_m: f64,
    /// Exposure time per speed band (the bands' order), s.
    pub band_exposure_s: Vec<f64>,
    /// The alarms, by level then time.
    pub alarms: Vec<Alarm>,
}

/// Nominal sample period of a series: the median positive step (0.1 s with fewer than two samples).
fn nominal_dt(t: &[f64]) -> f64 {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).filter(|x| x.is_finite() && *x > 0.0).collect();
    if d.is_empty() {
        return 0.1;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// The band of speed `v` for band lower edges `edges` (ascending, the first 0): the last edge ≤ v.
pub fn band_of(v: f64, edges: &[f64]) -> usize {
    edges.iter().rposition(|&e| v >= e).unwrap_or(0)
}

/// Counts exposure and alarms of `series` (one trip's car-following episodes) under `cal`; samples whose time
/// lies in one of `excluded` (closed spans, s) are not counted.
pub fn count_trip(
    series: &[EventSeries],
    excluded: &[(f64, f64)],
    cal: &Calibration,
    bridge_s: f64,
    band_edges: &[f64],
) -> TripCount {
    let assessor = RiskAssessor::new(cal);
    let mut out = TripCount { band_exposure_s: vec![0.0; band_edges.len()], ..Default::default() };
    for s in series {
        let dt = nominal_dt(&s.t);
        let n = s.t.len().min(s.gap.len()).min(s.v_host.len()).min(s.v_target.len());
        // Per sample: the level when counted, None when not.
        let levels: Vec<Option<(Level, f64, f64)>> = (0..n)
            .map(|i| {
                let (t, gap, v, vt) = (s.t[i], s.gap[i], s.v_host[i], s.v_target[i]);
                let measured = t.is_finite() && gap.is_finite() && v.is_finite() && vt.is_finite();
                if !measured || v < MIN_SPEED_MPS || excluded.iter().any(|&(a, b)| t >= a && t <= b) {
                    return None;
                }
                let a = assessor.assess(Lead::from_gap(gap), v, vt);
                Some((a.rl, a.ittc, a.tm))
            })
            .collect();
        for (i, l) in levels.iter().enumerate() {
            if l.is_some() {
                out.exposure_s += dt;
                out.distance_m += s.v_host[i] * dt;
                out.band_exposure_s[band_of(s.v_host[i], band_edges)] += dt;
            }
        }
        for k in 1..=3 {
            out.alarms.extend(runs(s, &levels, k, bridge_s));
        }
    }
    out.alarms.sort_by(|a, b| a.level.cmp(&b.level).then(a.t_start.total_cmp(&b.t_start)));
    out
}

/// The RL ≥ k alarms of one series.
fn runs(s: &EventSeries, levels: &[Option<(Level, f64, f64)>], k: usize, bridge_s: f64) -> Vec<Alarm> {
    let at = |i: usize| levels[i].filter(|(l, _, _)| l.index() >= k);
    let mut out: Vec<Alarm> = Vec::new();
    let mut last_on: Option<usize> = None;
    for i in 0..levels.len() {
        let Some((l, ittc, tm)) = at(i) else { continue };
        let joins = last_on.is_some_and(|j| s.t[i] - s.t[j] < bridge_s + 1e-9) && !out.is_empty();
        if let (true, Some(a)) = (joins, out.last_mut()) {
            a.t_end = s.t[i];
            a.peak_level = a.peak_level.max(l.index());
        } else {
            out.push(Alarm {
                trip: s.trip.clone(),
                episode: s.event_id,
                level: k,
                peak_level: l.index(),
                t_start: s.t[i],
                t_end: s.t[i],
                v: s.v_host[i],
                gap: s.gap[i],
                ttc: if ittc > 0.0 { 1.0 / ittc } else { f64::INFINITY },
                tm,
            });
        }
        last_on = Some(i);
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn series(v: f64, gaps: &[(f64, f64)], n: usize) -> EventSeries {
        // 10 Hz; each sample i gets (gap, v_target) from the schedule entry covering it.
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
        let pick = |i: usize| gaps[(i * gaps.len()) / n];
        EventSeries {
            trip: "a".into(),
            event_id: 1,
            t: t.clone(),
            v_host: vec![v; n],
            a_host: vec![0.0; n],
            v_target: (0..n).map(|i| pick(i).1).collect(),
            gap: (0..n).map(|i| pick(i).0).collect(),
            ittc: vec![f64::NAN; n],
            tm: vec![f64::NAN; n],
            thw: vec![f64::NAN; n],
            dy: vec![0.0; n],
        }
    }

    #[test]
    fn an_overlap_is_an_rl3_alarm_and_a_gap_shorter_than_the_bridge_joins_two_runs() {
        // 30 m/s ego, 20 m gap; lead at 38 m/s (opening: RL0) except 0.1 s dips of the gap to an overlap.
        let n = 100;
        let mut s = series(30.0, &[(20.0, 38.0)], n);
        for i in [30, 32, 60] {
            s.gap[i] = -0.1; // an overlap: RL3 whatever the calibration
        }
        let c = count_trip(&[s], &[], &Calibration::paper(), 0.3, &[0.0, 10.0, 20.0, 30.0]);
        assert!((c.exposure_s - 10.0).abs() < 1e-9, "{}", c.exposure_s);
        assert!((c.distance_m - 300.0).abs() < 1e-6);
        let bands = &c.band_exposure_s;
        assert!(bands[..3].iter().all(|&x| x == 0.0) && (bands[3] - 10.0).abs() < 1e-9, "{bands:?}");
        // Samples 30 and 32 (0.2 s apart < 0.3 s bridge) are one alarm, 60 another; at every level.
        let starts: Vec<(usize, f64, f64)> = c.alarms.iter().map(|a| (a.level, a.t_start, a.t_end)).collect();
        assert_eq!(starts.len(), 6, "{starts:?}");
        for k in 1..=3 {
            let mine: Vec<_> = starts.iter().filter(|x| x.0 == k).collect();
            assert!((mine[0].1 - 3.0).abs() < 1e-9 && (mine[0].2 - 3.2).abs() < 1e-9, "{mine:?}");
            assert!((mine[1].1 - 6.0).abs() < 1e-9);
        }
        // Excluded span and slow samples do not count.
        let mut s = series(30.0, &[(20.0, 38.0)], n);
        s.gap[30] = -0.1;
        s.v_host[90..].iter_mut().for_each(|v| *v = 0.5);
        let c = count_trip(&[s], &[(2.5, 3.5)], &Calibration::paper(), 0.3, &[0.0]);
        assert!(c.alarms.is_empty());
        assert!((c.exposure_s - (100.0 - 11.0 - 10.0) * 0.1).abs() < 1e-9, "{}", c.exposure_s);
    }

    #[test]
    fn bands_take_the_last_edge_below() {
        let e = [0.0, 10.0, 20.0];
        assert_eq!(band_of(0.0, &e), 0);
        assert_eq!(band_of(9.99, &e), 0);
        assert_eq!(band_of(10.0, &e), 1);
        assert_eq!(band_of(45.0, &e), 2);
    }
}
