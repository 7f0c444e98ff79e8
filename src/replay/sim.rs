//! The closed loop: the longitudinal plant, the controller interface and the outcomes of one run.
//!
//! Plant (eq. 14 with the lead as recorded): the ego's position x_h and speed v_h under the applied
//! acceleration a_k = sat(u_D,k + u_A,k) held over one step T (exact zero-order hold):
//! v_h,k+1 = v_h,k + T·a_k, x_h,k+1 = x_h,k + T·v_h,k + ½T²·a_k, with saturation to
//! the actuator limits (`controller.limits`) and no reversing (a stop inside the step ends at v = 0). The gap is
//! D_k = x_t(t_k) − x_h,k with the lead's reconstructed position ([`super::scene`]). A collision is the first
//! step with D ≤ 0; its impact speed is v_h − v_t there. The run ends at the collision or the window end.
//!
//! Every run assesses risk online with the calibration (the one implementation, `takeover::risk`); with the
//! system off the assessment only watches (what the system *would* have seen).

use super::ReplaySettings;
use super::driver::{DriverProfile, n_steps};
use super::scene::{Grid, Scene};
use serde::Serialize;
use takeover::risk::{Lead, Level, RiskAssessor};

/// What the closed loop hands the controller at step k.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Step index from the window start.
    pub k: usize,
    /// Trip time t_k, s.
    pub t: f64,
    /// Gap D_k, m.
    pub gap: f64,
    /// Ego speed, m/s.
    pub v_host: f64,
    /// Lead speed (measured disturbance w of eq. 14), m/s.
    pub v_target: f64,
    /// Acceleration applied over the previous step, m/s².
    pub a_prev: f64,
    /// The driver's desired-speed profile (preview from step k+1 on).
    pub driver: &'a DriverProfile,
    /// Driver takeover intent (DMS) now.
    pub intent: bool,
}

/// What the controller returns for step k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Driver's input u_D, m/s².
    pub u_d: f64,
    /// System's input u_A, m/s² (0 with the system off).
    pub u_a: f64,
    /// What the vehicle is asked for (u_D + u_A, possibly clipped by the controller); the plant saturates it.
    pub u: f64,
    /// Driver weight κ₁.
    pub kappa1: f64,
    /// System weight κ₂.
    pub kappa2: f64,
    /// Risk level used this step.
    pub rl: Level,
}

