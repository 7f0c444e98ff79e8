//! `ndrisk roc EVENTS_DIR [--calibration FILE] --out DIR`: reads the event tables and writes `DIR/roc.csv`
//! (`detector, threshold, tpr, fpr`) and `DIR/roc_summary.json` (AUCs with bootstrap CIs, the calibrated
//! algorithm's operating points at RL ≥ 1 and RL ≥ 2 with warning lead times, paired DeLong tests of the risk
//! sweeps against TTC, THW and TM under `delong`, cut-in sections), published together as one pair
//! ([`crate::output_set::FileSet`], as `calibrate` publishes its pair): DIR may hold other files (the calibration
//! used, a run's other outputs), which stay.
//! Without `--calibration` the paper's values ([`takeover::Calibration::paper`]) are used.
//!
//! [`crate::roc::stage::roc_stage`] computes the typed result ([`crate::roc::RocReport`] and the warnings).

use crate::commands::Ctx;
use crate::output_set::FileSet;
use crate::progress::{say, tell};
use crate::roc::stage::{ROC_CSV, ROC_SUMMARY, final_block, roc_stage, summary_json};
use crate::warnings::Outcome;
use anyhow::Context;
use std::path::PathBuf;
use takeover::Calibration;

/// Arguments of `ndrisk roc`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// EVENTS_DIR: one event set, or the N shard folders of one.
    #[command(flatten)]
    pub events: super::args::EventDirs,
    /// Calibration TOML (default: the paper's values).
    #[arg(long, value_parser = super::args::existing)]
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
    /// Seed of the fold assignment and of the calm-following windows' random offsets (`[roc] fold_seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// `driver`: also compare out of sample the population's thresholds with each driver's own, on
    /// leave-trips-out folds (K = --folds, else 5), clustered by driver (`[roc] by`; docs/statistics.md).
    #[arg(long, value_enum)]
    pub by: Option<crate::calibrate::CalibrateBy>,
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    super::event_set::check_event_dirs(&args.events.events_dir, "roc")?;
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
    let (tables, input, skipped_rows) = super::event_set::read_event_dirs(&args.events.events_dir)?;
    super::event_set::strict_rows(ctx, &skipped_rows)?;
    let mut settings = ctx.config.roc.clone();
    settings.folds = args.folds.unwrap_or(settings.folds);
    settings.fold_seed = args.seed.unwrap_or(settings.fold_seed);
    settings.by = args.by.unwrap_or(settings.by);
    // The moderate-braking band from the labels' thresholds, the overlap rule from the replayed controller's.
    let rules = crate::roc::CaseRules::new(&ctx.config.events, &ctx.config.replay.controller);
    let (report, warnings) = roc_stage(&ctx.config.calibrate, &tables, &input, &cal, &source, &settings, &rules)?;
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
