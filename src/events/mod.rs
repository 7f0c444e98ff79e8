//! Event extraction: lead selection, car-following episodes, braking onset, labels, cut-ins, and the per-sample
//! measures (docs/events.md; paper sections 3.2–3.3).
//!
//! The pipeline for one trip ([`extract_trip`], pure):
//!
//! 1. [`align`]: every ego sample gets the nearest target frame and lane sample within the ingest tolerance.
//! 2. [`lead`]: the in-lane nearest target with dx > 0, debounced across track-id switches, ghosts and dropouts.
//! 3. [`onset`]: braking phases (rising edge of `brake`, else smoothed deceleration) with their peaks.
//! 4. [`car_following`] and [`cut_in`]: the events; ADAS-active samples never belong to an event.
//! 5. [`label`]: dangerous / normal / ambiguous from deceleration only (never TTC/TM).
//! 6. [`measures`]: per-sample 1/TTC, TM, THW via `takeover::risk` (eq. 3), and the event minima.
//!
//! [`merge`] combines trips deterministically. This module is the science only: no file is read or written here
//! (the event set's files are [`crate::event_set`]).

pub mod align;
pub mod car_following;
pub mod cut_in;
pub mod ego_lane;
pub mod extract;
pub mod following;
pub mod label;
pub mod lead;
pub mod measures;
pub mod model;
pub mod onset;

pub use extract::{EventError, TripEvents, extract_trip, merge};
pub use model::{Event, EventKind, EventSeries, EventTables, Label, Onset};

use serde::{Deserialize, Serialize};

/// Standard gravity, m/s² (converts the thresholds given in g).
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// Settings of event extraction; every default is documented in
/// docs/events.md.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct EventSettings {
    /// Minimum car-following episode length, s (default 5 s).
    pub min_episode_s: f64,
    /// A car-following braking event starts at most this long before its onset (never before the end of the
    /// previous braking phase or the episode start), s (the paper's recorder keeps 15 s before the trigger).
    pub pre_onset_s: f64,
    /// … and ends this long after its onset (earlier at the next braking onset or the episode end), s (the
    /// recorder's 5 s after the trigger).
    pub post_onset_s: f64,
    /// Length of a normal car-following window, s (cut from calm following, comparable with a braking event's
    /// `pre_onset_s + post_onset_s`).
    pub normal_window_s: f64,
    /// A cut-in event ends at most this long after its crossing; the cutting car's following after that is
    /// ordinary car following, s.
    pub cut_in_post_s: f64,
    /// Track-id switches, ghosts and sensor dropouts of the lead shorter than this are bridged, s (default 0.3 s).
    pub bridge_s: f64,
    /// A nearer target interrupting the lead for less than this while the lead is still seen (ghost) is
    /// ignored, s.
    pub ghost_max_s: f64,
    /// An id switch is accepted when the new track's gap is within this distance of the old track's
    /// extrapolated gap, m.
    pub id_switch_max_gap_jump_m: f64,
    /// … and its relative speed within this of the old one's, m/s.
    pub id_switch_max_speed_jump_mps: f64,
    /// … and its lateral offset within this of the old one's, m.
    pub id_switch_max_lateral_jump_m: f64,
    /// Braking phase: smoothed acceleration at or below this, m/s² (default −0.5).
    pub phase_accel_mps2: f64,
    /// Braking phase: lasting at least this long, s (default 0.5 s).
    pub phase_min_s: f64,
    /// Braking phase: with a peak at or below this, m/s² (default −1.0).
    pub phase_peak_mps2: f64,
    /// Width of the centred moving average applied to acceleration before phase detection and peaks, s.
    pub accel_smoothing_s: f64,
    /// Without a brake signal the onset is moved back from the −0.5 m/s² crossing to where the smoothed
    /// deceleration began (last sample above this acceleration, m/s²) …
    pub onset_start_accel_mps2: f64,
    /// … looking back at most this long, s (0 = report the threshold crossing itself).
    pub onset_backtrack_max_s: f64,
    /// With a brake signal, pedal-on samples at most this far apart belong to one phase (pedal bounce), s.
    pub brake_debounce_s: f64,
    /// With a brake signal, a braking phase is the pedal-on stretch; its peak is searched until this long after
    /// release as well (deceleration lags the pedal), s.
    pub brake_peak_tail_s: f64,
    /// Dangerous: peak deceleration of a braking phase while following, in g (default 0.4 g).
    pub dangerous_decel_g: f64,
    /// Normal: no braking beyond this, in g (default 0.25 g).
    pub normal_max_decel_g: f64,
    /// Cut-in: the target is at most this far ahead at the crossing, m (default 60 m).
    pub cut_in_max_dx_m: f64,
    /// Target width assumed when the log has none, m.
    pub default_target_width_m: f64,
    /// Cut-in: the target must have been seen in the adjacent lane (centre outside the ego lane, less than one
    /// lane width beyond its line) within this long before the crossing, s.
    pub cut_in_lookback_s: f64,
    /// Cut-in: after the crossing its centre must be inside the ego lane within this long, s (default 10.3 s: the
    /// crossing-to-entry part of a lane change is shorter than the whole lane change, and naturalistic single lane
    /// changes last 6.28 s on average with a standard deviation of 2.0 s — Olsen, Lee & Wierwille 2002, 7,192
    /// lane changes of 16 commuters; the default is that mean + 2 SD) …
    pub cut_in_enter_within_s: f64,
    /// … and stay inside (debounced by `bridge_s`) at least this long, s (rejects aborted lane changes and ghosts).
    pub cut_in_min_in_lane_s: f64,
    /// Cut-in event window: starts this long before the crossing (not before the first sighting), s.
    pub cut_in_pre_s: f64,
    /// Width of the centred moving average applied to the target's lateral offset for the crossing, s.
    pub dy_smoothing_s: f64,
    /// Cut-in: a penetration change between two samples faster than this is a jump of the frame (the ego's own
    /// lane change, a track glitch), never a crossing, m/s.
    pub max_lateral_speed_mps: f64,
    /// Ego lane change from lane lines: both lines move by at least this fraction of the lane width between two
    /// consecutive measured samples, in the same direction.
    pub ego_lane_jump_frac: f64,
    /// Ego lane change without lane lines: all tracked targets move sideways together over a stretch of at
    /// least this long, s …
    pub ego_drift_min_s: f64,
    /// … and at most this long, s …
    pub ego_drift_max_s: f64,
    /// … each by at least this fraction of the default lane width …
    pub ego_drift_min_frac: f64,
    /// … with at least this many targets tracked at both ends of the stretch.
    pub ego_drift_min_targets: usize,
    /// A normal window keeps at least this far from every braking window (braking event, braking phase,
    /// cut-in), s.
    pub normal_guard_s: f64,
    /// Alarm window of the ROC: every case is scored over this long (the time before the onset; the first
    /// part of a normal window), s. A case with less before its onset is a short-exposure case.
    pub alarm_window_s: f64,
    /// The paper's case selection: a braking labelled dangerous by its deceleration stays dangerous only when
    /// its event's minimum TTC is at most this, else it is ambiguous, s. Off (absent) by default: it selects
    /// dangerous cases by TTC and so favours TTC in the ROC (docs/events.md §6).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dangerous_min_ttc_s: Option<f64>,
    /// Ego length for the overlap zone of lead selection (a target with −(L_ego + L_target) < dx ≤ 0 whose
    /// centre is in the ego lane is an overlap), m.
    pub ego_length_m: f64,
    /// Target length assumed when the log has none, m.
    pub default_target_length_m: f64,
    /// Host braking deceleration a_h of eq. 3, m/s² (default 7). Not a key of `[events]`: set from
    /// `[kinematics] a_host` ([`crate::config::PipelineConfig::share_kinematics`]); it stays in the serialised
    /// settings, so the settings digest of an extract folder (docs/scale.md) covers it.
    #[serde(skip_deserializing)]
    #[schemars(skip)]
    pub a_host_mps2: f64,
    /// Target braking deceleration a_t of eq. 3, m/s² (default 7); from `[kinematics] a_target`, as above.
    #[serde(skip_deserializing)]
    #[schemars(skip)]
    pub a_target_mps2: f64,
}