/// A closed-loop controller: the driver alone or driver + system. Errors carry a message (e.g. I − L singular).
pub trait Controller {
    /// One step.
    fn step(&mut self, obs: &Observation<'_>) -> Result<Command, String>;
    /// Back to the state of a new run (t = 0, κ₁ = Λ). A reset controller must behave exactly like a fresh one;
    /// what it may keep is what does not change its outputs (the takeover controller keeps its gain cache).
    fn reset(&mut self);
    /// Use the risk thresholds of `cal` (a driver's, [`takeover::Calibration::for_driver`]) from the next run
    /// on; controllers without thresholds ignore it.
    fn use_thresholds(&mut self, _cal: &takeover::Calibration) {}
}

/// Driver speed tracking, shared by the driver-alone loop: u_D = a_ff + (v_D − v_h)/τ, with a_ff the profile's own
/// acceleration (a driver who knows where they are going, plus a correction of time constant τ).
pub fn driver_tracking(obs: &Observation<'_>, tau_s: f64) -> f64 {
    obs.driver.a_ff(obs.k) + (obs.driver.v_at(obs.k) - obs.v_host) / tau_s
}

/// System off: the driver alone on the plant; risk is assessed online but only watched. κ₁ = Λ, κ₂ = 0.
#[derive(Debug, Clone)]
pub struct DriverAlone {
    assessor: RiskAssessor,
    tau_s: f64,
    total_privilege: f64,
}

impl DriverAlone {
    /// From the calibration's assessor and the replay settings.
    pub fn new(assessor: RiskAssessor, settings: &ReplaySettings, total_privilege: f64) -> Self {
        Self { assessor, tau_s: settings.driver_tau_s, total_privilege }
    }
}

impl Controller for DriverAlone {
    fn step(&mut self, obs: &Observation<'_>) -> Result<Command, String> {
        let rl = self.assessor.assess(Lead::from_gap(obs.gap), obs.v_host, obs.v_target).rl;
        let u_d = driver_tracking(obs, self.tau_s);
        Ok(Command { u_d, u_a: 0.0, u: u_d, kappa1: self.total_privilege, kappa2: 0.0, rl })
    }
    fn reset(&mut self) {}
}

/// One sample of a recorded run (for plots).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
pub struct TraceSample {
    /// Trip time, s.
    pub t: f64,
    /// Simulated gap, m.
    pub gap: f64,
    /// Recorded gap, m.
    pub gap_rec: f64,
    /// Simulated ego speed, m/s.
    pub v_host: f64,
    /// Recorded ego speed, m/s.
    pub v_rec: f64,
    /// Lead speed, m/s.
    pub v_target: f64,
    /// Applied acceleration, m/s².
    pub accel: f64,
    /// u_D, m/s².
    pub u_d: f64,
    /// u_A, m/s².
    pub u_a: f64,
    /// κ₁.
    pub kappa1: f64,
    /// κ₂.
    pub kappa2: f64,
    /// Risk level 0–3.
    pub rl: u8,
}

/// A recorded run.
pub type Trace = Vec<TraceSample>;

/// Outcomes of one run (one event × variant × system).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct RunOutcome {
    /// Simulated length, s (shorter than the window after a collision).
    pub sim_s: f64,
    /// Whether the ego hit the lead (D ≤ 0).
    pub collision: bool,
    /// Collision time (trip time), s.
    pub collision_t: Option<f64>,
    /// Closing speed v_h − v_t at the collision, m/s.
    pub impact_speed: Option<f64>,
    /// Smallest gap, m.
    pub min_gap: f64,
    /// Smallest TTC, s (+∞ when never closing).
    pub min_ttc: f64,
    /// Smallest TM (eq. 3), s.
    pub min_tm: f64,
    /// Largest deceleration applied, m/s² (positive).
    pub peak_decel: f64,
    /// Largest |jerk| of the applied acceleration over `jerk_window_s`, m/s³.
    pub peak_jerk: f64,
    /// Highest risk level seen.
    pub max_rl: u8,
    /// Time spent at RL0…RL3, s.
    pub time_at_rl: [f64; 4],
    /// First time with RL ≥ 1 (trip time), s.
    pub first_rl1_t: Option<f64>,
    /// First time the system intervened: braked (u_A ≤ −`intervention_accel_mps2`) while holding privilege
    /// (κ₂ > 0). At RL0 (κ₂ = 0) the system player shares the driver's own braking in the Nash game; that is not
    /// an intervention. Trip time, s.
    pub first_brake_t: Option<f64>,
    /// `first_rl1_t` − recorded onset, s (negative: before the driver braked).
    pub rl1_rel_onset_s: Option<f64>,
    /// `first_brake_t` − recorded onset, s.
    pub brake_rel_onset_s: Option<f64>,
    /// Largest κ₂ reached.
    pub max_kappa2: f64,
    /// Largest |simulated gap − recorded gap| over the run, m (how faithful the replay is).
    pub gap_err_max_m: f64,
    /// Ego speed at the end, m/s.
    pub v_end: f64,
}

/// Runs one closed loop. `trace`, when given, receives every step.
pub fn run(
    scene: &Scene,
    profile: &DriverProfile,
    ctl: &mut dyn Controller,
    assessor: &RiskAssessor,
    settings: &ReplaySettings,
    trace: Option<&mut Trace>,
) -> Result<RunOutcome, super::ReplayError> {
    let dt = settings.dt();
    let grid = scene.on_grid(dt, n_steps(scene, dt));
    run_on_grid(scene, &grid, profile, ctl, assessor, settings, trace)
}

