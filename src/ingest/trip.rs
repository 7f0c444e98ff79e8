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
    /// Who drove: a pseudonymous driver id (docs/ingest.md "Drivers"; `ndrisk extract --drivers` sets or
    /// overrides it). `None` when unknown.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driver: Option<String>,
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

/// Ego times at or above this many seconds are absolute epoch stamps (2001-09-09T01:46:40Z): no drive lasts 31
/// years, and a log that starts its clock at 0 stays far below.
pub const EPOCH_TIME_MIN_S: f64 = 1e9;

impl Trip {
    /// Total samples over all channels (for throughput figures).
    pub fn samples(&self) -> usize {
        self.ego.t.len() + self.targets.t.len() + self.lanes.as_ref().map_or(0, |l| l.t.len())
    }

    /// When the ego times are absolute epoch stamps (first finite `t` ≥ [`EPOCH_TIME_MIN_S`]), a note saying so
    /// with the first and last time in UTC, e.g. `t is absolute epoch time (s since 1970-01-01 UTC):
    /// 2025-12-15T12:00:40.020Z to 2025-12-15T12:01:12.000Z`.
    pub fn epoch_time_note(&self) -> Option<String> {
        let mut finite = self.ego.t.iter().copied().filter(|t| t.is_finite());
        let first = finite.next()?;
        let last = finite.next_back().unwrap_or(first);
        (first >= EPOCH_TIME_MIN_S)
            .then(|| format!("t is absolute epoch time (s since 1970-01-01 UTC): {} to {}", utc(first), utc(last)))
    }
}

/// `t` (s since 1970, ≥ 0) as an ISO 8601 UTC time with milliseconds (civil date from days: H. Hinnant's
/// `civil_from_days`).
fn utc(t: f64) -> String {
    let ms = (t * 1000.0).round() as i64;
    let (days, ms_of_day) = (ms.div_euclid(86_400_000), ms.rem_euclid(86_400_000));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    let (h, mi, s, milli) = (ms_of_day / 3_600_000, ms_of_day / 60_000 % 60, ms_of_day / 1000 % 60, ms_of_day % 1000);
    format!("{y:04}-{m:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{milli:03}Z")
}

#[cfg(test)]
mod epoch_tests {
    use super::*;

    #[test]
    fn utc_matches_known_dates() {
        // Reference values: `date -u -d @SECONDS +%FT%T` (GNU coreutils).
        assert_eq!(utc(0.0), "1970-01-01T00:00:00.000Z");
        assert_eq!(utc(951_782_400.0), "2000-02-29T00:00:00.000Z");
        assert_eq!(utc(1_765_800_040.02), "2025-12-15T12:00:40.020Z");
        assert_eq!(utc(4_107_542_399.999), "2100-02-28T23:59:59.999Z");
    }

    #[test]
    fn only_epoch_stamped_trips_get_a_note() {
        let mut trip = Trip::default();
        assert_eq!(trip.epoch_time_note(), None);
        trip.ego.t = vec![0.0, 0.02];
        assert_eq!(trip.epoch_time_note(), None);
        trip.ego.t = vec![f64::NAN, 1_765_800_040.02, 1_765_800_072.0];
        let note = trip.epoch_time_note().unwrap_or_default();
        assert!(note.ends_with("2025-12-15T12:00:40.020Z to 2025-12-15T12:01:12.000Z"), "{note}");
    }
}
