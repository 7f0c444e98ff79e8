//! # Closed-loop replay of recorded events and counterfactual safety benefit
//!
//! For every car-following and cut-in event of the event tables, the ego is re-simulated in closed loop from its
//! recorded state at the event start (for cut-ins: at the crossing, where the paper's section 3.3 starts the risk
//! assessment), with the lead (or cutting) target moving as recorded. The data path per event is:
//!
//! 1. [`scene`]: event series → [`scene::Scene`] — recorded host speed, the target's absolute speed and its
//!    position anchored on the recorded gap (recorded host position + gap), checked against the integral of its
//!    speed; events too short, without lead data, with the lead lost mid-event or whose gap and lead speed
//!    disagree are refused with a [`scene::SkipReason`] (never replayed on invented data).
//! 2. [`driver`]: the driver variants (counterfactuals) as a desired-speed profile: `as-recorded`, `late`
//!    (recorded braking shifted later by a reaction delay), `distracted` (no braking response at all).
//! 3. [`sim`]: the longitudinal plant (eq. 14, exact zero-order hold, actuator limits) driven by a
//!    [`sim::Controller`]; system off = the driver alone ([`sim::DriverAlone`]), system on = the takeover
//!    controller ([`system`]). Outcomes per run: collision, minima of gap/TTC/TM, peak deceleration and jerk,
//!    the system's intervention time relative to the recorded onset, time at each RL.
//! 4. [`summary`]: per-variant safety benefit (collisions without/with the system, impact-speed reduction,
//!    interventions beyond RL1 on normal events).
//!
//! [`replay_tables`] runs all of it in parallel over events (rayon) and returns rows sorted by
//! (trip, event, variant, system), so the output does not depend on the number of threads.

pub mod driver;
pub mod scene;
pub mod sim;
pub mod simulate;
pub mod stage;
pub mod summary;
pub mod system;

pub use driver::Variant;
pub use scene::{Scene, SkipReason, build_scene};
pub use sim::{Controller, RunOutcome, Trace};
pub use summary::{ReplaySummary, VariantSummary, summarise};

use crate::events::model::{EventKind, EventTables, Label};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use takeover::Calibration;
pub use takeover::drivers::ThresholdsSource;

/// Settings of the replay stage (`[replay]` in the pipeline TOML). Defaults are documented in docs/replay.md.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ReplaySettings {
    /// Reaction delay of the `late` driver: the recorded braking starts this much later, s.
    pub late_delay_s: f64,
    /// Events whose replayable window is shorter than this are skipped, s.
    pub min_event_s: f64,
    /// Lead dropouts (NaN gap or target speed) up to this long are bridged by linear interpolation; longer ones
    /// mean the lead was lost and the event is skipped, s (the extraction's `bridge_s`: 0.3 s).
    pub max_lead_dropout_s: f64,
    /// The lead is placed at (recorded host position + recorded gap); within any stretch of
    /// `lead_recon_window_s` that position may move by at most this much differently from the lead's integrated
    /// speed, m; otherwise the sensors disagree (id switch, range glitch) and the event is skipped.
    pub lead_recon_tolerance_m: f64,
    /// The tolerance grows with range: within a window it is max(`lead_recon_tolerance_m`, this × the largest
    /// recorded gap in the window), m per m of range. A range sensor's noise grows with range (synth's: σ of the
    /// range 0.05 m + 0.5 % and of the relative speed 0.08 m/s + 0.3 % of it, docs/synth.md), so a fixed 2 m
    /// refused leads at 50–95 m for noise alone; 0.06 (1.45 × the largest spread/range ratio measured beyond 30 m on
    /// synth, 0.041) reaches 2 m at 33 m and gives 4.8 m at 80 m (docs/replay.md).
    pub lead_recon_tolerance_per_m: f64,
    /// Length of the stretches over which `lead_recon_tolerance_m` is checked, s.
    pub lead_recon_window_s: f64,
    /// The disagreement is averaged over this centered window first (range noise), s; 0 = raw.
    pub lead_recon_smooth_s: f64,
    /// Samples whose recorded time step exceeds this are a hole in the log: the event is skipped, s.
    pub max_sample_step_s: f64,
    /// Driver model: time constant of speed tracking (feedback 1/τ on top of the profile's own acceleration), s.
    pub driver_tau_s: f64,
    /// The system counts as intervening once its command u_A is at or below minus this while κ₂ > 0, m/s².
    pub intervention_accel_mps2: f64,
    /// Peak jerk is measured as the change of applied acceleration over this window (a 10 Hz log's speed
    /// derivative is piecewise constant; a one-step difference would report its sample edges), s.
    pub jerk_window_s: f64,
    /// Events drawn in the time-series figure (the worst by impact speed without the system).
    pub plot_worst_events: usize,
    /// The takeover controller (horizons, step T = `controller.mpc.dt`, λ, reference mode, …). Its actuator
    /// limits are also the plant's, for the driver alone too; replay defaults them to −9 … +4 m/s² (a driver's
    /// emergency braking on a dry road) instead of the controller's −7 … +3 so that recorded hard braking is
    /// replayed unclipped.
    pub controller: takeover::LongitudinalSettings,
}

