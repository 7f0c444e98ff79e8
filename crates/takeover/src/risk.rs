//! Online risk assessment: TTC, 1/TTC, time margin (eq. 3), obvious risk (eq. 5), potential risk (eq. 6) and the
//! combined risk level (eq. 7). This is the one implementation in the workspace: the pipeline's ROC and
//! replay call it too.
//!
//! Conventions (docs/events.md §7): `gap` = D, bumper to bumper, m; `v_host` = v_h and `v_target` = v_t, m/s.
//! 1/TTC = (v_h − v_t)/D is signed (≤ 0 when opening). TM = (D + v_t²/2a_t − v_h²/2a_h)/v_h, +∞ below
//! [`MIN_HOST_SPEED_FOR_TM`] (no potential risk when standing). The free functions take a bare gap: a missing or
//! non-positive gap gives no risk there (1/TTC = 0, TM = +∞).
//!
//! The assessor takes the lead state explicitly ([`Lead`]): no lead, a gap D > 0, or an **overlap** (the lead's
//! rear is at or behind the ego's front bumper while its centre is in the ego lane, −(L_ego + L_target) < D ≤ 0).
//! An overlap is danger: TTC = 0, 1/TTC = +∞, THW = 0, TM = −∞, so OR3, PR3 and RL3 (eq. 7). A missing gap stays
//! "no lead" (RL0). [`Lead::from_gap`] maps a measured bumper gap to the state for callers that have only a gap.

use crate::calibration::{Calibration, Kinematics, ObviousRisk, PotentialRisk};
use serde::{Deserialize, Serialize};

/// Below this host speed (m/s) TM is +∞ (docs/events.md §7: "+∞ below 0.5 m/s host speed").
pub const MIN_HOST_SPEED_FOR_TM: f64 = 0.5;

/// Default extent of the overlap range behind the ego's front bumper, m: a gap D with −10 < D ≤ 0 is an overlap
/// in [`Lead::from_gap`] (L_ego + L_target of two 5 m passenger cars); a target further back is behind the ego.
pub const DEFAULT_OVERLAP_RANGE_M: f64 = 10.0;

/// The lead state the assessor is given.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Lead {
    /// No lead measured (no target in the lane ahead, or the measurement is missing): no risk.
    #[default]
    None,
    /// A lead at bumper gap D > 0, m. A finite D ≤ 0 here is assessed as [`Lead::Overlap`] (never as no risk);
    /// a non-finite D as [`Lead::None`].
    Gap(f64),
    /// The lead overlaps the ego (gap closed to ≤ 0 with the lead still in the lane): RL3.
    Overlap,
}

impl Lead {
    /// From a measured bumper gap with the default overlap range ([`DEFAULT_OVERLAP_RANGE_M`]).
    pub fn from_gap(gap: f64) -> Self {
        Self::from_gap_within(gap, DEFAULT_OVERLAP_RANGE_M)
    }

    /// From a measured bumper gap: non-finite → `None`; D > 0 → `Gap(D)`; −`overlap_range_m` < D ≤ 0 →
    /// `Overlap`; D ≤ −`overlap_range_m` (a target behind the ego) → `None`.
    pub fn from_gap_within(gap: f64, overlap_range_m: f64) -> Self {
        if !gap.is_finite() {
            Self::None
        } else if gap > 0.0 {
            Self::Gap(gap)
        } else if gap > -overlap_range_m {
            Self::Overlap
        } else {
            Self::None
        }
    }

    /// The state as assessed: `Gap(D)` with a finite D ≤ 0 is an overlap, with a non-finite D no lead.
    pub fn normalised(self) -> Self {
        match self {
            Self::Gap(d) if !d.is_finite() => Self::None,
            Self::Gap(d) if d <= 0.0 => Self::Overlap,
            other => other,
        }
    }

