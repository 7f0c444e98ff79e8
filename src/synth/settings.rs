//! The settings of `synth` (TOML section `[synth]` of `--config`): [`SynthSettings`] and its parts, each
//! documented where it is used — the onset scenes (`scene.rs`), the sensors (`sensor.rs`), the drivers
//! (`drivers.rs`), episodes and traffic (`world.rs`). Types only, so every file of `synth/` can read them and
//! this file imports none of them.

use serde::{Deserialize, Serialize};

/// Numbers of episodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Mix {
    /// Dangerous car following.
    pub dangerous_following: usize,
    /// Normal car following.
    pub normal_following: usize,
    /// Moderate lead braking (ambiguous).
    pub moderate_following: usize,
    /// Dangerous cut-ins.
    pub dangerous_cut_in: usize,
    /// Normal cut-ins.
    pub normal_cut_in: usize,
    /// ADAS stretches.
    pub adas: usize,
    /// Long car following (minutes behind one lead, several brakings of different strengths).
    pub long_following: usize,
    /// Cut-ins (normal) in front of an existing lead: the braking is the cut-in's (truth: the cut-in event).
    pub cut_in_with_lead: usize,
    /// Ego lane changes into an adjacent lane with a car ahead in it and one in the old lane (no event; listed
    /// in `truth_nonevents.csv` as `ego_lane_change`).
    pub ego_lane_change: usize,
}

impl Default for Mix {
    fn default() -> Self {
        Self {
            dangerous_following: 3,
            normal_following: 4,
            moderate_following: 1,
            dangerous_cut_in: 1,
            normal_cut_in: 2,
            adas: 1,
            long_following: 1,
            cut_in_with_lead: 0,
            ego_lane_change: 0,
        }
    }
}

impl Mix {
    /// The paper's population: 75 dangerous and 822 normal car following, 77 dangerous and 249 normal cut-ins.
    pub fn paper() -> Self {
        Self {
            dangerous_following: 75,
            normal_following: 822,
            moderate_following: 0,
            dangerous_cut_in: 77,
            normal_cut_in: 249,
            adas: 120,
            long_following: 0,
            cut_in_with_lead: 0,
            ego_lane_change: 0,
        }
    }
    /// `k` times every count (`synth --scale k`).
    pub fn scaled(&self, k: usize) -> Self {
        Self {
            dangerous_following: self.dangerous_following * k,
            normal_following: self.normal_following * k,
            moderate_following: self.moderate_following * k,
            dangerous_cut_in: self.dangerous_cut_in * k,
            normal_cut_in: self.normal_cut_in * k,
            adas: self.adas * k,
            long_following: self.long_following * k,
            cut_in_with_lead: self.cut_in_with_lead * k,
            ego_lane_change: self.ego_lane_change * k,
        }
    }
    /// Trip `i` of `n`'s share of a total (the counts differ by at most one between trips).
    pub fn share(&self, n: usize, i: usize) -> Self {
        let n = n.max(1);
        let f = |c: usize| c * (i + 1) / n - c * i / n;
        Self {
            dangerous_following: f(self.dangerous_following),
            normal_following: f(self.normal_following),
            moderate_following: f(self.moderate_following),
            dangerous_cut_in: f(self.dangerous_cut_in),
            normal_cut_in: f(self.normal_cut_in),
            adas: f(self.adas),
            long_following: f(self.long_following),
            cut_in_with_lead: f(self.cut_in_with_lead),
            ego_lane_change: f(self.ego_lane_change),
        }
    }
}

/// Ego driver (and ACC) model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DriverSettings {
    /// Reaction time range, s.
    pub reaction_s: [f64; 2],
    /// IDM time headway range, s.
    pub time_headway_s: [f64; 2],
    /// IDM standstill gap, m.
    pub idm_s0_m: f64,
    /// IDM maximum acceleration, m/s².
    pub idm_a_mps2: f64,
    /// IDM comfortable deceleration, m/s².
    pub idm_b_mps2: f64,
    /// Pedal goes on when the command asks for more deceleration than this, m/s².
    pub brake_on_mps2: f64,
    /// Pedal goes off when the command asks for less deceleration than this, m/s².
    pub brake_off_mps2: f64,
    /// Deceleration without pedal (engine drag), m/s².
    pub coast_decel_mps2: f64,
    /// Lag of the realised acceleration in normal driving, s.
    pub accel_lag_s: f64,
    /// Lag of the realised deceleration in hard braking, s.
    pub brake_lag_s: f64,
    /// Braking cap in normal following, m/s² (below 0.25 g).
    pub normal_decel_max_mps2: f64,
    /// Braking cap in moderate episodes and after a dangerous onset, m/s².
    pub moderate_decel_max_mps2: f64,
    /// ACC deceleration cap, m/s².
    pub acc_decel_max_mps2: f64,
    /// ACC reaction, s.
    pub acc_reaction_s: f64,
    /// ACC time headway, s.
    pub acc_time_headway_s: f64,
}

