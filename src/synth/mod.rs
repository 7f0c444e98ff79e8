//! `ndrisk synth`: realistic synthetic field-operational-test logs with exact ground truth.
//!
//! A trip is a sequence of episodes separated by free-driving transitions, built on a fine noise-free grid
//! ([`world`]) and then logged through a sensor model ([`sensor`]) into a [`Trip`]; the truth ([`truth`])
//! comes from the noise-free motion. Everything is drawn from a [`ChaCha8Rng`] seeded with `seed` on stream
//! `index`, so a trip depends only on (settings, profile, number of trips, seed, index) — never on `--jobs`.
//!
//! Episodes (see `docs/synth.md` for the full model):
//! - **normal car following**: a lead with gentle sin² speed changes (|a| ≤ 1 m/s²), the driver an IDM with a
//!   reaction time of 0.6–1.4 s and braking capped at 2 m/s² (< 0.25 g); the lead finally changes lane out;
//! - **moderate lead braking** (default profile only): the lead brakes 2.5–3.5 m/s², the driver up to 3.5 m/s²
//!   (labels between the thresholds → `ambiguous`);
//! - **dangerous car following**: ego speed v ~ U(4, 20) m/s, 1/TTC = −0.0717·v + c with c a split normal of
//!   5/50/95 % points 0.49/1.18/1.73 (eq. 4) and TM a split normal with 5/50/95 % quantiles 0/0.5/1.4 s (the
//!   paper's 95th/50th/5th percentiles of eq. 6); (v, c, TM) is drawn from a fitted joint population on the
//!   reachable scenes whose marginals and conditional means are those targets ([`scene::ScenePopulation`]), so
//!   nothing is redrawn and the *realised* onsets follow Table 1 (checked in tests); the scene (gap, lead speed)
//!   is solved as in [`scene`], the history is a steady following then a manoeuvre (together ≥ `history_s` = 16 s) ending exactly in
//!   that scene (retried for the same scene), and the driver then brakes 4.4–7.5 m/s² (more if needed to avoid
//!   a collision);
//! - **cut-ins** from the left or right lane: the near edge's penetration at the driver's braking onset is a
//!   normal around the lane line (dangerous: mean 0, sd 0.10 lane; normal: mean 0.08, sd 0.12 lane), so most
//!   drivers brake when the car reaches the line (section 3.3, Fig. 16), dangerous ones slightly earlier;
//! - **ADAS stretches**: ACC follows a lead with `adas` = 1, no pedal; listed in `truth_nonevents.csv`.
//!
//! Draws whose braking peak falls within `label_margin_mps2` of 0.25 g or 0.4 g are redrawn, so the labels do
//! not hinge on sensor noise. Settings are [`SynthSettings`] (TOML section `[synth]` of `--config`).
//!
//! **Drivers** ([`drivers`], `[synth.drivers]`, `--drivers N`): trip i belongs to driver i mod N (`d01`…), and a
//! driver's dangerous car-following onsets come from the population re-weighted by its latent scores (a
//! Gaussian copula in the normal scores of c and TM), so each driver has a true offset of the 1/TTC intercept
//! and of TM (SDs `sd_ittc`, `sd_tm`; `truth_drivers.csv`) while all drivers together draw the population.
//! With 0 drivers (the default) nothing of this is drawn and the output is the same as without the feature.

pub mod drivers;
pub mod scene;
pub mod sensor;
pub mod truth;
pub mod world;

pub use drivers::{Driver, DriversSettings};
pub use scene::OnsetSettings;
pub use sensor::SensorSettings;
pub use truth::{TripTruth, TruthDriver, TruthEvent, TruthNonEvent, TruthOnset, TruthRow};

use crate::ingest::{Trip, TripMeta};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use world::{Design, Episode};

