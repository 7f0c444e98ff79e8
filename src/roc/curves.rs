//! Per-case scores and the ROC curves built from them.
//!
//! Every curve is kept in alarm-growing order (threshold index k = 0 … K−1, the set of firing cases grows with
//! k) with each case's first firing index (K = never fires). For `ttc`/`thw`/`tm` that index is the rank of the
//! case's window minimum among the distinct finite minima; for the risk sweeps the first grid value at which
//! RL ≥ 1 holds somewhere in the window (binary search, monotone).

use super::RocSettings;
use super::cases::Prepared;
use crate::stats::{self, RocPoint};
use rayon::prelude::*;
use takeover::risk::Level;
use takeover::{Calibration, RiskAssessor};

/// What is computed once per case (and per calibration for the sweeps and operating points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CaseScore {
    /// Window minima of TTC, THW, TM.
    pub minima: [f64; 3],
    /// First firing index along the `risk_thr1` sweep (K = never).
    pub thr1: usize,
    /// First firing index along the `risk_pr1` sweep.
    pub pr1: usize,
    /// Whether the sweeps' monotonicity spot check held.
    pub monotone: bool,
    /// Time of the first alarm at RL ≥ 1 and RL ≥ 2 of the calibrated algorithm.
    pub alarms: [Option<f64>; 2],
}

/// The two risk sweeps of Fig. 13 for one calibration: `risk_thr1` (thr1 swept, strictest first, PR1 threshold
/// fixed) and `risk_pr1` (PR1 threshold swept ascending, thr1 fixed).
pub(crate) struct Sweeps {
    /// thr1 values in alarm-growing order (descending).
    pub thr1: Vec<f64>,
    /// PR1 thresholds in alarm-growing order (ascending).
    pub pr1: Vec<f64>,
    thr1_cals: Vec<RiskAssessor>,
    pr1_cals: Vec<RiskAssessor>,
    calibrated: RiskAssessor,
    /// The PR1 threshold held fixed in `risk_thr1`, s.
    pub pr1_fixed: f64,
    /// thr1 held fixed in `risk_pr1`, s⁻¹.
    pub thr1_fixed: f64,
}

impl Sweeps {
    /// The sweeps over modified copies of `calibration` (the one implementation of OR/PR/RL).
    pub fn new(calibration: &Calibration, settings: &RocSettings) -> Self {
        let pr1_fixed = settings.pr1_fixed.unwrap_or(calibration.potential_risk.tm_pr1);
        let thr1_fixed = settings.thr1_fixed;
        let build = |values: &[f64], set: &dyn Fn(&mut Calibration, f64)| -> Vec<RiskAssessor> {
            values
                .iter()
                .map(|&t| {
                    let mut c = calibration.clone();
                    set(&mut c, t);
                    RiskAssessor::new(&c)
                })
                .collect()
        };
        let mut thr1 = settings.thr1_sweep.values();
        thr1.reverse(); // larger thr1 = fewer alarms: strictest first
        let pr1 = settings.pr1_sweep.values(); // larger PR1 threshold = more alarms: ascending
        let thr1_cals = build(&thr1, &|c, t| {
            c.obvious_risk.floor_or1 = t;
            c.potential_risk.tm_pr1 = pr1_fixed;
        });
        let pr1_cals = build(&pr1, &|c, t| {
            c.obvious_risk.floor_or1 = thr1_fixed;
            c.potential_risk.tm_pr1 = t;
        });
        Self { thr1, pr1, thr1_cals, pr1_cals, calibrated: RiskAssessor::new(calibration), pr1_fixed, thr1_fixed }
    }
}

/// RL ≥ 1 along one sweep: the alarm set {RL ≥ 1} = {OR ≥ 2} ∪ {PR ≥ 2} ∪ {OR ≥ 1 ∧ PR ≥ 1} (eq. 7) is upward
/// closed in (OR, PR), OR falls as thr1 rises and PR rises with the PR1 threshold (eqs. 5–6), so a case's alarm
/// is monotone along the sweep and its first firing index is found by binary search (⌈log₂ K⌉ + 1 window scans
/// instead of K). As a spot check of that property, a case that fires at its first index but not at the most
/// lenient one is flagged (`non_monotone` in the summary).
fn first_firing(p: &Prepared, cals: &[RiskAssessor]) -> (usize, bool) {
    let s = p.series;
    let fires = |a: &RiskAssessor| {
        p.samples().any(|i| {
            let (l, v_t) = p.lead(i);
            a.assess(l, s.v_host[i], v_t).rl >= Level::L1
        })
    };
    let (mut lo, mut hi) = (0usize, cals.len());
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if fires(&cals[mid]) { hi = mid } else { lo = mid + 1 }
    }
    let consistent = lo >= cals.len() || cals.last().is_some_and(fires);
    (lo, consistent)
}