    /// Whether this is (or is assessed as) an overlap.
    pub fn is_overlap(self) -> bool {
        self.normalised() == Self::Overlap
    }

    /// TTC, s: 0 for an overlap, +∞ without a lead, [`ttc`] for a gap.
    pub fn ttc(self, v_host: f64, v_target: f64) -> f64 {
        match self.normalised() {
            Self::None => f64::INFINITY,
            Self::Gap(d) => ttc(d, v_host, v_target),
            Self::Overlap => 0.0,
        }
    }

    /// Signed 1/TTC, s⁻¹: +∞ for an overlap, 0 without a lead, [`inverse_ttc`] for a gap.
    pub fn inverse_ttc(self, v_host: f64, v_target: f64) -> f64 {
        match self.normalised() {
            Self::None => 0.0,
            Self::Gap(d) => inverse_ttc(d, v_host, v_target),
            Self::Overlap => f64::INFINITY,
        }
    }

    /// THW, s: 0 for an overlap, +∞ without a lead, [`thw`] for a gap.
    pub fn thw(self, v_host: f64) -> f64 {
        match self.normalised() {
            Self::None => f64::INFINITY,
            Self::Gap(d) => thw(d, v_host),
            Self::Overlap => 0.0,
        }
    }

    /// TM (eq. 3), s: −∞ for an overlap, +∞ without a lead, [`time_margin`] for a gap.
    pub fn time_margin(self, v_host: f64, v_target: f64, k: &Kinematics) -> f64 {
        match self.normalised() {
            Self::None => f64::INFINITY,
            Self::Gap(d) => time_margin(d, v_host, v_target, k),
            Self::Overlap => f64::NEG_INFINITY,
        }
    }
}

/// Time to collision D/(v_h − v_t) when closing, else +∞.
pub fn ttc(gap: f64, v_host: f64, v_target: f64) -> f64 {
    let closing = v_host - v_target;
    if gap.is_finite() && gap > 0.0 && closing > 0.0 { gap / closing } else { f64::INFINITY }
}

/// Signed inverse TTC (v_h − v_t)/D in s⁻¹; 0 when the gap is missing or not positive.
pub fn inverse_ttc(gap: f64, v_host: f64, v_target: f64) -> f64 {
    if gap.is_finite() && gap > 0.0 { (v_host - v_target) / gap } else { 0.0 }
}

/// Time headway D/v_h in s; +∞ when standing or without a gap.
pub fn thw(gap: f64, v_host: f64) -> f64 {
    if gap.is_finite() && gap > 0.0 && v_host > 0.0 { gap / v_host } else { f64::INFINITY }
}

/// Time margin of eq. 3 in s: the time the host may wait before braking at `a_host` if the target brakes at
/// `a_target` now.
pub fn time_margin(gap: f64, v_host: f64, v_target: f64, k: &Kinematics) -> f64 {
    if !(gap.is_finite() && gap > 0.0) || v_host < MIN_HOST_SPEED_FOR_TM {
        return f64::INFINITY;
    }
    let vt = v_target.max(0.0);
    (gap + vt * vt / (2.0 * k.a_target) - v_host * v_host / (2.0 * k.a_host)) / v_host
}

/// A risk level 0–3 (RL, OR or PR).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
pub enum Level {
    /// No risk.
    #[default]
    L0 = 0,
    /// Level 1.
    L1 = 1,
    /// Level 2.
    L2 = 2,
    /// Level 3.
    L3 = 3,
}

impl Level {
    /// 0–3.
    pub fn index(self) -> usize {
        self as usize
    }
    /// From 0–3 (values above 3 saturate).
    pub fn from_index(i: usize) -> Self {
        match i {
            0 => Self::L0,
            1 => Self::L1,
            2 => Self::L2,
            _ => Self::L3,
        }
    }
}

impl std::fmt::Display for Level {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.index())
    }
}

