//! The trips a command works on: the `--mapping` file (when given) and the trips under LOGS it lets discovery
//! find ([`super::discover`]: its `[ego] file` marks CSV trip folders). Shared by `validate` and extraction.

use super::discover::discover;
use super::{EGO_CSV, IngestLimits, Mapping, TripSource};
use anyhow::Context;
use std::path::Path;

/// The `--mapping` file (when given), the trips under `logs` it lets us find (its `[ego] file` marks CSV trip
/// folders) and one line per thing the search passed over (links to what was already found, folders too deep);
/// no trip at all is an error saying what a trip is. Shared by `validate` and `extract`.
pub fn mapping_and_trips(
    logs: &Path,
    mapping: Option<&Path>,
    limits: &IngestLimits,
) -> anyhow::Result<(Option<Mapping>, Vec<TripSource>, Vec<String>)> {
    let mapping = match mapping {
        Some(p) => Some(Mapping::load(p).with_context(|| format!("cannot use mapping {}", p.display()))?),
        None => None,
    };
    let ego_file = mapping.as_ref().and_then(|m| m.ego.file.as_deref()).unwrap_or(EGO_CSV);
    let found =
        discover(logs, ego_file, limits).with_context(|| format!("cannot search {} for trips", logs.display()))?;
    let (sources, skipped) = (found.trips, found.skipped);
    if sources.is_empty() {
        // What the search passed over (folders deeper than max_folder_depth, links) may be where the trips are.
        let mut msg =
            format!("no trips under {} (a trip is a folder with {ego_file} or an .mcap file)", logs.display());
        for line in skipped.iter().take(5) {
            msg.push_str(&format!("\n  {line}"));
        }
        if skipped.len() > 5 {
            msg.push_str(&format!("\n  … and {} more", skipped.len() - 5));
        }
        anyhow::bail!(msg);
    }
    Ok((mapping, sources, skipped))
}
