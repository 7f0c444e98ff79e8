//! Plain data of the event tables (docs/events.md §8). Writing/reading them is in `event_set::tables`.

use serde::{Deserialize, Serialize};

/// Kind of event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// Car-following episode.
    CarFollowing,
    /// Cut-in.
    CutIn,
}

impl EventKind {
    /// Table spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::CarFollowing => "car_following",
            Self::CutIn => "cut_in",
        }
    }
    /// Parse the table spelling.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "car_following" => Some(Self::CarFollowing),
            "cut_in" => Some(Self::CutIn),
            _ => None,
        }
    }
}

/// Label of an event (docs/events.md §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Label {
    /// Braking with peak deceleration ≥ 0.4 g while following a lead.
    Dangerous,
    /// No braking beyond 0.25 g and no ADAS.
    Normal,
    /// Anything else; excluded from ROC.
    Ambiguous,
}

impl Label {
    /// Table spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Dangerous => "dangerous",
            Self::Normal => "normal",
            Self::Ambiguous => "ambiguous",
        }
    }
    /// Parse the table spelling.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "dangerous" => Some(Self::Dangerous),
            "normal" => Some(Self::Normal),
            "ambiguous" => Some(Self::Ambiguous),
            _ => None,
        }
    }
}

/// One row of `events.parquet` / `events.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Event {
    /// Trip id.
    pub trip: String,
    /// Event number within the trip.
    pub event_id: u32,
    /// Kind.
    pub kind: EventKind,
    /// Label.
    pub label: Label,
    /// Start, s (trip time).
    pub t_start: f64,
    /// End, s.
    pub t_end: f64,
    /// Lead (or cutting) target's track id (the first one when ids switched).
    pub lead_id: i64,
    /// Driver's braking onset inside the event.
    pub onset_t: Option<f64>,
    /// Peak deceleration, m/s² (positive).
    pub peak_decel: f64,
    /// Minimum TTC, s (+∞ when never closing).
    pub min_ttc: f64,
    /// Minimum TM, s.
    pub min_tm: f64,
    /// Minimum THW, s.
    pub min_thw: f64,
    /// Cut-ins: when the target's near edge reached the lane line.
    pub crossing_t: Option<f64>,
    /// Cut-ins: when the target's centre entered the ego lane (docs/events.md §5).
    #[serde(default)]
    pub entry_t: Option<f64>,
    /// Cut-ins cut by the record's edge, kept flagged: `crossing_before_record` (the near edge was already over
    /// the line when the record began; `crossing_t` is then the target's first sample) or `entry_near_record_end`
    /// (the record ends less than `cut_in_min_in_lane_s` after the entry). Such a cut-in has no
    /// `section_at_onset` (not used for Fig. 16). Empty otherwise.
    #[serde(default)]
    pub truncated: Option<String>,
    /// Cut-ins: quarter-lane section `y0`…`y4` of the target at the driver's onset.
    pub section_at_onset: Option<String>,
    /// Start of the event's alarm window, s: `onset_t − alarm_window_s` when the event reaches back that far,
    /// else its start; a normal window's start (docs/events.md §4).
    pub alarm_start_t: f64,
    /// Length of the alarm window, s: `alarm_window_s` exactly for a full one, less for a short-exposure case
    /// (clipped by a previous braking, the episode start or a cut-in's window).
    pub exposure_s: f64,
    /// The trip's driver id (`trip.toml` / MCAP `trip` metadata, or `extract --drivers`); empty when unknown.
    #[serde(default)]
    pub driver: Option<String>,
}

/// One row of `onsets.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Onset {
    /// Trip id.
    pub trip: String,
    /// Event number within the trip.
    pub event_id: u32,
    /// Label of the event.
    pub label: Label,
    /// Onset time, s.
    pub onset_t: f64,
    /// Host speed at onset, m/s.
    pub v_host: f64,
    /// Target speed at onset, m/s.
    pub v_target: f64,
    /// Gap at onset, m.
    pub gap: f64,
    /// 1/TTC at onset, s⁻¹.
    pub ittc: f64,
    /// TM at onset, s.
    pub tm: f64,
    /// THW at onset, s.
    pub thw: f64,
    /// The trip's driver id; empty when unknown (a file without the column reads as unknown).
    #[serde(default)]
    pub driver: Option<String>,
}

/// The aligned per-sample series of one event (rows of `series.parquet`). NaN where the lead was not seen.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EventSeries {
    /// Trip id.
    pub trip: String,
    /// Event number within the trip.
    pub event_id: u32,
    /// Time, s.
    pub t: Vec<f64>,
    /// Host speed, m/s.
    pub v_host: Vec<f64>,
    /// Host acceleration, m/s².
    pub a_host: Vec<f64>,
    /// Target absolute speed, m/s.
    pub v_target: Vec<f64>,
    /// Gap, m.
    pub gap: Vec<f64>,
    /// 1/TTC, s⁻¹.
    pub ittc: Vec<f64>,
    /// TM, s.
    pub tm: Vec<f64>,
    /// THW, s.
    pub thw: Vec<f64>,
    /// Lateral offset of the target, m.
    pub dy: Vec<f64>,
}

/// Everything `extract` writes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EventTables {
    /// Events, sorted by (trip, event_id).
    pub events: Vec<Event>,
    /// Braking onsets inside events.
    pub onsets: Vec<Onset>,
    /// Per-event series.
    pub series: Vec<EventSeries>,
}
