//! `ndrisk calibrate EVENTS_DIR --out calibration.toml`: reads the event tables, runs
//! [`crate::calibrate::calibrate`] ([`calibrate`], the typed result) and writes the calibration TOML plus the
//! report JSON (Table 1 with the intercept's SE, bootstrap CIs, counts, the onsets used) next to it. The two files
//! are published as one pair ([`crate::output_set::FileSet`]: staged beside their final names, one commit
//! journal, renames): after a `kill -9` at any point they are the old pair or the new pair, or a journal that
//! the next writer or reader rolls forward to the new pair. [`write`] is the plain writer `ndrisk run` uses.

use super::write_atomic;
use crate::calibrate::CalibrationReport;
use crate::cli::Ctx;
use crate::error::{Outcome, UsageError};
use crate::events::EventTables;
use crate::output_set::FileSet;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Arguments of `ndrisk calibrate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder written by `ndrisk extract` (events.parquet, onsets.csv, series.parquet), or the N folders of
    /// `extract --shard I/N` (combined as `ndrisk merge` combines them).
    #[arg(required = true, num_args = 1..)]
    pub events_dir: Vec<PathBuf>,
    /// Calibration TOML to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Report JSON to write (default: next to the TOML, `<stem>.report.json`).
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Default report path: `calibration.toml` → `calibration.report.json` in the same folder.
pub fn report_path(out: &Path) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "calibration".into());
    out.with_file_name(format!("{stem}.report.json"))
}

/// The typed result of the calibration stage: what `calibration.toml` and its report JSON hold.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// The report (`<stem>.report.json`), with the calibration in it.
    pub report: CalibrationReport,
    /// The calibration TOML text, as written.
    pub toml: String,
    /// The stage's warnings, each naming the input.
    pub warnings: Vec<String>,
}

/// Calibrate from the event tables read from `input` (named in errors and warnings).
pub fn calibrate(ctx: &Ctx, tables: &EventTables, input: &str) -> anyhow::Result<Calibrated> {
    let report = crate::calibrate::calibrate(tables, &ctx.config.calibrate)
        .with_context(|| format!("cannot calibrate from {input}"))?;
    let toml = report.calibration.to_toml_string().context("cannot serialise the calibration")?;
    let warnings = report.warnings.iter().map(|w| format!("{input}: {w}")).collect();
    Ok(Calibrated { report, toml, warnings })
}

/// The report JSON text.
fn report_json(c: &Calibrated) -> anyhow::Result<String> {
    let mut json = serde_json::to_string_pretty(&c.report).context("cannot serialise the calibration report")?;
    json.push('\n');
    Ok(json)
}

/// Writes the calibration TOML to `out` and the report JSON to `report_file`, each atomically (for a caller that
/// publishes the folder holding them as a whole, like `ndrisk run`; the command publishes the pair with
/// [`FileSet`]).
pub fn write(c: &Calibrated, out: &Path, report_file: &Path) -> anyhow::Result<()> {
    write_atomic(out, c.toml.as_bytes())?;
    write_atomic(report_file, report_json(c)?.as_bytes())
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let report_file = args.report.clone().unwrap_or_else(|| report_path(&args.out));
    if report_file == args.out {
        return Err(UsageError(format!("--report {} is the same file as --out", report_file.display())).into());
    }
    // The pair is staged beside its final names and published with one commit (crate::output_set::FileSet); a
    // second writer of either file is refused before anything is read.
    let (set, notes) = FileSet::begin(&[&args.out, &report_file])
        .with_context(|| format!("cannot write {} and {}", args.out.display(), report_file.display()))?;
    for n in notes {
        eprintln!("note: {n}");
    }
    let (tables, input, skipped_rows) = super::event_set::read_event_dirs(&args.events_dir)?;
    super::event_set::strict_rows(ctx, &skipped_rows)?;
    let c = calibrate(ctx, &tables, &input)?;
    set.write(0, c.toml.as_bytes()).with_context(|| format!("cannot write {}", args.out.display()))?;
    set.write(1, report_json(&c)?.as_bytes()).with_context(|| format!("cannot write {}", report_file.display()))?;
    set.commit().with_context(|| format!("cannot publish {} and {}", args.out.display(), report_file.display()))?;
    if ctx.verbose > 0 {
        let (r, k) = (&c.report, &c.report.calibration);
        eprintln!(
            "calibrate: {} onsets; 1/TTC slope {:.4} (p = {:.3e}, speed dependent: {}), c5/c50/c95 = {:.3}/{:.3}/{:.3}; \
             TM thresholds {:.3}/{:.3}/{:.3} s; wrote {} and {}",
            r.counts.used,
            r.fit_ittc.slope,
            r.fit_ittc.p,
            k.obvious_risk.speed_dependent,
            k.obvious_risk.intercept_p5,
            k.obvious_risk.intercept_p50,
            k.obvious_risk.intercept_p95,
            k.potential_risk.tm_pr1,
            k.potential_risk.tm_pr2,
            k.potential_risk.tm_pr3,
            args.out.display(),
            report_file.display()
        );
    }
    Ok(Outcome::from_warnings(skipped_rows).merge(Outcome::from_warnings(c.warnings)))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn report_sits_next_to_the_toml() {
        assert_eq!(report_path(Path::new("out/cal.toml")), PathBuf::from("out/cal.report.json"));
        assert_eq!(report_path(Path::new("calibration.toml")), PathBuf::from("calibration.report.json"));
    }

    #[test]
    fn atomic_write_replaces_content() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/x.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path().join("sub")).unwrap().count(), 1);
    }
}
