//! The commands' side of the event set ([`crate::event_set`]): whether a stage read enough to publish, its
//! outcome, the manifest written last, the printed summary, and `--strict` on skipped rows.

use crate::error::{Outcome, UsageError};
use crate::event_set::EventSetError;
pub use crate::event_set::{
    OUTPUT_FILES, Plan, SUMMARY_JSON, Skipped, Summary, count_events, plan, read_rows, summarise,
};
use crate::events::EventTables;
use crate::progress::say;
use crate::shard::{self, Manifest};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// A stage that read none of its N > 0 trips, or skipped more than `[outcome] max_skipped_share` of them, has
/// failed (exit 1; nothing is published, the previous `out` stays): the error names `logs`, the counts, the
/// setting and the first reasons. An empty shard (0 of 0) succeeds.
pub(crate) fn check_enough_read(
    summary: &Summary,
    max_skipped_share: f64,
    logs: &str,
    out: &Path,
) -> anyhow::Result<()> {
    let (found, read) = (summary.trips_found, summary.trips_read);
    if found == 0 {
        return Ok(());
    }
    let skipped = found - read.min(found);
    let share = skipped as f64 / found as f64;
    let why = if read == 0 {
        format!("read 0 of {found} trip(s) under {logs}")
    } else if share > max_skipped_share {
        format!(
            "skipped {skipped} of {found} trips under {logs} ({:.0} %), more than [outcome] max_skipped_share = {} \
             ({:.0} %)",
            share * 100.0,
            crate::error::Num(max_skipped_share),
            max_skipped_share * 100.0
        )
    } else {
        return Ok(());
    };
    let mut msg = format!("{why}; nothing written ({} is left as it was)", out.display());
    for k in summary.skipped.iter().take(3) {
        msg.push_str(&format!("\n  skipped {}: {}", k.source, k.reason));
    }
    if summary.skipped.len() > 3 {
        msg.push_str(&format!("\n  … and {} more", summary.skipped.len() - 3));
    }
    Err(anyhow::anyhow!(msg))
}

/// The outcome of an extraction with this summary: every skipped trip and warning is a warning (exit 3).
pub(crate) fn outcome(summary: &Summary) -> Outcome {
    let mut warnings: Vec<String> = summary.skipped.iter().map(|s| format!("skipped: {}", s.reason)).collect();
    warnings.extend(summary.warnings.iter().cloned());
    Outcome::from_warnings(warnings)
}

/// Digests the outputs into `manifest` and writes it (atomically, last: it marks the folder complete).
pub(crate) fn write_manifest(out: &Path, manifest: &mut Manifest) -> anyhow::Result<()> {
    manifest.outputs = shard::digest_outputs(out, &OUTPUT_FILES)
        .with_context(|| format!("cannot hash the outputs in {}", out.display()))?;
    let json = manifest.to_json()?;
    super::write_atomic(&out.join(shard::MANIFEST_JSON), json.as_bytes())
}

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
