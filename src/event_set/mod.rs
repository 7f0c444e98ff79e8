//! The event set: what `extract` writes and `merge`, `calibrate`, `roc` and `replay` read (docs/events.md §8,
//! docs/scale.md). One room for its contract, its files and the stages that write it:
//!
//! - the contract: the file names ([`OUTPUT_FILES`]), the `summary.json` type ([`Summary`], resolved from trip
//!   records by [`summarise`]), the shard manifest and partition rule ([`shard`]);
//! - its files: the event and onset tables ([`tables`]), `series.parquet` ([`series_file`]) on the Parquet
//!   column I/O ([`parquet_io`]), the per-trip spill files of a running extraction ([`spill`]);
//! - reading one folder or a complete set of shard folders ([`read_event_dirs`], [`plan`]);
//! - the stages that write a set: [`extract`] (trips → events, per trip in parallel, published whole) and
//!   [`merge`] (shard folders → the unsharded set, byte for byte), and what both do before publishing
//!   ([`publish`]).
//!
//! The stages take a plain request, `&PipelineConfig` and `strict`, print nothing and return what the commands
//! print; the science they call is [`crate::events`] (which reads and writes no file).

pub mod error;
pub mod extract;
pub mod files;
pub mod merge;
pub mod ordinary;
pub mod parquet_io;
pub mod publish;
mod read;
pub mod series_file;
pub mod shard;
pub mod spill;
mod summary;
pub mod tables;

pub use error::{EventSetError, RequestError, TablesError};
pub use extract::{ExtractReport, ExtractRequest, UpToDate, extract};
pub use files::{EVENTS_CSV, EVENTS_PARQUET, MANIFEST_JSON, ONSETS_CSV, OUTPUT_FILES, SERIES_PARQUET, SUMMARY_JSON};
pub use merge::{MergeReport, MergeRequest, merge};
pub use read::{Plan, plan, read_event_dirs, read_rows};
pub use series_file::{SeriesFile, SeriesWriter, read_series};
pub use shard::{Manifest, ShardError, ShardSpec, TripRecord};
pub use summary::{Skipped, Summary, count_events, outcome, summarise};
pub use tables::{read_tables, write_tables};