impl Default for DriverSettings {
    fn default() -> Self {
        Self {
            reaction_s: [0.6, 1.4],
            time_headway_s: [1.0, 2.0],
            idm_s0_m: 2.5,
            idm_a_mps2: 1.2,
            idm_b_mps2: 1.5,
            brake_on_mps2: 0.8,
            brake_off_mps2: 0.4,
            coast_decel_mps2: 0.5,
            accel_lag_s: 0.4,
            brake_lag_s: 0.12,
            normal_decel_max_mps2: 2.0,
            moderate_decel_max_mps2: 3.5,
            acc_decel_max_mps2: 2.0,
            acc_reaction_s: 0.2,
            acc_time_headway_s: 1.8,
        }
    }
}

/// Other traffic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TrafficSettings {
    /// Share of trucks among leads and adjacent cars.
    pub truck_share: f64,
    /// Largest acceleration of a lead's gentle speed changes, m/s².
    pub lead_gentle_accel_mps2: f64,
    /// Range of lead speeds, m/s.
    pub lead_speed_range_mps: [f64; 2],
    /// Deceleration range of a moderately braking lead, m/s².
    pub moderate_lead_decel_mps2: [f64; 2],
    /// Adjacent-lane cars per second.
    pub adjacent_per_s: f64,
    /// Ego width (collision check), m.
    pub ego_width_m: f64,
}

impl Default for TrafficSettings {
    fn default() -> Self {
        Self {
            truck_share: 0.1,
            lead_gentle_accel_mps2: 1.0,
            lead_speed_range_mps: [3.0, 32.0],
            moderate_lead_decel_mps2: [2.5, 3.5],
            adjacent_per_s: 0.08,
            ego_width_m: 1.8,
        }
    }
}

/// Episode timing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeSettings {
    /// Duration of following before the lead leaves (normal / moderate), s.
    pub follow_s: [f64; 2],
    /// Duration of ACC following, s.
    pub adas_follow_s: [f64; 2],
    /// Free driving after a lead has left, s.
    pub after_exit_s: f64,
    /// Free driving between episodes, s.
    pub gap_s: [f64; 2],
    /// Peak acceleration of free speed changes, m/s².
    pub transition_accel_mps2: f64,
    /// Ego cruise speed range at the start of an episode, m/s.
    pub cruise_speed_mps: [f64; 2],
    /// Redraws of an episode before it is skipped.
    pub max_redraws: usize,
    /// An episode's start speed is drawn within this of the current speed (when the range allows), m/s.
    pub start_speed_step_mps: f64,
    /// Following before every braking of a car-following episode that is an ROC case (dangerous, or light and
    /// labelled normal), counted from the lead's appearance and from the end of the episode's previous braking,
    /// s: the `[events]`/`[roc]` `alarm_window_s` (15 s) plus a 1 s margin (the extracted episode starts at the
    /// first target frame and the logged pedal switch rises at the next ego sample, each well under 0.1 s late;
    /// a lead dropout at the start is shorter than 0.25 s), so that every such case has the full alarm window.
    pub history_s: f64,
}

impl Default for EpisodeSettings {
    fn default() -> Self {
        Self {
            follow_s: [22.0, 40.0],
            adas_follow_s: [20.0, 40.0],
            after_exit_s: 1.5,
            gap_s: [4.0, 8.0],
            transition_accel_mps2: 1.2,
            cruise_speed_mps: [6.0, 28.0],
            max_redraws: 200,
            start_speed_step_mps: 6.0,
            history_s: 16.0,
        }
    }
}

