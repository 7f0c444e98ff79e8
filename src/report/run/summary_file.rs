//! `summary.json` of `ndrisk run` (data-schema/run-summary.schema.json): every stage with its status, what
//! extraction read, the calibration's thresholds and fits, the ROC's AUCs and operating points, the figures, the
//! warnings and the settings that differ from the defaults. Library types, so a consumer of a run folder reads
//! them without the CLI; [`super::run_pipeline`] fills and writes them.

use crate::events::{EventKind, EventTables, Label};
use crate::report::html::{self, StageStatus};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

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
    /// What the numbers below are: `out of sample` wherever folds ran, else `in sample` or `external
    /// calibration`.
    pub evidence: String,
    /// FPR at which each detector's curve ends (`support.fpr_max`).
    pub fpr_max: BTreeMap<String, f64>,
    /// The primary comparison's matched FPR (the calibrated algorithm's FPR at RL ≥ 1, or the floor).
    pub primary_fpr: f64,
    /// TPR at that FPR: `rl>=1` and each threshold detector.
    pub primary_tpr: BTreeMap<String, f64>,
    /// Full-range AUC per detector: descriptive (chord beyond `fpr_max`).
    pub auc: BTreeMap<String, f64>,
    /// The calibrated algorithm's operating points.
    pub operating_points: Vec<RunOperatingPoint>,
    /// The verdict on the paper's claim, over the support.
    pub verdict: String,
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

/// The machine-readable `out/summary.json` of the run.
#[allow(clippy::too_many_arguments)]
pub(super) fn summary_file(
    out: &Path,
    logs: &Path,
    stages: &[(String, StageStatus)],
    tables: &EventTables,
    ex_summary: &crate::event_set::Summary,
    cal_report: Option<&crate::calibrate::CalibrationReport>,
    roc_summary: Option<&crate::roc::RocSummary>,
    figs: &super::figures::Figures,
    (warnings, settings): (&[String], &[String]),
) -> RunSummaryFile {
    RunSummaryFile {
        tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
        input: super::shown_path(logs),
        stages: stages
            .iter()
            .map(|(n, s)| {
                let (status, detail) = match s {
                    StageStatus::Done(d) => ("done", d.clone()),
                    StageStatus::Skipped(d) => ("skipped", d.clone()),
                    StageStatus::Failed(d) => ("failed", d.clone()),
                };
                StageRecord { stage: n.clone(), status: status.into(), detail }
            })
            .collect(),
        trips_read: ex_summary.trips_read,
        trips_skipped: ex_summary.skipped.clone(),
        events_by_kind: events_by_kind(tables),
        onsets: tables.onsets.len(),
        calibration: cal_report.map(|r| RunCalibration {
            obvious_risk: r.calibration.obvious_risk,
            potential_risk: r.calibration.potential_risk,
            fit: r.calibration.fit,
            onsets_used: r.counts.used,
        }),
        roc: roc_summary.map(|s| {
            let (d, dets, ops) = match &s.out_of_sample {
                Some(o) => (&o.delong, &o.detectors, &o.operating_points),
                None => (&s.delong, &s.detectors, &s.operating_points),
            };
            let mut primary_tpr: BTreeMap<String, f64> =
                d.primary.rows.iter().map(|r| (r.detector.clone(), r.tpr)).collect();
            primary_tpr.insert("rl>=1".into(), d.primary.algorithm_tpr);
            RunRoc {
                counts: s.counts,
                evidence: d.evidence.clone(),
                fpr_max: dets.iter().map(|x| (x.detector.clone(), x.support.fpr_max)).collect(),
                primary_fpr: d.primary.matched_fpr,
                primary_tpr,
                auc: dets.iter().map(|x| (x.detector.clone(), x.auc)).collect(),
                verdict: d.risk_vs_ttc.clone(),
                operating_points: ops
                    .iter()
                    .map(|o| RunOperatingPoint {
                        name: o.name.clone(),
                        tpr: o.tpr,
                        fpr: o.fpr,
                        lead_time_median_s: o.lead_time.median,
                    })
                    .collect(),
            }
        }),
        figures: figs.files.iter().map(|p| rel(out, p)).collect(),
        warnings: warnings.to_vec(),
        settings: settings.to_vec(),
    }
}

/// `path` relative to `root` with `/` separators (for stable listings).
fn rel(root: &Path, path: &Path) -> String {
    let p = path.strip_prefix(root).unwrap_or(path);
    p.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect::<Vec<_>>().join("/")
}

fn events_by_kind(t: &EventTables) -> BTreeMap<String, BTreeMap<String, usize>> {
    let mut m: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    for e in &t.events {
        *m.entry(e.kind.as_str().into()).or_default().entry(e.label.as_str().into()).or_default() += 1;
    }
    m
}

pub(super) fn html_summary(
    logs: &Path,
    t: &EventTables,
    ex: &crate::event_set::Summary,
    stages: Vec<(String, StageStatus)>,
    settings: Vec<String>,
) -> html::RunSummary {
    let mut events = Vec::new();
    for kind in [EventKind::CarFollowing, EventKind::CutIn] {
        for label in [Label::Dangerous, Label::Normal, Label::Ambiguous] {
            let n = t.events.iter().filter(|e| e.kind == kind && e.label == label).count();
            events.push(html::EventCount { kind: kind.as_str().into(), label: label.as_str().into(), n });
        }
    }
    let skipped = ex.skipped.iter().map(|s| (s.source.clone(), s.reason.clone())).collect();
    html::RunSummary {
        input: super::shown_path(logs),
        tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
        trips_ok: ex.trips_read,
        skipped,
        events,
        onsets: t.onsets.len(),
        stages,
        settings,
    }
}