/// Population profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// `default_mix` episodes per trip.
    #[default]
    Default,
    /// The paper's population (`paper_mix`), spread over all trips.
    Paper,
}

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
    fn episodes(&self) -> Vec<Episode> {
        let mut v = vec![];
        v.extend(std::iter::repeat_n(Episode::Following(Design::Dangerous), self.dangerous_following));
        v.extend(std::iter::repeat_n(Episode::Following(Design::Normal), self.normal_following));
        v.extend(std::iter::repeat_n(Episode::Following(Design::Moderate), self.moderate_following));
        v.extend(std::iter::repeat_n(Episode::CutIn(Design::Dangerous), self.dangerous_cut_in));
        v.extend(std::iter::repeat_n(Episode::CutIn(Design::Normal), self.normal_cut_in));
        v.extend(std::iter::repeat_n(Episode::Adas, self.adas));
        v.extend(std::iter::repeat_n(Episode::LongFollowing, self.long_following));
        v.extend(std::iter::repeat_n(Episode::CutInWithLead, self.cut_in_with_lead));
        v.extend(std::iter::repeat_n(Episode::EgoLaneChange, self.ego_lane_change));
        v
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
        }
    }
}

/// Trip id of trip `index`.
pub fn trip_id(index: usize) -> String {
    format!("trip_{index:04}")
}

/// The seeded generator of trip `index`: ChaCha8 seeded with `seed`, on stream `index`.
pub fn trip_rng(seed: u64, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    rng
}

/// The episodes of trip `index` of `n_trips`, in trip order.
pub fn trip_episodes(
    s: &SynthSettings,
    profile: Profile,
    n_trips: usize,
    rng: &mut ChaCha8Rng,
    index: usize,
) -> Vec<Episode> {
    let mix = match profile {
        Profile::Default => s.default_mix,
        Profile::Paper => s.paper_mix.share(n_trips, index),
    };
    let mut eps = mix.episodes();
    eps.shuffle(rng);
    eps
}

/// Generate trip `index` of `n_trips` with all its truth (pure; deterministic in its arguments). With
/// `s.drivers.count` > 0 the trip belongs to driver `index mod count` of [`drivers::drivers`] (SDs outside the
/// population's are clamped there; the command and config loading refuse them first).
pub fn generate_trip_full(
    s: &SynthSettings,
    profile: Profile,
    n_trips: usize,
    seed: u64,
    index: usize,
) -> (Trip, TripTruth) {
    if s.drivers.count == 0 {
        return generate_trip_for(s, profile, n_trips, seed, index, None);
    }
    let driver = drivers::driver(s, seed, drivers::driver_of_trip(index, s.drivers.count));
    generate_trip_for(s, profile, n_trips, seed, index, driver.as_ref())
}

/// [`generate_trip_full`] of a given driver (`None`: no driver, the trip of `s.drivers.count` = 0). The
/// driver's id goes into the trip's metadata and its tilt into the dangerous car-following onsets; the trip's
/// stream draws nothing else, so a driver without effect gives the same trip as no driver (but for the id).
pub fn generate_trip_for(
    s: &SynthSettings,
    profile: Profile,
    n_trips: usize,
    seed: u64,
    index: usize,
    driver: Option<&Driver>,
) -> (Trip, TripTruth) {
    let mut rng = trip_rng(seed, index);
    let eps = trip_episodes(s, profile, n_trips, &mut rng, index);
    let w = world::build_world_for(&mut rng, s, &eps, driver.map(|d| &d.tilt));
    let id = trip_id(index);
    let meta = TripMeta {
        id: id.clone(),
        vehicle: "synth".into(),
        source: "synth".into(),
        notes: format!("ndrisk synth seed={seed} profile={profile:?} trip {} of {n_trips}", index + 1).to_lowercase(),
        driver: driver.map(|d| d.id.clone()),
    };
    let (trip, st) = sensor::observe(&mut rng, &w, s, meta);
    let truth = truth::compute_truth(&id, &w, &st.ids, &st.ghosts, s);
    (trip, truth)
}

/// Generate trip `index` of `n_trips`: the logged trip and its `truth.csv` rows.
pub fn generate_trip(
    s: &SynthSettings,
    profile: Profile,
    n_trips: usize,
    seed: u64,
    index: usize,
) -> (Trip, Vec<TruthRow>) {
    let (trip, t) = generate_trip_full(s, profile, n_trips, seed, index);
    (trip, t.rows())
}

#[cfg(test)]
mod tests;
