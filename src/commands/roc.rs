//! `ndrisk roc EVENTS_DIR [--calibration FILE] --out DIR`: reads the event tables and writes `DIR/roc.csv`
//! (`detector, threshold, tpr, fpr`) and `DIR/roc_summary.json` (AUCs with bootstrap CIs, the calibrated
//! algorithm's operating points at RL ≥ 1 and RL ≥ 2 with warning lead times, paired DeLong tests of the risk
//! sweeps against TTC, THW and TM under `delong`, cut-in sections), published together as one pair
//! ([`crate::output_set::FileSet`], as `calibrate` publishes its pair): DIR may hold other files (the calibration
//! used, a run's other outputs), which stay.
//! Without `--calibration` the paper's values ([`takeover::Calibration::paper`]) are used.
//!
//! [`roc`] computes the typed result ([`crate::roc::RocReport`] and the warnings), [`write`] writes it.

use crate::commands::Ctx;
use crate::error::Outcome;
use crate::events::EventTables;
use crate::output_set::FileSet;
use crate::progress::{say, tell};
use crate::roc::RocReport;
use anyhow::Context;
use std::path::{Path, PathBuf};
use takeover::Calibration;

/// ROC curve file name.
pub const ROC_CSV: &str = "roc.csv";
/// Summary file name.
pub const ROC_SUMMARY: &str = "roc_summary.json";

/// Arguments of `ndrisk roc`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder written by `ndrisk extract`, or the N folders of `extract --shard I/N`.
    #[arg(required = true, num_args = 1..)]
    pub events_dir: Vec<PathBuf>,
    /// Calibration TOML (default: the paper's values).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Output folder.
    /// Other files in it are left alone; an existing roc.csv or roc_summary.json that ndrisk did not write
    /// is refused unless --replace.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace a file at --out that is not what this command writes.
    #[arg(long)]
    pub replace: bool,
    /// Out-of-sample ROC over K folds of clusters (`[roc] folds`; off by default; 2 <= K <= clusters).
    #[arg(long, value_name = "K")]
    pub folds: Option<usize>,
    /// Seed of the fold assignment (`[roc] fold_seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// `driver`: also compare out of sample the population's thresholds with each driver's own, on
    /// leave-trips-out folds (K = --folds, else 5), clustered by driver (`[roc] by`; docs/statistics.md).
    #[arg(long, value_enum)]
    pub by: Option<crate::calibrate::CalibrateBy>,
}

/// The ROC of the event tables read from `input` with calibration `cal` (from `source`, a file or `paper`), and
/// the stage's warnings (events left out, non-monotone sweeps).
pub fn roc(
    ctx: &Ctx,
    tables: &EventTables,
    input: &str,
    cal: &Calibration,
    source: &str,
    settings: &crate::roc::RocSettings,
) -> anyhow::Result<(RocReport, Vec<String>)> {
    let report = crate::roc::roc(tables, cal, source, settings, &ctx.config.calibrate)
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

fn summary_json(report: &RocReport) -> anyhow::Result<String> {
    let mut json = serde_json::to_string_pretty(&report.summary).context("cannot serialise the ROC summary")?;
    json.push('\n');
    Ok(json)
}

/// Writes `out/roc.csv` and `out/roc_summary.json`, each atomically (for `ndrisk run`, which publishes its whole
/// folder; the command publishes the pair with [`FileSet`]).
pub fn write(report: &RocReport, out: &Path) -> anyhow::Result<()> {
    super::write_atomic(&out.join(ROC_CSV), crate::roc::to_csv(&report.rows).as_bytes())?;
    super::write_atomic(&out.join(ROC_SUMMARY), summary_json(report)?.as_bytes())
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    // The pair is published with one commit (FileSet, as calibrate does): DIR may hold other files, such as the
    // calibration used; a second writer of either file is refused before anything is read.
    let (csv, json) = (args.out.join(ROC_CSV), args.out.join(ROC_SUMMARY));
    let is_csv = |b: &[u8]| b.starts_with(b"detector,threshold,");
    let is_json = |b: &[u8]| serde_json::from_slice::<serde_json::Value>(b).is_ok_and(|v| v.get("detectors").is_some());
    super::check_own_files(
        &[(&csv, is_csv, "an ndrisk ROC table"), (&json, is_json, "an ndrisk ROC summary")],
        args.replace,
    )?;
    let (set, notes) = FileSet::begin(&[&csv, &json])
        .with_context(|| format!("cannot write {} and {}", csv.display(), json.display()))?;
    for n in notes {
        tell!("note: {n}");
    }
    let (cal, source) = match &args.calibration {
        Some(p) => {
            super::settle_calibration(p)?;
            (Calibration::load(p)?, p.display().to_string())
        }
        None => (Calibration::paper(), "paper".to_string()),
    };
    let (tables, input, skipped_rows) = super::event_set::read_event_dirs(&args.events_dir)?;
    super::event_set::strict_rows(ctx, &skipped_rows)?;
    let mut settings = ctx.config.roc.clone();
    settings.folds = args.folds.unwrap_or(settings.folds);
    settings.fold_seed = args.seed.unwrap_or(settings.fold_seed);
    settings.by = args.by.unwrap_or(settings.by);
    let (report, warnings) = roc(ctx, &tables, &input, &cal, &source, &settings)?;
    set.write(0, crate::roc::to_csv(&report.rows).as_bytes())
        .with_context(|| format!("cannot write {}", csv.display()))?;
    set.write(1, summary_json(&report)?.as_bytes()).with_context(|| format!("cannot write {}", json.display()))?;
    set.commit().with_context(|| format!("cannot publish {} and {}", csv.display(), json.display()))?;
    for line in final_block(&report.summary, &input, &[&csv, &json]) {
        say!("{line}");
    }
    if ctx.verbose > 0 {
        eprintln!("roc: clustered verdict: {}", report.summary.verdict);
    }
    Ok(Outcome::from_warnings(skipped_rows).merge(Outcome::from_warnings(warnings)))
}

/// What `roc` prints when it has written `files`: the events used, every detector's AUC, the calibrated
/// operating points and the verdict (also the ROC block of `run`'s final block).
pub fn final_block(s: &crate::roc::RocSummary, input: &str, files: &[&Path]) -> Vec<String> {
    let c = &s.counts;
    let aucs: Vec<String> = s.detectors.iter().map(|d| format!("{} {:.3}", d.detector, d.auc)).collect();
    let ops: Vec<String> =
        s.operating_points.iter().map(|o| format!("{}: TPR {:.3}, FPR {:.3}", o.name, o.tpr, o.fpr)).collect();
    let mut lines = vec![
        format!(
            "ROC of {input}: {} dangerous and {} normal car-following events, calibration {}",
            c.dangerous, c.normal, s.calibration_source
        ),
        format!("  AUC: {}", aucs.join(", ")),
    ];
    if !ops.is_empty() {
        lines.push(format!("  operating points: {}", ops.join("; ")));
    }
    lines.push(format!("  verdict: {}", s.delong.risk_vs_ttc));
    if let Some(p) = &s.personalisation {
        lines.push(format!("  personalisation ({} drivers, {} folds by trip): {}", p.drivers, p.folds, p.verdict));
    }
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    if !names.is_empty() {
        lines.push(format!("wrote {}", names.join(" and ")));
    }
    lines
}
