//! False alarms of a calibration over ordinary driving (`ndrisk alarms`; docs/statistics.md "False alarms per hour
//! of driving"): how often the risk levels RL ≥ 1, 2, 3 of a calibration — the paper's, or one fitted to the
//! user's own data — would fire over **all car-following time** of the logs outside dangerous events, per hour of
//! following, per 100 km, per speed band and per driver. It needs no positive case, so it answers on data without a
//! single hard braking.
//!
//! The stage reads the logs itself ([`crate::ingest`]) rather than an event set: the event tables hold only the
//! event windows, not the following time between them. Per trip, in parallel: the trip is read, its events are
//! extracted ([`crate::events::extract_trip`]: the dangerous events' windows are excluded), its car-following
//! episodes are taken as series ([`crate::events::following`]) and counted under each calibration
//! ([`count::count_trip`]). Nothing is printed; [`AlarmsReport`] carries what the command prints and
//! [`write`] the files: `alarms.csv` (every alarm, so a reviewer can look at each), `alarms_summary.json`
//! ([`AlarmsSummary`]).

pub mod count;
mod summary;

pub use count::{Alarm, MIN_SPEED_MPS, TripCount, band_of, count_trip};
pub use summary::{AlarmsSummary, BandRates, CalibrationAlarms, DriverRates, LevelRates, summarise};

use crate::config::PipelineConfig;
use crate::events::{Label, extract_trip, following::following_series};
use crate::ingest::read_trip_with;
use anyhow::Context;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use takeover::Calibration;

/// Lower edges of the speed bands, m/s (0–36, 36–72, 72–108, ≥ 108 km/h).
pub const BAND_EDGES_MPS: [f64; 4] = [0.0, 10.0, 20.0, 30.0];

/// What to count, and where: the plain form of `ndrisk alarms`' arguments.
#[derive(Debug, Clone)]
pub struct AlarmsRequest {
    /// A folder searched recursively for trips, or one trip.
    pub logs: PathBuf,
    /// Mapping TOML or `preset:NAME`.
    pub mapping: Option<PathBuf>,
    /// Drivers file `trip,driver`.
    pub drivers: Option<PathBuf>,
    /// The calibrations, each with the name it is reported by (its file, or `paper`).
    pub calibrations: Vec<(String, Calibration)>,
}

/// One trip's result: its id and driver, and one count per calibration.
#[derive(Debug, Clone)]
pub struct TripAlarms {
    /// Trip id.
    pub trip: String,
    /// Driver, when known.
    pub driver: Option<String>,
    /// Per calibration, in the request's order.
    pub counts: Vec<TripCount>,
}

/// What the stage found, for the command to print and [`write`] to write.
#[derive(Debug, Clone)]
pub struct AlarmsReport {
    /// `alarms_summary.json`.
    pub summary: AlarmsSummary,
    /// Every alarm with its calibration's name, in calibration, trip, level, time order.
    pub alarms: Vec<(String, Option<String>, Alarm)>,
    /// Trips that could not be read or extracted, with the reason (each a warning).
    pub warnings: Vec<String>,
}