/// The three 1/TTC thresholds of eq. 5 at host speed `v`: max(ittc_p(v), thr_i) for p = 5, 50, 95.
/// When the slope is not speed dependent, ittc_p = intercept_p.
pub fn obvious_thresholds(v_host: f64, o: &ObviousRisk) -> [f64; 3] {
    let s = if o.speed_dependent { o.slope * v_host } else { 0.0 };
    [
        (s + o.intercept_p5).max(o.floor_or1),
        (s + o.intercept_p50).max(o.floor_or2),
        (s + o.intercept_p95).max(o.floor_or3),
    ]
}

/// Obvious risk OR0–OR3 of eq. 5.
pub fn obvious_risk(ittc: f64, v_host: f64, o: &ObviousRisk) -> Level {
    let [t1, t2, t3] = obvious_thresholds(v_host, o);
    if ittc.is_nan() || ittc < t1 {
        Level::L0
    } else if ittc < t2 {
        Level::L1
    } else if ittc < t3 {
        Level::L2
    } else {
        Level::L3
    }
}

/// The TM thresholds of eq. 6 at host speed `v` (speed term only when `speed_dependent`).
pub fn potential_thresholds(v_host: f64, p: &PotentialRisk) -> [f64; 3] {
    let s = if p.speed_dependent { p.slope * v_host } else { 0.0 };
    [p.tm_pr1 + s, p.tm_pr2 + s, p.tm_pr3 + s]
}

/// Potential risk PR0–PR3 of eq. 6: PR0 TM > pr1; PR1 pr2 < TM ≤ pr1; PR2 pr3 < TM ≤ pr2; PR3 TM ≤ pr3.
pub fn potential_risk(tm: f64, v_host: f64, p: &PotentialRisk) -> Level {
    let [p1, p2, p3] = potential_thresholds(v_host, p);
    if tm.is_nan() || tm > p1 {
        Level::L0
    } else if tm > p2 {
        Level::L1
    } else if tm > p3 {
        Level::L2
    } else {
        Level::L3
    }
}

/// Combined risk level of eq. 7.
/// RL3: PR3 ∨ OR3; RL2: (PR2 ∨ OR2) ∧ ¬PR3 ∧ ¬OR3; RL1: PR1 ∧ OR1; RL0 otherwise
/// (PR0∧OR0, PR1∧OR0, PR0∧OR1).
pub fn risk_level(or: Level, pr: Level) -> Level {
    if or == Level::L3 || pr == Level::L3 {
        Level::L3
    } else if or == Level::L2 || pr == Level::L2 {
        Level::L2
    } else if or == Level::L1 && pr == Level::L1 {
        Level::L1
    } else {
        Level::L0
    }
}

/// Everything the assessor computes for one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
pub struct Assessment {
    /// Signed 1/TTC, s⁻¹.
    pub ittc: f64,
    /// Time margin, s (+∞ when no potential risk).
    pub tm: f64,
    /// Obvious risk level.
    pub or: Level,
    /// Potential risk level.
    pub pr: Level,
    /// Combined risk level.
    pub rl: Level,
}

/// Risk assessment built once from a calibration; `assess` is allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RiskAssessor {
    /// 1/TTC thresholds.
    pub obvious: ObviousRisk,
    /// TM thresholds.
    pub potential: PotentialRisk,
    /// Decelerations of eq. 3.
    pub kinematics: Kinematics,
}

impl RiskAssessor {
    /// From a calibration file's tables.
    pub fn new(cal: &Calibration) -> Self {
        Self { obvious: cal.obvious_risk, potential: cal.potential_risk, kinematics: cal.kinematics }
    }

