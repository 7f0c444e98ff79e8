//! ROC comparison of TTC, THW, TM and the risk algorithm (paper section 3.2, Fig. 13), warning lead time and the
//! cut-in statistics of section 3.3 ([`cut_in`]).
//!
//! Events: car-following events labelled dangerous (positives) or normal (negatives); ambiguous ones are
//! excluded (docs/events.md §6: labels never use TTC or TM, so the ROC is not biased towards them). A detector fires
//! on a dangerous event if its alarm holds at any sample from the event's start up to the braking onset (a
//! warning after the driver braked is worthless), on a normal event at any sample. Events are the bounded
//! windows of docs/events.md §4 (a braking event ≤ 15 s before its onset, a normal window 20 s). TPR = TP/(TP + FN) over
//! dangerous, FPR = FP/(FP + TN) over normal events (Table 3).
//!
//! Detectors (all measures from `takeover::risk`, the one implementation):
//! - `ttc`: TTC ≤ θ, `thw`: THW ≤ θ, `tm`: TM ≤ θ (eq. 3) — θ over every distinct per-event minimum, so the
//!   curve is the exact empirical ROC;
//! - `risk_thr1`: RL ≥ 1 (eq. 7) with thr1 (`floor_or1`) swept and the PR1 threshold fixed (calibration's
//!   `tm_pr1`, paper 1.4 s);
//! - `risk_pr1`: RL ≥ 1 with the PR1 threshold (`tm_pr1`) swept and thr1 = 0.33 s⁻¹.
//!
//! The sweeps build modified calibrations and assess each sample with [`takeover::RiskAssessor`].
//! AUC by the trapezoid rule with (0,0) and (1,1) added; its CI and those of the operating points come from a
//! stratified percentile bootstrap (dangerous and normal events resampled separately, seeded).
//!
//! Paired DeLong tests ([`delong`]) of each risk sweep's AUC against TTC, THW and TM on the same events. The
//! per-event score is minus the event's first firing index along the curve's alarm-growing order (K = never
//! fires): for `ttc`/`thw`/`tm` that index is the rank of the event's window minimum among the distinct minima,
//! for the risk sweeps the first grid value at which RL ≥ 1 holds. The Mann–Whitney AUC of these scores (ties ½)
//! is exactly the trapezoid AUC of the reported curve (tested), so the test is about the AUCs in `detectors`.

pub mod cut_in;
pub mod delong;

use crate::events::{Event, EventKind, EventSeries, EventTables, Label};
use crate::stats::{self, BootstrapSettings, Interval, RocPoint};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use takeover::risk::{Lead, Level};
use takeover::{Calibration, RiskAssessor};

/// An evenly spaced sweep: `count` values `from + i·step`, rounded to 1e-9 so that they print cleanly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// First value.
    pub from: f64,
    /// Spacing.
    pub step: f64,
    /// Number of values.
    pub count: usize,
}

impl Sweep {
    /// The values, ascending for a positive step.
    pub fn values(&self) -> Vec<f64> {
        (0..self.count).map(|i| ((self.from + self.step * i as f64) * 1e9).round() / 1e9).collect()
    }
}

/// Settings of `ndrisk roc` (`[roc]` in the pipeline config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RocSettings {
    /// thr1 values of the `risk_thr1` curve, s⁻¹ (default 0 to 1.5 by 0.02).
    pub thr1_sweep: Sweep,
    /// PR1 thresholds of the `risk_pr1` curve, s (default 0 to 5 by 0.05).
    pub pr1_sweep: Sweep,
    /// thr1 held fixed while PR1 is swept (paper: 0.33 s⁻¹).
    pub thr1_fixed: f64,
    /// PR1 threshold held fixed while thr1 is swept; `None` = the calibration's `tm_pr1` (paper: 1.4 s).
    pub pr1_fixed: Option<f64>,
    /// Bootstrap of AUCs and operating points.
    pub bootstrap: BootstrapSettings,
}

impl Default for RocSettings {
    fn default() -> Self {
        Self {
            thr1_sweep: Sweep { from: 0.0, step: 0.02, count: 76 },
            pr1_sweep: Sweep { from: 0.0, step: 0.05, count: 101 },
            thr1_fixed: 0.33,
            pr1_fixed: None,
            bootstrap: BootstrapSettings::default(),
        }
    }
}

