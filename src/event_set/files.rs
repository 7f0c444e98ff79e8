//! The file names of an event set (docs/events.md §8, docs/scale.md): the contract every reader of a set names
//! them by.

/// The events as Parquet.
pub const EVENTS_PARQUET: &str = "events.parquet";
/// Events as CSV.
pub const EVENTS_CSV: &str = "events.csv";
/// Onsets.
pub const ONSETS_CSV: &str = "onsets.csv";

/// The aligned per-sample series of every event, one row group per trip ([`super::series_file`]).
pub const SERIES_PARQUET: &str = "series.parquet";
/// Name of the summary file.
pub const SUMMARY_JSON: &str = "summary.json";

/// The files an extract folder holds besides the manifest, each with a digest in it.
pub const OUTPUT_FILES: [&str; 5] = [EVENTS_PARQUET, EVENTS_CSV, ONSETS_CSV, SERIES_PARQUET, SUMMARY_JSON];
/// The manifest, written last ([`super::shard::Manifest`]).
pub const MANIFEST_JSON: &str = "manifest.json";