/// Counts the alarms of every calibration of `req` over the car-following time of the trips under `req.logs`.
pub fn alarms(req: &AlarmsRequest, config: &PipelineConfig, strict: bool) -> anyhow::Result<AlarmsReport> {
    if req.calibrations.is_empty() {
        anyhow::bail!("no calibration to count the alarms of");
    }
    let (mapping, sources, not_searched) =
        crate::ingest::search::mapping_and_trips(&req.logs, req.mapping.as_deref(), &config.ingest.limits)?;
    let (_, drivers) = crate::event_set::extract::read_drivers(req.drivers.as_deref())?;
    let cals: Vec<&Calibration> = req.calibrations.iter().map(|(_, c)| c).collect();
    let bar = crate::progress::bar(sources.len() as u64, "alarms");
    let results: Vec<Result<TripAlarms, String>> = sources
        .par_iter()
        .map(|src| {
            let r = one_trip(src, mapping.as_ref(), drivers.as_ref(), config, &cals);
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let mut warnings = not_searched;
    let mut trips = Vec::new();
    for r in results {
        match r {
            Ok(t) => trips.push(t),
            Err(why) if strict => anyhow::bail!("--strict: {why}"),
            Err(why) => warnings.push(format!("skipped: {why}")),
        }
    }
    let found = sources.len();
    let skipped = found - trips.len();
    if trips.is_empty() || skipped as f64 / found as f64 > config.outcome.max_skipped_share {
        anyhow::bail!(
            "read {} of {found} trip(s) under {} (at most [outcome] max_skipped_share = {} may be skipped); nothing \
             written{}",
            trips.len(),
            req.logs.display(),
            crate::error::Num(config.outcome.max_skipped_share),
            warnings.first().map(|w| format!("\n  {w}")).unwrap_or_default()
        );
    }
    let names: Vec<&str> = req.calibrations.iter().map(|(n, _)| n.as_str()).collect();
    let summary = summarise(&trips, &names, found, config.events.bridge_s, &config.calibrate.bootstrap);
    let mut alarms = Vec::new();
    for (c, name) in names.iter().enumerate() {
        for t in &trips {
            alarms.extend(t.counts[c].alarms.iter().map(|a| (name.to_string(), t.driver.clone(), a.clone())));
        }
    }
    Ok(AlarmsReport { summary, alarms, warnings })
}

/// One trip: read, extract (for the dangerous windows), following series, one count per calibration.
fn one_trip(
    src: &crate::ingest::TripSource,
    mapping: Option<&crate::ingest::Mapping>,
    drivers: Option<&BTreeMap<String, String>>,
    config: &PipelineConfig,
    cals: &[&Calibration],
) -> Result<TripAlarms, String> {
    let name = src.display_name();
    let mut trip = read_trip_with(src, mapping, &config.ingest.limits).map_err(|e| e.to_string())?;
    if trip.meta.id.is_empty() {
        trip.meta.id = name.clone();
    }
    if let Some(d) = drivers.and_then(|m| m.get(&trip.meta.id)) {
        trip.meta.driver = Some(d.clone());
    }
    let ev = extract_trip(&trip, &config.events, &config.ingest).map_err(|e| format!("{name}: {e}"))?;
    let excluded: Vec<(f64, f64)> =
        ev.events.iter().filter(|e| e.label == Label::Dangerous).map(|e| (e.t_start, e.t_end)).collect();
    let series = following_series(&trip, &config.events, &config.ingest).map_err(|e| format!("{name}: {e}"))?;
    let counts =
        cals.iter().map(|c| count_trip(&series, &excluded, c, config.events.bridge_s, &BAND_EDGES_MPS)).collect();
    Ok(TripAlarms { trip: trip.meta.id.clone(), driver: trip.meta.driver.clone(), counts })
}

/// `alarms.csv` columns.
pub const ALARMS_CSV_HEADER: &str = "calibration,trip,driver,episode,level,peak_level,t_start,t_end,v,gap,ttc,tm";

/// A number as `alarms.csv` writes it: shortest round trip, empty when not finite (TTC and TM are +∞ when the gap
/// is opening: no collision course), as the other tables write a missing value.
fn finite_or_empty(x: f64) -> String {
    if x.is_finite() { x.to_string() } else { String::new() }
}

/// The `alarms.csv` text (shortest round-trip floats; empty for an infinite TTC or TM).
pub fn alarms_csv(alarms: &[(String, Option<String>, Alarm)]) -> String {
    let mut out = format!("{ALARMS_CSV_HEADER}\n");
    for (cal, driver, a) in alarms {
        let q =
            |s: &str| if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.into() };
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            q(cal),
            q(&a.trip),
            q(driver.as_deref().unwrap_or("")),
            a.episode,
            a.level,
            a.peak_level,
            a.t_start,
            a.t_end,
            a.v,
            a.gap,
            finite_or_empty(a.ttc),
            finite_or_empty(a.tm)
        ));
    }
    out
}

/// Writes `out/alarms.csv` and `out/alarms_summary.json`, each atomically (the figure is
/// `crate::report::alarm_plots`).
pub fn write(r: &AlarmsReport, out: &Path) -> anyhow::Result<()> {
    let w = |name: &str, bytes: &[u8]| {
        let p = out.join(name);
        crate::atomic::write_file(&p, bytes).with_context(|| format!("cannot write {}", p.display()))
    };
    w("alarms.csv", alarms_csv(&r.alarms).as_bytes())?;
    let json = serde_json::to_string_pretty(&r.summary).context("cannot serialise the alarm summary")?;
    w("alarms_summary.json", format!("{json}\n").as_bytes())
}
