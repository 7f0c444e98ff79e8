//! ROC comparison of TTC, THW, TM and the risk algorithm (paper section 3.2, Fig. 13), warning lead time and the
//! cut-in statistics of section 3.3 ([`cut_in`]).
//!
//! Cases: car-following events labelled dangerous (positives) against calm-following windows (normal, without
//! onset: the paper's negatives) in the main ROC; light brakings (normal with an onset) and moderate brakings
//! (ambiguous, 0.25–0.4 g) are further strata of negatives ([`strata`]), other ambiguous events are excluded
//! (docs/events.md §6: labels never use TTC or TM, so the ROC is not biased towards them). Every case is
//! scored over the same alarm window of `alarm_window_s` = 15 s ([`cases`]): the 15 s before its onset, or a 15 s
//! stretch at a seeded random offset in a calm-following window; a case with less exposure is left out of the
//! main ROC, listed, and scored in the all-cases ROC beside it. A detector fires on a case if its alarm holds at any sample of the
//! window. TPR = TP/(TP + FN) over dangerous, FPR = FP/(FP + TN) over normal cases (Table 3).
//!
//! Detectors (all measures from `takeover::risk`, the one implementation):
//! - `ttc`: TTC ≤ θ, `thw`: THW ≤ θ, `tm`: TM ≤ θ (eq. 3) — θ over every distinct per-event minimum, so the
//!   curve is the exact empirical ROC;
//! - `risk_thr1`: RL ≥ 1 (eq. 7) with thr1 (`floor_or1`) swept and the PR1 threshold fixed (calibration's
//!   `tm_pr1`, paper 1.4 s);
//! - `risk_pr1`: RL ≥ 1 with the PR1 threshold (`tm_pr1`) swept and thr1 = 0.33 s⁻¹.
//!
//! The sweeps build modified calibrations and assess each sample with [`takeover::RiskAssessor`] ([`curves`]).
//! AUC and partial AUC (FPR ≤ 0.2) by the trapezoid rule; their CIs, those of the operating points and of the AUC
//! differences come from one cluster bootstrap ([`compare`]; clusters = `[roc] cluster_by`, default recording).
//!
//! Paired DeLong tests ([`delong`]) of each risk sweep's AUC against TTC, THW and TM on the same cases, plain and
//! cluster-robust (Obuchowski 1997). The per-case score is minus the case's first firing index along the curve's
//! alarm-growing order, whose Mann–Whitney AUC (ties ½) is exactly the trapezoid AUC of the reported curve
//! (tested). The paper's claim that the risk curve contains the TTC curve is tested with a simultaneous (sup-t)
//! cluster-bootstrap band of TPR_risk − TPR_ttc over FPR ≤ 0.5. With `folds` > 0 ([`folds`]) the risk thresholds
//! are fitted on K − 1 folds of clusters and every case is scored by the fold it was left out of; the verdict
//! states the clustered, out-of-sample result.

pub mod cases;
pub mod compare;
mod curves;
pub mod cut_in;
pub mod delong;
pub mod folds;
pub mod personal;
pub mod stage;
pub mod strata;

use crate::calibrate::CalibrateSettings;
use crate::events::{EventTables, Label};
use crate::stats::{self, BootstrapSettings, ClusterBy, Interval};
use serde::{Deserialize, Serialize};
use takeover::Calibration;

pub use cases::{CaseRules, MAX_ROC_GAP_M, MAX_ROC_SPEED_MPS, alarm_window, available_exposure_s, offset_fraction};
pub use compare::{ContainmentBand, MIN_CLUSTERS, PrimaryComparison, PrimaryRow, Support, SupportTest, TprAt};
pub use folds::FoldCalibration;
pub use strata::{StrataSummary, Stratum, StratumCurve, StratumSummary, claim_word};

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

