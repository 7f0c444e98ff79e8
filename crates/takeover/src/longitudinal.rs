//! Longitudinal gradual-takeover controller: online risk → κ → Nash MPC on eq. 14 → u_D + u_A → limits.
//!
//! This is the API a replay drives step by step with a recorded lead vehicle:
//! [`LongitudinalController::new`] (online κ from RL and the DMS intent) or
//! [`LongitudinalController::with_schedule`] (scripted κ), then [`LongitudinalController::step`] every T.
//!
//! Target trajectories (T_i of eq. 17, rows z = [gap, v] for k+1…k+N_p; docs/controller.md):
//! - driver intent model t_D: speed v_D + a_D·jT (the driver's target speed and acceleration intent), and the gap
//!   that speed implies, d + (v_t − v_D)jT − a_D(jT)²/2 — a driver who has not noticed the lead has no gap goal
//!   of his own;
//! - system plan t_A: the lead's speed v_t, lowered by (d − d_min)/τ_gap when the gap is below `min_gap_m`, and
//!   the gap that speed implies (never below `min_gap_m`);
//! - T₁ = t_D, T₂ = [`ReferenceMode::blend`] of both with σ = κ₂/Λ passed through [`ShareFilter`].
//!
//! Overlap ([`Lead::Overlap`], a gap closed to ≤ 0 with the lead still in the lane) is confirmed before it acts:
//! it must be read on consecutive steps spanning `overlap_confirm_s`. Until then the last gap reading is held
//! (no lead if there was none), so one glitch at standstill neither brakes nor takes privilege. A confirmed overlap
//! is assessed RL3 with gap 0 in the MPC state, so the privilege escalates at the RL3 rate and never returns
//! while the overlap lasts (the return needs RL0).

use crate::calibration::{Calibration, read_small_file};
use crate::controller::{
    ActuatorLimits, ControllerError, MpcSettings, NashMpc, PrivilegeSource, ReferenceMode, SettingsError, ShareFilter,
    StepOutput, finite,
};
use crate::model::{discretise, longitudinal_continuous};
use crate::privilege::{PrivilegeMachine, Schedule};
use crate::risk::{Lead, RiskAssessor};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Gap used internally when there is no lead (non-finite gap): large enough never to matter.
pub const NO_LEAD_GAP_M: f64 = 1000.0;

/// Settings of the longitudinal controller (defaults: the paper's cut-in section 5.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct LongitudinalSettings {
    /// Horizons, sample time, input weights.
    pub mpc: MpcSettings,
    /// λ₁, λ₂ on the speed row (section 5.3: 100, 100).
    pub lambda: [f64; 2],
    /// Actuator limits on u_D + u_A.
    pub limits: ActuatorLimits,
    /// How T₂ is formed.
    pub reference: ReferenceMode,
    /// Smallest gap the system plan accepts, m.
    pub min_gap_m: f64,
    /// Time constant with which the plan reopens a gap below `min_gap_m`, s.
    pub gap_time_constant_s: f64,
    /// RL must stay 0 this long before the privilege returns, s.
    pub return_hold_s: f64,
    /// Time constant of each of the two smoothing stages of σ in the reference blend, s (0: off).
    pub share_smoothing_s: f64,
    /// An overlap reading must last this long (consecutive steps) before it is acted on, s (0: at once).
    pub overlap_confirm_s: f64,
}

/// Default of `overlap_confirm_s`, s: 0.2 s is 20 steps at T = 0.01 s and two samples of a 10 Hz sensor, far
/// shorter than the 0.5 s RL3 ramp of eq. 9.
pub const DEFAULT_OVERLAP_CONFIRM_S: f64 = 0.2;

impl Default for LongitudinalSettings {
    fn default() -> Self {
        Self {
            mpc: MpcSettings::default(),
            lambda: [100.0, 100.0],
            limits: ActuatorLimits::default(),
            reference: ReferenceMode::default(),
            min_gap_m: 3.0,
            gap_time_constant_s: 2.0,
            return_hold_s: 0.0,
            share_smoothing_s: 0.15,
            overlap_confirm_s: DEFAULT_OVERLAP_CONFIRM_S,
        }
    }
}

/// Largest settings file read, bytes (the settings are about 20 numbers).
pub const MAX_SETTINGS_FILE_BYTES: u64 = 1 << 20;