/// Why no ROC could be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RocError {
    /// No usable normal car-following events.
    #[error(
        "ROC needs normal car-following events with a series for the false-positive rate, found none \
         ({events} events in total, {without_series} car-following events without a series)"
    )]
    NoNormalEvents {
        /// Events in the input.
        events: usize,
        /// Car-following events lacking a series.
        without_series: usize,
    },
    /// No usable dangerous car-following events.
    #[error(
        "ROC needs dangerous car-following events with an onset and a series for the true-positive rate, found \
         none ({events} events in total, {without_onset} dangerous without onset, {without_series} car-following \
         events without a series)"
    )]
    NoDangerousEvents {
        /// Events in the input.
        events: usize,
        /// Dangerous events without onset.
        without_onset: usize,
        /// Car-following events lacking a series.
        without_series: usize,
    },
    /// A setting is out of range.
    #[error("roc setting {name} is invalid: {why}")]
    Setting {
        /// Setting.
        name: &'static str,
        /// Expected.
        why: &'static str,
    },
}

/// One row of `roc.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RocRow {
    /// Detector name (`ttc`, `thw`, `tm`, `risk_thr1`, `risk_pr1`).
    pub detector: &'static str,
    /// Threshold θ (s for ttc/thw/tm/risk_pr1, s⁻¹ for risk_thr1).
    pub threshold: f64,
    /// True-positive rate.
    pub tpr: f64,
    /// False-positive rate.
    pub fpr: f64,
}

/// Summary of one detector's curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DetectorSummary {
    /// Name, as in `roc.csv`.
    pub detector: String,
    /// What is swept.
    pub description: String,
    /// Number of thresholds (rows in `roc.csv`).
    pub thresholds: usize,
    /// AUC estimate.
    pub auc: f64,
    /// Bootstrap CI of the AUC.
    pub auc_ci: Option<Interval>,
}

/// Distribution of warning lead times (s) before the driver's onset on detected dangerous events.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LeadTime {
    /// Detected dangerous events.
    pub n: usize,
    /// Mean, s.
    pub mean: Option<f64>,
    /// Type-7 quantiles 5 / 25 / 50 / 75 / 95 %, s.
    pub p5: Option<f64>,
    /// 25 %.
    pub p25: Option<f64>,
    /// Median.
    pub median: Option<f64>,
    /// 75 %.
    pub p75: Option<f64>,
    /// 95 %.
    pub p95: Option<f64>,
    /// Minimum.
    pub min: Option<f64>,
    /// Maximum.
    pub max: Option<f64>,
}

/// The calibrated algorithm at one risk level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct OperatingPoint {
    /// `rl>=1` or `rl>=2`.
    pub name: String,
    /// True positives.
    pub tp: usize,
    /// False negatives.
    pub fn_: usize,
    /// False positives.
    pub fp: usize,
    /// True negatives.
    pub tn: usize,
    /// TPR.
    pub tpr: f64,
    /// FPR.
    pub fpr: f64,
    /// Bootstrap CI of the TPR.
    pub tpr_ci: Option<Interval>,
    /// Bootstrap CI of the FPR.
    pub fpr_ci: Option<Interval>,
    /// Lead time of the first alarm before the onset on detected dangerous events.
    pub lead_time: LeadTime,
}

/// Event counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RocCounts {
    /// Events in the input.
    pub events: usize,
    /// Dangerous car-following events used (positives).
    pub dangerous: usize,
    /// Normal car-following events used (negatives).
    pub normal: usize,
    /// Ambiguous car-following events (excluded).
    pub ambiguous_excluded: usize,
    /// Dangerous car-following events without onset (excluded).
    pub dangerous_without_onset: usize,
    /// Car-following events without a series (excluded).
    pub without_series: usize,
    /// Events failing the monotonicity spot check of the risk sweeps (expected 0; see `risk_curve`).
    pub non_monotone: usize,
}

/// One paired DeLong comparison in `roc_summary.json` (`delong.comparisons`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DelongComparison {
    /// Detector a (a risk sweep).
    pub a: String,
    /// Detector b (a threshold detector).
    pub b: String,
    /// AUC of a (equals its `detectors` AUC).
    pub auc_a: f64,
    /// AUC of b.
    pub auc_b: f64,
    /// auc_a − auc_b.
    pub diff: f64,
    /// DeLong standard error of the difference (`None` with fewer than 2 events of a label).
    pub se: Option<f64>,
    /// z = diff / se.
    pub z: Option<f64>,
    /// Two-sided p of H₀: equal AUCs.
    pub p: Option<f64>,
    /// 95 % CI of the difference, [lo, hi].
    pub ci95: Option<[f64; 2]>,
    /// Dangerous events (positives).
    pub m: usize,
    /// Normal events (negatives).
    pub n: usize,
    /// `ok`, `too_few_events` or `zero_variance`.
    pub status: delong::DelongStatus,
    /// The result in plain words at 5 %.
    pub verdict: String,
}

