//! `summary.json` of `ndrisk run` (data-schema/run-summary.schema.json): every stage with its status, what
//! extraction read, the calibration's thresholds and fits, the ROC's AUCs and operating points, the figures, the
//! warnings and the settings that differ from the defaults. Library types, so a consumer of a run folder reads
//! them without the CLI; `commands::run` fills and writes them.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One stage in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StageRecord {
    /// Stage name (`extract`, `calibrate`, `roc`, `simulate`, `replay`).
    pub stage: String,
    /// `done`, `skipped` or `failed`.
    pub status: String,
    /// What it wrote, why it was skipped, or the error.
    pub detail: String,
}

/// The calibration part of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RunCalibration {
    /// eq. 4–5 thresholds.
    pub obvious_risk: takeover::calibration::ObviousRisk,
    /// eq. 6–7 thresholds.
    pub potential_risk: takeover::calibration::PotentialRisk,
    /// Table 1 fits.
    pub fit: Option<takeover::calibration::Fits>,
    /// Onsets the calibration used.
    pub onsets_used: usize,
}

/// One operating point in the ROC part of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RunOperatingPoint {
    /// `RL>=1` or `RL>=2`.
    pub name: String,
    /// True-positive rate.
    pub tpr: f64,
    /// False-positive rate.
    pub fpr: f64,
    /// Median warning lead time, s.
    pub lead_time_median_s: Option<f64>,
}

/// The ROC part of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RunRoc {
    /// Events in the ROC.
    pub counts: crate::roc::RocCounts,
    /// AUC per detector.
    pub auc: BTreeMap<String, f64>,
    /// The calibrated algorithm's operating points.
    pub operating_points: Vec<RunOperatingPoint>,
}

/// `summary.json` of `ndrisk run`. The `trips_skipped`, `calibration` and `roc` objects are written with their keys
/// sorted at every depth, as this file has always had them ([`sorted_keys`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RunSummaryFile {
    /// `ndrisk <version>`.
    pub tool: String,
    /// LOGS, relative to the working directory when inside it.
    pub input: String,
    /// Every stage with its status.
    pub stages: Vec<StageRecord>,
    /// Trips read by extract.
    pub trips_read: usize,
    /// Trips extract skipped, with reasons.
    #[serde(serialize_with = "sorted_keys")]
    pub trips_skipped: Vec<crate::event_set::Skipped>,
    /// Events by kind, then label.
    pub events_by_kind: BTreeMap<String, BTreeMap<String, usize>>,
    /// Rows of onsets.csv.
    pub onsets: usize,
    /// The calibration, when calibration succeeded.
    #[serde(serialize_with = "sorted_keys")]
    pub calibration: Option<RunCalibration>,
    /// The ROC, when it succeeded.
    #[serde(serialize_with = "sorted_keys")]
    pub roc: Option<RunRoc>,
    /// Figure files, relative to DIR.
    pub figures: Vec<String>,
    /// Every warning of every stage.
    pub warnings: Vec<String>,
    /// Settings that differ from the defaults, `table.key = value` (empty: all defaults).
    pub settings: Vec<String>,
}

/// Serialises `v` with the keys of every object sorted (through [`serde_json::Value`], whose maps are sorted).
pub(crate) fn sorted_keys<T: Serialize, S: serde::Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    serde_json::to_value(v).map_err(serde::ser::Error::custom)?.serialize(s)
}