impl LongitudinalSettings {
    /// Parses settings from TOML text: this struct's keys at the top level, `[mpc]` and `[limits]` as tables
    /// (the layout of `[replay.controller]` in ndrisk's config). A missing key takes its default, an unknown key
    /// is an error; `origin` names the source in messages. Ranges are checked when a controller is built.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, SettingsError> {
        toml::from_str(text).map_err(|e| SettingsError::Parse { path: origin.into(), message: e.to_string() })
    }

    /// Reads a settings file ([`Self::from_toml_str`]): a regular file of at most [`MAX_SETTINGS_FILE_BYTES`].
    pub fn load(path: &Path) -> Result<Self, SettingsError> {
        let text = read_small_file(path, MAX_SETTINGS_FILE_BYTES, "a settings file")
            .map_err(|source| SettingsError::Io { path: path.display().to_string(), source })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Serialises to TOML, every key written ([`Self::from_toml_str`] reads it back equal).
    pub fn to_toml_string(&self) -> Result<String, SettingsError> {
        toml::to_string(self).map_err(|e| SettingsError::Parse { path: "<serialise>".into(), message: e.to_string() })
    }
}

/// One sample of measurements and driver intent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
pub struct LongitudinalInput {
    /// The lead: none, a bumper gap (m), or an overlap ([`Lead::from_gap`] maps a measured gap).
    pub lead: Lead,
    /// Host speed, m/s.
    pub v_host: f64,
    /// Lead speed, m/s (ignored without a lead; a non-finite speed during an overlap is taken as 0).
    pub v_target: f64,
    /// The driver's target speed, m/s (driver intent model).
    pub driver_speed: f64,
    /// The driver's acceleration intent over the horizon, m/s².
    pub driver_accel: f64,
    /// DMS: the driver intends to take over (return Mode 1 vs Mode 2, eq. 10).
    pub driver_intent: bool,
}

/// The longitudinal controller.
#[derive(Debug, Clone)]
pub struct LongitudinalController {
    settings: LongitudinalSettings,
    mpc: NashMpc,
    assessor: RiskAssessor,
    privilege: PrivilegeSource,
    share: ShareFilter,
    t: f64,
    /// Time of the first of the consecutive overlap readings now running (None: the last reading was none).
    overlap_since: Option<f64>,
    /// The last gap reading (gap, lead speed), held while an overlap reading is not yet confirmed.
    last_gap: Option<(f64, f64)>,
}

impl LongitudinalController {
    /// Online privilege (eqs. 8–10) from the calibration's risk thresholds and handover table.
    pub fn new(cal: &Calibration, settings: LongitudinalSettings) -> Result<Self, ControllerError> {
        let m = PrivilegeMachine::new(cal, settings.return_hold_s);
        Self::build(cal, settings, PrivilegeSource::Online(m))
    }

    /// Scripted κ (eq. 8 ramp); the risk is still assessed online and reported.
    pub fn with_schedule(
        cal: &Calibration,
        settings: LongitudinalSettings,
        schedule: Schedule,
    ) -> Result<Self, ControllerError> {
        Self::build(cal, settings, PrivilegeSource::Scripted(schedule))
    }