/// DeLong tests of the risk sweeps against TTC, THW and TM (`roc_summary.json` key `delong`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DelongSummary {
    /// How the scores and the test are defined.
    pub method: String,
    /// Significance level of the verdicts.
    pub alpha: f64,
    /// Does the data support the paper's claim that the risk algorithm beats TTC? In words.
    pub risk_vs_ttc: String,
    /// `risk_thr1` and `risk_pr1` each against `ttc`, `thw`, `tm`.
    pub comparisons: Vec<DelongComparison>,
}

/// Everything `roc` computes; `summary` is serialised as `roc_summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RocSummary {
    /// Tool and version.
    pub tool: String,
    /// SHA-256 over the event tables (as in the calibration's provenance).
    pub input_digest: String,
    /// Where the calibration came from (file or `paper`).
    pub calibration_source: String,
    /// The calibration's thresholds used by the operating points and sweeps.
    pub calibration: Calibration,
    /// Counts.
    pub counts: RocCounts,
    /// PR1 threshold held fixed in `risk_thr1`, s.
    pub pr1_fixed: f64,
    /// thr1 held fixed in `risk_pr1`, s⁻¹.
    pub thr1_fixed: f64,
    /// Per detector.
    pub detectors: Vec<DetectorSummary>,
    /// Paired DeLong tests of the AUC differences (risk sweeps vs TTC, THW, TM).
    #[serde(default)]
    pub delong: DelongSummary,
    /// The calibrated algorithm at RL ≥ 1 and RL ≥ 2.
    pub operating_points: Vec<OperatingPoint>,
    /// Section 3.3, Fig. 16.
    pub cut_in: cut_in::CutInStats,
    /// Bootstrap settings.
    pub bootstrap: BootstrapSettings,
}

/// The ROC result: csv rows and the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct RocReport {
    /// Rows of `roc.csv`, in detector order then ascending threshold.
    pub rows: Vec<RocRow>,
    /// Summary.
    pub summary: RocSummary,
    /// Car-following events left out because their row or series holds a non-finite or implausible value
    /// (trip, event, why); not in the summary's counts, which describe the events used.
    pub skipped: Vec<(String, u32, String)>,
}

/// Largest |speed| of a series sample the ROC uses, m/s (as replay's `MAX_REPLAY_SPEED_MPS`).
pub const MAX_ROC_SPEED_MPS: f64 = 1000.0;
/// Largest |gap| of a series sample the ROC uses, m (as replay's `MAX_REPLAY_GAP_M`).
pub const MAX_ROC_GAP_M: f64 = 10_000.0;

/// Why event `e` cannot enter the ROC: a non-finite start or onset time, or a sample of its alarm window
/// (`lo..hi` of `s`) with a non-finite time, an infinite gap or speed, or one beyond the limits above — values a
/// hand-edited or foreign event set may hold, which would make the event's scores meaningless; `None` for a
/// usable event. A NaN gap or speed is a sample without a measurement (extract writes them where the lead is not
/// seen); the detectors pass over it, so it is kept.
fn implausible(e: &Event, s: &EventSeries, lo: usize, hi: usize) -> Option<String> {
    use crate::error::Num;
    if !e.t_start.is_finite() || e.onset_t.is_some_and(|t| !t.is_finite()) {
        return Some(format!("t_start = {}, onset_t = {:?} in events.parquet: not finite", e.t_start, e.onset_t));
    }
    for i in lo..hi {
        let checks = [
            ("t", if s.t[i].is_nan() { f64::INFINITY } else { s.t[i] }, f64::MAX, "s"),
            ("gap", s.gap[i], MAX_ROC_GAP_M, "m"),
            ("v_host", s.v_host[i], MAX_ROC_SPEED_MPS, "m/s"),
            ("v_target", s.v_target[i], MAX_ROC_SPEED_MPS, "m/s"),
        ];
        let bad = |x: f64, max: f64| !x.is_nan() && (x.is_infinite() || x.abs() > max);
        if let Some((name, x, max, unit)) = checks.iter().find(|(_, x, max, _)| bad(*x, *max)) {
            let why = if x.is_finite() {
                format!("is not plausible (|{name}| <= {} {unit})", Num(*max))
            } else {
                "is not finite".to_string()
            };
            return Some(format!("series.parquet sample {i}: {name} = {} {unit} {why}", Num(*x)));
        }
    }
    None
}

