//! The commands' side of the event set ([`crate::event_set`]): the printed summary, `--strict` on skipped rows,
//! and reading the sets named on the command line.

use super::UsageError;
use crate::event_set::{EventSetError, Summary};
use crate::events::EventTables;
use crate::progress::say;
use std::path::{Path, PathBuf};

/// Prints an event set's summary and the files written.
pub(crate) fn print_summary(s: &Summary, out: &Path) {
    say!("trips: {} found, {} read, {} skipped", s.trips_found, s.trips_read, s.skipped.len());
    for k in &s.skipped {
        say!("  skipped {}: {}", k.source, k.reason);
    }
    if s.ego_lane_changes > 0 {
        say!("  {} ego lane change(s) found (never cut-ins)", s.ego_lane_changes);
    }
    if s.trips_default_lane > 0 {
        say!("  {} trip(s) without lane lines: default lane used", s.trips_default_lane);
    }
    for e in &s.epoch_time_trips {
        say!("  {e}");
    }
    say!("events: {} ({} with onsets)", s.events, s.onsets);
    for (kind, m) in &s.events_by_kind {
        let parts: Vec<String> = m.iter().map(|(l, n)| format!("{l} {n}")).collect();
        say!("  {kind}: {}", parts.join(", "));
    }
    if let Some(o) = &s.ordinary_braking_onsets {
        let med = |m: &crate::event_set::ordinary::Measure| m.percentiles.map(|p| format!("{:.3}", p[1]));
        say!(
            "  ordinary braking onsets (descriptive, not Table 1): {}; median 1/TTC {} 1/s, median TM {} s",
            o.onsets,
            med(&o.ittc).unwrap_or_else(|| "n/a".into()),
            med(&o.tm).unwrap_or_else(|| "n/a".into())
        );
    }
    say!("wrote {}/{{events.parquet,events.csv,onsets.csv,series.parquet,summary.json,manifest.json}}", out.display());
}

/// With `--strict`, the first skipped `onsets.csv` row is an error.
pub(crate) fn strict_rows(ctx: &super::Ctx, skipped: &[String]) -> anyhow::Result<()> {
    match skipped.first() {
        Some(first) if ctx.strict => anyhow::bail!("--strict: {first}"),
        _ => Ok(()),
    }
}

/// [`crate::event_set::read_event_dirs`]; no folder is a usage error (exit 2).
pub(crate) fn read_event_dirs(dirs: &[PathBuf]) -> anyhow::Result<(EventTables, String, Vec<String>)> {
    match crate::event_set::read_event_dirs(dirs) {
        Err(EventSetError::NoFolder) => Err(UsageError("no event folder given".into()).into()),
        r => Ok(r?),
    }
}
