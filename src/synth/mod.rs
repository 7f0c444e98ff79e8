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
//! not hinge on sensor noise. Settings are [`SynthSettings`] ([`settings`], TOML section `[synth]` of `--config`).
//!
//! **Drivers** ([`drivers`], `[synth.drivers]`, `--drivers N`): trip i belongs to driver i mod N (`d01`…), and a
//! driver's dangerous car-following onsets come from the population re-weighted by its latent scores (a
//! Gaussian copula in the normal scores of c and TM), so each driver has a true offset of the 1/TTC intercept
//! and of TM (SDs `sd_ittc`, `sd_tm`; `truth_drivers.csv`) while all drivers together draw the population.
//! With 0 drivers (the default) nothing of this is drawn and the output is the same as without the feature.

pub mod drivers;
mod labels;
pub mod scene;
pub mod sensor;
pub mod settings;
pub mod truth;
pub mod world;

pub use drivers::Driver;
pub use settings::{
    CutInSettings, DangerousSettings, DriverSettings, DriversSettings, EpisodeSettings, LongFollowingSettings, Mix,
    OnsetSettings, SensorSettings, SynthSettings, TrafficSettings,
};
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

impl Mix {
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
