//! What a stage that writes an event set does before publishing it: the check that it read enough to publish
//! ([`check_enough_read`], README.md "Exit codes": 0 of N, or more than `[outcome] max_skipped_share` skipped,
//! fails and publishes nothing), the summary written as JSON, and the manifest written last
//! ([`write_manifest`]: it marks the folder complete).

use super::OUTPUT_FILES;
use super::shard::{self, Manifest};
use super::summary::Summary;
use anyhow::Context;
use serde::Serialize;
use std::path::Path;

/// A stage that read none of its N > 0 trips, or skipped more than `[outcome] max_skipped_share` of them, has
/// failed (exit 1; nothing is published, the previous `out` stays): the error names `logs`, the counts, the
/// setting and the first reasons. An empty shard (0 of 0) succeeds.
pub fn check_enough_read(summary: &Summary, max_skipped_share: f64, logs: &str, out: &Path) -> anyhow::Result<()> {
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
            crate::format::Num(max_skipped_share),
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

/// Writes `value` as pretty JSON with a final newline to `path`, atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> anyhow::Result<()> {
    let json = serde_json::to_string_pretty(value).with_context(|| format!("cannot write {}", path.display()))?;
    crate::atomic::write_file(path, format!("{json}\n").as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Digests the outputs into `manifest` and writes it (atomically, last: it marks the folder complete).
pub fn write_manifest(out: &Path, manifest: &mut Manifest) -> anyhow::Result<()> {
    manifest.outputs = shard::digest_outputs(out, &OUTPUT_FILES)
        .with_context(|| format!("cannot hash the outputs in {}", out.display()))?;
    let json = manifest.to_json()?;
    let path = out.join(shard::MANIFEST_JSON);
    crate::atomic::write_file(&path, json.as_bytes()).with_context(|| format!("cannot write {}", path.display()))
}