impl Default for ReplaySettings {
    fn default() -> Self {
        Self {
            late_delay_s: 1.0,
            min_event_s: 2.0,
            max_lead_dropout_s: 0.3,
            lead_recon_tolerance_m: 2.0,
            lead_recon_tolerance_per_m: 0.06,
            lead_recon_window_s: 5.0,
            lead_recon_smooth_s: 1.0,
            max_sample_step_s: 0.5,
            driver_tau_s: 0.3,
            intervention_accel_mps2: 0.2,
            jerk_window_s: 0.1,
            plot_worst_events: 4,
            controller: takeover::LongitudinalSettings {
                limits: takeover::ActuatorLimits { min_accel: -9.0, max_accel: 4.0, ..Default::default() },
                ..Default::default()
            },
        }
    }
}

/// A request of the replay or simulate stage that cannot be carried out as asked: how the command was called, not
/// the data (the CLI exits 2, `crate::cli::exit`).
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// A `--variants` entry that is not a variant.
    #[error("--variants: unknown variant {0:?} (as-recorded, late, distracted)")]
    UnknownVariant(String),
    /// A scenario name that is not one of the paper's.
    #[error("unknown scenario {0}")]
    UnknownScenario(String),
    /// `[replay]` with `--late-delay` applied is out of range.
    #[error(transparent)]
    Setting(ReplayError),
}

/// Errors of the replay stage (bad settings; per-event problems are [`SkipReason`]s).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A setting is out of range.
    #[error("replay setting {field} = {value} is invalid: {why}")]
    Setting {
        /// Key in `[replay]`.
        field: &'static str,
        /// Value given.
        value: f64,
        /// What is expected.
        why: &'static str,
    },
    /// The controller failed (e.g. I − L(k) singular); names trip and event.
    #[error("trip {trip} event {event_id}: controller failed at t = {t:.2} s: {message}")]
    Controller {
        /// Trip id.
        trip: String,
        /// Event id.
        event_id: u32,
        /// Simulation time (trip time), s.
        t: f64,
        /// The controller's message.
        message: String,
    },
}

impl ReplaySettings {
    /// Simulation step T = the controller's sample time, s (paper section 5.1: 0.01 s).
    pub fn dt(&self) -> f64 {
        self.controller.mpc.dt
    }
    /// Strongest deceleration of the plant, m/s² (positive).
    pub fn max_decel(&self) -> f64 {
        -self.controller.limits.min_accel
    }
    /// Strongest acceleration of the plant, m/s².
    pub fn max_accel(&self) -> f64 {
        self.controller.limits.max_accel
    }
    /// Checks ranges.
    pub fn check(&self) -> Result<(), ReplayError> {
        let lim = &self.controller.limits;
        let pos: [(&'static str, f64); 9] = [
            ("lead_recon_window_s", self.lead_recon_window_s),
            ("jerk_window_s", self.jerk_window_s),
            ("controller.mpc.dt", self.controller.mpc.dt),
            ("-controller.limits.min_accel", -lim.min_accel),
            ("min_event_s", self.min_event_s),
            ("lead_recon_tolerance_m", self.lead_recon_tolerance_m),
            ("max_sample_step_s", self.max_sample_step_s),
            ("controller.limits.max_accel", lim.max_accel),
            ("driver_tau_s", self.driver_tau_s),
        ];
        for (field, value) in pos {
            if !(value.is_finite() && value > 0.0) {
                return Err(ReplayError::Setting { field, value, why: "must be a finite number > 0" });
            }
        }
        let nonneg: [(&'static str, f64); 5] = [
            ("lead_recon_smooth_s", self.lead_recon_smooth_s),
            ("lead_recon_tolerance_per_m", self.lead_recon_tolerance_per_m),
            ("late_delay_s", self.late_delay_s),
            ("max_lead_dropout_s", self.max_lead_dropout_s),
            ("intervention_accel_mps2", self.intervention_accel_mps2),
        ];
        for (field, value) in nonneg {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ReplayError::Setting { field, value, why: "must be a finite number >= 0" });
            }
        }
        Ok(())
    }
}

