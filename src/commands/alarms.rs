//! `ndrisk alarms LOGS [--calibration FILE]... --out DIR`: how often a calibration's risk levels would warn over
//! the car-following time of the logs ([`crate::alarms`]; docs/statistics.md "False alarms per hour of driving").
//! Writes `DIR/alarms.csv`, `DIR/alarms_summary.json` and `DIR/alarms_rates.svg|png`, published together as the
//! set DIR. Without `--calibration` the paper's values are used; two or more compare them.

use super::Ctx;
use crate::alarms::{AlarmsReport, AlarmsRequest};
use crate::progress::say;
use crate::warnings::Outcome;
use anyhow::Context;
use std::path::{Path, PathBuf};
use takeover::Calibration;

/// Arguments of `ndrisk alarms`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A folder searched recursively for trips (CSV folders and .mcap files), or one trip.
    #[arg(value_parser = super::args::existing)]
    pub logs: PathBuf,
    /// Calibration TOML whose risk levels are counted (repeat to compare several; default: the paper's values).
    #[arg(long, value_parser = super::args::existing)]
    pub calibration: Vec<PathBuf>,
    /// `--out DIR` and `--replace`.
    #[command(flatten)]
    pub out: super::args::FolderOut,
    /// Mapping TOML or `preset:NAME` for foreign names and units.
    #[arg(long, value_parser = super::args::mapping)]
    pub mapping: Option<PathBuf>,
    /// Drivers file `trip,driver` (rates per driver; intervals resample drivers).
    #[arg(long, value_name = "FILE", value_parser = super::args::existing)]
    pub drivers: Option<PathBuf>,
}

/// The calibrations of `--calibration` (the paper's when none), each with its name.
pub fn load_calibrations(files: &[PathBuf]) -> anyhow::Result<Vec<(String, Calibration)>> {
    if files.is_empty() {
        return Ok(vec![("paper".into(), Calibration::paper())]);
    }
    files
        .iter()
        .map(|p| {
            super::settle_calibration(p)?;
            let c = Calibration::load(p).with_context(|| format!("cannot use calibration {}", p.display()))?;
            Ok((p.display().to_string(), c))
        })
        .collect()
}

/// The lines `alarms` prints: per calibration the exposure and the RL ≥ 1/2/3 rates, the interval note, the files.
pub fn final_block(r: &AlarmsReport, out: &Path) -> Vec<String> {
    let s = &r.summary;
    let mut lines = vec![format!(
        "alarms over the car following of {} of {} trips ({} {}{}):",
        s.trips_read,
        s.trips_found,
        s.clusters,
        s.cluster_by,
        if s.clusters == 1 { "" } else { "s" }
    )];
    for c in &s.calibrations {
        lines.push(format!("  {}: {:.2} h, {:.1} km of car following", c.calibration, c.exposure_h, c.distance_km));
        for l in &c.levels {
            let show = |x: Option<f64>| x.map_or("n/a".to_string(), |v| format!("{v:.2}"));
            let ci = l.per_hour_ci.map(|i| format!(" [{:.2}, {:.2}]", i.lo, i.hi)).unwrap_or_default();
            lines.push(format!(
                "    RL ≥ {}: {} alarms, {} per hour{ci}, {} per 100 km",
                l.level,
                l.alarms,
                show(l.per_hour),
                show(l.per_100km)
            ));
        }
    }
    if let Some(n) = &s.interval_note {
        lines.push(format!("  {n}"));
    }
    lines.push(format!("wrote {}/{{alarms.csv,alarms_summary.json,alarms_rates.svg,alarms_rates.png}}", out.display()));
    lines
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let calibrations = load_calibrations(&args.calibration)?;
    let mut inputs: Vec<&Path> = vec![&args.logs];
    inputs.extend(args.calibration.iter().chain(&args.mapping).chain(&args.drivers).map(PathBuf::as_path));
    let set = super::begin_out(&args.out.out, &inputs, "alarms", args.out.replace)?;
    let req = AlarmsRequest { logs: args.logs.clone(), mapping: args.mapping, drivers: args.drivers, calibrations };
    let r = crate::alarms::alarms(&req, &ctx.config, ctx.strict)?;
    crate::alarms::write(&r, set.staging())?;
    crate::report::alarm_plots::draw_alarm_figure(&r.summary, set.staging())?;
    let what = format!("alarms of {} calibration(s) over {}", req.calibrations.len(), args.logs.display());
    let replaced =
        set.publish(&what).with_context(|| format!("cannot publish the alarms as {}", args.out.out.display()))?;
    super::print_notes(&Vec::from_iter(replaced));
    for line in final_block(&r, &args.out.out) {
        say!("{line}");
    }
    Ok(Outcome::from_warnings(r.warnings))
}