/// Long car following (continuous drives: one lead for minutes, several brakings).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LongFollowingSettings {
    /// Following before the lead leaves, s.
    pub duration_s: [f64; 2],
    /// First lead braking after the episode start, s (≥ `[synth.episodes] history_s`).
    pub first_braking_s: [f64; 2],
    /// Time from one lead braking to the next, s (the lead's gentle speed changes stop `history_s` before each).
    pub spacing_s: [f64; 2],
    /// No lead braking starts later than this before the lead leaves, s.
    pub after_last_braking_s: f64,
    /// Share of hard brakings (the driver brakes ≥ 0.4 g).
    pub hard_share: f64,
    /// Share of moderate brakings (the driver's cap is the moderate one).
    pub moderate_share: f64,
    /// Lead deceleration of a light braking, m/s².
    pub light_lead_decel_mps2: [f64; 2],
    /// Lead deceleration of a hard braking, m/s².
    pub hard_lead_decel_mps2: [f64; 2],
    /// Driver's peak deceleration in a hard braking, m/s².
    pub hard_driver_decel_mps2: [f64; 2],
}

impl Default for LongFollowingSettings {
    fn default() -> Self {
        Self {
            duration_s: [90.0, 240.0],
            first_braking_s: [16.0, 24.0],
            spacing_s: [30.0, 55.0],
            after_last_braking_s: 10.0,
            hard_share: 0.35,
            moderate_share: 0.2,
            light_lead_decel_mps2: [0.8, 1.6],
            hard_lead_decel_mps2: [4.0, 6.0],
            hard_driver_decel_mps2: [4.6, 7.0],
        }
    }
}

/// Dangerous car following.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DangerousSettings {
    /// Steady following before the manoeuvre, s (≥ 5 s so the episode is long enough before onset); lengthened
    /// where needed so that steady phase and manoeuvre together last at least `[synth.episodes] history_s`.
    pub steady_s: [f64; 2],
    /// Manoeuvre (gap curve) before onset, s.
    pub manoeuvre_s: [f64; 2],
    /// Manoeuvre before an opening onset (negative 1/TTC), s.
    pub opening_manoeuvre_s: [f64; 2],
    /// The gap before onset stays above min(min_history_gap_m, this × onset gap).
    pub min_history_gap_frac: f64,
    /// Time headway of the steady phase, s.
    pub steady_thw_s: [f64; 2],
    /// Share of episodes in which the lead is braking at onset (else: approach to a slower lead).
    pub lead_brake_share: f64,
    /// Lead deceleration at onset, m/s².
    pub lead_decel_mps2: [f64; 2],
    /// Lead deceleration limit in the manoeuvre, m/s².
    pub lead_decel_limit_mps2: f64,
    /// Lead acceleration limit in the manoeuvre, m/s².
    pub lead_accel_limit_mps2: f64,
    /// Smallest gap before onset (or the onset gap if smaller), m.
    pub min_history_gap_m: f64,
    /// Histories (and brakings after onset) tried per scene before the scene is given up; the scene itself
    /// is never redrawn for a failed history (that would reshape the population).
    pub history_tries: usize,
    /// Following after onset before the lead leaves, s.
    pub post_s: [f64; 2],
    /// Driver's peak deceleration range, m/s² (≥ 0.4 g).
    pub driver_peak_decel_mps2: [f64; 2],
    /// Upper limit when raised to avoid a collision, m/s².
    pub driver_peak_decel_limit_mps2: f64,
}

impl Default for DangerousSettings {
    fn default() -> Self {
        Self {
            steady_s: [5.5, 9.0],
            manoeuvre_s: [2.0, 6.0],
            opening_manoeuvre_s: [1.0, 3.0],
            min_history_gap_frac: 0.6,
            steady_thw_s: [0.6, 2.0],
            lead_brake_share: 0.6,
            lead_decel_mps2: [2.0, 6.0],
            lead_decel_limit_mps2: 8.0,
            lead_accel_limit_mps2: 3.0,
            min_history_gap_m: 3.0,
            history_tries: 200,
            post_s: [8.0, 12.0],
            driver_peak_decel_mps2: [4.4, 7.5],
            driver_peak_decel_limit_mps2: 9.5,
        }
    }
}

