//! The commands' side of the event set ([`crate::event_set`]): the printed summary, `--strict` on skipped rows,
//! and reading the sets named on the command line.

use super::UsageError;
use crate::event_set::{EventSetError, Summary};
use crate::events::EventTables;
use crate::progress::say;
use std::path::{Path, PathBuf};

/// Prints an event set's summary and, when `wrote`, the files written (an up-to-date set wrote nothing).
pub(crate) fn print_summary(s: &Summary, out: &Path, wrote: bool) {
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
    if !wrote {
        return;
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

/// Checks, before anything is read or written, that every EVENTS_DIR given to `command` is an event folder: a
/// file, a logs folder (trips found), another command's output or a folder without event tables is refused (exit
/// 1, like every input that exists but holds nothing usable) with a message saying what it is and what folder the
/// command needs — not "onsets.csv: Not a directory".
pub(crate) fn check_event_dirs(dirs: &[PathBuf], command: &str) -> anyhow::Result<()> {
    use crate::event_set::files::{EVENTS_CSV, EVENTS_PARQUET, ONSETS_CSV};
    for d in dirs {
        let meta = match std::fs::metadata(d) {
            Ok(m) => m,
            Err(_) => continue, // the reader says what is wrong with it
        };
        let (what, hint) = if !meta.is_dir() {
            ("is a file, not a folder".to_string(), String::new())
        } else if [EVENTS_PARQUET, ONSETS_CSV, EVENTS_CSV].iter().any(|f| d.join(f).exists()) {
            continue;
        } else if let Some(m) = crate::output_set::Marker::read(d) {
            (format!("holds the output of `ndrisk {}` ({})", m.command, m.what), String::new())
        } else {
            match crate::ingest::find_trips(d) {
                Ok(trips) if !trips.is_empty() => (
                    format!("is a logs folder ({} found)", crate::format::plural(trips.len(), "trip")),
                    format!(" (`ndrisk extract {} --out EVENTS` writes one)", d.display()),
                ),
                _ => (format!("holds no event tables ({ONSETS_CSV}, {EVENTS_PARQUET})"), String::new()),
            }
        };
        anyhow::bail!("{} {what}; {command} needs an events folder written by `ndrisk extract`{hint}", d.display());
    }
    Ok(())
}

/// [`crate::event_set::read_event_dirs`]; no folder is a usage error (exit 2).
pub(crate) fn read_event_dirs(dirs: &[PathBuf]) -> anyhow::Result<(EventTables, String, Vec<String>)> {
    match crate::event_set::read_event_dirs(dirs) {
        Err(EventSetError::NoFolder) => Err(UsageError("no event folder given".into()).into()),
        r => Ok(r?),
    }
}
