//! The trip part of `summary.json` ([`Summary`]): resolved from the trip records in path order ([`summarise`],
//! shared by `extract` and `merge` so a merged summary is the unsharded one), the event counts of the final
//! tables ([`count_events`]) and the outcome it gives ([`outcome`]).

use super::error::EventSetError;
use super::shard::TripRecord;
use crate::events::{EventKind, EventTables, Label};
use crate::warnings::Outcome;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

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
    /// The onsets of the non-dangerous car-following brakings, described (not Table 1; left out when there are
    /// none; [`super::ordinary`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ordinary_braking_onsets: Option<super::ordinary::OrdinaryOnsets>,
}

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
pub fn count_events(summary: &mut Summary, tables: &EventTables) {
    summary.events = tables.events.len();
    summary.onsets = tables.onsets.len();
    for kind in [EventKind::CarFollowing, EventKind::CutIn] {
        let m = summary.events_by_kind.entry(kind.as_str().to_string()).or_default();
        for l in [Label::Dangerous, Label::Normal, Label::Ambiguous] {
            m.insert(l.as_str().to_string(), tables.events.iter().filter(|e| e.kind == kind && e.label == l).count());
        }
    }
    summary.ordinary_braking_onsets = super::ordinary::ordinary_onsets(tables);
}

/// The outcome of an extraction with this summary: every skipped trip and warning is a warning (exit 3).
pub fn outcome(summary: &Summary) -> Outcome {
    let mut warnings: Vec<String> = summary.skipped.iter().map(|s| format!("skipped: {}", s.reason)).collect();
    warnings.extend(summary.warnings.iter().cloned());
    Outcome::from_warnings(warnings)
}