/// Cut-ins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CutInSettings {
    /// Ego speed range, m/s.
    pub ego_speed_mps: [f64; 2],
    /// Gap at crossing, dangerous, m.
    pub dangerous_gap_m: [f64; 2],
    /// Gap at crossing, normal, m.
    pub normal_gap_m: [f64; 2],
    /// Ego minus cutting car speed, dangerous, m/s.
    pub dangerous_closing_mps: [f64; 2],
    /// Ego minus cutting car speed, normal, m/s.
    pub normal_closing_mps: [f64; 2],
    /// Duration of the lateral move (adjacent lane centre → ego lane centre), s.
    pub lateral_duration_s: [f64; 2],
    /// Near-edge penetration at onset, mean (lane widths; + inside, 0 = on the line), dangerous.
    pub dangerous_onset_pen_mean: f64,
    /// Its standard deviation.
    pub dangerous_onset_pen_sd: f64,
    /// Near-edge penetration at onset, mean, normal.
    pub normal_onset_pen_mean: f64,
    /// Its standard deviation.
    pub normal_onset_pen_sd: f64,
    /// Driver's peak deceleration, dangerous, m/s².
    pub dangerous_peak_decel_mps2: [f64; 2],
    /// Driver's peak deceleration, normal, m/s².
    pub normal_peak_decel_mps2: [f64; 2],
}

impl Default for CutInSettings {
    fn default() -> Self {
        Self {
            ego_speed_mps: [8.0, 25.0],
            dangerous_gap_m: [4.0, 14.0],
            normal_gap_m: [10.0, 30.0],
            dangerous_closing_mps: [1.5, 6.0],
            normal_closing_mps: [0.0, 2.5],
            lateral_duration_s: [2.5, 4.5],
            dangerous_onset_pen_mean: 0.0,
            dangerous_onset_pen_sd: 0.10,
            normal_onset_pen_mean: 0.08,
            normal_onset_pen_sd: 0.12,
            dangerous_peak_decel_mps2: [4.4, 7.0],
            normal_peak_decel_mps2: [0.9, 2.0],
        }
    }
}

/// All settings of `synth` (defaults: the documented thresholds, the paper's distributions).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SynthSettings {
    /// Simulation step of the noise-free world, s.
    pub dt_s: f64,
    /// Lane width, m.
    pub lane_width_m: f64,
    /// g, m/s².
    pub g_mps2: f64,
    /// Dangerous label: braking peak ≥ this × g (default 0.4).
    pub dangerous_decel_g: f64,
    /// Normal label: no braking beyond this × g (default 0.25).
    pub normal_max_decel_g: f64,
    /// Braking peaks are kept at least this far from both thresholds, m/s².
    pub label_margin_mps2: f64,
    /// A gap below this after onset (with lateral overlap) counts as a collision and the draw is redone, m.
    pub min_gap_after_onset_m: f64,
    /// Onset scene distributions.
    pub onset: OnsetSettings,
    /// Dangerous car following.
    pub dangerous: DangerousSettings,
    /// Long car following.
    pub long_following: LongFollowingSettings,
    /// Cut-ins.
    pub cut_in: CutInSettings,
    /// Driver.
    pub driver: DriverSettings,
    /// Traffic.
    pub traffic: TrafficSettings,
    /// Episode timing.
    pub episodes: EpisodeSettings,
    /// Sensors.
    pub sensor: SensorSettings,
    /// Episodes per trip of `--profile default`.
    pub default_mix: Mix,
    /// Episodes in total of `--profile paper`.
    pub paper_mix: Mix,
    /// Drivers (`--drivers`; left out of `synth_settings.toml` when off, so the output without drivers is as
    /// before).
    #[serde(skip_serializing_if = "DriversSettings::is_off")]
    pub drivers: DriversSettings,
    /// The hard cases of cut-in detection (docs/synth.md, "Hard cases"): a 3 s lane-line dropout over the middle
    /// of every ego lane change (and the lane change in the ego's yaw rate and steer), and normal cut-ins without
    /// a lead that pause with the near edge over the line, so crossing → entry takes ≥ 4.5 s. Off by default and
    /// then left out of `synth_settings.toml`, so the output without it is as before.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub hard_cases: bool,
}

