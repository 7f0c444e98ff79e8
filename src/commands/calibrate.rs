//! `ndrisk calibrate EVENTS_DIR --out calibration.toml`: reads the event tables, runs the calibration stage
//! ([`crate::calibrate::stage`]) and writes the calibration TOML plus the report JSON (Table 1 with the
//! intercept's SE, bootstrap CIs, counts, the onsets used) next to it. The two files are published as one pair
//! ([`crate::output_set::FileSet`]: staged beside their final names, one commit journal, renames): after a
//! `kill -9` at any point they are the old pair or the new pair, or a journal that the next writer or reader rolls
//! forward to the new pair.

use super::UsageError;
use crate::calibrate::stage::{calibrate_with, final_block, is_calibration, is_report, report_json, report_path};
use crate::commands::Ctx;
use crate::output_set::FileSet;
use crate::progress::{say, tell};
use crate::warnings::Outcome;
use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `ndrisk calibrate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// EVENTS_DIR: one event set, or the N shard folders of one.
    #[command(flatten)]
    pub events: super::args::EventDirs,
    /// Calibration TOML to write.
    /// An existing file that is not an ndrisk calibration is refused unless --replace; other files beside it
    /// are left alone.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace a file at --out (or --report) that is not what this command writes.
    #[arg(long)]
    pub replace: bool,
    /// Report JSON to write (default: next to the TOML, `<stem>.report.json`).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// `driver`: also fit the random-intercept model of 1/TTC and TM per driver and write each driver's
    /// thresholds (`[population_model]`, `[drivers."<id>"]`; docs/statistics.md). Default: `[calibrate] by`.
    #[arg(long, value_enum)]
    pub by: Option<crate::calibrate::CalibrateBy>,
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    super::event_set::check_event_dirs(&args.events.events_dir, "calibrate")?;
    let report_file = args.report.clone().unwrap_or_else(|| report_path(&args.out));
    if report_file == args.out {
        return Err(UsageError(format!("--report {} is the same file as --out", report_file.display())).into());
    }
    // The pair is staged beside its final names and published with one commit (crate::output_set::FileSet); a
    // second writer of either file is refused before anything is read.
    super::check_own_files(
        &[
            (&args.out, is_calibration, "an ndrisk calibration"),
            (&report_file, is_report, "an ndrisk calibration report"),
        ],
        args.replace,
    )?;
    let (set, notes) = FileSet::begin(&[&args.out, &report_file])
        .with_context(|| format!("cannot write {} and {}", args.out.display(), report_file.display()))?;
    for n in notes {
        tell!("note: {n}");
    }
    let (tables, input, skipped_rows) = super::event_set::read_event_dirs(&args.events.events_dir)?;
    super::event_set::strict_rows(ctx, &skipped_rows)?;
    let mut settings = ctx.config.calibrate.clone();
    if let Some(by) = args.by {
        settings.by = by;
    }
    let c = calibrate_with(&ctx.config, &settings, &tables, &input)?;
    set.write(0, c.toml.as_bytes()).with_context(|| format!("cannot write {}", args.out.display()))?;
    set.write(1, report_json(&c)?.as_bytes()).with_context(|| format!("cannot write {}", report_file.display()))?;
    set.commit().with_context(|| format!("cannot publish {} and {}", args.out.display(), report_file.display()))?;
    for line in final_block(&c, &input, &[&args.out, &report_file]) {
        say!("{line}");
    }
    Ok(Outcome::from_warnings(skipped_rows).merge(Outcome::from_warnings(c.warnings)))
}