/// Default alarm window, s.
pub const DEFAULT_ALARM_WINDOW_S: f64 = 15.0;
/// Default minimum warning lead, s: M. Green (2000), "How long does it take to stop? Methodological analysis of
/// driver perception-brake times", *Transportation Human Factors* 2(3), 195–216 — about 1.25 s for an
/// unexpected but common signal such as a lead's brake lights (0.7–0.75 s fully aware, 1.5 s surprised).
pub const DEFAULT_MIN_LEAD_S: f64 = 1.25;
/// Default seed of the fold assignment.
pub const DEFAULT_FOLD_SEED: u64 = 20261222;
/// Folds `run` uses when there are at least [`MIN_CLUSTERS`] clusters (at most that many).
pub const RUN_FOLDS: usize = 5;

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
    /// Bootstrap of AUCs, partial AUCs, operating points, AUC differences and the containment band (resamples
    /// clusters).
    pub bootstrap: BootstrapSettings,
    /// Alarm window every case of the main ROC is scored over, s (default 15 s = the paper's recorder history;
    /// the same value as the event tables' `[events] alarm_window_s`).
    pub alarm_window_s: f64,
    /// How cases are clustered for the clustered DeLong test, the bootstrap and the folds: `recording`
    /// (default: the trip id up to its last `/`), `trip`, or `driver` (refused until trips name drivers).
    pub cluster_by: ClusterBy,
    /// Folds K of the out-of-sample ROC (0 = off, the default; `roc --folds K`; at most the number of clusters).
    pub folds: usize,
    /// Seed of the fold assignment and of the calm-following cases' random offsets (`roc --seed`;
    /// docs/statistics.md "Negatives in strata").
    pub fold_seed: u64,
    /// `driver`: also compare, out of sample, the population's thresholds with each driver's own
    /// (`roc --by driver`; [`personal`]). Default `population`: no such comparison.
    pub by: crate::calibrate::CalibrateBy,
    /// Minimum warning lead, s (default [`DEFAULT_MIN_LEAD_S`] = 1.25 s, a driver's perception-brake time for an
    /// unexpected but common signal, Green 2000): every case is scored over the `alarm_window_s` before its onset
    /// (or the first `alarm_window_s` of a window without onset) less its last `min_lead_s`, so an alarm counts
    /// only when it leaves the driver at least this long.
    pub min_lead_s: f64,
    /// Upper FPR of the partial AUC (default 0.2).
    pub partial_auc_max_fpr: f64,
    /// Upper FPR of the containment band (default 0.5).
    pub band_max_fpr: f64,
    /// FPR grid step of the containment band (default 0.005).
    pub band_step: f64,
}

impl Default for RocSettings {
    fn default() -> Self {
        Self {
            thr1_sweep: Sweep { from: 0.0, step: 0.02, count: 76 },
            pr1_sweep: Sweep { from: 0.0, step: 0.05, count: 101 },
            thr1_fixed: 0.33,
            pr1_fixed: None,
            bootstrap: BootstrapSettings::default(),
            alarm_window_s: DEFAULT_ALARM_WINDOW_S,
            cluster_by: ClusterBy::Recording,
            folds: 0,
            fold_seed: DEFAULT_FOLD_SEED,
            by: crate::calibrate::CalibrateBy::Population,
            min_lead_s: DEFAULT_MIN_LEAD_S,
            partial_auc_max_fpr: 0.2,
            band_max_fpr: 0.5,
            band_step: 0.005,
        }
    }
}

/// Why no ROC could be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RocError {
    /// No usable calm-following case (normal, no onset) with the full alarm window.
    #[error(
        "ROC needs normal car-following windows without a braking onset (calm following) with a series and the \
         full [roc] alarm_window_s = {alarm_window_s} s of exposure for the false-positive rate, found none: {why} \
         ({events} events in total, {without_series} car-following events without a series)"
    )]
    NoNormalEvents {
        /// Events in the input.
        events: usize,
        /// Car-following events lacking a series.
        without_series: usize,
        /// `[roc] alarm_window_s`, s.
        alarm_window_s: f64,
        /// The normal cases there are and their longest exposure, in words.
        why: String,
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
    /// The cases cannot be clustered.
    #[error("{0}")]
    Cluster(String),
    /// More folds than clusters (or fewer than 2).
    #[error(
        "roc.folds = {folds} needs 2 <= folds <= the number of clusters; the cases form {formed} \
         (roc.cluster_by = \"{cluster_by}\")",
        formed = crate::format::plural(*clusters, "cluster")
    )]
    Folds {
        /// Folds asked for.
        folds: usize,
        /// Clusters.
        clusters: usize,
        /// How cases are clustered.
        cluster_by: &'static str,
    },
    /// The personalisation comparison (`by = "driver"`) cannot be made.
    #[error("roc --by driver: {0}")]
    Personalisation(String),
    /// A fold's training calibration failed.
    #[error("out-of-sample ROC: the calibration of fold {fold} of {folds} (fitted without it) failed: {why}")]
    FoldCalibration {
        /// Fold.
        fold: usize,
        /// Folds.
        folds: usize,
        /// Cause.
        why: String,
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
    /// Where the curve ends (its most lenient threshold): no statistic reads it beyond `fpr_max`.
    pub support: Support,
    /// TPR at FPR 0.01, 0.05, 0.1 where inside the support (`None` beyond it).
    pub tpr_at_fpr: Vec<TprAt>,
    /// Mean TPR over the support [0, fpr_max] (the step-function area divided by fpr_max); `None` when the
    /// support is narrower than `compare::MIN_SUPPORT_FPR` = 0.05 (operating points only).
    pub support_mean_tpr: Option<f64>,
    /// Full-range AUC (trapezoid with (0, 0) and (1, 1)): descriptive only, it closes the curve with a chord from
    /// its last point to (1, 1) (`auc_chord` of it) and enters no test or verdict.
    pub auc: f64,
    /// Cluster-bootstrap CI of the AUC.
    pub auc_ci: Option<Interval>,
    /// The part of `auc` that is the chord beyond `support.fpr_max`: (1 − fpr_max)·(1 + tpr_at_fpr_max)/2.
    pub auc_chord: f64,
    /// Partial AUC over FPR ≤ `partial_auc_max_fpr` (unnormalised, at most that FPR; chance = its square / 2); as
    /// `auc`, descriptive (a chord where the support ends below `partial_auc_max_fpr`).
    pub partial_auc: f64,
    /// Cluster-bootstrap CI of the partial AUC.
    pub partial_auc_ci: Option<Interval>,
}