/// Whether the active safety system takes part in a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum System {
    /// The driver alone (risk is still assessed, monitor-only).
    Off,
    /// Driver and active safety system in the Nash game.
    On,
}

impl System {
    /// Table spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Off => "off",
            Self::On => "on",
        }
    }
}

/// One row of `replay.csv`: one event × driver variant × system off/on.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayRow {
    /// Trip id.
    pub trip: String,
    /// Event id within the trip.
    pub event_id: u32,
    /// Event kind.
    pub kind: EventKind,
    /// Event label.
    pub label: Label,
    /// Driver variant.
    pub variant: Variant,
    /// System off/on.
    pub system: System,
    /// Start of the replayed window (trip time), s.
    pub t0: f64,
    /// Recorded braking onset (trip time), s, if any.
    pub onset_t: Option<f64>,
    /// Largest |integrated lead position − (recorded host position + recorded gap)|, m.
    pub lead_recon_err_m: f64,
    /// The trip's driver, when known.
    pub driver: Option<String>,
    /// Whose risk thresholds the run used: the driver's own (`[drivers."<id>"]` of the calibration) or the
    /// population's.
    pub thresholds: ThresholdsSource,
    /// The run's outcomes.
    pub outcome: RunOutcome,
}

/// Everything [`replay_tables`] returns.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReplayResult {
    /// Rows sorted by (trip, event_id, variant, system).
    pub rows: Vec<ReplayRow>,
    /// Events that were not replayed, with the reason (sorted by trip, event).
    pub skipped: Vec<(String, u32, SkipReason)>,
}

/// One run of a scene: the driver alone (`Off`) or with the system controller `on` (`On`; reset first).
#[allow(clippy::too_many_arguments)]
pub fn run_one(
    scene: &Scene,
    grid: &scene::Grid,
    profile: &driver::DriverProfile,
    sys: System,
    cal: &Calibration,
    settings: &ReplaySettings,
    on: &mut dyn Controller,
    trace: Option<&mut Trace>,
) -> Result<RunOutcome, ReplayError> {
    let assessor = takeover::RiskAssessor::new(cal);
    match sys {
        System::Off => {
            let mut alone = sim::DriverAlone::new(assessor, settings, cal.handover.total_privilege);
            sim::run_on_grid(scene, grid, profile, &mut alone, &assessor, settings, trace)
        }
        System::On => {
            on.reset();
            sim::run_on_grid(scene, grid, profile, on, &assessor, settings, trace)
        }
    }
}

/// Re-runs one event with traces (for figures): `(scene, trace off, trace on)`, or `None` when the event is not
/// in the tables or is skipped.
pub fn trace_event(
    tables: &EventTables,
    trip: &str,
    event_id: u32,
    variant: Variant,
    cal: &Calibration,
    settings: &ReplaySettings,
    system: &SystemFactory<'_>,
) -> Result<Option<(Scene, Trace, Trace)>, ReplayError> {
    let ev = tables.events.iter().find(|e| e.trip == trip && e.event_id == event_id);
    let se = tables.series.iter().find(|s| s.trip == trip && s.event_id == event_id);
    let (Some(ev), Some(se)) = (ev, se) else { return Ok(None) };
    let Ok(scene) = build_scene(ev, se, settings) else { return Ok(None) };
    let profile = driver::profile(&scene, variant, settings);
    let (mut off, mut on) = (Trace::new(), Trace::new());
    let mut ctl = system();
    let (cal, _) = cal.for_driver(ev.driver.as_deref());
    let cal = &cal;
    ctl.use_thresholds(cal);
    let grid = scene.on_grid(settings.dt(), driver::n_steps(&scene, settings.dt()));
    run_one(&scene, &grid, &profile, System::Off, cal, settings, ctl.as_mut(), Some(&mut off))?;
    run_one(&scene, &grid, &profile, System::On, cal, settings, ctl.as_mut(), Some(&mut on))?;
    Ok(Some((scene, off, on)))
}

