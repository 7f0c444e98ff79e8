//! The canonical trip model and its I/O (docs/data-format.md).
//!
//! A trip is a folder (`ego.csv`, `targets.csv`, optional `lanes.csv`, optional `trip.toml`) or one `.mcap` file
//! (topics `/ego`, `/targets`, `/lanes`, JSON messages with JSON Schema). Both read into [`Trip`].
//!
//! - [`csv`] and [`mcap`]: `write_trip` / `read_trip` for each format (bit-exact f64 round trip);
//! - [`mapping`]: renames and unit scales for a team's own files; [`mapping::presets`]: the shipped mappings;
//! - [`discover`]: [`find_trips`] under a folder, [`TripSource`]; [`read_trip`] reads either kind;
//! - [`validate`]: [`validate_trip`] lists every [`Problem`] (file, channel, row);
//! - [`channels`]: the channels, their canonical columns and the embedded JSON Schemas of `data-schema/`;

pub mod channels;
mod columns;
pub mod csv;
pub mod discover;
pub mod drivers;
pub mod error;
pub mod limits;
pub mod mapping;
pub mod mcap;
pub(crate) mod number;
#[cfg(test)]
mod roundtrip_tests;
pub mod search;
#[cfg(test)]
pub(crate) mod test_util;
pub mod trip;
pub mod validate;

pub use discover::{EGO_CSV, TripSource, find_trips, find_trips_with};
pub use error::{IngestError, Problem};
pub use limits::IngestLimits;
pub use mapping::Mapping;
pub use trip::{EgoChannel, LaneChannel, TargetChannel, TargetClass, Trip, TripMeta};
pub use validate::{ValidateSettings, validate_trip};

use serde::{Deserialize, Serialize};

/// Reads a trip from either kind of source, with the default [`IngestLimits`].
pub fn read_trip(src: &TripSource, mapping: Option<&Mapping>) -> Result<Trip, IngestError> {
    read_trip_with(src, mapping, &IngestLimits::default())
}

/// Reads a trip from either kind of source within `limits`.
pub fn read_trip_with(src: &TripSource, mapping: Option<&Mapping>, limits: &IngestLimits) -> Result<Trip, IngestError> {
    match src {
        TripSource::CsvDir(d) => csv::read_trip_with(d, mapping, limits),
        TripSource::Mcap(p) => mcap::read_trip_with(p, mapping, limits),
    }
}

/// [`read_trip_with`], and the warnings of reading it (a CSV folder's [`csv::read_trip_noted`]: a partial last row
/// dropped, a header field that is an optional column but for case; none for MCAP).
pub fn read_trip_noted(
    src: &TripSource,
    mapping: Option<&Mapping>,
    limits: &IngestLimits,
) -> Result<(Trip, Vec<Problem>), IngestError> {
    match src {
        TripSource::CsvDir(d) => csv::read_trip_noted(d, mapping, limits),
        TripSource::Mcap(p) => mcap::read_trip_with(p, mapping, limits).map(|t| (t, Vec::new())),
    }
}

/// Opens `path` for reading after checking that it is a regular file (following links): a directory, FIFO,
/// device or dangling link is refused with a message naming it, and a FIFO is never opened (it would block).
pub fn open_regular(path: &std::path::Path, channel: &str) -> Result<std::fs::File, IngestError> {
    let file = path.display().to_string();
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) => {
            let dangling = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
            if dangling {
                let message = "is a symbolic link to a file that does not exist (dangling link)".to_string();
                return Err(IngestError::Format { file, channel: channel.into(), message });
            }
            return Err(IngestError::io(file, e));
        }
    };
    if !meta.is_file() {
        return Err(IngestError::Format { file, channel: channel.into(), message: discover::kind_of(&meta).into() });
    }
    std::fs::File::open(path).map_err(|e| IngestError::io(file, e))
}

/// Settings for reading and aligning logs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IngestSettings {
    /// Channels are aligned to the nearest sample within this tolerance (s).
    pub align_tolerance_s: f64,
    /// Lane width assumed when a trip has no lane lines (m), lane centred on the ego.
    pub default_lane_width_m: f64,
    /// Plausibility checks of `validate` (and of every command that reads logs).
    pub validate: ValidateSettings,
    /// Resource limits of discovery and the readers (`[ingest.limits]`, docs/reliability.md).
    pub limits: IngestLimits,
}

impl Default for IngestSettings {
    fn default() -> Self {
        Self {
            align_tolerance_s: 0.15,
            default_lane_width_m: 3.5,
            validate: ValidateSettings::default(),
            limits: IngestLimits::default(),
        }
    }
}
