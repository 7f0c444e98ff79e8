//! The ROC stage as the commands use it: the event tables and a calibration in, the [`RocReport`] and the
//! stage's warnings (each naming the input) out ([`roc_stage`]); the two files it is written to ([`write`],
//! [`ROC_CSV`], [`ROC_SUMMARY`]) and the lines that say what was found ([`final_block`]). Nothing is printed here.

use super::RocReport;
use crate::events::EventTables;
use anyhow::Context;
use std::path::Path;
use takeover::Calibration;

/// ROC curve file name.
pub const ROC_CSV: &str = "roc.csv";
/// Summary file name.
pub const ROC_SUMMARY: &str = "roc_summary.json";

/// Writes `bytes` to `path` atomically; the error names the file.
fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    crate::atomic::write_file(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// The ROC of the event tables read from `input` with calibration `cal` (from `source`, a file or `paper`), and
/// the stage's warnings (events left out, non-monotone sweeps); `rules` carry the configured moderate-braking
/// band and the controller's overlap rule ([`super::CaseRules::new`]).
#[allow(clippy::too_many_arguments)]
pub fn roc_stage(
    calibrate: &crate::calibrate::CalibrateSettings,
    tables: &EventTables,
    input: &str,
    cal: &Calibration,
    source: &str,
    settings: &super::RocSettings,
    rules: &super::CaseRules,
) -> anyhow::Result<(RocReport, Vec<String>)> {
    let report = super::roc_with(tables, cal, source, settings, calibrate, rules)
        .with_context(|| format!("cannot compute the ROC from {input}"))?;
    let s = &report.summary;
    let mut warnings: Vec<String> = report
        .skipped
        .iter()
        .map(|(trip, ev, why)| format!("{input}: trip {trip} event {ev} left out of the ROC: {why}"))
        .collect();
    if s.counts.without_series > 0 {
        warnings.push(format!(
            "{input}: {} car-following events have no series and were left out of the ROC",
            s.counts.without_series
        ));
    }
    if s.counts.dangerous_without_onset > 0 {
        warnings.push(format!(
            "{input}: {} dangerous car-following events have no braking onset and were left out of the ROC",
            s.counts.dangerous_without_onset
        ));
    }
    if let Some(why) = &s.personalisation_not_made {
        warnings.push(format!("{input}: {why}"));
    }
    if s.counts.non_monotone > 0 {
        warnings.push(format!(
            "{} events were not monotone in a risk sweep (check the calibration)",
            s.counts.non_monotone
        ));
    }
    Ok((report, warnings))
}

/// The `roc_summary.json` text.
pub fn summary_json(report: &RocReport) -> anyhow::Result<String> {
    let mut json = serde_json::to_string_pretty(&report.summary).context("cannot serialise the ROC summary")?;
    json.push('\n');
    Ok(json)
}

/// Writes `out/roc.csv` and `out/roc_summary.json`, each atomically (for `ndrisk run`, which publishes its whole
/// folder; the command publishes the pair with [`crate::output_set::FileSet`]).
pub fn write(report: &RocReport, out: &Path) -> anyhow::Result<()> {
    write_file(&out.join(ROC_CSV), super::to_csv(&report.rows).as_bytes())?;
    write_file(&out.join(ROC_SUMMARY), summary_json(report)?.as_bytes())
}

/// One stratum in one line: its negatives, the primary comparison's TPRs and the claim's word.
fn stratum_line(st: &super::StratumSummary) -> String {
    let word = super::strata::claim_word(&st.verdict);
    match &st.primary {
        Some(p) => {
            let rows: Vec<String> = p.rows.iter().map(|r| format!("{} {:.3}", r.detector, r.tpr)).collect();
            format!(
                "  negatives {} ({}, {}): TPR at FPR {:.3}: RL >= 1 {:.3}; {}; {word}",
                st.stratum.name(),
                st.negatives,
                st.evidence,
                p.matched_fpr,
                p.algorithm_tpr,
                rows.join(", ")
            )
        }
        None => format!("  negatives {} (0): {word}", st.stratum.name()),
    }
}

/// The lines `roc` prints when it has written `files`: the events used, where each curve ends, the primary
/// comparison, the calibrated operating points and the verdict — out of sample when folds ran, each line saying
/// which (also the ROC block of `run`'s final block).
pub fn final_block(s: &super::RocSummary, input: &str, files: &[&Path]) -> Vec<String> {
    let c = &s.counts;
    let (d, ops) = match &s.out_of_sample {
        Some(o) => (&o.delong, &o.operating_points),
        None => (&s.delong, &s.operating_points),
    };
    let label = &d.evidence;
    let ends: Vec<String> = s.detectors.iter().map(|d| format!("{} {:.3}", d.detector, d.support.fpr_max)).collect();
    let ops: Vec<String> = ops.iter().map(|o| format!("{}: TPR {:.3}, FPR {:.3}", o.name, o.tpr, o.fpr)).collect();
    let p = &d.primary;
    let rows: Vec<String> = p.rows.iter().map(|r| format!("{} {:.3}", r.detector, r.tpr)).collect();
    let mut lines = vec![
        format!(
            "ROC of {input}: {} dangerous and {} normal car-following events, calibration {} ({}); windows end {} s \
             before the onset",
            c.dangerous, c.normal, s.calibration_source, s.delong.evidence, s.min_lead_s
        ),
        format!("  curves end at FPR: {}", ends.join(", ")),
        format!(
            "  primary comparison ({label}, {}): TPR at FPR {:.3}: RL >= 1 {:.3}; {}",
            crate::format::plural(p.clusters, "cluster"),
            p.matched_fpr,
            p.algorithm_tpr,
            rows.join(", ")
        ),
    ];
    if !ops.is_empty() {
        lines.push(format!("  operating points ({label}): {}", ops.join("; ")));
    }
    lines.push(format!("  verdict ({label}): {}", d.risk_vs_ttc));
    for st in &s.strata.strata {
        lines.push(stratum_line(st));
    }
    if let Some(p) = &s.personalisation {
        lines.push(format!(
            "  personalisation ({} drivers, {} folds stratified by driver): {}",
            p.drivers, p.folds, p.verdict
        ));
    }
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    if !names.is_empty() {
        lines.push(format!("wrote {}", names.join(" and ")));
    }
    lines
}
