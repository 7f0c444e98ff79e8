//! Event extraction: lead selection, car-following episodes, braking onset, labels, cut-ins, and the per-sample
//! measures (SPEC "Definitions and defaults", "Event tables").

pub mod model;

pub use model::{Event, EventKind, EventSeries, EventTables, Label, Onset};

use serde::{Deserialize, Serialize};

/// Settings of event extraction; defaults are SPEC's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EventSettings {
    /// Minimum car-following episode length, s.
    pub min_episode_s: f64,
}

impl Default for EventSettings {
    fn default() -> Self {
        Self { min_episode_s: 5.0 }
    }
}