/// Distribution of warning lead times (s) before the driver's onset on detected dangerous events.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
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
    /// Detected cases whose alarm was already on at the first sample of the scored window (their lead is the
    /// window's length at least: the detector warned before the window began, or all along).
    pub at_window_start: usize,
    /// Share of all dangerous cases detected with a lead ≥ 1 s.
    pub tpr_lead_1s: Option<f64>,
    /// Share of all dangerous cases detected with a lead ≥ 2 s.
    pub tpr_lead_2s: Option<f64>,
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
    /// Dangerous cases in the main ROC (positives, full alarm window).
    pub dangerous: usize,
    /// Calm-following cases in the main ROC (negatives, full alarm window; the other strata under `strata`).
    pub normal: usize,
    /// Dangerous cases with less than `alarm_window_s` of exposure (all-cases ROC only).
    pub dangerous_short_exposure: usize,
    /// Normal cases with less than `alarm_window_s` of exposure (all-cases ROC only).
    pub normal_short_exposure: usize,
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
    /// Plain DeLong standard error of the difference (cases independent; `None` with fewer than 2 of a label).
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
    /// `ok`, `too_few_events` or `zero_variance` (plain test).
    pub status: delong::DelongStatus,
    /// The cluster-robust test (Obuchowski 1997) of the same difference: the one the verdict uses.
    pub clustered: delong::ClusteredTest,
    /// Cluster-bootstrap percentile CI of the difference.
    pub bootstrap_ci95: Option<Interval>,
    /// The clustered result in plain words at 5 %.
    pub verdict: String,
}

/// DeLong tests of the risk sweeps against TTC, THW and TM (`roc_summary.json` key `delong`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DelongSummary {
    /// How the scores and the test are defined.
    pub method: String,
    /// Significance level of the verdicts.
    pub alpha: f64,
    /// What the numbers are: `in sample` (the risk thresholds were fitted on these events), `out of sample`
    /// (each case scored by a calibration fitted without its fold) or `external calibration` (fitted on other
    /// data: the calibration's input digest differs from the ROC's).
    pub evidence: String,
    /// Does the data support the paper's claim that the risk algorithm beats TTC? In words, from the primary
    /// comparison and the support tests against TTC (never from a chord).
    pub risk_vs_ttc: String,
    /// The primary comparison: TPR of TTC, THW and TM at the calibrated algorithm's FPR.
    pub primary: PrimaryComparison,
    /// Each risk sweep against TTC, THW and TM over the FPR range both cover.
    pub support_tests: Vec<SupportTest>,
    /// `risk_thr1` and `risk_pr1` each against `ttc`, `thw`, `tm`: full-range AUCs with their chords,
    /// descriptive only (the verdicts do not use them).
    pub comparisons: Vec<DelongComparison>,
    /// How cases were clustered, and the number of clusters.
    pub cluster_by: ClusterBy,
    /// Clusters holding a case of the main ROC.
    pub clusters: usize,
    /// Containment bands of each risk sweep against TTC over the common support (at most `band_max_fpr`).
    pub bands: Vec<ContainmentBand>,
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
    /// Minimum warning lead, s: every case's scored window ends this long before its onset.
    pub min_lead_s: f64,
    /// How long a gap closed to <= 0 must last before it counts as an overlap (RL3, TTC = 0), s: the controller's
    /// `[replay.controller] overlap_confirm_s` (docs/statistics.md "Detectors").
    pub overlap_confirm_s: f64,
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
    /// The alarm windows and the cases left out of the main ROC for short exposure, with the all-cases ROC.
    pub exposure: ExposureSummary,
    /// The out-of-sample ROC (`folds` > 0), else `None`.
    pub out_of_sample: Option<OutOfSample>,
    /// Population vs drivers' own thresholds out of sample (`by = "driver"`), else left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub personalisation: Option<personal::Personalisation>,
    /// Why the personalisation comparison asked for (`by = "driver"`) could not be made.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub personalisation_not_made: Option<String>,
    /// The ROC against each stratum of negatives (calm following, light braking, moderate braking, all).
    pub strata: StrataSummary,
    /// The verdict on the paper's claim, from the clustered tests and the containment band — out of sample when
    /// `folds` > 0, else in sample (and saying so) — and the strata where it holds or does not.
    pub verdict: String,
}