impl Default for EventSettings {
    fn default() -> Self {
        Self {
            min_episode_s: 5.0,
            pre_onset_s: 15.0,
            post_onset_s: 5.0,
            normal_window_s: 20.0,
            cut_in_post_s: 10.0,
            bridge_s: 0.3,
            ghost_max_s: 0.5,
            id_switch_max_gap_jump_m: 3.0,
            id_switch_max_speed_jump_mps: 3.0,
            id_switch_max_lateral_jump_m: 1.0,
            phase_accel_mps2: -0.5,
            phase_min_s: 0.5,
            phase_peak_mps2: -1.0,
            accel_smoothing_s: 0.3,
            onset_start_accel_mps2: -0.15,
            onset_backtrack_max_s: 1.0,
            brake_debounce_s: 0.3,
            brake_peak_tail_s: 0.5,
            dangerous_decel_g: 0.4,
            normal_max_decel_g: 0.25,
            cut_in_max_dx_m: 60.0,
            default_target_width_m: 1.8,
            cut_in_lookback_s: 3.0,
            cut_in_enter_within_s: 10.3,
            cut_in_min_in_lane_s: 1.0,
            cut_in_pre_s: 3.0,
            dy_smoothing_s: 0.3,
            max_lateral_speed_mps: 3.0,
            ego_lane_jump_frac: 0.5,
            ego_drift_min_s: 2.0,
            ego_drift_max_s: 5.0,
            ego_drift_min_frac: 0.6,
            ego_drift_min_targets: 2,
            normal_guard_s: 5.0,
            alarm_window_s: 15.0,
            dangerous_min_ttc_s: None,
            ego_length_m: 4.5,
            default_target_length_m: 4.5,
            a_host_mps2: 7.0,
            a_target_mps2: 7.0,
        }
    }
}

impl EventSettings {
    /// Deceleration (positive, m/s²) from which a braking phase makes an event dangerous.
    pub fn dangerous_decel_mps2(&self) -> f64 {
        self.dangerous_decel_g * STANDARD_GRAVITY
    }
    /// Deceleration (positive, m/s²) a normal event never exceeds.
    pub fn normal_max_decel_mps2(&self) -> f64 {
        self.normal_max_decel_g * STANDARD_GRAVITY
    }
    /// The decelerations of eq. 3 as the `takeover` type.
    pub fn kinematics(&self) -> takeover::calibration::Kinematics {
        takeover::calibration::Kinematics { a_host: self.a_host_mps2, a_target: self.a_target_mps2 }
    }
}