/// The lead state of series sample `i`: a NaN gap is no lead, a gap > 0 a lead, a finite gap ≤ 0 an overlap
/// (extract keeps a lead whose gap closes to ≤ 0 only while it overlaps the ego, docs/events.md), scored as
/// TTC = THW = 0, TM = −∞ and RL3 by `takeover::risk`.
fn lead_at(s: &EventSeries, i: usize) -> Lead {
    Lead::from_gap(s.gap[i])
}

/// One event prepared for the detectors: its window of samples.
struct Prepared<'a> {
    event: &'a Event,
    series: &'a EventSeries,
    /// Samples [lo, hi) inside the alarm window.
    lo: usize,
    hi: usize,
}

impl Prepared<'_> {
    fn samples(&self) -> impl Iterator<Item = usize> + '_ {
        self.lo..self.hi
    }
    /// Minimum of a per-sample measure over the window (NaN ignored; +∞ when none).
    fn min_of(&self, f: impl Fn(usize) -> f64) -> f64 {
        self.samples().map(f).filter(|x| !x.is_nan()).fold(f64::INFINITY, f64::min)
    }
    /// First time in the window at which `alarm` holds.
    fn first_alarm(&self, alarm: impl Fn(usize) -> bool) -> Option<f64> {
        self.samples().find(|&i| alarm(i)).map(|i| self.series.t[i])
    }
}

/// A curve in "alarm set grows with k" order: each event's first firing index (K = never).
struct Curve {
    name: &'static str,
    description: String,
    thresholds: Vec<f64>,
    first_d: Vec<usize>,
    first_n: Vec<usize>,
}