/// A case left out of the main ROC for short exposure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ShortCase {
    /// Trip id.
    pub trip: String,
    /// Event id.
    pub event_id: u32,
    /// `dangerous` or `normal`.
    pub label: Label,
    /// Exposure available, s.
    pub exposure_s: f64,
}

/// AUC of one detector on all cases (`exposure.all_cases`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct AllCasesAuc {
    /// Detector.
    pub detector: String,
    /// AUC over every case, each scored over the exposure it has (at most the alarm window).
    pub auc: f64,
}

/// Equal alarm exposure (`roc_summary.json` key `exposure`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ExposureSummary {
    /// Alarm window of every case in the main ROC, s.
    pub alarm_window_s: f64,
    /// Which part of each case is scored.
    pub definition: String,
    /// Cases with less exposure, left out of the main ROC (trip, event order).
    pub short_cases: Vec<ShortCase>,
    /// Dangerous and normal cases of the all-cases ROC.
    pub all_cases_dangerous: usize,
    /// Normal cases of the all-cases ROC.
    pub all_cases_normal: usize,
    /// AUCs of the all-cases ROC.
    pub all_cases: Vec<AllCasesAuc>,
}

/// The out-of-sample ROC (`roc_summary.json` key `out_of_sample`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct OutOfSample {
    /// Folds K.
    pub folds: usize,
    /// Seed of the fold assignment.
    pub seed: u64,
    /// Each fold's calibration.
    pub fold_calibrations: Vec<FoldCalibration>,
    /// Detectors scored out of sample (the threshold detectors are as in sample: nothing is fitted).
    pub detectors: Vec<DetectorSummary>,
    /// The calibrated algorithm at RL ≥ 1 and RL ≥ 2, each case at its fold's calibration.
    pub operating_points: Vec<OperatingPoint>,
    /// Plain and clustered DeLong tests on the out-of-sample curves.
    pub delong: DelongSummary,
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
    if !(settings.alarm_window_s.is_finite() && settings.alarm_window_s > 0.0) {
        return Err(RocError::Setting { name: "alarm_window_s", why: "must be a finite number of seconds > 0" });
    }
    if !(settings.min_lead_s.is_finite() && settings.min_lead_s >= 0.0 && settings.min_lead_s < settings.alarm_window_s)
    {
        return Err(RocError::Setting { name: "min_lead_s", why: "must be in [0, alarm_window_s)" });
    }
    let fpr = |x: f64| x.is_finite() && x > 0.0 && x <= 1.0;
    if !fpr(settings.partial_auc_max_fpr) || !fpr(settings.band_max_fpr) {
        return Err(RocError::Setting { name: "partial_auc_max_fpr/band_max_fpr", why: "must be in (0, 1]" });
    }
    if !(fpr(settings.band_step) && settings.band_step <= settings.band_max_fpr) {
        return Err(RocError::Setting { name: "band_step", why: "must be in (0, band_max_fpr]" });
    }
    if settings.folds == 1 {
        return Err(RocError::Setting { name: "folds", why: "must be 0 (off) or at least 2" });
    }
    Ok(())
}

/// References to the cases.
fn refs<'a, 'b>(v: &'a [cases::Prepared<'b>]) -> Vec<&'a cases::Prepared<'b>> {
    v.iter().collect()
}

