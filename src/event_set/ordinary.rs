//! The onsets of the **ordinary** (non-dangerous) car-following brakings, described: 1/TTC and TM at each onset
//! against speed, as percentiles and a naive least-squares line (docs/events.md "Ordinary braking onsets").
//!
//! This is not Table 1 and gives no threshold: Table 1 and the risk thresholds are fitted on the dangerous
//! onsets only (`ndrisk calibrate`, docs/statistics.md). It is what a set without a single hard braking can still
//! say — whether onset extraction finds the driver's everyday brakings where one expects them, how 1/TTC and TM
//! at those onsets change with speed, and where a calibration's thresholds sit against them. The line's p-value
//! treats the onsets as independent, which onsets of one trip are not: read it as description, not as a test.

use crate::events::{EventKind, EventTables, Label};
use crate::stats::ols::{OlsFit, ols};
use crate::stats::quantile::quantile;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// What the field describes, written into it so no reader mistakes it for Table 1.
pub const ORDINARY_ONSETS_NOTE: &str = "descriptive only: onsets of the non-dangerous car-following brakings \
     (labels normal and ambiguous); Table 1 and the thresholds are fitted on the dangerous onsets (calibration)";

/// Fewest onsets for percentiles and a line.
pub const MIN_ORDINARY_ONSETS: usize = 3;

/// The ordinary onsets of an event set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct OrdinaryOnsets {
    /// [`ORDINARY_ONSETS_NOTE`].
    pub note: String,
    /// Onsets described (non-dangerous car-following events with an onset).
    pub onsets: usize,
    /// 1/TTC at the onset, s⁻¹ (every onset; negative when the gap was opening).
    pub ittc: Measure,
    /// TM at the onset, s (finite ones: TM is +∞ when the lead was not closing).
    pub tm: Measure,
}

/// One measure at the onsets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Measure {
    /// Onsets with a finite value.
    pub n: usize,
    /// Onsets left out because the value is not finite.
    pub not_finite: usize,
    /// 5th, 50th and 95th percentile (type 7), when n ≥ [`MIN_ORDINARY_ONSETS`].
    pub percentiles: Option<[f64; 3]>,
    /// Least squares against the host speed at the onset (m/s), when it can be fitted.
    pub against_speed: Option<OlsFit>,
}

fn measure(v: &[f64], y: &[f64]) -> Measure {
    let (x, y): (Vec<f64>, Vec<f64>) = v.iter().zip(y).filter(|(a, b)| a.is_finite() && b.is_finite()).unzip();
    let n = x.len();
    let percentiles = (n >= MIN_ORDINARY_ONSETS)
        .then(|| [0.05, 0.5, 0.95].map(|p| quantile(&y, p).unwrap_or(f64::NAN)))
        .filter(|p| p.iter().all(|q| q.is_finite()));
    let against_speed = if n >= MIN_ORDINARY_ONSETS { ols(&x, &y).ok() } else { None };
    Measure { n, not_finite: v.len() - n, percentiles, against_speed }
}

/// The ordinary onsets of `tables`; `None` when there are none.
pub fn ordinary_onsets(tables: &EventTables) -> Option<OrdinaryOnsets> {
    let following: BTreeSet<(&str, u32)> = tables
        .events
        .iter()
        .filter(|e| e.kind == EventKind::CarFollowing && e.label != Label::Dangerous)
        .map(|e| (e.trip.as_str(), e.event_id))
        .collect();
    let rows: Vec<_> = tables.onsets.iter().filter(|o| following.contains(&(o.trip.as_str(), o.event_id))).collect();
    if rows.is_empty() {
        return None;
    }
    let v: Vec<f64> = rows.iter().map(|o| o.v_host).collect();
    let ittc: Vec<f64> = rows.iter().map(|o| o.ittc).collect();
    let tm: Vec<f64> = rows.iter().map(|o| o.tm).collect();
    Some(OrdinaryOnsets {
        note: ORDINARY_ONSETS_NOTE.into(),
        onsets: rows.len(),
        ittc: measure(&v, &ittc),
        tm: measure(&v, &tm),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::events::{Event, Onset};

    fn ev(id: u32, label: Label, kind: EventKind) -> Event {
        Event {
            trip: "a".into(),
            event_id: id,
            kind,
            label,
            t_start: 0.0,
            t_end: 1.0,
            lead_id: 1,
            onset_t: Some(0.5),
            peak_decel: 1.0,
            min_ttc: 1.0,
            min_tm: 1.0,
            min_thw: 1.0,
            crossing_t: None,
            entry_t: None,
            truncated: None,
            section_at_onset: None,
            alarm_start_t: 0.0,
            exposure_s: 1.0,
            driver: None,
        }
    }

    fn on(id: u32, label: Label, v: f64, ittc: f64, tm: f64) -> Onset {
        Onset {
            trip: "a".into(),
            event_id: id,
            label,
            onset_t: 0.5,
            v_host: v,
            v_target: v,
            gap: 10.0,
            ittc,
            tm,
            thw: 1.0,
            driver: None,
        }
    }

    #[test]
    fn only_non_dangerous_car_following_onsets_are_described() {
        // ittc = 0.1 + 0.01 v exactly on 4 ordinary onsets but for a small wiggle; one dangerous and one cut-in
        // onset that must not enter; one TM infinite.
        let mut t = EventTables::default();
        for (i, (v, w)) in [(10.0, 0.001), (15.0, -0.001), (20.0, 0.001), (25.0, -0.001)].iter().enumerate() {
            let id = i as u32 + 1;
            t.events.push(ev(id, Label::Normal, EventKind::CarFollowing));
            let tm = if i == 3 { f64::INFINITY } else { 2.0 + 0.1 * v };
            t.onsets.push(on(id, Label::Normal, *v, 0.1 + 0.01 * v + w, tm));
        }
        t.events.push(ev(5, Label::Dangerous, EventKind::CarFollowing));
        t.onsets.push(on(5, Label::Dangerous, 20.0, 9.0, -1.0));
        t.events.push(ev(6, Label::Normal, EventKind::CutIn));
        t.onsets.push(on(6, Label::Normal, 20.0, 9.0, -1.0));
        let o = ordinary_onsets(&t).unwrap();
        assert_eq!(o.onsets, 4);
        assert_eq!((o.ittc.n, o.ittc.not_finite, o.tm.n, o.tm.not_finite), (4, 0, 3, 1));
        let f = o.ittc.against_speed.unwrap();
        assert!((f.slope - 0.01).abs() < 5e-4 && (f.intercept - 0.1).abs() < 1e-2, "{f:?}");
        // Type-7 median of 0.201, 0.249, 0.301, 0.349 = (0.249 + 0.301) / 2.
        assert!((o.ittc.percentiles.unwrap()[1] - 0.275).abs() < 1e-12);
        assert!(ordinary_onsets(&EventTables::default()).is_none());
    }
}