    /// Assess one sample: the lead state (gap D in m, overlap or none), host speed v_h and target speed v_t
    /// (m/s). An overlap is RL3 (1/TTC = +∞, TM = −∞) whatever the speeds.
    pub fn assess(&self, lead: Lead, v_host: f64, v_target: f64) -> Assessment {
        let ittc = lead.inverse_ttc(v_host, v_target);
        let tm = lead.time_margin(v_host, v_target, &self.kinematics);
        let or = obvious_risk(ittc, v_host, &self.obvious);
        let pr = potential_risk(tm, v_host, &self.potential);
        Assessment { ittc, tm, or, pr, rl: risk_level(or, pr) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn paper() -> RiskAssessor {
        RiskAssessor::new(&Calibration::paper())
    }

    #[test]
    fn ttc_examples_from_section_1() {
        // Paper section 1: 31 vs 30 m/s at 10 m and 6 vs 5 m/s at 10 m both have TTC = 10 s.
        assert_eq!(ttc(10.0, 31.0, 30.0), 10.0);
        assert_eq!(ttc(10.0, 6.0, 5.0), 10.0);
        assert_eq!(ttc(10.0, 5.0, 6.0), f64::INFINITY);
        assert_eq!(inverse_ttc(10.0, 5.0, 6.0), -0.1);
    }

    #[test]
    fn time_margin_separates_the_two_ttc_cases() {
        // Same TTC, but TM (eq. 3, a = 7) is much smaller at 31 m/s: (10 + 900/14 − 961/14)/31.
        let k = Kinematics { a_host: 7.0, a_target: 7.0 };
        let fast = time_margin(10.0, 31.0, 30.0, &k);
        let slow = time_margin(10.0, 6.0, 5.0, &k);
        assert!((fast - (10.0 + 900.0 / 14.0 - 961.0 / 14.0) / 31.0).abs() < 1e-12);
        assert!((slow - (10.0 + 25.0 / 14.0 - 36.0 / 14.0) / 6.0).abs() < 1e-12);
        assert!(fast < slow);
        assert_eq!(time_margin(10.0, 0.4, 0.0, &k), f64::INFINITY);
    }

    #[test]
    fn obvious_thresholds_use_floor_at_high_speed() {
        let o = Calibration::paper().obvious_risk;
        // At 10 m/s: 0.49 − 0.717 < 0.33, so the floor applies; 1.18 − 0.717 = 0.463 < 0.66; 1.73 − 0.717 = 1.013.
        let [t1, t2, t3] = obvious_thresholds(10.0, &o);
        assert_eq!(t1, 0.33);
        assert_eq!(t2, 0.66);
        assert!((t3 - 1.013).abs() < 1e-12);
        // At 0 m/s the lines themselves.
        assert_eq!(obvious_thresholds(0.0, &o), [0.49, 1.18, 1.73]);
    }

    #[test]
    fn eq7_truth_table() {
        use Level::*;
        let expect = |or, pr| risk_level(or, pr);
        assert_eq!(expect(L0, L0), L0);
        assert_eq!(expect(L1, L0), L0);
        assert_eq!(expect(L0, L1), L0);
        assert_eq!(expect(L1, L1), L1);
        assert_eq!(expect(L2, L0), L2);
        assert_eq!(expect(L0, L2), L2);
        assert_eq!(expect(L2, L1), L2);
        assert_eq!(expect(L3, L0), L3);
        assert_eq!(expect(L0, L3), L3);
        assert_eq!(expect(L2, L3), L3);
    }

    #[test]
    fn eq6_boundaries() {
        let p = Calibration::paper().potential_risk;
        assert_eq!(potential_risk(1.41, 10.0, &p), Level::L0);
        assert_eq!(potential_risk(1.4, 10.0, &p), Level::L1);
        assert_eq!(potential_risk(0.5, 10.0, &p), Level::L2);
        assert_eq!(potential_risk(0.0, 10.0, &p), Level::L3);
        assert_eq!(potential_risk(f64::INFINITY, 10.0, &p), Level::L0);
    }

    #[test]
    fn overlap_is_rl3_and_missing_gap_is_no_lead() {
        let r = paper();
        let o = r.assess(Lead::Overlap, 0.0, 0.0);
        assert_eq!((o.or, o.pr, o.rl), (Level::L3, Level::L3, Level::L3));
        assert_eq!((o.ittc, o.tm), (f64::INFINITY, f64::NEG_INFINITY));
        assert_eq!(Lead::Overlap.ttc(10.0, 10.0), 0.0);
        assert_eq!(r.assess(Lead::Gap(-0.5), 10.0, 12.0).rl, Level::L3, "a non-positive Gap is an overlap");
        let none = r.assess(Lead::None, 20.0, 0.0);
        assert_eq!((none.rl, none.ittc, none.tm), (Level::L0, 0.0, f64::INFINITY));
        assert_eq!(r.assess(Lead::Gap(f64::NAN), 20.0, 0.0).rl, Level::L0);
        assert_eq!(Lead::from_gap(f64::NAN), Lead::None);
        assert_eq!(Lead::from_gap(0.0), Lead::Overlap);
        assert_eq!(Lead::from_gap(-9.0), Lead::Overlap);
        assert_eq!(Lead::from_gap(-10.0), Lead::None, "behind the ego: an ordinary target");
        assert_eq!(Lead::from_gap(3.0), Lead::Gap(3.0));
    }

    proptest! {
        /// Risk never falls when the gap shrinks with speeds fixed (more danger ⇒ RL not lower).
        #[test]
        fn rl_monotone_in_gap(v_h in 0.0f64..40.0, v_t in 0.0f64..40.0, d in 0.5f64..150.0, shrink in 0.0f64..1.0) {
            let r = paper();
            let far = r.assess(Lead::Gap(d), v_h, v_t).rl;
            let near = r.assess(Lead::Gap(d * (1.0 - 0.99 * shrink)), v_h, v_t).rl;
            prop_assert!(near >= far, "gap {d} -> {}, rl {far:?} -> {near:?}", d * (1.0 - 0.99 * shrink));
        }

        /// Risk never falls when the lead slows with host speed and gap fixed.
        #[test]
        fn rl_monotone_in_target_speed(v_h in 0.0f64..40.0, v_t in 0.0f64..40.0, d in 0.5f64..150.0, dv in 0.0f64..20.0) {
            let r = paper();
            let a = r.assess(Lead::Gap(d), v_h, v_t).rl;
            let b = r.assess(Lead::Gap(d), v_h, (v_t - dv).max(0.0)).rl;
            prop_assert!(b >= a);
        }

        /// Risk never falls as the measured gap shrinks to and through 0 (into the overlap range), speeds fixed:
        /// the gap maps to the lead state with [`Lead::from_gap`], and the overlap is RL3.
        #[test]
        fn rl_monotone_as_gap_shrinks_through_zero(
            v_h in 0.0f64..40.0, v_t in 0.0f64..40.0, d in -9.9f64..60.0, drop in 0.0f64..70.0,
        ) {
            let r = paper();
            let near_gap = (d - drop).max(-9.9);
            let far = r.assess(Lead::from_gap(d), v_h, v_t).rl;
            let near = r.assess(Lead::from_gap(near_gap), v_h, v_t).rl;
            prop_assert!(near >= far, "gap {d} -> {near_gap}: rl {far:?} -> {near:?}");
            if near_gap <= 0.0 {
                prop_assert_eq!(near, Level::L3);
            }
        }

        /// OR and PR are each monotone in their measure.
        #[test]
        fn levels_monotone(v in 0.0f64..40.0, x in -2.0f64..4.0, dx in 0.0f64..2.0) {
            let c = Calibration::paper();
            prop_assert!(obvious_risk(x + dx, v, &c.obvious_risk) >= obvious_risk(x, v, &c.obvious_risk));
            prop_assert!(potential_risk(x - dx, v, &c.potential_risk) >= potential_risk(x, v, &c.potential_risk));
        }
    }
}