/// The calibration of each driver among `drivers` ([`Calibration::for_driver`]), each without the other drivers'
/// tables (a calibration of a thousand drivers is not copied a thousand times).
fn driver_calibrations<'a>(
    cal: &Calibration,
    drivers: impl Iterator<Item = Option<&'a str>>,
) -> std::collections::BTreeMap<Option<&'a str>, (Calibration, ThresholdsSource)> {
    let mut out = std::collections::BTreeMap::new();
    for d in drivers {
        out.entry(d).or_insert_with(|| cal.for_driver_alone(d));
    }
    out
}

/// Builds the closed-loop controller for "system on" runs. Called once per rayon worker job; the controller is
/// [`Controller::reset`] before every run, so results do not depend on which worker ran which event.
pub type SystemFactory<'a> = dyn Fn() -> Box<dyn Controller> + Sync + 'a;

/// Replays every car-following and cut-in event of `tables` with every variant in `variants`, system off and on.
/// `system` builds the system-on controller (normally [`system::factory`]); tests plug simpler loops.
pub fn replay_tables(
    tables: &EventTables,
    cal: &Calibration,
    settings: &ReplaySettings,
    variants: &[Variant],
    system: &SystemFactory<'_>,
) -> Result<ReplayResult, ReplayError> {
    replay_tables_with_progress(tables, cal, settings, variants, system, &|| {})
}

