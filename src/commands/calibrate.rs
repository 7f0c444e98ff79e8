//! `ndrisk calibrate EVENTS_DIR --out calibration.toml`: reads the event tables, runs
//! [`crate::calibrate::calibrate`] ([`calibrate`], the typed result) and writes the calibration TOML plus the
//! report JSON (Table 1 with the intercept's SE, bootstrap CIs, counts, the onsets used) next to it. The two files
//! are published as one pair ([`crate::output_set::FileSet`]: staged beside their final names, one commit
//! journal, renames): after a `kill -9` at any point they are the old pair or the new pair, or a journal that
//! the next writer or reader rolls forward to the new pair. [`write`] is the plain writer `ndrisk run` uses.

use super::write_atomic;
use crate::calibrate::CalibrationReport;
use crate::commands::Ctx;
use crate::error::{Outcome, UsageError};
use crate::events::EventTables;
use crate::output_set::FileSet;
use crate::progress::{say, tell};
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
    calibrate_with(ctx, &ctx.config.calibrate, tables, input)
}

/// [`calibrate`] with `settings` instead of the config's `[calibrate]`.
pub fn calibrate_with(
    ctx: &Ctx,
    settings: &crate::calibrate::CalibrateSettings,
    tables: &EventTables,
    input: &str,
) -> anyhow::Result<Calibrated> {
    let report = crate::calibrate::calibrate(tables, settings).map_err(|e| {
        let hint = match e {
            crate::calibrate::CalibrateError::TooFewOnsets { .. } => format!(
                "; an event is dangerous when its peak deceleration reaches [events] dangerous_decel_g = {} g \
                 (docs/events.md \"6. Labels\"); [calibrate] min_onsets = {}",
                crate::error::Num(ctx.config.events.dangerous_decel_g),
                ctx.config.calibrate.min_onsets
            ),
            _ => String::new(),
        };
        anyhow::anyhow!("cannot calibrate from {input}: {e}{hint}")
    })?;
    let mut report = report;
    let changed = ctx.config.non_default();
    if !changed.is_empty() {
        report.calibration.provenance.notes = format!("settings that differ from the defaults: {}", changed.join("; "));
    }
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

/// What `calibrate` prints when it has written `files`: the onsets used, Table 1's two fits, the thresholds, the
/// files (also the calibration block of `run`'s final block).
pub fn final_block(c: &Calibrated, input: &str, files: &[&Path]) -> Vec<String> {
    let (r, k) = (&c.report, &c.report.calibration);
    let fit = |f: &crate::stats::ols::OlsFit| {
        format!("{:.3} + {:.4}·v (p = {:.3}, R² = {:.2}, n = {})", f.intercept, f.slope, f.p, f.r2, f.n)
    };
    let o = &k.obvious_risk;
    let pr = &k.potential_risk;
    let mut lines = vec![
        format!(
            "calibrated from {input}: {} braking onsets used of {} dangerous car-following events",
            r.counts.used, r.counts.dangerous_car_following
        ),
        format!("  Table 1: 1/TTC = {} 1/s; TM = {} s", fit(&r.fit_ittc), fit(&r.fit_tm)),
        format!(
            "  obvious risk (1/TTC, 1/s): c5 / c50 / c95 = {:.3} / {:.3} / {:.3}{}",
            o.intercept_p5,
            o.intercept_p50,
            o.intercept_p95,
            if o.speed_dependent { format!(" + {:.4}·v", o.slope) } else { " (not speed dependent)".into() }
        ),
        format!("  potential risk (TM, s): PR1 / PR2 / PR3 = {:.2} / {:.2} / {:.2}", pr.tm_pr1, pr.tm_pr2, pr.tm_pr3),
    ];
    if let Some(d) = &r.drivers {
        lines.extend(driver_lines(d));
    }
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    if !names.is_empty() {
        lines.push(format!("wrote {}", names.join(" and ")));
    }
    lines
}

/// The per-driver lines of the final block: the model of each measure in words and the risk-level changes.
fn driver_lines(d: &crate::calibrate::drivers::DriverReport) -> Vec<String> {
    let m = &d.model;
    let words = |tau: f64, ci: [f64; 2], icc: f64, icc_ci: [f64; 2], p: f64, unit: &str| {
        format!(
            "τ = {tau:.3} {unit} (95 % CI {:.3}–{:.3}), ICC = {icc:.2} ({:.2}–{:.2}), LR test of τ² = 0: p {}",
            ci[0],
            ci[1],
            icc_ci[0],
            icc_ci[1],
            if p < 0.001 { "< 0.001".to_string() } else { format!("= {p:.3}") }
        )
    };
    let c = &d.risk_level_changes;
    vec![
        format!("  drivers: {} drivers, {} dangerous onsets", m.n_drivers, d.onsets),
        format!("    1/TTC: {}", words(m.tau_ittc, d.tau_ittc_ci, m.icc_ittc, m.icc_ittc_ci, m.lrt_p_ittc, "1/s")),
        format!("    TM:    {}", words(m.tau_tm, d.tau_tm_ci, m.icc_tm, m.icc_tm_ci, m.lrt_p_tm, "s")),
        format!(
            "    a driver's own thresholds change the risk level at {} of {} onsets ({} higher, {} lower)",
            c.higher + c.lower,
            c.onsets,
            c.higher,
            c.lower
        ),
    ]
}

/// Whether `bytes` are a calibration TOML ndrisk wrote (its `[provenance] tool` names ndrisk).
fn is_calibration(bytes: &[u8]) -> bool {
    let Ok(t) = std::str::from_utf8(bytes).map(toml::from_str::<toml::Table>) else { return false };
    t.ok().and_then(|t| t.get("provenance")?.get("tool")?.as_str().map(|s| s.starts_with("ndrisk"))).unwrap_or(false)
}

/// Whether `bytes` are a calibration report JSON (an object with the calibration in it).
fn is_report(bytes: &[u8]) -> bool {
    serde_json::from_slice::<serde_json::Value>(bytes).is_ok_and(|v| v.get("calibration").is_some())
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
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
    let (tables, input, skipped_rows) = super::event_set::read_event_dirs(&args.events_dir)?;
    super::event_set::strict_rows(ctx, &skipped_rows)?;
    let mut settings = ctx.config.calibrate.clone();
    if let Some(by) = args.by {
        settings.by = by;
    }
    let c = calibrate_with(ctx, &settings, &tables, &input)?;
    set.write(0, c.toml.as_bytes()).with_context(|| format!("cannot write {}", args.out.display()))?;
    set.write(1, report_json(&c)?.as_bytes()).with_context(|| format!("cannot write {}", report_file.display()))?;
    set.commit().with_context(|| format!("cannot publish {} and {}", args.out.display(), report_file.display()))?;
    for line in final_block(&c, &input, &[&args.out, &report_file]) {
        say!("{line}");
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