impl Default for SynthSettings {
    fn default() -> Self {
        Self {
            dt_s: 0.01,
            lane_width_m: 3.5,
            g_mps2: 9.80665,
            dangerous_decel_g: 0.4,
            normal_max_decel_g: 0.25,
            label_margin_mps2: 0.25,
            min_gap_after_onset_m: 0.5,
            onset: OnsetSettings::default(),
            dangerous: DangerousSettings::default(),
            long_following: LongFollowingSettings::default(),
            cut_in: CutInSettings::default(),
            driver: DriverSettings::default(),
            traffic: TrafficSettings::default(),
            episodes: EpisodeSettings::default(),
            sensor: SensorSettings::default(),
            default_mix: Mix::default(),
            paper_mix: Mix::paper(),
            drivers: DriversSettings::default(),
            hard_cases: false,
        }
    }
}

/// Distributions of the onset draw (defaults: the paper's eq. 4 and eq. 6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct OnsetSettings {
    /// Ego speed at onset is uniform in [v_min, v_max] (m/s).
    pub v_min_mps: f64,
    /// See `v_min_mps`.
    pub v_max_mps: f64,
    /// Slope of 1/TTC on speed (eq. 4), s⁻¹ per m/s.
    pub ittc_slope: f64,
    /// 5 % point of the intercept c in 1/TTC = slope·v + c (eq. 4), s⁻¹.
    pub ittc_c_p5: f64,
    /// 50 % point of c.
    pub ittc_c_p50: f64,
    /// 95 % point of c.
    pub ittc_c_p95: f64,
    /// Paper's TM "5th percentile" (5 % of drivers have braked: the 95 % quantile of TM), s.
    pub tm_paper_p5: f64,
    /// Paper's TM 50th percentile (the median), s.
    pub tm_paper_p50: f64,
    /// Paper's TM "95th percentile" (the 5 % quantile of TM), s.
    pub tm_paper_p95: f64,
    /// a_h = a_t of eq. 3, m/s².
    pub a_tm_mps2: f64,
    /// Smallest gap at onset, m.
    pub min_gap_m: f64,
    /// Largest gap at onset, m (within the sensor range).
    pub max_gap_m: f64,
    /// Opening scenes (lead faster than the ego): the lead pulled away from a gap ≥ the history's minimum gap
    /// with at most this mean relative acceleration, m/s² (see [`super::scene::SceneDomain`]).
    pub opening_accel_mps2: f64,
    /// Bins of the population fit in v, c and TM (equal-probability cells; TM's must put edges on 5/50/95 %).
    pub fit_bins: [usize; 3],
    /// Iterations of the population fit at most.
    pub fit_max_iterations: usize,
    /// The fit stops when every constraint is met to this.
    pub fit_tolerance: f64,
}

impl Default for OnsetSettings {
    fn default() -> Self {
        Self {
            v_min_mps: 4.0,
            v_max_mps: 20.0,
            ittc_slope: -0.0717,
            ittc_c_p5: 0.49,
            ittc_c_p50: 1.18,
            ittc_c_p95: 1.73,
            tm_paper_p5: 1.4,
            tm_paper_p50: 0.5,
            tm_paper_p95: 0.0,
            a_tm_mps2: 7.0,
            min_gap_m: 2.0,
            max_gap_m: 100.0,
            opening_accel_mps2: 1.2,
            fit_bins: [24, 48, 40],
            fit_max_iterations: 400,
            fit_tolerance: 1e-9,
        }
    }
}