impl Curve {
    /// Per-event scores for the DeLong test: minus the first firing index (higher = alarms sooner = more
    /// dangerous-looking), dangerous then normal.
    fn scores(&self) -> (Vec<f64>, Vec<f64>) {
        let f = |v: &[usize]| v.iter().map(|&k| -(k as f64)).collect::<Vec<f64>>();
        (f(&self.first_d), f(&self.first_n))
    }
    /// ROC points for k = 0..K, with per-event weights (resample multiplicities).
    fn points(&self, wd: &[usize], wn: &[usize]) -> Vec<RocPoint> {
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

fn check(settings: &RocSettings) -> Result<(), RocError> {
    for (name, s) in [("thr1_sweep", settings.thr1_sweep), ("pr1_sweep", settings.pr1_sweep)] {
        if s.count == 0 || !s.from.is_finite() || !s.step.is_finite() || s.step <= 0.0 {
            return Err(RocError::Setting { name, why: "needs count >= 1 and a finite step > 0" });
        }
    }
    if !settings.thr1_fixed.is_finite() || settings.pr1_fixed.is_some_and(|p| !p.is_finite()) {
        return Err(RocError::Setting { name: "thr1_fixed/pr1_fixed", why: "must be finite" });
    }
    if !(settings.bootstrap.level > 0.0 && settings.bootstrap.level < 1.0) {
        return Err(RocError::Setting { name: "bootstrap.level", why: "must be in (0, 1)" });
    }
    Ok(())
}

/// Score curve "score ≤ θ" over all distinct finite scores.
fn score_curve(name: &'static str, description: &str, sd: &[f64], sn: &[f64]) -> Curve {
    let mut th: Vec<f64> = sd.iter().chain(sn).copied().filter(|x| x.is_finite()).collect();
    th.sort_by(f64::total_cmp);
    th.dedup();
    let first = |s: &[f64]| -> Vec<usize> {
        s.iter().map(|&x| if x.is_finite() { th.partition_point(|&t| t < x) } else { th.len() }).collect()
    };
    Curve { name, description: description.into(), first_d: first(sd), first_n: first(sn), thresholds: th }
}

/// RL ≥ 1 sweep: `cals[k]` are the modified calibrations in alarm-growing order.
///
/// The alarm set {RL ≥ 1} = {OR ≥ 2} ∪ {PR ≥ 2} ∪ {OR ≥ 1 ∧ PR ≥ 1} (eq. 7) is upward closed in (OR, PR), OR falls
/// as thr1 rises and PR rises with the PR1 threshold (eqs. 5–6), so an event's alarm is monotone along the sweep
/// and its first firing index is found by binary search (⌈log₂ K⌉ + 1 window scans instead of K). As a spot check
/// of that property, an event that fires at its first index but not at the most lenient one is counted in
/// `non_monotone`.
fn risk_curve(
    name: &'static str,
    description: String,
    thresholds: Vec<f64>,
    cals: &[RiskAssessor],
    dangerous: &[Prepared],
    normal: &[Prepared],
    non_monotone: &mut usize,
) -> Curve {
    let first = |evs: &[Prepared]| -> Vec<(usize, bool)> {
        evs.par_iter()
            .map(|p| {
                let s = p.series;
                let fires = |a: &RiskAssessor| {
                    p.samples().any(|i| a.assess(lead_at(s, i), s.v_host[i], s.v_target[i]).rl >= Level::L1)
                };
                // Smallest k with fires(k), K when none.
                let (mut lo, mut hi) = (0usize, cals.len());
                while lo < hi {
                    let mid = lo + (hi - lo) / 2;
                    if fires(&cals[mid]) { hi = mid } else { lo = mid + 1 }
                }
                let consistent = lo >= cals.len() || cals.last().is_some_and(fires);
                (lo, consistent)
            })
            .collect()
    };
    let d = first(dangerous);
    let n = first(normal);
    *non_monotone += d.iter().chain(&n).filter(|x| !x.1).count();
    Curve {
        name,
        description,
        thresholds,
        first_d: d.into_iter().map(|x| x.0).collect(),
        first_n: n.into_iter().map(|x| x.0).collect(),
    }
}

fn lead_summary(mut v: Vec<f64>) -> LeadTime {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| stats::quantile_sorted(&v, p).ok();
    LeadTime {
        n: v.len(),
        mean: (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64),
        p5: q(0.05),
        p25: q(0.25),
        median: q(0.5),
        p75: q(0.75),
        p95: q(0.95),
        min: v.first().copied(),
        max: v.last().copied(),
    }
}

/// Significance level of the DeLong verdicts.
const DELONG_ALPHA: f64 = 0.05;

/// DeLong tests of `risk_thr1` and `risk_pr1` against `ttc`, `thw` and `tm` on the same events.
fn delong_summary(curves: &[Curve]) -> DelongSummary {
    let find = |name: &str| curves.iter().find(|c| c.name == name);
    let mut comparisons = Vec::new();
    for a in ["risk_thr1", "risk_pr1"] {
        for b in ["ttc", "thw", "tm"] {
            let (Some(ca), Some(cb)) = (find(a), find(b)) else { continue };
            let ((ap, an), (bp, bn)) = (ca.scores(), cb.scores());
            // Scores are finite integers and both curves cover the same events, so this cannot fail; an
            // error would only drop the comparison.
            let Ok(t) = delong::delong_paired(&ap, &an, &bp, &bn, 0.95) else { continue };
            comparisons.push(DelongComparison {
                a: a.into(),
                b: b.into(),
                auc_a: t.auc_a,
                auc_b: t.auc_b,
                diff: t.diff,
                se: t.se,
                z: t.z,
                p: t.p,
                ci95: t.ci,
                m: t.m,
                n: t.n,
                status: t.status,
                verdict: delong::verdict(a, b, &t, DELONG_ALPHA),
            });
        }
    }
    let vs_ttc: Vec<&DelongComparison> = comparisons.iter().filter(|c| c.b == "ttc").collect();
    let beats = |c: &&DelongComparison| c.p.is_some_and(|p| p < DELONG_ALPHA) && c.diff > 0.0;
    let lower = |c: &&DelongComparison| c.p.is_some_and(|p| p < DELONG_ALPHA) && c.diff < 0.0;
    let detail = vs_ttc.iter().map(|c| c.verdict.clone()).collect::<Vec<_>>().join("; ");
    let risk_vs_ttc = if vs_ttc.is_empty() {
        "no comparison with TTC".to_string()
    } else if vs_ttc.iter().all(beats) {
        format!("supported: every risk sweep has a significantly higher AUC than TTC at 5 % ({detail})")
    } else if vs_ttc.iter().any(beats) {
        format!("partly supported: only some risk sweeps have a significantly higher AUC than TTC at 5 % ({detail})")
    } else if vs_ttc.iter().any(lower) {
        format!("contradicted: a risk sweep has a significantly lower AUC than TTC at 5 % ({detail})")
    } else {
        format!("not supported: no significant AUC difference from TTC at 5 % ({detail})")
    };
    DelongSummary {
        method: "DeLong, DeLong & Clarke-Pearson (1988) paired test of AUC differences on the same dangerous and \
                 normal events; per-event score = minus the first firing index along the swept curve (ties 1/2), \
                 so the AUCs are those of `detectors`; two-sided p, 95 % CI = diff -/+ 1.96 se, no multiplicity \
                 adjustment"
            .into(),
        alpha: DELONG_ALPHA,
        risk_vs_ttc,
        comparisons,
    }
}

/// Computes the ROC curves, AUCs with CIs, operating points, lead times and cut-in statistics.
/// `calibration_source` names the calibration in the summary.
pub fn roc(
    tables: &EventTables,
    calibration: &Calibration,
    calibration_source: &str,
    settings: &RocSettings,
) -> Result<RocReport, RocError> {
    check(settings)?;
    let (dangerous, normal, mut counts, skipped) = prepare(tables)?;
    let mut curves = threshold_curves(&dangerous, &normal, &calibration.kinematics);
    let pr1_fixed = settings.pr1_fixed.unwrap_or(calibration.potential_risk.tm_pr1);
    let mut nm = 0;
    curves.extend(risk_sweeps(calibration, settings, pr1_fixed, &dangerous, &normal, &mut nm));
    counts.non_monotone = nm;

    // Operating points of the calibrated algorithm: each event's first alarm at RL ≥ 1 and RL ≥ 2.
    let assessor = RiskAssessor::new(calibration);
    let levels = [Level::L1, Level::L2];
    let alarm_first = |evs: &[Prepared]| -> Vec<[Option<f64>; 2]> {
        evs.par_iter()
            .map(|p| {
                let s = p.series;
                let rl = |i: usize| assessor.assess(lead_at(s, i), s.v_host[i], s.v_target[i]).rl;
                [p.first_alarm(|i| rl(i) >= levels[0]), p.first_alarm(|i| rl(i) >= levels[1])]
            })
            .collect()
    };
    let ad = alarm_first(&dangerous);
    let an = alarm_first(&normal);

    // Estimates and the stratified bootstrap over one statistic vector laid out by `Layout`.
    let layout = Layout { curves: curves.len() };
    let ones_d = vec![1usize; dangerous.len()];
    let ones_n = vec![1usize; normal.len()];
    let stat = |wd: &[usize], wn: &[usize]| layout.statistic(&curves, &ad, &an, wd, wn);
    let est = stat(&ones_d, &ones_n);
    let weights = |idx: &[usize], n: usize| {
        let mut w = vec![0usize; n];
        for &i in idx {
            w[i] += 1;
        }
        w
    };
    let (nd, nn) = (dangerous.len(), normal.len());
    let ci = stats::bootstrap_groups(&[nd, nn], &est, &settings.bootstrap, |g| {
        Some(stat(&weights(&g[0], nd), &weights(&g[1], nn)))
    });

    let (rows, detectors) = curve_tables(&curves, &est, &ci, &layout, &ones_d, &ones_n);
    let delong = delong_summary(&curves);
    let operating_points = (0..2)
        .map(|j| {
            let tp = ad.iter().filter(|a| a[j].is_some()).count();
            let fp = an.iter().filter(|a| a[j].is_some()).count();
            let leads: Vec<f64> =
                dangerous.iter().zip(&ad).filter_map(|(p, a)| Some(p.event.onset_t? - a[j]?)).collect();
            OperatingPoint {
                name: format!("rl>={}", j + 1),
                tp,
                fn_: nd - tp,
                fp,
                tn: nn - fp,
                tpr: est[layout.tpr(j)],
                fpr: est[layout.fpr(j)],
                tpr_ci: ci[layout.tpr(j)],
                fpr_ci: ci[layout.fpr(j)],
                lead_time: lead_summary(leads),
            }
        })
        .collect();

    Ok(RocReport {
        skipped,
        rows,
        summary: RocSummary {
            tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
            input_digest: crate::calibrate::provenance::input_digest(tables),
            calibration_source: calibration_source.to_string(),
            calibration: calibration.clone(),
            counts,
            pr1_fixed,
            thr1_fixed: settings.thr1_fixed,
            detectors,
            delong,
            operating_points,
            cut_in: cut_in::cut_in_stats(&tables.events),
            bootstrap: settings.bootstrap,
        },
    })
}

/// The car-following events with a series, in (trip, event_id) order, split into dangerous (alarm window from
/// the event start up to the onset) and normal (the whole window); ambiguous ones and those without a series or
/// (dangerous) onset are counted and left out.
/// Events with a non-finite or implausible value ([`implausible`]) are left out and returned with the reason.
#[allow(clippy::type_complexity)]
fn prepare(
    tables: &EventTables,
) -> Result<(Vec<Prepared<'_>>, Vec<Prepared<'_>>, RocCounts, Vec<(String, u32, String)>), RocError> {
    let series: HashMap<(&str, u32), &EventSeries> =
        tables.series.iter().map(|s| ((s.trip.as_str(), s.event_id), s)).collect();
    let mut counts = RocCounts {
        events: tables.events.len(),
        dangerous: 0,
        normal: 0,
        ambiguous_excluded: 0,
        dangerous_without_onset: 0,
        without_series: 0,
        non_monotone: 0,
    };
    let mut dangerous = Vec::new();
    let mut normal = Vec::new();
    let mut skipped = Vec::new();
    let mut events: Vec<&Event> = tables.events.iter().filter(|e| e.kind == EventKind::CarFollowing).collect();
    events.sort_by(|a, b| a.trip.cmp(&b.trip).then(a.event_id.cmp(&b.event_id)));
    for e in events {
        if e.label == Label::Ambiguous {
            counts.ambiguous_excluded += 1;
            continue;
        }
        let Some(s) = series.get(&(e.trip.as_str(), e.event_id)).copied() else {
            counts.without_series += 1;
            continue;
        };
        let n = s.t.len().min(s.gap.len()).min(s.v_host.len()).min(s.v_target.len());
        let lo = s.t[..n].partition_point(|&t| t < e.t_start);
        let p = match e.label {
            Label::Dangerous => match e.onset_t {
                Some(onset) => {
                    let hi = s.t[..n].partition_point(|&t| t <= onset);
                    Prepared { event: e, series: s, lo, hi: hi.max(lo) }
                }
                None => {
                    counts.dangerous_without_onset += 1;
                    continue;
                }
            },
            _ => Prepared { event: e, series: s, lo: 0, hi: n },
        };
        if let Some(why) = implausible(e, s, p.lo, p.hi) {
            skipped.push((e.trip.clone(), e.event_id, why));
        } else if e.label == Label::Dangerous {
            dangerous.push(p);
        } else {
            normal.push(p);
        }
    }
    counts.dangerous = dangerous.len();
    counts.normal = normal.len();
    if normal.is_empty() {
        return Err(RocError::NoNormalEvents { events: counts.events, without_series: counts.without_series });
    }
    if dangerous.is_empty() {
        return Err(RocError::NoDangerousEvents {
            events: counts.events,
            without_onset: counts.dangerous_without_onset,
            without_series: counts.without_series,
        });
    }
    Ok((dangerous, normal, counts, skipped))
}

/// The TTC, THW and TM detectors: each event's minimum over its alarm window is its score.
fn threshold_curves(dangerous: &[Prepared], normal: &[Prepared], k: &takeover::calibration::Kinematics) -> Vec<Curve> {
    let minima = |evs: &[Prepared]| -> Vec<[f64; 3]> {
        evs.par_iter()
            .map(|p| {
                let s = p.series;
                [
                    p.min_of(|i| lead_at(s, i).ttc(s.v_host[i], s.v_target[i])),
                    p.min_of(|i| lead_at(s, i).thw(s.v_host[i])),
                    p.min_of(|i| lead_at(s, i).time_margin(s.v_host[i], s.v_target[i], k)),
                ]
            })
            .collect()
    };
    let md = minima(dangerous);
    let mn = minima(normal);
    let col = |m: &[[f64; 3]], j: usize| m.iter().map(|r| r[j]).collect::<Vec<f64>>();
    vec![
        score_curve("ttc", "TTC <= threshold (s)", &col(&md, 0), &col(&mn, 0)),
        score_curve("thw", "THW <= threshold (s)", &col(&md, 1), &col(&mn, 1)),
        score_curve("tm", "TM (eq. 3) <= threshold (s)", &col(&md, 2), &col(&mn, 2)),
    ]
}

/// The two risk-algorithm sweeps of Fig. 13, each over calibrations that differ in one threshold:
/// `risk_thr1` (thr1 swept, strictest first, PR1 threshold fixed) and `risk_pr1` (PR1 threshold swept
/// ascending, thr1 fixed).
fn risk_sweeps(
    calibration: &Calibration,
    settings: &RocSettings,
    pr1_fixed: f64,
    dangerous: &[Prepared],
    normal: &[Prepared],
    non_monotone: &mut usize,
) -> Vec<Curve> {
    let sweep = |name: &'static str, desc: String, values: Vec<f64>, set: &dyn Fn(&mut Calibration, f64)| {
        let cals: Vec<RiskAssessor> = values
            .iter()
            .map(|&t| {
                let mut c = calibration.clone();
                set(&mut c, t);
                RiskAssessor::new(&c)
            })
            .collect();
        let mut nm = 0;
        let curve = risk_curve(name, desc, values, &cals, dangerous, normal, &mut nm);
        (curve, nm)
    };
    let mut thr1: Vec<f64> = settings.thr1_sweep.values();
    thr1.reverse(); // larger thr1 = fewer alarms: strictest first
    let (a, na) = sweep(
        "risk_thr1",
        format!("RL >= 1 (eq. 7) with thr1 = threshold (1/s), PR1 threshold fixed at {pr1_fixed} s"),
        thr1,
        &|c, t| {
            c.obvious_risk.floor_or1 = t;
            c.potential_risk.tm_pr1 = pr1_fixed;
        },
    );
    let (b, nb) = sweep(
        "risk_pr1",
        format!("RL >= 1 (eq. 7) with PR1 threshold tm_pr1 = threshold (s), thr1 fixed at {} 1/s", settings.thr1_fixed),
        settings.pr1_sweep.values(), // larger PR1 threshold = more alarms: ascending
        &|c, t| {
            c.obvious_risk.floor_or1 = settings.thr1_fixed;
            c.potential_risk.tm_pr1 = t;
        },
    );
    *non_monotone += na + nb;
    vec![a, b]
}

/// Positions in the statistic vector the bootstrap resamples: the AUC of every curve, then TPR and FPR of the
/// operating points RL ≥ 1 and RL ≥ 2.
struct Layout {
    curves: usize,
}

impl Layout {
    fn auc(&self, k: usize) -> usize {
        debug_assert!(k < self.curves);
        k
    }
    fn tpr(&self, j: usize) -> usize {
        self.curves + 2 * j
    }
    fn fpr(&self, j: usize) -> usize {
        self.curves + 2 * j + 1
    }
    /// The statistic for per-event weights (resample multiplicities) `wd`, `wn`.
    fn statistic(
        &self,
        curves: &[Curve],
        ad: &[[Option<f64>; 2]],
        an: &[[Option<f64>; 2]],
        wd: &[usize],
        wn: &[usize],
    ) -> Vec<f64> {
        let mut out = vec![0.0; self.curves + 4];
        for (k, c) in curves.iter().enumerate() {
            out[self.auc(k)] = stats::auc_trapezoid(&c.points(wd, wn));
        }
        let (td, tn): (usize, usize) = (wd.iter().sum(), wn.iter().sum());
        for j in 0..2 {
            let hit_d: usize = ad.iter().zip(wd).filter(|(a, _)| a[j].is_some()).map(|(_, w)| w).sum();
            let hit_n: usize = an.iter().zip(wn).filter(|(a, _)| a[j].is_some()).map(|(_, w)| w).sum();
            out[self.tpr(j)] = hit_d as f64 / td.max(1) as f64;
            out[self.fpr(j)] = hit_n as f64 / tn.max(1) as f64;
        }
        out
    }
}

/// `roc.csv` rows (per curve, thresholds ascending) and the per-detector summaries with AUC and its CI.
fn curve_tables(
    curves: &[Curve],
    est: &[f64],
    ci: &[Option<Interval>],
    layout: &Layout,
    ones_d: &[usize],
    ones_n: &[usize],
) -> (Vec<RocRow>, Vec<DetectorSummary>) {
    let mut rows = Vec::new();
    let mut detectors = Vec::new();
    for (k, c) in curves.iter().enumerate() {
        let pts = c.points(ones_d, ones_n);
        let mut r: Vec<RocRow> = c
            .thresholds
            .iter()
            .zip(&pts)
            .map(|(&threshold, p)| RocRow { detector: c.name, threshold, tpr: p.tpr, fpr: p.fpr })
            .collect();
        r.sort_by(|a, b| a.threshold.total_cmp(&b.threshold));
        rows.extend(r);
        detectors.push(DetectorSummary {
            detector: c.name.to_string(),
            description: c.description.clone(),
            thresholds: c.thresholds.len(),
            auc: est[layout.auc(k)],
            auc_ci: ci[layout.auc(k)],
        });
    }
    (rows, detectors)
}

/// `roc.csv` text: header `detector,threshold,tpr,fpr`, one row per point, floats in Rust's shortest
/// round-trip form (deterministic).
pub fn to_csv(rows: &[RocRow]) -> String {
    let mut s = String::from("detector,threshold,tpr,fpr\n");
    for r in rows {
        s.push_str(&format!("{},{},{},{}\n", r.detector, r.threshold, r.tpr, r.fpr));
    }
    s
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests;
