//! Per-sample risk measures of an event and their minima. The definitions are `takeover::risk` (TTC, 1/TTC,
//! THW, TM of eq. 3) — called here, never re-implemented.
//!
//! From the aligned target row: gap D = dx, v_h = ego speed, v_t = v_h + vx_rel. Samples where the lead was not
//! seen are NaN in the series and ignored by the minima.

use crate::events::model::EventSeries;
use crate::ingest::TargetChannel;
use takeover::calibration::Kinematics;
use takeover::risk;

/// The measures of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measures {
    /// Gap D, m.
    pub gap: f64,
    /// Host speed, m/s.
    pub v_host: f64,
    /// Target speed, m/s.
    pub v_target: f64,
    /// TTC, s (+∞ when not closing).
    pub ttc: f64,
    /// Signed 1/TTC, s⁻¹.
    pub ittc: f64,
    /// TM (eq. 3), s.
    pub tm: f64,
    /// THW, s.
    pub thw: f64,
}

/// Measures from gap, host speed and relative speed (target − host).
///
/// A gap ≤ 0 is an **overlap** (the lead's rear is level with or behind the ego's front, lead selection keeps it
/// as the lead, docs/events.md §2): TTC = 0, 1/TTC = +∞, TM = −∞ and THW = 0 — the most dangerous values, never
/// the "no risk" a bare negative gap would give.
pub fn measures(gap: f64, v_host: f64, vx_rel: f64, k: &Kinematics) -> Measures {
    let v_target = v_host + vx_rel;
    if gap <= 0.0 {
        return Measures { gap, v_host, v_target, ttc: 0.0, ittc: f64::INFINITY, tm: f64::NEG_INFINITY, thw: 0.0 };
    }
    Measures {
        gap,
        v_host,
        v_target,
        ttc: risk::ttc(gap, v_host, v_target),
        ittc: risk::inverse_ttc(gap, v_host, v_target),
        tm: risk::time_margin(gap, v_host, v_target, k),
        thw: risk::thw(gap, v_host),
    }
}

/// Inputs of [`series`]: the trip's ego columns and targets.
#[derive(Debug, Clone, Copy)]
pub struct SeriesInput<'a> {
    /// Ego time, s.
    pub t: &'a [f64],
    /// Ego speed, m/s.
    pub v: &'a [f64],
    /// Ego acceleration (smoothed), m/s².
    pub a: &'a [f64],
    /// Targets.
    pub targets: &'a TargetChannel,
    /// Decelerations of eq. 3.
    pub kinematics: &'a Kinematics,
}

/// The per-sample series of ego samples `first..first + rows.len()` with the followed target's row per sample.
pub fn series(inp: &SeriesInput<'_>, trip: &str, event_id: u32, first: usize, rows: &[Option<usize>]) -> EventSeries {
    let n = rows.len();
    let mut s = EventSeries {
        trip: trip.to_string(),
        event_id,
        t: Vec::with_capacity(n),
        v_host: Vec::with_capacity(n),
        a_host: Vec::with_capacity(n),
        v_target: Vec::with_capacity(n),
        gap: Vec::with_capacity(n),
        ittc: Vec::with_capacity(n),
        tm: Vec::with_capacity(n),
        thw: Vec::with_capacity(n),
        dy: Vec::with_capacity(n),
    };
    for (k, row) in rows.iter().enumerate() {
        let i = first + k;
        let v = inp.v.get(i).copied().unwrap_or(f64::NAN);
        s.t.push(inp.t.get(i).copied().unwrap_or(f64::NAN));
        s.v_host.push(v);
        s.a_host.push(inp.a.get(i).copied().unwrap_or(f64::NAN));
        match row {
            Some(r) => {
                let m = measures(inp.targets.dx[*r], v, inp.targets.vx_rel[*r], inp.kinematics);
                s.v_target.push(m.v_target);
                s.gap.push(m.gap);
                s.ittc.push(m.ittc);
                s.tm.push(m.tm);
                s.thw.push(m.thw);
                s.dy.push(inp.targets.dy[*r]);
            }
            None => {
                for col in [&mut s.v_target, &mut s.gap, &mut s.ittc, &mut s.tm, &mut s.thw, &mut s.dy] {
                    col.push(f64::NAN);
                }
            }
        }
    }
    s
}

/// Minimum TTC, TM and THW over the samples of `s` at or after `from_t` (+∞ when none).
pub fn minima(s: &EventSeries, from_t: f64) -> (f64, f64, f64) {
    let mut m = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for i in 0..s.t.len() {
        if s.t[i] < from_t - super::align::TIME_EPS || !s.gap[i].is_finite() {
            continue;
        }
        m.0 = m.0.min(risk::ttc(s.gap[i], s.v_host[i], s.v_target[i]));
        if !s.tm[i].is_nan() {
            m.1 = m.1.min(s.tm[i]);
        }
        if !s.thw[i].is_nan() {
            m.2 = m.2.min(s.thw[i]);
        }
    }
    m
}

/// Index of the series sample to report at `t_on`: the nearest one where the target was seen, within `max_dt`.
pub fn sample_at(s: &EventSeries, t_on: f64, max_dt: f64) -> Option<usize> {
    (0..s.t.len())
        .filter(|&i| s.gap[i].is_finite() && (s.t[i] - t_on).abs() <= max_dt + super::align::TIME_EPS)
        .min_by(|&a, &b| (s.t[a] - t_on).abs().total_cmp(&(s.t[b] - t_on).abs()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::lead::tests::targets;

    const K: Kinematics = Kinematics { a_host: 7.0, a_target: 7.0 };

    #[test]
    fn measures_by_hand() {
        // D = 20 m, v_h = 15 m/s, v_t = 10 m/s: TTC 4 s, 1/TTC 0.25, THW 4/3 s,
        // TM = (20 + 100/14 − 225/14)/15 (eq. 3).
        let m = measures(20.0, 15.0, -5.0, &K);
        assert_eq!(m.ttc, 4.0);
        assert_eq!(m.ittc, 0.25);
        assert!((m.thw - 20.0 / 15.0).abs() < 1e-12);
        assert!((m.tm - (20.0 + 100.0 / 14.0 - 225.0 / 14.0) / 15.0).abs() < 1e-12);
    }

    #[test]
    fn series_nan_where_unseen_and_minima_from_time() {
        let tg = targets(&[(0.0, 1, 20.0, 0.0, -5.0), (0.2, 1, 10.0, 0.5, -5.0)]);
        let t = [0.0, 0.1, 0.2];
        let v = [15.0, 15.0, 15.0];
        let a = [0.0; 3];
        let inp = SeriesInput { t: &t, v: &v, a: &a, targets: &tg, kinematics: &K };
        let s = series(&inp, "trip", 1, 0, &[Some(0), None, Some(1)]);
        assert!(s.gap[1].is_nan() && s.dy[1].is_nan());
        assert_eq!(s.dy[2], 0.5);
        let (ttc, tm, thw) = minima(&s, 0.0);
        assert_eq!(ttc, 2.0);
        assert!((thw - 10.0 / 15.0).abs() < 1e-12);
        assert!((tm - (10.0 + 100.0 / 14.0 - 225.0 / 14.0) / 15.0).abs() < 1e-12);
        assert_eq!(minima(&s, 0.15).0, 2.0);
        assert_eq!(minima(&s, 0.25).0, f64::INFINITY);
        assert_eq!(sample_at(&s, 0.11, 0.15), Some(2)); // nearest *seen* sample
        assert_eq!(sample_at(&s, 0.5, 0.15), None);
    }
}