/// [`replay_tables`], calling `tick` once per event (for a progress bar).
pub fn replay_tables_with_progress(
    tables: &EventTables,
    cal: &Calibration,
    settings: &ReplaySettings,
    variants: &[Variant],
    system: &SystemFactory<'_>,
    tick: &(dyn Fn() + Sync),
) -> Result<ReplayResult, ReplayError> {
    settings.check()?;
    // Pair each event with its series (both sorted by trip, event_id; look up by key to be safe).
    let mut series_by_key: std::collections::BTreeMap<(&str, u32), &crate::events::model::EventSeries> =
        std::collections::BTreeMap::new();
    for s in &tables.series {
        series_by_key.insert((s.trip.as_str(), s.event_id), s);
    }
    let mut events: Vec<&crate::events::model::Event> = tables.events.iter().collect();
    events.sort_by(|a, b| (a.trip.as_str(), a.event_id).cmp(&(b.trip.as_str(), b.event_id)));
    let by_driver = driver_calibrations(cal, events.iter().map(|e| e.driver.as_deref()));

    type PerEvent = Result<Result<Vec<ReplayRow>, (String, u32, SkipReason)>, ReplayError>;
    let per_event: Vec<PerEvent> = events
        .par_iter()
        .map_init(system, |ctl, ev| {
            tick();
            let Some(series) = series_by_key.get(&(ev.trip.as_str(), ev.event_id)) else {
                return Ok(Err((ev.trip.clone(), ev.event_id, SkipReason::NoSeries)));
            };
            let scene = match build_scene(ev, series, settings) {
                Ok(s) => s,
                Err(r) => return Ok(Err((ev.trip.clone(), ev.event_id, r))),
            };
            // The trip's driver's thresholds when the calibration has them (assessor of the driver-alone loop
            // and the system's), else the population's.
            let (cal, thresholds) =
                by_driver.get(&ev.driver.as_deref()).map_or((cal, ThresholdsSource::Population), |(c, s)| (c, *s));
            ctl.use_thresholds(cal);
            // One sweep of the recording for all variants and runs (profiles look N_p beyond the last step).
            let grid = scene.on_grid(settings.dt(), driver::profile_len(&scene, settings).saturating_sub(1));
            let mut rows = Vec::with_capacity(variants.len() * 2);
            // Variants whose profiles coincide (events without a braking onset) give identical runs: run once.
            let mut done: Vec<(driver::DriverProfile, [RunOutcome; 2])> = Vec::new();
            for &variant in variants {
                let profile = driver::profile_on_grid(&scene, &grid, variant, settings);
                let cached = done.iter().find(|(p, _)| *p == profile).map(|(_, o)| o.clone());
                let outs = match cached {
                    Some(o) => o,
                    None => {
                        // A failure on one event (non-finite state in the controller, …) skips that event only.
                        let run = |sys, ctl: &mut Box<dyn Controller>| {
                            run_one(&scene, &grid, &profile, sys, cal, settings, ctl.as_mut(), None)
                        };
                        let o = match (run(System::Off, ctl), run(System::On, ctl)) {
                            (Ok(a), Ok(b)) => [a, b],
                            (Err(e), _) | (_, Err(e)) => {
                                let (t, message) = match e {
                                    ReplayError::Controller { t, message, .. } => (t, message),
                                    other => (scene.t0(), other.to_string()),
                                };
                                return Ok(Err((ev.trip.clone(), ev.event_id, SkipReason::Failed { t, message })));
                            }
                        };
                        done.push((profile, o.clone()));
                        o
                    }
                };
                for (sys, out) in [System::Off, System::On].into_iter().zip(outs) {
                    rows.push(ReplayRow {
                        trip: scene.trip.clone(),
                        event_id: scene.event_id,
                        kind: scene.kind,
                        label: scene.label,
                        variant,
                        system: sys,
                        t0: scene.t0(),
                        onset_t: scene.onset_t,
                        lead_recon_err_m: scene.recon_max_err_m,
                        driver: ev.driver.clone(),
                        thresholds,
                        outcome: out,
                    });
                }
            }
            Ok(Ok(rows))
        })
        .collect();

    let mut result = ReplayResult::default();
    for r in per_event {
        match r? {
            Ok(rows) => result.rows.extend(rows),
            Err(skip) => result.skipped.push(skip),
        }
    }
    result.rows.sort_by(|a, b| {
        (a.trip.as_str(), a.event_id, a.variant, a.system).cmp(&(b.trip.as_str(), b.event_id, b.variant, b.system))
    });
    result.skipped.sort_by(|a, b| (a.0.as_str(), a.1).cmp(&(b.0.as_str(), b.1)));
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::model::{EventKind, Label};
    use crate::replay::scene::tests::braking_lead;

    /// Two dangerous events (lead brakes hard, the recorded driver brakes too) and one normal event
    /// (lead at constant speed, far).
    pub(super) fn tables() -> EventTables {
        let mut t = EventTables::default();
        // Lead at 20 m/s, 25 m ahead, brakes at 6 m/s² from 3 s; host at 20 m/s. Distracted: hits.
        let (mut ev, s) = braking_lead("t1", 1, Label::Dangerous, 20.0, 25.0, 6.0, 3.0, 10.0);
        ev.onset_t = Some(104.0);
        t.events.push(ev);
        t.series.push(s);
        let (mut ev, s) = braking_lead("t0", 2, Label::Dangerous, 15.0, 20.0, 4.0, 2.0, 10.0);
        ev.onset_t = Some(103.0);
        t.events.push(ev);
        t.series.push(s);
        let (ev, s) = braking_lead("t0", 1, Label::Normal, 15.0, 40.0, 0.0, 0.0, 10.0);
        t.events.push(ev);
        t.series.push(s);
        // A cut-in too short to replay.
        let (mut ev, s) = braking_lead("t2", 1, Label::Normal, 15.0, 40.0, 0.0, 0.0, 10.0);
        ev.kind = EventKind::CutIn;
        ev.crossing_t = Some(109.0);
        t.events.push(ev);
        t.series.push(s);
        t
    }

    fn replay_with(jobs: usize) -> ReplayResult {
        let cal = Calibration::paper();
        let set = ReplaySettings::default();
        let f = system::factory(&cal, &set).unwrap();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().unwrap();
        pool.install(|| replay_tables(&tables(), &cal, &set, &Variant::ALL, &f)).unwrap()
    }

    #[test]
    fn system_avoids_distracted_collisions_and_leaves_normal_driving_alone() {
        let r = replay_with(2);
        assert_eq!(r.skipped.len(), 1);
        assert!(r.skipped[0].2.to_string().contains("too short"), "{:?}", r.skipped);
        assert_eq!(r.rows.len(), 3 * 3 * 2);
        let find = |trip: &str, id: u32, v: Variant, s: System| {
            r.rows.iter().find(|x| x.trip == trip && x.event_id == id && x.variant == v && x.system == s).unwrap()
        };
        for (trip, id) in [("t1", 1), ("t0", 2)] {
            let off = &find(trip, id, Variant::Distracted, System::Off).outcome;
            let on = &find(trip, id, Variant::Distracted, System::On).outcome;
            assert!(off.collision, "{trip}/{id} off: {off:?}");
            assert!(!on.collision, "{trip}/{id} on: {on:?}");
            assert!(on.first_brake_t.is_some() && on.max_kappa2 > 0.0);
        }
        let n_off = &find("t0", 1, Variant::AsRecorded, System::Off).outcome;
        let n_on = &find("t0", 1, Variant::AsRecorded, System::On).outcome;
        assert_eq!((n_off.max_rl, n_on.max_rl), (0, 0));
        assert!(n_on.first_brake_t.is_none(), "{n_on:?}");
        // Sorted output.
        let keys: Vec<_> = r.rows.iter().map(|x| (x.trip.clone(), x.event_id, x.variant, x.system)).collect();
        let mut sorted = keys.clone();
        sorted.sort();
        assert_eq!(keys, sorted);
    }

    /// An event of a trip whose driver has thresholds in the calibration is replayed with them (the driver-alone
    /// loop's assessor and the system's); another driver's or an unknown one's with the population's.
    #[test]
    fn a_known_driver_is_replayed_with_the_drivers_thresholds() {
        let mut cal = Calibration::paper();
        // A driver warned much earlier than the population: every eq. 4 intercept and eq. 6 TM threshold raised.
        let own = takeover::drivers::DriverThresholds {
            n_onsets: 30,
            ittc_offset: -1.0,
            ittc_offset_sd: 0.05,
            tm_offset: 3.0,
            tm_offset_sd: 0.05,
            intercept_p5: cal.obvious_risk.intercept_p5 - 1.0,
            intercept_p50: cal.obvious_risk.intercept_p50 - 1.0,
            intercept_p95: cal.obvious_risk.intercept_p95 - 1.0,
            tm_pr1: cal.potential_risk.tm_pr1 + 3.0,
            tm_pr2: cal.potential_risk.tm_pr2 + 3.0,
            tm_pr3: cal.potential_risk.tm_pr3 + 3.0,
        };
        cal.schema_version = takeover::drivers::SCHEMA_VERSION_DRIVERS;
        cal.drivers.insert("early".into(), own);
        let mut t = tables();
        for e in &mut t.events {
            e.driver = Some(if e.trip == "t1" { "early".into() } else { "someone else".into() });
        }
        let set = ReplaySettings::default();
        let f = system::factory(&cal, &set).unwrap();
        let with = replay_tables(&t, &cal, &set, &[Variant::AsRecorded], &f).unwrap();
        for e in &mut t.events {
            e.driver = None;
        }
        let without = replay_tables(&t, &cal, &set, &[Variant::AsRecorded], &f).unwrap();
        let row = |r: &ReplayResult, trip: &str, sys: System| {
            r.rows.iter().find(|x| x.trip == trip && x.system == sys).unwrap().clone()
        };
        let (a, b) = (row(&with, "t1", System::On), row(&without, "t1", System::On));
        assert_eq!((a.thresholds, a.driver.as_deref()), (ThresholdsSource::Driver, Some("early")));
        assert_eq!(b.thresholds, ThresholdsSource::Population);
        let (ta, tb) = (a.outcome.first_rl1_t.unwrap(), b.outcome.first_rl1_t.unwrap());
        assert!(ta < tb, "the driver's thresholds warn earlier: RL1 at {ta} s vs the population's {tb} s");
        assert!(a.outcome.time_at_rl[0] < b.outcome.time_at_rl[0], "{:?} vs {:?}", a.outcome, b.outcome);
        let other = row(&with, "t0", System::On);
        assert_eq!(
            (other.thresholds, other.outcome),
            (ThresholdsSource::Population, row(&without, "t0", System::On).outcome)
        );
    }

    #[test]
    fn deterministic_across_thread_counts() {
        assert_eq!(replay_with(1), replay_with(3));
    }

    #[test]
    fn settings_are_checked() {
        let s = ReplaySettings { late_delay_s: -1.0, ..Default::default() };
        assert!(s.check().unwrap_err().to_string().contains("late_delay_s"));
        assert!(ReplaySettings::default().check().is_ok());
    }

    #[test]
    fn one_event_with_non_finite_input_is_skipped_with_a_reason_and_the_others_replayed() {
        let cal = Calibration::paper();
        let set = ReplaySettings::default();
        let f = system::factory(&cal, &set).unwrap();
        type Series = crate::events::model::EventSeries;
        type Case = (&'static str, fn(&mut Series));
        let cases: [Case; 9] = [
            ("a_host NaN", |s| s.a_host.iter_mut().for_each(|a| *a = f64::NAN)),
            ("a_host inf", |s| s.a_host[3] = f64::INFINITY),
            ("v_target huge", |s| s.v_target.iter_mut().for_each(|v| *v = 1e300)),
            ("gap huge", |s| s.gap.iter_mut().for_each(|v| *v = 1e300)),
            ("v_host huge", |s| s.v_host.iter_mut().for_each(|v| *v = 1e300)),
            ("both huge", |s| {
                s.v_host.iter_mut().for_each(|v| *v = 1e200);
                s.v_target.iter_mut().for_each(|v| *v = 1e200);
                s.gap.iter_mut().for_each(|v| *v = 20.0);
            }),
            ("both 1e154", |s| {
                s.v_host.iter_mut().for_each(|v| *v = 1e154);
                s.v_target.iter_mut().for_each(|v| *v = 1e154);
                s.gap.iter_mut().for_each(|v| *v = 20.0);
            }),
            ("gap tiny", |s| s.gap.iter_mut().for_each(|v| *v = 1e-300)),
            ("a_host huge", |s| s.a_host.iter_mut().for_each(|v| *v = -1e300)),
        ];
        for (what, poison) in cases {
            let mut t = tables();
            let k = t.series.iter().position(|s| s.trip == "t1").unwrap();
            poison(&mut t.series[k]);
            let r = replay_tables(&t, &cal, &set, &Variant::ALL, &f);
            let r = match r {
                Ok(r) => r,
                Err(e) => panic!("{what}: the whole replay failed: {e}"),
            };
            assert!(r.rows.iter().any(|x| x.trip == "t0"), "{what}: other events must be replayed");
            let t1_rows = r.rows.iter().filter(|x| x.trip == "t1").count();
            let t1_skipped = r.skipped.iter().any(|x| x.0 == "t1");
            assert!(t1_skipped != (t1_rows > 0), "{what}: t1 either replayed or skipped: {:?}", r.skipped);
            if what.contains("huge") && !what.contains("a_host") {
                assert!(t1_skipped, "{what}: {:?}", r.skipped);
            }
        }
    }

    /// A controller that fails on one event stops that event only.
    #[test]
    fn a_controller_failure_skips_that_event_only() {
        #[derive(Debug)]
        struct FailsFast;
        impl Controller for FailsFast {
            fn step(&mut self, obs: &sim::Observation<'_>) -> Result<sim::Command, String> {
                if obs.v_host > 19.0 {
                    return Err("state is not finite".into());
                }
                let rl = takeover::Level::L0;
                Ok(sim::Command { u_d: 0.0, u_a: 0.0, u: 0.0, kappa1: 1.0, kappa2: 0.0, rl })
            }
            fn reset(&mut self) {}
        }
        let cal = Calibration::paper();
        let set = ReplaySettings::default();
        let f = || Box::new(FailsFast) as Box<dyn Controller>;
        let r = replay_tables(&tables(), &cal, &set, &[Variant::AsRecorded], &f).unwrap();
        let why: Vec<String> = r.skipped.iter().map(|s| format!("{} {} {}", s.0, s.1, s.2)).collect();
        assert!(why.iter().any(|w| w.starts_with("t1 1 replay failed at t = ") && w.contains("not finite")), "{why:?}");
        assert!(r.rows.iter().any(|x| x.trip == "t0"));
    }
}
