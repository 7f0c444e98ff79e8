//! Reading an event set: one folder as it is, or several folders that are the complete shards of one extraction,
//! checked ([`plan`]) and combined in memory as `merge` combines them ([`read_rows`], [`read_event_dirs`]).

use super::error::EventSetError;
use super::shard::{self, Manifest, TripRecord};
use super::summary::{Summary, summarise};
use super::tables;
use crate::events::EventTables;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A checked shard set: the folders with their manifests, every trip record in path order (with the index of its
/// folder), the merged summary's trip part, and for each trip id kept the folder that holds its events.
#[derive(Debug)]
pub struct Plan {
    /// Folders and manifests, as given.
    pub sets: Vec<(PathBuf, Manifest)>,
    /// All trip records in path order, with the index into `sets`.
    pub records: Vec<(usize, TripRecord)>,
    /// Summary without event counts.
    pub summary: Summary,
    /// Trip id → index into `sets` of the folder whose events of that trip are kept.
    pub kept: BTreeMap<String, usize>,
}

/// Reads and checks the manifests of `dirs` and resolves the trips over the whole set.
pub fn plan(dirs: &[PathBuf], strict: bool) -> Result<Plan, EventSetError> {
    let mut sets = Vec::with_capacity(dirs.len());
    for d in dirs {
        let m = Manifest::read(d)?;
        sets.push((d.clone(), m));
    }
    shard::check_set(&sets)?;
    for (d, m) in &sets {
        if !m.outputs_intact(d) {
            let (dir, manifest, shard) = (d.display().to_string(), shard::MANIFEST_JSON, m.shard.to_string());
            return Err(EventSetError::Changed { dir, manifest, shard });
        }
    }
    let mut records: Vec<(usize, TripRecord)> =
        sets.iter().enumerate().flat_map(|(i, (_, m))| m.inputs.iter().map(move |r| (i, r.clone()))).collect();
    // Path order, as `find_trips` sorts (by components, not by string).
    records.sort_by(|a, b| Path::new(&a.1.path).cmp(Path::new(&b.1.path)));
    let refs: Vec<&TripRecord> = records.iter().map(|(_, r)| r).collect();
    let (summary, kept_flags) = summarise(&refs, strict)?;
    let kept = records
        .iter()
        .zip(kept_flags)
        .filter(|(_, k)| *k)
        .filter_map(|((i, r), _)| r.trip.clone().map(|t| (t, *i)))
        .collect();
    Ok(Plan { sets, records, summary, kept })
}

/// The event and onset rows of a checked set, sorted by (trip, event_id); series only when `with_series`.
/// An unparseable `onsets.csv` row is an error (`merge` copies the rows: it must not lose one).
pub fn read_rows(plan: &Plan, with_series: bool) -> Result<EventTables, EventSetError> {
    let (all, skipped) = read_rows_skipping(plan, with_series)?;
    match skipped.into_iter().next() {
        Some(first) => Err(EventSetError::BadRow(first)),
        None => Ok(all),
    }
}

/// [`read_rows`], returning one message per unparseable `onsets.csv` row, skipped.
fn read_rows_skipping(plan: &Plan, with_series: bool) -> Result<(EventTables, Vec<String>), EventSetError> {
    let mut all = EventTables::default();
    let mut skipped = Vec::new();
    for (i, (d, _)) in plan.sets.iter().enumerate() {
        let (t, s) = if with_series { tables::read_tables_skipping(d) } else { tables::read_event_rows_skipping(d) }
            .map_err(|source| EventSetError::Read { dir: d.display().to_string(), source })?;
        skipped.extend(s);
        let mine = |trip: &str| plan.kept.get(trip) == Some(&i);
        all.events.extend(t.events.into_iter().filter(|e| mine(&e.trip)));
        all.onsets.extend(t.onsets.into_iter().filter(|o| mine(&o.trip)));
        all.series.extend(t.series.into_iter().filter(|s| mine(&s.trip)));
    }
    all.events.sort_by(|a, b| (a.trip.as_str(), a.event_id).cmp(&(b.trip.as_str(), b.event_id)));
    all.onsets.sort_by(|a, b| (a.trip.as_str(), a.event_id).cmp(&(b.trip.as_str(), b.event_id)));
    all.series.sort_by(|a, b| (a.trip.as_str(), a.event_id).cmp(&(b.trip.as_str(), b.event_id)));
    Ok((all, skipped))
}

/// The event tables of `dirs` for `calibrate`, `roc` and `replay`: one folder as it is; several must be the
/// complete shards of one extraction (as for `merge`) and are combined in memory like `merge` combines them.
/// Also returns how the input is named in messages, and one warning per `onsets.csv` row that could not be parsed
/// and was skipped (per-event isolation: the other events are used).
pub fn read_event_dirs(dirs: &[PathBuf]) -> Result<(EventTables, String, Vec<String>), EventSetError> {
    match dirs {
        [] => Err(EventSetError::NoFolder),
        [d] => {
            let (t, skipped) = tables::read_tables_skipping(d)
                .map_err(|source| EventSetError::Read { dir: d.display().to_string(), source })?;
            Ok((t, d.display().to_string(), skipped))
        }
        _ => {
            let p = plan(dirs, false).map_err(|e| EventSetError::NotOneSet(Box::new(e)))?;
            let (t, skipped) = read_rows_skipping(&p, true)?;
            Ok((t, dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", "), skipped))
        }
    }
}
