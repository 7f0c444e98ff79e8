//! The canonical trip model and its I/O (SPEC "Canonical log format").
//!
//! A trip is a folder (`ego.csv`, `targets.csv`, optional `lanes.csv`, optional `trip.toml`) or one `.mcap` file
//! (topics `/ego`, `/targets`, `/lanes`, JSON messages with JSON Schema). Both read into [`Trip`].

pub mod trip;

pub use trip::{EgoChannel, LaneChannel, TargetChannel, TargetClass, Trip, TripMeta};

use serde::{Deserialize, Serialize};

/// Settings for reading and aligning logs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IngestSettings {
    /// Channels are aligned to the nearest sample within this tolerance (s).
    pub align_tolerance_s: f64,
    /// Lane width assumed when a trip has no lane lines (m), lane centred on the ego.
    pub default_lane_width_m: f64,
}

impl Default for IngestSettings {
    fn default() -> Self {
        Self { align_tolerance_s: 0.15, default_lane_width_m: 3.5 }
    }
}
