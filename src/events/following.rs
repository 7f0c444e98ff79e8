//! Car-following time of a whole trip, not only its event windows: every lead segment long enough to be an episode
//! (docs/events.md §4, the time the events are cut from), as per-sample series — what the false-alarm count of
//! `ndrisk alarms` runs the risk levels over ([`crate::events`] is the science; nothing here reads or writes a
//! file).
//!
//! The same steps as [`super::extract_trip`] up to the episodes: the trip is checked, aligned
//! ([`super::align`]), the lead is selected and debounced ([`super::lead::segments`], ADAS-active samples end a
//! segment), and segments shorter than `min_episode_s` are dropped ([`super::car_following::episodes`]). Unlike
//! the events, a cutting-in car's following is kept as following time.

use super::extract::{EgoBasics, EventError, ego_basics};
use super::measures::{SeriesInput, series};
use super::model::EventSeries;
use super::{EventSettings, align, car_following, lead};
use crate::ingest::{IngestSettings, Trip};

/// The car-following episodes of `trip`, each as a series (`event_id` = episode number from 1, in time order;
/// samples where the lead was not seen have NaN gap and measures).
pub fn following_series(
    trip: &Trip,
    settings: &EventSettings,
    ingest: &IngestSettings,
) -> Result<Vec<EventSeries>, EventError> {
    let EgoBasics { dt, a_s, adas } = ego_basics(trip, settings)?;
    let s = settings;
    let ego = &trip.ego;
    let t = ego.t.as_slice();
    let lanes = trip.lanes.as_ref().map(|l| (l.t.as_slice(), l.left.as_slice(), l.right.as_slice()));
    let al = align::align(t, &trip.targets.t, lanes, ingest.align_tolerance_s, ingest.default_lane_width_m);
    let segs = lead::segments(t, dt, &al, &trip.targets, &adas, s);
    let k = s.kinematics();
    let inp = SeriesInput { t, v: &ego.speed, a: &a_s, targets: &trip.targets, kinematics: &k };
    let id = trip.meta.id.as_str();
    Ok(car_following::episodes(t, segs, s)
        .into_iter()
        .enumerate()
        .map(|(i, g)| series(&inp, id, u32::try_from(i + 1).unwrap_or(u32::MAX), g.first, &g.rows))
        .collect())
}