    fn build(cal: &Calibration, s: LongitudinalSettings, privilege: PrivilegeSource) -> Result<Self, ControllerError> {
        for (name, v) in [("lambda[0]", s.lambda[0]), ("lambda[1]", s.lambda[1]), ("min_gap_m", s.min_gap_m)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ControllerError::Setting { name, value: v, why: "must be finite and >= 0" });
            }
        }
        if !(s.overlap_confirm_s.is_finite() && s.overlap_confirm_s >= 0.0) {
            return Err(ControllerError::Setting {
                name: "overlap_confirm_s",
                value: s.overlap_confirm_s,
                why: "must be finite and >= 0",
            });
        }
        if !(s.gap_time_constant_s.is_finite() && s.gap_time_constant_s > 0.0) {
            return Err(ControllerError::Setting {
                name: "gap_time_constant_s",
                value: s.gap_time_constant_s,
                why: "must be > 0",
            });
        }
        let model = discretise(&longitudinal_continuous(), s.mpc.dt)?;
        Ok(Self {
            settings: s,
            mpc: NashMpc::new(model, s.mpc)?,
            assessor: RiskAssessor::new(cal),
            privilege,
            share: ShareFilter::new(s.share_smoothing_s, s.mpc.dt),
            t: 0.0,
            overlap_since: None,
            last_gap: None,
        })
    }

    /// Time of the next step, s (0 after construction or reset).
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Settings.
    pub fn settings(&self) -> &LongitudinalSettings {
        &self.settings
    }
    /// The underlying MPC (prediction matrices, gains).
    pub fn mpc(&self) -> &NashMpc {
        &self.mpc
    }
    /// [`NashMpc::prefill_lattice`] for this controller's privilege machine and λ: after it no step solves.
    pub fn prefill_gain_table(&mut self) -> Result<usize, ControllerError> {
        self.mpc.prefill_lattice(&self.privilege, (self.settings.lambda[0], self.settings.lambda[1]))
    }
    /// Assess risk with the thresholds of `cal` from now on — e.g. one driver's,
    /// [`Calibration::for_driver`] — keeping the handover, kinematics-free state and Nash-gain table this
    /// controller was built with (the privilege machine's durations are the population's in every driver's
    /// calibration). Call it between runs, before [`Self::reset`].
    pub fn set_thresholds(&mut self, cal: &Calibration) {
        self.assessor = RiskAssessor::new(cal);
    }

    /// Back to t = 0, κ₁ = Λ and σ = 0, ready for a new run with the same settings. The model has not changed,
    /// so the Nash-gain table is kept: gains are a function of the weights' bits alone, and a replay that reuses
    /// one controller per worker finds the κ values of earlier ramps there. The output of a run after `reset()`
    /// is bit-identical to that of a freshly built controller.
    pub fn reset(&mut self) {
        self.t = 0.0;
        self.privilege.reset();
        self.share.reset();
        self.overlap_since = None;
        self.last_gap = None;
    }

    /// Whether an overlap is confirmed now (read on consecutive steps over at least `overlap_confirm_s`).
    pub fn overlap_confirmed(&self) -> bool {
        self.overlap_since.is_some_and(|t0| self.overlap_span(t0) >= self.settings.overlap_confirm_s)
    }

    /// Time spanned by the overlap readings since `t0` up to the current step, s (rounded to 1e-9 so that
    /// n steps of T = 0.01 s span exactly (n − 1)·T).
    fn overlap_span(&self, t0: f64) -> f64 {
        ((self.t - t0) * 1e9).round() / 1e9
    }

    /// The lead state acted on this step, with the lead speed: confirms overlaps and holds the last gap
    /// reading while one is pending.
    fn effective_lead(&mut self, lead: Lead, v_target: f64, v_host: f64) -> Result<(Lead, f64), ControllerError> {
        match lead.normalised() {
            Lead::None => {
                self.overlap_since = None;
                Ok((Lead::None, v_host))
            }
            Lead::Gap(d) => {
                self.overlap_since = None;
                let v_t = finite("v_target", v_target)?;
                self.last_gap = Some((d, v_t));
                Ok((Lead::Gap(d), v_t))
            }
            Lead::Overlap => {
                let t0 = *self.overlap_since.get_or_insert(self.t);
                if self.overlap_span(t0) >= self.settings.overlap_confirm_s {
                    Ok((Lead::Overlap, if v_target.is_finite() { v_target } else { 0.0 }))
                } else {
                    Ok(self.last_gap.map_or((Lead::None, v_host), |(d, v_t)| (Lead::Gap(d), v_t)))
                }
            }
        }
    }

    /// One step at the current time; advances time by T. Allocation-free.
    pub fn step(&mut self, input: &LongitudinalInput) -> Result<StepOutput, ControllerError> {
        let v_host = finite("v_host", input.v_host)?;
        let v_d = finite("driver_speed", input.driver_speed)?;
        let a_d = finite("driver_accel", input.driver_accel)?;
        let (lead, v_t) = self.effective_lead(input.lead, input.v_target, v_host)?;
        let gap = match lead {
            Lead::Gap(d) => d,
            Lead::Overlap => 0.0,
            Lead::None => NO_LEAD_GAP_M,
        };
        let assessment = self.assessor.assess(lead, v_host, v_t);
        let dt = self.settings.mpc.dt;
        let (k1, k2) = self.privilege.step(self.t, assessment.rl, input.driver_intent, dt);
        let total = self.privilege.total();
        let sigma = self.share.step(if total > 0.0 { (k2 / total).clamp(0.0, 1.0) } else { 0.0 });
        let lambda = (self.settings.lambda[0], self.settings.lambda[1]);
        let s = &self.settings;
        let v_a = v_t + (gap - s.min_gap_m).min(0.0) / s.gap_time_constant_s;
        let blend = s.reference.blender(sigma, lambda);
        let min_gap = s.min_gap_m;
        {
            let (t1, t2) = self.mpc.targets_mut();
            for (j, (r1, r2)) in (1u32..).zip(t1.chunks_exact_mut(2).zip(t2.chunks_exact_mut(2))) {
                let tau = f64::from(j) * dt;
                let v_dj = v_d + a_d * tau;
                let gap_d = gap + (v_t - v_d) * tau - 0.5 * a_d * tau * tau;
                let gap_a = (gap + (v_t - v_a) * tau).max(min_gap);
                r1[0] = gap_d;
                r1[1] = v_dj;
                r2[0] = blend.position.apply(gap_d, gap_a);
                r2[1] = blend.velocity.apply(v_dj, v_a);
            }
        }
        let out = self.mpc.step(&[gap, v_host], &[v_t], (k1, k2), lambda)?;
        self.t += dt;
        let lim = &self.settings.limits;
        Ok(StepOutput {
            u_d: out.u_d,
            u_a: out.u_a,
            u: (out.u_d + out.u_a).clamp(lim.min_accel, lim.max_accel),
            kappa1: k1,
            kappa2: k2,
            rl: assessment.rl,
            assessment,
            condition: out.condition,
            recomputed: out.recomputed,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::controller::MpcSettings;
    use crate::risk::Level;

    fn input(gap: f64, v: f64, vt: f64) -> LongitudinalInput {
        LongitudinalInput {
            lead: Lead::from_gap(gap),
            v_host: v,
            v_target: vt,
            driver_speed: v,
            driver_accel: 0.0,
            driver_intent: false,
        }
    }

    #[test]
    fn no_risk_no_conflict() {
        // Far lead at equal speed: RL0, κ₂ = 0, the system agrees with a speed-keeping driver.
        let mut c = LongitudinalController::new(&Calibration::paper(), LongitudinalSettings::default()).unwrap();
        let o = c.step(&input(80.0, 20.0, 20.0)).unwrap();
        assert_eq!(o.rl, Level::L0);
        assert_eq!(o.kappa2, 0.0);
        assert!(o.u.abs() < 1e-9, "{o:?}");
        assert!((c.time() - 0.01).abs() < 1e-15);
    }

    #[test]
    fn risk_brakes_and_reports() {
        let mut c = LongitudinalController::new(&Calibration::paper(), LongitudinalSettings::default()).unwrap();
        let mut last = None;
        for _ in 0..50 {
            last = Some(c.step(&input(8.0, 12.0, 10.0)).unwrap());
        }
        let o = last.unwrap();
        assert!(o.rl >= Level::L2, "{o:?}");
        assert!(o.kappa2 > 0.0 && o.u < 0.0 && o.u_a < 0.0, "{o:?}");
        assert!(!o.recomputed || o.kappa1 > 0.0);
    }

    /// Closed loop on a point-mass plant: a lead 12 m ahead at 10 m/s brakes at 3 m/s² for 1.5 s and then holds
    /// its speed (escalation, then the return once RL is 0 again). Two runs through one controller with
    /// `reset()` between them; every output's bits, and whether the step solved.
    fn two_runs(entries: usize) -> (Vec<[u64; 6]>, Vec<bool>, LongitudinalController) {
        let mut s = LongitudinalSettings::default();
        s.mpc.gain_cache_entries = entries;
        let mut c = LongitudinalController::new(&Calibration::paper(), s).unwrap();
        let (mut bits, mut solved) = (Vec::new(), Vec::new());
        for _ in 0..2 {
            c.reset();
            let (mut gap, mut v, mut vt) = (12.0, 12.0, 10.0);
            for k in 0..1000 {
                let o = c.step(&input(gap, v, vt)).unwrap();
                bits.push([o.u_d, o.u_a, o.u, o.kappa1, o.kappa2, o.condition].map(f64::to_bits));
                solved.push(o.recomputed);
                let a_t = if k < 150 { -3.0 } else { 0.0 };
                vt = (vt + a_t * 0.01).max(0.0);
                v = (v + o.u * 0.01).max(0.0);
                gap += (vt - v) * 0.01;
            }
        }
        (bits, solved, c)
    }

    #[test]
    fn reset_keeps_gain_table_and_outputs_do_not_depend_on_it() {
        let (plain, plain_solved, _) = two_runs(0);
        let (cached, cached_solved, c) = two_runs(MpcSettings::default().gain_cache_entries);
        assert_eq!(plain, cached, "outputs differ with the gain table");
        // The run after reset() equals the first one (the controller is as new) …
        assert_eq!(plain[..1000], plain[1000..]);
        // … and with the table it solves nothing: every κ of the ramps is found.
        let n = |v: &[bool]| v.iter().filter(|x| **x).count();
        assert!(n(&cached_solved[..1000]) > 100, "κ ramps expected: {}", n(&cached_solved[..1000]));
        assert_eq!(n(&cached_solved[1000..]), 0);
        // Without the table the second run solves as often as the first (less one: its first κ = Λ equals the
        // last κ of the first run, so those gains are still in use).
        assert_eq!(n(&plain_solved[1000..]) + 1, n(&plain_solved[..1000]));
        let st = c.mpc().gain_cache_stats();
        assert_eq!(st.misses as usize, n(&cached_solved));
        assert!(st.hits as usize >= n(&cached_solved[..1000]), "{st:?}");
    }

    #[test]
    fn prefilled_table_solves_nothing_and_changes_nothing() {
        let (plain, _, _) = two_runs(0);
        let mut c = LongitudinalController::new(&Calibration::paper(), LongitudinalSettings::default()).unwrap();
        assert_eq!(c.prefill_gain_table().unwrap(), 601);
        assert_eq!(c.prefill_gain_table().unwrap(), 0, "already there");
        assert_eq!(c.mpc().gain_cache_stats().entries, 601);
        // A clone of the prefilled controller runs the braking event without a single solve, bit for bit.
        let mut run = c.clone();
        let (mut gap, mut v, mut vt) = (12.0, 12.0, 10.0);
        for (k, want) in plain[..1000].iter().enumerate() {
            let o = run.step(&input(gap, v, vt)).unwrap();
            assert!(!o.recomputed, "step {k} solved");
            assert_eq!(&[o.u_d, o.u_a, o.u, o.kappa1, o.kappa2, o.condition].map(f64::to_bits), want, "step {k}");
            let a_t = if k < 150 { -3.0 } else { 0.0 };
            vt = (vt + a_t * 0.01).max(0.0);
            v = (v + o.u * 0.01).max(0.0);
            gap += (vt - v) * 0.01;
        }
        assert_eq!(run.mpc().gain_cache_stats().misses, 0);
    }

    /// Closed loop: a lead 6 m ahead at 10 m/s brakes hard to a stop, the ego (12 m/s, a driver who keeps
    /// the speed and wants to take over) is slowed by the system; from t = 3 s the sensor reports the lead as
    /// overlapped (e.g. a cut-in so close that its rear is beside the ego's bumper) until the end at 8 s. The
    /// system must end holding the full privilege, with RL3 on every step after the confirmation.
    #[test]
    fn overlapped_lead_ends_with_the_system_holding_privilege() {
        let cal = Calibration::paper();
        let mut c = LongitudinalController::new(&cal, LongitudinalSettings::default()).unwrap();
        let (mut gap, mut v, mut vt) = (6.0, 12.0, 10.0);
        let mut last = None;
        for k in 0..800 {
            let lead = if k >= 300 { Lead::Overlap } else { Lead::Gap(gap) };
            let o = c
                .step(&LongitudinalInput { lead, driver_intent: true, driver_speed: 12.0, ..input(gap, v, vt) })
                .unwrap();
            if k >= 320 {
                assert!(c.overlap_confirmed(), "step {k}");
                assert_eq!(o.rl, Level::L3, "step {k}");
                assert_eq!(o.assessment.tm, f64::NEG_INFINITY);
            }
            vt = (vt - 6.0 * 0.01).max(0.0);
            v = (v + o.u * 0.01).max(0.0);
            gap = (gap + (vt - v) * 0.01).max(0.1);
            last = Some(o);
        }
        let o = last.unwrap();
        assert_eq!((o.kappa1, o.kappa2), (0.0, cal.handover.total_privilege), "{o:?}");
    }

    /// At standstill behind a stopped lead 2 m ahead, one overlap glitch (a single step) is not confirmed:
    /// RL stays 0, κ₂ stays 0, no braking beyond what the driver asks for, and the controller is as if the glitch
    /// had not happened.
    #[test]
    fn one_overlap_glitch_at_standstill_does_not_brake() {
        let cal = Calibration::paper();
        let mut c = LongitudinalController::new(&cal, LongitudinalSettings::default()).unwrap();
        let mut clean = c.clone();
        for k in 0..300 {
            let lead = if k == 100 { Lead::Overlap } else { Lead::Gap(2.0) };
            let o = c.step(&LongitudinalInput { lead, ..input(2.0, 0.0, 0.0) }).unwrap();
            let want = clean.step(&input(2.0, 0.0, 0.0)).unwrap();
            assert_eq!(o.rl, Level::L0, "step {k}");
            assert_eq!(o.kappa2, 0.0, "step {k}");
            assert!(!c.overlap_confirmed());
            assert_eq!(o, want, "step {k}: the glitch changed the output");
        }
        // A glitch right after start (no gap reading yet to hold) is no lead, not a brake either.
        let mut fresh = LongitudinalController::new(&cal, LongitudinalSettings::default()).unwrap();
        let o = fresh.step(&LongitudinalInput { lead: Lead::Overlap, ..input(2.0, 0.0, 0.0) }).unwrap();
        assert_eq!((o.rl, o.kappa2), (Level::L0, 0.0));
        // With confirmation off (0 s) the same single reading is acted on at once.
        let s = LongitudinalSettings { overlap_confirm_s: 0.0, ..LongitudinalSettings::default() };
        let mut eager = LongitudinalController::new(&cal, s).unwrap();
        let o = eager.step(&LongitudinalInput { lead: Lead::Overlap, ..input(2.0, 0.0, 0.0) }).unwrap();
        assert_eq!(o.rl, Level::L3);
        assert!(o.kappa2 > 0.0);
    }

    #[test]
    fn overlap_confirm_setting_is_checked() {
        let s = LongitudinalSettings { overlap_confirm_s: -1.0, ..LongitudinalSettings::default() };
        let e = LongitudinalController::new(&Calibration::paper(), s).unwrap_err();
        assert!(e.to_string().contains("overlap_confirm_s"), "{e}");
    }

    #[test]
    fn settings_round_trip_through_toml_and_a_file() {
        let s = LongitudinalSettings {
            limits: ActuatorLimits { min_accel: -9.0, max_accel: 4.0, ..ActuatorLimits::default() },
            reference: ReferenceMode::Gated,
            ..LongitudinalSettings::default()
        };
        let text = s.to_toml_string().unwrap();
        assert!(text.contains("[limits]") && text.contains("min_accel = -9.0"), "{text}");
        assert_eq!(LongitudinalSettings::from_toml_str(&text, "<test>").unwrap(), s);
        let dir = std::env::temp_dir().join(format!("takeover-settings-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("controller.toml");
        std::fs::write(&path, &text).unwrap();
        assert_eq!(LongitudinalSettings::load(&path).unwrap(), s);
        // Missing keys take their defaults.
        let partial =
            LongitudinalSettings::from_toml_str("[limits]\nmin_accel = -9.0\nmax_accel = 4.0\n", "p").unwrap();
        assert_eq!(partial.limits, s.limits);
        assert_eq!(partial.mpc, MpcSettings::default());
        // A typo is an error naming the origin and the key; a directory and a missing file name the path.
        let e = LongitudinalSettings::from_toml_str("[limits]\nmin_acel = -9.0\n", "team.toml").unwrap_err();
        assert!(e.to_string().contains("team.toml") && e.to_string().contains("min_acel"), "{e}");
        let e = LongitudinalSettings::load(&dir).unwrap_err().to_string();
        assert!(e.contains(&dir.display().to_string()) && e.contains("not a regular file"), "{e}");
        let e = LongitudinalSettings::load(&dir.join("none.toml")).unwrap_err().to_string();
        assert!(e.starts_with("cannot read controller settings"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_lead_is_not_an_error() {
        let mut c = LongitudinalController::new(&Calibration::paper(), LongitudinalSettings::default()).unwrap();
        let o = c.step(&input(f64::NAN, 15.0, f64::NAN)).unwrap();
        assert_eq!(o.rl, Level::L0);
        assert!(c.step(&input(10.0, f64::NAN, 5.0)).is_err());
    }
}