/// Sensor settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSettings {
    /// Ego channel rate is drawn per trip uniformly in this range, Hz.
    pub ego_rate_hz: [f64; 2],
    /// Timestamp jitter σ as a fraction of the period (clamped at ±0.2 periods).
    pub jitter_frac: f64,
    /// Camera/radar frame rate, Hz.
    pub target_rate_hz: f64,
    /// Ego speed noise σ, m/s.
    pub speed_sigma_mps: f64,
    /// Ego accel noise σ, m/s².
    pub accel_sigma_mps2: f64,
    /// Brake pressure per m/s² of brake deceleration, bar.
    pub pressure_bar_per_mps2: f64,
    /// Brake pressure noise σ, bar.
    pub pressure_sigma_bar: f64,
    /// Yaw-rate noise σ, rad/s.
    pub yaw_sigma_rps: f64,
    /// Steer noise σ, rad.
    pub steer_sigma_rad: f64,
    /// Wheelbase, m.
    pub wheelbase_m: f64,
    /// dx noise σ = base + per_m·dx.
    pub dx_sigma: [f64; 2],
    /// dy noise σ = base + per_m·dx.
    pub dy_sigma: [f64; 2],
    /// vx_rel noise σ = base + per_m·dx.
    pub vx_sigma: [f64; 2],
    /// ax_rel noise σ, m/s².
    pub ax_sigma_mps2: f64,
    /// AR(1) coefficient of target noise between frames.
    pub noise_rho: f64,
    /// Range of the sensor, m.
    pub range_m: f64,
    /// Field of view: |dy| ≤ base + slope·dx.
    pub fov: [f64; 2],
    /// At most this many targets per frame (nearest first).
    pub max_targets: usize,
    /// Dropouts per second of track life.
    pub dropout_per_s: f64,
    /// Duration range of dropouts of leads and cutting cars, s. A dropout of d s hides at most ⌈15·d⌉ camera frames,
    /// and the ego samples nearest to them span as long: up to 0.18 s that is ≤ 3 frames, ≤ 0.2 s of ego samples,
    /// below the 0.3 s that extraction (`bridge_s`) and replay (`max_lead_dropout_s`) bridge (0.25 s hid up to 4
    /// frames, 6 ego samples at 20 Hz = 0.30 s, and replay refused such an event).
    pub dropout_lead_s: [f64; 2],
    /// Duration range of dropouts of other targets, s.
    pub dropout_other_s: [f64; 2],
    /// Probability that a lead / cutting car's track id switches once.
    pub id_switch_lead_p: f64,
    /// Probability that another target's track id switches once.
    pub id_switch_other_p: f64,
    /// Ghost targets per second.
    pub ghost_per_s: f64,
    /// Ghost life in frames.
    pub ghost_frames: [usize; 2],
    /// No dropout / id switch of an event's actor within this of its onset or crossing, s.
    pub protect_s: f64,
    /// Lane-line noise σ, m.
    pub lane_sigma_m: f64,
    /// Lane dropouts per second.
    pub lane_dropout_per_s: f64,
    /// Lane dropout duration range, s.
    pub lane_dropout_s: [f64; 2],
    /// Whether the trips have lane lines (`lanes` channel); without, the extractor uses the default lane.
    pub lane_lines: bool,
}

impl Default for SensorSettings {
    fn default() -> Self {
        Self {
            ego_rate_hz: [20.0, 50.0],
            jitter_frac: 0.05,
            target_rate_hz: 15.0,
            speed_sigma_mps: 0.02,
            accel_sigma_mps2: 0.08,
            pressure_bar_per_mps2: 12.0,
            pressure_sigma_bar: 0.2,
            yaw_sigma_rps: 0.002,
            steer_sigma_rad: 0.0005,
            wheelbase_m: 2.7,
            dx_sigma: [0.05, 0.005],
            dy_sigma: [0.03, 0.002],
            vx_sigma: [0.08, 0.003],
            ax_sigma_mps2: 0.3,
            noise_rho: 0.8,
            range_m: 150.0,
            fov: [2.0, 0.7],
            max_targets: 8,
            dropout_per_s: 0.05,
            dropout_lead_s: [0.07, 0.18],
            dropout_other_s: [0.1, 1.0],
            id_switch_lead_p: 0.3,
            id_switch_other_p: 0.1,
            ghost_per_s: 1.0 / 60.0,
            ghost_frames: [2, 5],
            protect_s: 0.6,
            lane_sigma_m: 0.03,
            lane_dropout_per_s: 1.0 / 90.0,
            lane_dropout_s: [0.3, 1.5],
            lane_lines: true,
        }
    }
}

/// Drivers of `synth` (`[synth.drivers]`; flags `--drivers`, `--driver-sd-ittc`, `--driver-sd-tm` override).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DriversSettings {
    /// Number of drivers the trips are assigned to (trip i → driver i mod N); 0: trips carry no driver.
    pub count: usize,
    /// SD of the drivers' true offsets of the 1/TTC intercept c of eq. 4, s⁻¹ (0: no driver effect).
    pub sd_ittc: f64,
    /// SD of the drivers' true offsets of TM at onset (eq. 6), s (0: no driver effect).
    pub sd_tm: f64,
}

impl DriversSettings {
    /// The settings of `synth` without drivers (skipped in `synth_settings.toml`, which stays as before).
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }
}