/// The lead-time summary of detected cases (lead, alarm on at the window's first sample) out of `cases`
/// dangerous cases.
fn lead_summary(leads: Vec<(f64, bool)>, cases: usize) -> LeadTime {
    let at_window_start = leads.iter().filter(|l| l.1).count();
    let share =
        |min: f64| (cases > 0).then(|| leads.iter().filter(|l| l.0 >= min - 1e-9).count() as f64 / cases as f64);
    let (tpr_lead_1s, tpr_lead_2s) = (share(1.0), share(2.0));
    let mut v: Vec<f64> = leads.into_iter().map(|l| l.0).collect();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| stats::quantile_sorted(&v, p).ok();
    LeadTime {
        at_window_start,
        tpr_lead_1s,
        tpr_lead_2s,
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

/// Lead times of the detected dangerous cases filled into the operating points.
fn with_lead_times(
    mut ops: Vec<OperatingPoint>,
    d: &[&cases::Prepared],
    sd: &[curves::CaseScore],
) -> Vec<OperatingPoint> {
    for (j, op) in ops.iter_mut().enumerate() {
        let leads: Vec<(f64, bool)> = d
            .iter()
            .zip(sd)
            .filter_map(|(p, s)| {
                let t = s.alarms[j]?;
                Some((p.event.onset_t? - t, p.hi > p.lo && t <= p.series.t[p.lo]))
            })
            .collect();
        op.lead_time = lead_summary(leads, d.len());
    }
    ops
}

/// Lead times of threshold detector `name` (`ttc`, `thw`, `tm`) at threshold θ on the dangerous cases `d`.
fn detector_leads(d: &[&cases::Prepared], name: &str, theta: f64, k: &takeover::calibration::Kinematics) -> LeadTime {
    let leads: Vec<(f64, bool)> = d
        .iter()
        .filter_map(|p| {
            let s = p.series;
            let m = |i: usize| {
                let (l, v_t) = p.lead(i);
                match name {
                    "ttc" => l.ttc(s.v_host[i], v_t),
                    "thw" => l.thw(s.v_host[i]),
                    _ => l.time_margin(s.v_host[i], v_t, k),
                }
            };
            let t = p.first_alarm(|i| m(i) <= theta)?;
            Some((p.event.onset_t? - t, t <= s.t[p.lo]))
        })
        .collect();
    lead_summary(leads, d.len())
}

/// The primary comparison's rows with each detector's lead times at its matched threshold.
fn with_detector_leads(
    mut p: PrimaryComparison,
    d: &[&cases::Prepared],
    k: &takeover::calibration::Kinematics,
) -> PrimaryComparison {
    for r in &mut p.rows {
        if let Some(theta) = r.threshold {
            r.lead_time = detector_leads(d, &r.detector, theta, k);
        } else {
            r.lead_time = lead_summary(Vec::new(), d.len());
        }
    }
    p
}

/// The tests of an analysis (`evidence` says what its numbers are).
fn delong_summary(
    a: &compare::Analysis,
    cluster_by: ClusterBy,
    evidence: &str,
    d: &[&cases::Prepared],
    k: &takeover::calibration::Kinematics,
) -> DelongSummary {
    DelongSummary {
        evidence: evidence.to_string(),
        primary: with_detector_leads(a.primary.clone(), d, k),
        support_tests: a.support_tests.clone(),
        method: "Primary comparison and support tests: see `primary.definition` and docs/statistics.md \
                 \"Support\"; the verdict uses them only. `comparisons`: DeLong, DeLong & Clarke-Pearson (1988) paired test of AUC differences on the same cases (plain: \
                 cases independent) and its cluster-robust variance (Obuchowski 1997, clusters = cluster_by) under \
                 `clustered`, which the verdicts use; per-case score = minus the first firing index along the swept \
                 curve (ties 1/2), so the AUCs are those of `detectors`; two-sided p, 95 % CI = diff -/+ 1.96 se, no \
                 multiplicity adjustment; `bootstrap_ci95` = cluster-bootstrap percentile CI of the difference"
            .into(),
        alpha: compare::ALPHA,
        risk_vs_ttc: a.claim.clone(),
        comparisons: a.comparisons.clone(),
        cluster_by,
        clusters: a.clusters,
        bands: a.bands.clone(),
    }
}

/// What the main analysis's numbers are: `external calibration` when the calibration's provenance names other
/// input than these event tables (e.g. `paper`), else `in sample`.
fn evidence(calibration: &Calibration, input_digest: &str) -> &'static str {
    if calibration.provenance.input_digest == input_digest { "in sample" } else { "external calibration" }
}

/// The verdict of the summary: the primary comparison, the support tests and the bands, out of sample when there
/// is one.
fn verdict(main: &DelongSummary, oos: Option<&OutOfSample>) -> String {
    let (what, d) = match oos {
        Some(o) => (format!("out of sample ({} folds of clusters)", o.folds), &o.delong),
        None if main.evidence == "in sample" => {
            ("in sample (the risk thresholds were fitted on these dangerous onsets; use --folds K)".into(), main)
        }
        None => ("external calibration (fitted on other data than these events)".into(), main),
    };
    let bands: Vec<&str> = d.bands.iter().map(|b| b.verdict.as_str()).collect();
    format!(
        "{what}, clustered by {} ({}): {}; containment: {}",
        d.cluster_by.name(),
        crate::format::plural(d.clusters, "cluster"),
        d.risk_vs_ttc,
        if bands.is_empty() { "no band".to_string() } else { bands.join("; ") }
    )
}

/// The all-cases ROC (every case over the exposure it has): AUC per detector.
fn all_cases(
    c: &cases::Cases,
    sd: &[curves::CaseScore],
    sn: &[curves::CaseScore],
    ssd: &[curves::CaseScore],
    ssn: &[curves::CaseScore],
    sweeps: &curves::Sweeps,
    window_s: f64,
) -> ExposureSummary {
    let d: Vec<curves::CaseScore> = sd.iter().chain(ssd).copied().collect();
    let n: Vec<curves::CaseScore> = sn.iter().chain(ssn).copied().collect();
    let all = curves::curves(&d, &n, sweeps);
    let mut short_cases: Vec<ShortCase> = c
        .short_dangerous
        .iter()
        .chain(&c.short_normal)
        .map(|p| ShortCase {
            trip: p.event.trip.clone(),
            event_id: p.event.event_id,
            label: p.event.label,
            exposure_s: p.window.exposure_s,
        })
        .collect();
    short_cases.sort_by(|a, b| a.trip.cmp(&b.trip).then(a.event_id.cmp(&b.event_id)));
    ExposureSummary {
        alarm_window_s: window_s,
        definition: format!(
            "every case is scored over {window_s} s: a dangerous case over the {window_s} s before its onset, a \
             calm-following window (normal, without onset: the main ROC's negatives) over a {window_s} s stretch at \
             a random offset seeded per case (its end may adjoin the approach to the next braking; light and \
             moderate brakings are under `strata`); exposure = onset (or window end) \
             minus max(window start, first series sample), full when short of {window_s} s by at most one sample \
             interval (windows start at the first sample at or after onset - {window_s} s); cases with less are \
             left out of the main ROC and listed here, and scored over what they have in the all-cases ROC"
        ),
        short_cases,
        all_cases_dangerous: d.len(),
        all_cases_normal: n.len(),
        all_cases: all
            .iter()
            .zip(curves::aucs(&all))
            .map(|(c, auc)| AllCasesAuc { detector: c.name.to_string(), auc })
            .collect(),
    }
}

/// `roc.csv` rows: per curve, thresholds ascending.
fn rows(curves: &[curves::Curve]) -> Vec<RocRow> {
    let mut rows = Vec::new();
    for c in curves {
        let pts = c.points(&vec![1; c.first_d.len()], &vec![1; c.first_n.len()]);
        let mut r: Vec<RocRow> = c
            .thresholds
            .iter()
            .zip(&pts)
            .map(|(&threshold, p)| RocRow { detector: c.name, threshold, tpr: p.tpr, fpr: p.fpr })
            .collect();
        r.sort_by(|a, b| a.threshold.total_cmp(&b.threshold));
        rows.extend(r);
    }
    rows
}

/// Computes the ROC curves, AUCs with CIs, operating points, lead times, clustered tests, containment bands,
/// the all-cases ROC, the out-of-sample ROC when `settings.folds` > 0 (calibrations fitted with `calibrate`) and
/// the cut-in statistics. `calibration_source` names the calibration in the summary.
pub fn roc(
    tables: &EventTables,
    calibration: &Calibration,
    calibration_source: &str,
    settings: &RocSettings,
    calibrate: &CalibrateSettings,
) -> Result<RocReport, RocError> {
    roc_with(tables, calibration, calibration_source, settings, calibrate, &CaseRules::default())
}

/// Why there is no calm-following case with the full window: the normal cases there are, in words.
fn no_normal(c: &cases::Cases, events: usize, window_s: f64) -> RocError {
    let longest = |v: &[cases::Prepared]| v.iter().map(|p| p.window.exposure_s).fold(f64::NEG_INFINITY, f64::max);
    let mut why = if c.short_normal.is_empty() {
        "there is no calm-following case".to_string()
    } else {
        format!(
            "{} calm-following cases are all shorter (longest exposure {:.2} s); lower [roc] alarm_window_s to score \
             them",
            c.short_normal.len(),
            longest(&c.short_normal)
        )
    };
    let light = c.light.len() + c.short_light.len();
    if light > 0 {
        why.push_str(&format!(
            "; {light} normal cases with a braking onset (light braking, longest exposure {:.2} s) are no negatives of \
             the main ROC",
            longest(&c.light).max(longest(&c.short_light))
        ));
    }
    RocError::NoNormalEvents { events, without_series: c.without_series, alarm_window_s: window_s, why }
}

/// [`roc`] with the moderate-braking band and the overlap rule of `rules` (the commands pass the configured
/// `[events]` and `[replay.controller]` settings, [`CaseRules::new`]).
pub fn roc_with(
    tables: &EventTables,
    calibration: &Calibration,
    calibration_source: &str,
    settings: &RocSettings,
    calibrate: &CalibrateSettings,
    rules: &CaseRules,
) -> Result<RocReport, RocError> {
    check(settings)?;
    let c = cases::prepare(tables, settings, rules);
    let counts = RocCounts {
        events: tables.events.len(),
        dangerous: c.dangerous.len(),
        normal: c.normal.len(),
        dangerous_short_exposure: c.short_dangerous.len(),
        normal_short_exposure: c.short_normal.len(),
        ambiguous_excluded: c.ambiguous,
        dangerous_without_onset: c.dangerous_without_onset,
        without_series: c.without_series,
        non_monotone: 0,
    };
    if c.normal.is_empty() {
        return Err(no_normal(&c, counts.events, settings.alarm_window_s));
    }
    if c.dangerous.is_empty() {
        return Err(RocError::NoDangerousEvents {
            events: counts.events,
            without_onset: counts.dangerous_without_onset,
            without_series: counts.without_series,
        });
    }
    let (d, n) = (refs(&c.dangerous), refs(&c.normal));
    let sweeps = curves::Sweeps::new(calibration, settings);
    let k = &calibration.kinematics;
    let (sd, sn) = (curves::score_cases(&d, &sweeps, k), curves::score_cases(&n, &sweeps, k));
    let (ssd, ssn) = (
        curves::score_cases(&refs(&c.short_dangerous), &sweeps, k),
        curves::score_cases(&refs(&c.short_normal), &sweeps, k),
    );
    let counts = RocCounts { non_monotone: sd.iter().chain(&sn).filter(|s| !s.monotone).count(), ..counts };
    let (cd, cn, names) = folds::clusters_of(&d, &n, settings.cluster_by)?;
    let main = curves::curves(&sd, &sn, &sweeps);
    let a = compare::analyse(&main, &sd, &sn, &cd, &cn, settings);
    let input_digest = crate::calibrate::provenance::input_digest(tables);
    let delong = delong_summary(&a, settings.cluster_by, evidence(calibration, &input_digest), &d, k);
    let oos = if settings.folds > 0 {
        let (od, on, fits) =
            folds::out_of_sample(tables, &d, &n, (&cd, &cn), &names, settings, calibrate, settings.cluster_by)?;
        let oos = compare::analyse(&curves::curves(&od, &on, &sweeps), &od, &on, &cd, &cn, settings);
        Some((oos, od, fits))
    } else {
        None
    };
    let headline = oos.as_ref().map_or((&a, delong.evidence.as_str()), |o| (&o.0, "out of sample"));
    let band_g = (
        rules.moderate_band_mps2.0 / crate::events::STANDARD_GRAVITY,
        rules.moderate_band_mps2.1 / crate::events::STANDARD_GRAVITY,
    );
    let strata_input = strata::StrataInput {
        tables,
        cases: &c,
        scores: (&sd, &sn),
        sweeps: &sweeps,
        kinematics: k,
        main: headline,
        band_g: ((band_g.0 * 1e9).round() / 1e9, (band_g.1 * 1e9).round() / 1e9),
    };
    let strata = strata::strata(&strata_input, settings, calibrate, &|p| with_detector_leads(p, &d, k))?;
    let out_of_sample = oos.map(|(oos, od, fits)| OutOfSample {
        folds: settings.folds,
        seed: settings.fold_seed,
        fold_calibrations: fits,
        detectors: oos.detectors.clone(),
        operating_points: with_lead_times(oos.operating_points.clone(), &d, &od),
        delong: delong_summary(&oos, settings.cluster_by, "out of sample", &d, k),
    });
    let (personalisation, personalisation_not_made) = match settings.by {
        crate::calibrate::CalibrateBy::Population => (None, None),
        crate::calibrate::CalibrateBy::Driver => match personal::personalisation(tables, &d, &n, settings, calibrate) {
            Ok(p) => (Some(p), None),
            Err(e) => (None, Some(e.to_string())),
        },
    };
    let verdict = format!("{}; {}", verdict(&delong, out_of_sample.as_ref()), strata.verdict);
    Ok(RocReport {
        skipped: c.skipped.clone(),
        rows: rows(&main),
        summary: RocSummary {
            tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
            input_digest,
            calibration_source: calibration_source.to_string(),
            calibration: calibration.clone(),
            counts,
            min_lead_s: settings.min_lead_s,
            overlap_confirm_s: rules.overlap_confirm_s,
            pr1_fixed: sweeps.pr1_fixed,
            thr1_fixed: settings.thr1_fixed,
            detectors: a.detectors,
            delong,
            operating_points: with_lead_times(a.operating_points, &d, &sd),
            cut_in: cut_in::cut_in_stats(&tables.events),
            bootstrap: settings.bootstrap,
            exposure: all_cases(&c, &sd, &sn, &ssd, &ssn, &sweeps, settings.alarm_window_s),
            out_of_sample,
            personalisation,
            personalisation_not_made,
            strata,
            verdict,
        },
    })
}

/// The alarm window of one case of the main ROC ([`scored_windows`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ScoredWindow {
    /// Trip id.
    pub trip: String,
    /// Event id.
    pub event_id: u32,
    /// Label.
    pub label: Label,
    /// Window start and end, s.
    pub start: f64,
    /// End (the onset for a case with an onset), s.
    pub end: f64,
    /// Time spanned by the series samples scored (last − first), s.
    pub sample_span_s: f64,
    /// The series' median sample interval, s.
    pub sample_interval_s: f64,
}

