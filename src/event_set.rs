//! The event set `extract` writes and `merge`, `calibrate`, `roc` and `replay` read: its file names, the
//! `summary.json` type, how the trip part of the summary is resolved from trip records, and reading one folder or
//! a complete set of shard folders (docs/scale.md). The commands write and print it (`commands::event_set`); none
//! of them imports from another.

use crate::events::tables::{self, TablesError};
use crate::events::{self, EventKind, EventTables, Label};
use crate::shard::{self, Manifest, ShardError, TripRecord};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Why an event set could not be read or resolved.
#[derive(Debug, thiserror::Error)]
pub enum EventSetError {
    /// A trip record with neither a trip id nor a reason to skip (a damaged manifest).
    #[error("trip {0}: the record has neither a trip id nor a reason to skip")]
    Record(String),
    /// `--strict`: the first problem in path order.
    #[error("--strict: {0}")]
    Strict(String),
    /// A manifest, or the set of shards, is not what a complete extraction leaves.
    #[error(transparent)]
    Shard(#[from] ShardError),
    /// A folder whose tables no longer match its manifest.
    #[error(
        "{dir}: the tables do not match its {manifest} (changed, or the extract did not finish); rerun \
         `ndrisk extract --shard {shard}` into it"
    )]
    Changed { dir: String, manifest: &'static str, shard: String },
    /// An `onsets.csv` row that does not parse, where no row may be lost (`merge`).
    #[error("{0}")]
    BadRow(String),
    /// The tables of a folder could not be read.
    #[error("cannot read event tables in {dir}")]
    Read { dir: String, source: TablesError },
    /// Several folders that are not the shards of one extraction.
    #[error("these folders are not one set of extract shards")]
    NotOneSet(#[source] Box<EventSetError>),
    /// No folder was given.
    #[error("no event folder given")]
    NoFolder,
}

/// A skipped trip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Skipped {
    /// Folder or file of the trip.
    pub source: String,
    /// Why (file, channel, row, values).
    pub reason: String,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Summary {
    /// Trips found under LOGS (in this shard, with `--shard`).
    pub trips_found: usize,
    /// Trips read and extracted.
    pub trips_read: usize,
    /// Trips skipped, with reasons.
    pub skipped: Vec<Skipped>,
    /// Problems that did not stop a trip (validation findings, empty channels, unused label overrides).
    pub warnings: Vec<String>,
    /// Trips extracted with the default lane throughout (no lane lines).
    pub trips_default_lane: usize,
    /// The ego's own lane changes over all trips read (never cut-ins; docs/events.md §5).
    #[serde(default)]
    pub ego_lane_changes: usize,
    /// Samples over all channels of the trips read.
    pub samples: usize,
    /// Number of events.
    pub events: usize,
    /// Events by kind, then label.
    pub events_by_kind: BTreeMap<String, BTreeMap<String, usize>>,
    /// Rows of onsets.csv.
    pub onsets: usize,
    /// Whether a labels file overrode labels.
    pub labels_file: Option<String>,
    /// The `--drivers` file that set trips' drivers (left out when none was given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drivers_file: Option<String>,
    /// Trips whose times are absolute epoch stamps, `trip id: note` (left out when there are none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub epoch_time_trips: Vec<String>,
}

/// Name of the summary file.
pub const SUMMARY_JSON: &str = "summary.json";

/// The files an extract folder holds besides the manifest, each with a digest in it.
pub const OUTPUT_FILES: [&str; 5] = [
    events::tables::EVENTS_PARQUET,
    events::tables::EVENTS_CSV,
    events::tables::ONSETS_CSV,
    events::tables::SERIES_PARQUET,
    SUMMARY_JSON,
];

/// The trip part of `summary.json` from trip records in path order, resolving trip ids used twice as an unsharded
/// run does (the first in path order is kept, later ones are skipped); `kept[i]` says whether the events of
/// record i belong in the tables. `--strict` stops at the first problem in path order. Shared with `merge`, so
/// a merged summary is the unsharded one.
pub fn summarise(records: &[&TripRecord], strict: bool) -> Result<(Summary, Vec<bool>), EventSetError> {
    let mut summary = Summary { trips_found: records.len(), ..Default::default() };
    let mut kept = vec![false; records.len()];
    let mut seen_ids = BTreeSet::new();
    for (i, r) in records.iter().enumerate() {
        match (&r.skipped, &r.trip) {
            (Some(reason), _) => summary.skipped.push(Skipped { source: r.source.clone(), reason: reason.clone() }),
            (None, Some(id)) if !seen_ids.insert(id.clone()) => summary.skipped.push(Skipped {
                source: r.source.clone(),
                reason: format!("trip id `{id}` already used by an earlier trip; skipped"),
            }),
            (None, Some(_)) => {
                summary.warnings.extend(r.warnings.iter().cloned());
                summary.trips_read += 1;
                summary.samples += r.samples;
                summary.trips_default_lane += usize::from(r.default_lane);
                summary.ego_lane_changes += r.ego_lane_changes;
                if let (Some(id), Some(note)) = (&r.trip, &r.epoch_time) {
                    summary.epoch_time_trips.push(format!("{id}: {note}"));
                }
                kept[i] = true;
            }
            (None, None) => return Err(EventSetError::Record(r.source.clone())),
        }
        if strict {
            if let Some(s) = summary.skipped.first() {
                return Err(EventSetError::Strict(s.reason.clone()));
            }
            if let Some(w) = summary.warnings.first() {
                return Err(EventSetError::Strict(w.clone()));
            }
        }
    }
    Ok((summary, kept))
}

/// Fills the event counts of `summary` from the final tables.
pub fn count_events(summary: &mut Summary, tables: &crate::events::EventTables) {
    summary.events = tables.events.len();
    summary.onsets = tables.onsets.len();
    for kind in [EventKind::CarFollowing, EventKind::CutIn] {
        let m = summary.events_by_kind.entry(kind.as_str().to_string()).or_default();
        for l in [Label::Dangerous, Label::Normal, Label::Ambiguous] {
            m.insert(l.as_str().to_string(), tables.events.iter().filter(|e| e.kind == kind && e.label == l).count());
        }
    }
}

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
