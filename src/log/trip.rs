//! [`Trip`]: one drive, columnar. Every channel has its own time base `t` (s, strictly increasing for ego and
//! lanes; non-decreasing for targets, which have one row per target per time). Optional columns are `None` when
//! the source did not have them at all; a value missing inside a column is NaN and is a validation problem.

use serde::{Deserialize, Serialize};

/// Trip metadata (`trip.toml`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TripMeta {
    /// Trip id, unique within a dataset (e.g. `trip_0003`, `part1/2-3`).
    pub id: String,
    /// Vehicle name.
    #[serde(default)]
    pub vehicle: String,
    /// Where the data came from (`synth`, `openacc`, …).
    #[serde(default)]
    pub source: String,
    /// Free text.
    #[serde(default)]
    pub notes: String,
}

/// Ego CAN signals.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EgoChannel {
    /// Time, s.
    pub t: Vec<f64>,
    /// Speed, m/s.
    pub speed: Vec<f64>,
    /// Longitudinal acceleration, m/s² (derived from speed when absent).
    pub accel: Option<Vec<f64>>,
    /// Brake switch 0/1.
    pub brake: Option<Vec<bool>>,
    /// Brake pressure, bar.
    pub brake_pressure: Option<Vec<f64>>,
    /// Yaw rate, rad/s.
    pub yaw_rate: Option<Vec<f64>>,
    /// Front-wheel angle, rad.
    pub steer: Option<Vec<f64>>,
    /// An assistance function was controlling the car (0/1).
    pub adas: Option<Vec<bool>>,
}

/// Object class of a tracked target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TargetClass {
    /// Passenger car.
    Car,
    /// Truck or bus.
    Truck,
    /// Motorcycle.
    Motorcycle,
    /// Bicycle.
    Bicycle,
    /// Pedestrian.
    Pedestrian,
    /// Unknown.
    #[default]
    Unknown,
}

impl TargetClass {
    /// The canonical lowercase name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Car => "car",
            Self::Truck => "truck",
            Self::Motorcycle => "motorcycle",
            Self::Bicycle => "bicycle",
            Self::Pedestrian => "pedestrian",
            Self::Unknown => "unknown",
        }
    }
    /// Parse the canonical name (case-insensitive); `None` for anything else.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.trim().to_ascii_lowercase().as_str() {
            "car" => Self::Car,
            "truck" => Self::Truck,
            "motorcycle" => Self::Motorcycle,
            "bicycle" => Self::Bicycle,
            "pedestrian" => Self::Pedestrian,
            "unknown" => Self::Unknown,
            _ => return None,
        })
    }
}

/// Camera/radar tracked targets, one row per target per time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TargetChannel {
    /// Time, s.
    pub t: Vec<f64>,
    /// Track id.
    pub id: Vec<i64>,
    /// Class.
    pub class: Vec<TargetClass>,
    /// Gap from ego front bumper to target rear, m.
    pub dx: Vec<f64>,
    /// Lateral offset of the target centre, m, left positive.
    pub dy: Vec<f64>,
    /// Target minus ego longitudinal speed, m/s.
    pub vx_rel: Vec<f64>,
    /// Relative acceleration, m/s².
    pub ax_rel: Option<Vec<f64>>,
    /// Width, m.
    pub width: Option<Vec<f64>>,
    /// Length, m.
    pub length: Option<Vec<f64>>,
}

impl TargetChannel {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// Lane lines of the ego lane.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LaneChannel {
    /// Time, s.
    pub t: Vec<f64>,
    /// Lateral offset of the left line from the ego centre, m (positive).
    pub left: Vec<f64>,
    /// Lateral offset of the right line, m (negative).
    pub right: Vec<f64>,
    /// Detection quality (source-specific scale).
    pub quality: Option<Vec<f64>>,
}

/// One trip.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trip {
    /// Metadata.
    pub meta: TripMeta,
    /// Ego signals.
    pub ego: EgoChannel,
    /// Targets.
    pub targets: TargetChannel,
    /// Lane lines, when the source has them.
    pub lanes: Option<LaneChannel>,
}

impl Trip {
    /// Total samples over all channels (for throughput figures).
    pub fn samples(&self) -> usize {
        self.ego.t.len() + self.targets.t.len() + self.lanes.as_ref().map_or(0, |l| l.t.len())
    }
}