/// [`run`] with the scene already sampled on the simulation grid (`scene.on_grid(dt, n_steps(scene, dt))`), so
/// that the runs of one event share it.
pub fn run_on_grid(
    scene: &Scene,
    grid: &Grid,
    profile: &DriverProfile,
    ctl: &mut dyn Controller,
    assessor: &RiskAssessor,
    settings: &ReplaySettings,
    mut trace: Option<&mut Trace>,
) -> Result<RunOutcome, super::ReplayError> {
    let dt = settings.dt();
    let n = n_steps(scene, dt).min(grid.x_target.len().saturating_sub(1));
    let t0 = scene.t0();
    let mut x_h = 0.0_f64;
    let mut v_h = scene.v_host.first().copied().unwrap_or(0.0);
    let mut a_prev = scene.a_host.first().copied().filter(|a| a.is_finite()).unwrap_or(0.0);
    let jerk_lag = ((settings.jerk_window_s / dt).round() as usize).max(1);
    let mut a_hist: Vec<f64> = Vec::with_capacity(n + 1);
    let mut out = RunOutcome {
        sim_s: 0.0,
        collision: false,
        collision_t: None,
        impact_speed: None,
        min_gap: f64::INFINITY,
        min_ttc: f64::INFINITY,
        min_tm: f64::INFINITY,
        peak_decel: 0.0,
        peak_jerk: 0.0,
        max_rl: 0,
        time_at_rl: [0.0; 4],
        first_rl1_t: None,
        first_brake_t: None,
        rl1_rel_onset_s: None,
        brake_rel_onset_s: None,
        max_kappa2: 0.0,
        gap_err_max_m: 0.0,
        v_end: v_h,
    };
    for k in 0..=n {
        let t = t0 + k as f64 * dt;
        let (x_t, v_t) = (grid.x_target[k], grid.v_target[k]);
        let gap = x_t - x_h;
        out.min_gap = out.min_gap.min(gap);
        out.gap_err_max_m = out.gap_err_max_m.max((gap - grid.gap[k]).abs());
        out.v_end = v_h;
        out.sim_s = t - t0;
        if gap <= 0.0 {
            out.collision = true;
            out.collision_t = Some(t);
            out.impact_speed = Some(v_h - v_t);
            break;
        }
        out.min_ttc = out.min_ttc.min(takeover::risk::ttc(gap, v_h, v_t));
        out.min_tm = out.min_tm.min(takeover::risk::time_margin(gap, v_h, v_t, &assessor.kinematics));
        if k == n {
            break;
        }
        let obs = Observation {
            k,
            t,
            gap,
            v_host: v_h,
            v_target: v_t,
            a_prev,
            driver: profile,
            intent: profile.intent_at(t),
        };
        let cmd = ctl.step(&obs).map_err(|message| super::ReplayError::Controller {
            trip: scene.trip.clone(),
            event_id: scene.event_id,
            t,
            message,
        })?;
        let rl = cmd.rl.index();
        out.time_at_rl[rl] += dt;
        out.max_rl = out.max_rl.max(rl as u8);
        if rl >= 1 && out.first_rl1_t.is_none() {
            out.first_rl1_t = Some(t);
        }
        if cmd.kappa2 > 0.0 && cmd.u_a <= -settings.intervention_accel_mps2 && out.first_brake_t.is_none() {
            out.first_brake_t = Some(t);
        }
        out.max_kappa2 = out.max_kappa2.max(cmd.kappa2);
        // Plant: saturate, no reversing, exact ZOH.
        let u = cmd.u;
        let mut a = if u.is_finite() { u.clamp(-settings.max_decel(), settings.max_accel()) } else { 0.0 };
        if v_h + dt * a < 0.0 {
            // Stops inside the step: covers v²/(2|a|) and ends at rest; the mean acceleration is −v/T.
            x_h += if a < 0.0 { v_h * v_h / (-2.0 * a) } else { 0.0 };
            a = -v_h / dt;
            v_h = 0.0;
        } else {
            x_h += dt * v_h + 0.5 * dt * dt * a;
            v_h += dt * a;
        }
        out.peak_decel = out.peak_decel.max(-a);
        a_hist.push(a);
        if a_hist.len() > jerk_lag {
            let j = (a - a_hist[a_hist.len() - 1 - jerk_lag]).abs() / (jerk_lag as f64 * dt);
            out.peak_jerk = out.peak_jerk.max(j);
        }
        a_prev = a;
        if let Some(tr) = trace.as_deref_mut() {
            tr.push(TraceSample {
                t,
                gap,
                gap_rec: grid.gap[k],
                v_host: obs.v_host,
                v_rec: grid.v_host[k],
                v_target: v_t,
                accel: a,
                u_d: cmd.u_d,
                u_a: cmd.u_a,
                kappa1: cmd.kappa1,
                kappa2: cmd.kappa2,
                rl: rl as u8,
            });
        }
    }
    if let Some(on) = scene.onset_t {
        out.rl1_rel_onset_s = out.first_rl1_t.map(|t| t - on);
        out.brake_rel_onset_s = out.first_brake_t.map(|t| t - on);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::model::Label;
    use crate::replay::driver::{Variant, profile};
    use crate::replay::scene::{build_scene, tests::braking_lead};
    use takeover::Calibration;

    /// A trivial "system": full braking from the first RL ≥ 2 on, on top of the driver.
    struct BrakeAtRl2 {
        inner: DriverAlone,
        assessor: RiskAssessor,
        latched: bool,
    }
    impl Controller for BrakeAtRl2 {
        fn step(&mut self, obs: &Observation<'_>) -> Result<Command, String> {
            let mut c = self.inner.step(obs)?;
            let rl = self.assessor.assess(Lead::from_gap(obs.gap), obs.v_host, obs.v_target).rl;
            self.latched |= rl >= Level::L2;
            if self.latched {
                c.u_a = -8.0 - c.u_d.max(0.0);
                c.u = c.u_d + c.u_a;
                c.kappa2 = 0.1;
            }
            Ok(c)
        }
        fn reset(&mut self) {
            self.latched = false;
        }
    }

    fn setup() -> (RiskAssessor, ReplaySettings) {
        (RiskAssessor::new(&Calibration::paper()), ReplaySettings::default())
    }

    #[test]
    fn as_recorded_driver_alone_reproduces_the_recorded_gap() {
        let (ra, set) = setup();
        let (ev, s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 2.0, 3.0, 10.0);
        let sc = build_scene(&ev, &s, &set).unwrap();
        let p = profile(&sc, Variant::AsRecorded, &set);
        let mut ctl = DriverAlone::new(ra, &set, 0.1);
        let o = run(&sc, &p, &mut ctl, &ra, &set, None).unwrap();
        // Host at constant 15 m/s: exact tracking; gap differs from the log only by the lead's
        // linear-in-time position interpolation between 10 Hz samples (≤ ¼·|a|·(0.1 s)²/2 = 2.5 mm).
        assert!(o.gap_err_max_m < 0.005, "{}", o.gap_err_max_m);
        // Lead stops from 15 m/s at 2 m/s² after 3 s: 30 + 45 + 56.25 = 131.25 m vs 150 m of host travel → hit.
        assert!(o.collision);
        let tc = o.collision_t.unwrap();
        // Analytic: lead at 30 + 15t − (t−3)²; host 15t ⇒ (t−3)² = 30 ⇒ t = 3 + √30 = 8.477 s (lead still moving).
        assert!((tc - 100.0 - (3.0 + 30f64.sqrt())).abs() < 0.011, "{tc}");
        // Closing speed there = 2·(t − 3) = 2√30.
        assert!((o.impact_speed.unwrap() - 2.0 * 30f64.sqrt()).abs() < 0.05);
    }

    #[test]
    fn a_braking_system_avoids_the_collision_and_reports_its_timing() {
        let (ra, set) = setup();
        let (mut ev, s) = braking_lead("a", 1, Label::Dangerous, 15.0, 30.0, 2.0, 3.0, 10.0);
        ev.onset_t = Some(104.0);
        let sc = build_scene(&ev, &s, &set).unwrap();
        let p = profile(&sc, Variant::Distracted, &set);
        let mut sys = BrakeAtRl2 { inner: DriverAlone::new(ra, &set, 0.1), assessor: ra, latched: false };
        let mut tr = Trace::new();
        let o = run(&sc, &p, &mut sys, &ra, &set, Some(&mut tr)).unwrap();
        assert!(!o.collision, "{o:?}");
        assert!(o.min_gap > 0.0 && o.max_rl >= 2);
        assert!(o.peak_decel > 7.9 && o.peak_decel <= set.max_decel() + 1e-9);
        let tb = o.first_brake_t.unwrap();
        assert!((o.brake_rel_onset_s.unwrap() - (tb - 104.0)).abs() < 1e-12);
        let total: f64 = o.time_at_rl.iter().sum();
        assert!((total - o.sim_s).abs() < 1e-6, "{total} vs {}", o.sim_s);
        assert_eq!(tr.len(), n_steps(&sc, set.dt()));
        // No reversing after stopping.
        assert!(tr.iter().all(|s| s.v_host >= 0.0));
    }
}