/// The alarm windows of the cases the main ROC scores (dangerous, then normal, each in (trip, event) order): every
/// one is `settings.alarm_window_s` long.
pub fn scored_windows(tables: &EventTables, settings: &RocSettings) -> Vec<ScoredWindow> {
    let c = cases::prepare(tables, settings, &CaseRules::default());
    c.dangerous
        .iter()
        .chain(&c.normal)
        .map(|p| ScoredWindow {
            trip: p.event.trip.clone(),
            event_id: p.event.event_id,
            label: p.event.label,
            start: p.window.start,
            end: p.window.end,
            sample_span_s: p.sample_span_s(),
            sample_interval_s: cases::median_interval_s(p.series),
        })
        .collect()
}

/// The `[roc]` settings `ndrisk run` uses: the configured ones, with `folds` = [`RUN_FOLDS`] (at most the
/// clusters) when the config leaves them off and the main ROC's cases form at least [`MIN_CLUSTERS`] clusters;
/// otherwise the
/// second value says why the ROC stays in sample (a note the run prints).
pub fn run_settings(tables: &EventTables, configured: &RocSettings) -> (RocSettings, Option<String>) {
    let mut s = configured.clone();
    if s.folds > 0 {
        return (s, None);
    }
    let c = cases::prepare(tables, &s, &CaseRules::default());
    let clusters = folds::clusters_of(&refs(&c.dangerous), &refs(&c.normal), s.cluster_by).map(|x| x.2.len());
    match clusters {
        Ok(k) if k >= MIN_CLUSTERS => {
            s.folds = RUN_FOLDS.min(k);
            (s, None)
        }
        Ok(k) => (
            s,
            Some(format!(
                "roc: in-sample only (no out-of-sample folds): the cases form {} (roc.cluster_by = \"{}\"), \
                 out-of-sample folds need at least {MIN_CLUSTERS} (compare::MIN_CLUSTERS)",
                crate::format::plural(k, "cluster"),
                configured.cluster_by.name()
            )),
        ),
        Err(e) => (s, Some(format!("roc: in-sample only (no out-of-sample folds): {e}"))),
    }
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