/// The scores of every case for one calibration's sweeps (`kinematics` of eq. 3 for TM).
pub(crate) fn score_cases(
    cases: &[&Prepared],
    sweeps: &Sweeps,
    k: &takeover::calibration::Kinematics,
) -> Vec<CaseScore> {
    cases
        .par_iter()
        .map(|p| {
            let s = p.series;
            let minima = [
                p.min_of(|i| p.lead(i).0.ttc(s.v_host[i], p.lead(i).1)),
                p.min_of(|i| p.lead(i).0.thw(s.v_host[i])),
                p.min_of(|i| p.lead(i).0.time_margin(s.v_host[i], p.lead(i).1, k)),
            ];
            let (thr1, m1) = first_firing(p, &sweeps.thr1_cals);
            let (pr1, m2) = first_firing(p, &sweeps.pr1_cals);
            let rl = |i: usize| sweeps.calibrated.assess(p.lead(i).0, s.v_host[i], p.lead(i).1).rl;
            let alarms = [p.first_alarm(|i| rl(i) >= Level::L1), p.first_alarm(|i| rl(i) >= Level::L2)];
            CaseScore { minima, thr1, pr1, monotone: m1 && m2, alarms }
        })
        .collect()
}

/// A curve in "alarm set grows with k" order: each case's first firing index (K = never).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Curve {
    pub name: &'static str,
    pub description: String,
    pub thresholds: Vec<f64>,
    pub first_d: Vec<usize>,
    pub first_n: Vec<usize>,
}

impl Curve {
    /// Per-case scores for the DeLong tests: minus the first firing index (higher = alarms sooner = more
    /// dangerous-looking), dangerous then normal.
    pub fn scores(&self) -> (Vec<f64>, Vec<f64>) {
        let f = |v: &[usize]| v.iter().map(|&k| -(k as f64)).collect::<Vec<f64>>();
        (f(&self.first_d), f(&self.first_n))
    }
    /// ROC points for k = 0..K, with per-case weights (resample multiplicities).
    pub fn points(&self, wd: &[usize], wn: &[usize]) -> Vec<RocPoint> {
        let k = self.thresholds.len();
        let cum = |first: &[usize], w: &[usize]| {
            let mut h = vec![0usize; k + 1];
            for (&f, &wi) in first.iter().zip(w) {
                h[f.min(k)] += wi;
            }
            let total: usize = w.iter().sum();
            let mut acc = 0usize;
            h.iter()
                .take(k)
                .map(|&c| {
                    acc += c;
                    if total == 0 { 0.0 } else { acc as f64 / total as f64 }
                })
                .collect::<Vec<f64>>()
        };
        let tpr = cum(&self.first_d, wd);
        let fpr = cum(&self.first_n, wn);
        tpr.into_iter().zip(fpr).map(|(tpr, fpr)| RocPoint { fpr, tpr }).collect()
    }
}

/// Score curve "score ≤ θ" over all distinct finite scores.
pub(crate) fn score_curve(name: &'static str, description: &str, sd: &[f64], sn: &[f64]) -> Curve {
    let mut th: Vec<f64> = sd.iter().chain(sn).copied().filter(|x| x.is_finite()).collect();
    th.sort_by(f64::total_cmp);
    th.dedup();
    let first = |s: &[f64]| -> Vec<usize> {
        s.iter().map(|&x| if x.is_finite() { th.partition_point(|&t| t < x) } else { th.len() }).collect()
    };
    Curve { name, description: description.into(), first_d: first(sd), first_n: first(sn), thresholds: th }
}

/// The five curves (`ttc`, `thw`, `tm`, `risk_thr1`, `risk_pr1`) of dangerous cases `d` and normal cases `n`.
pub(crate) fn curves(d: &[CaseScore], n: &[CaseScore], sweeps: &Sweeps) -> Vec<Curve> {
    let col = |v: &[CaseScore], j: usize| v.iter().map(|c| c.minima[j]).collect::<Vec<f64>>();
    let idx = |v: &[CaseScore], f: fn(&CaseScore) -> usize| v.iter().map(f).collect::<Vec<usize>>();
    vec![
        score_curve("ttc", "TTC <= threshold (s)", &col(d, 0), &col(n, 0)),
        score_curve("thw", "THW <= threshold (s)", &col(d, 1), &col(n, 1)),
        score_curve("tm", "TM (eq. 3) <= threshold (s)", &col(d, 2), &col(n, 2)),
        Curve {
            name: "risk_thr1",
            description: format!(
                "RL >= 1 (eq. 7) with thr1 = threshold (1/s), PR1 threshold fixed at {:.3} s",
                sweeps.pr1_fixed
            ),
            thresholds: sweeps.thr1.clone(),
            first_d: idx(d, |c| c.thr1),
            first_n: idx(n, |c| c.thr1),
        },
        Curve {
            name: "risk_pr1",
            description: format!(
                "RL >= 1 (eq. 7) with PR1 threshold tm_pr1 = threshold (s), thr1 fixed at {:.3} 1/s",
                sweeps.thr1_fixed
            ),
            thresholds: sweeps.pr1.clone(),
            first_d: idx(d, |c| c.pr1),
            first_n: idx(n, |c| c.pr1),
        },
    ]
}

/// AUC of every curve (trapezoid with (0, 0) and (1, 1)), unit weights.
pub(crate) fn aucs(curves: &[Curve]) -> Vec<f64> {
    curves
        .iter()
        .map(|c| stats::auc_trapezoid(&c.points(&vec![1; c.first_d.len()], &vec![1; c.first_n.len()])))
        .collect()
}
