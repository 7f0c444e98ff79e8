//! System on: the takeover controller ([`takeover::LongitudinalController`]) as a [`Controller`] of the replay
//! loop — online risk assessment (eqs. 3, 5–7), privilege handover (eqs. 8–10) and the Nash MPC between the
//! driver player and the active safety system (eqs. 11–28). This is the one place the controller plugs in.
//!
//! The driver player's intent each step is the variant's desired speed v_D(t_k) and its acceleration
//! (v_D(t_{k+1}) − v_D(t_k))/T ([`super::driver`]); the DMS takeover intent is the variant's
//! "driver is responding" flag. The vehicle receives u_D + u_A clipped to the controller's actuator limits,
//! which are also the plant's limits.

use super::ReplaySettings;
use super::sim::{Command, Controller, Observation};
use takeover::{Calibration, ControllerError, LongitudinalController, LongitudinalInput};

/// The takeover controller in the replay loop.
#[derive(Debug, Clone)]
pub struct TakeoverSystem {
    ctl: LongitudinalController,
}

impl TakeoverSystem {
    /// Builds the controller from the calibration and `settings.controller`.
    pub fn new(cal: &Calibration, settings: &ReplaySettings) -> Result<Self, ControllerError> {
        Ok(Self { ctl: LongitudinalController::new(cal, settings.controller)? })
    }
}

impl Controller for TakeoverSystem {
    fn step(&mut self, obs: &Observation<'_>) -> Result<Command, String> {
        let input = LongitudinalInput {
            lead: takeover::Lead::from_gap(obs.gap),
            v_host: obs.v_host,
            v_target: obs.v_target,
            driver_speed: obs.driver.v_at(obs.k),
            driver_accel: obs.driver.a_ff(obs.k),
            driver_intent: obs.intent,
        };
        let o = self.ctl.step(&input).map_err(|e| e.to_string())?;
        Ok(Command { u_d: o.u_d, u_a: o.u_a, u: o.u, kappa1: o.kappa1, kappa2: o.kappa2, rl: o.rl })
    }
    fn reset(&mut self) {
        self.ctl.reset();
    }
    fn use_thresholds(&mut self, cal: &Calibration) {
        self.ctl.set_thresholds(cal);
    }
}

/// A factory of system-on controllers for [`super::replay_tables`]: checks the controller settings and fills its
/// Nash-gain table once, then hands out copies, one per worker job (reset between runs).
pub fn factory(
    cal: &Calibration,
    settings: &ReplaySettings,
) -> Result<impl Fn() -> Box<dyn Controller> + Sync, ControllerError> {
    let mut proto = TakeoverSystem::new(cal, settings)?;
    // Solve the Nash gains of every κ the privilege machine can reach once (601 values for the paper's ramps,
    // ≈ 15 ms), so that no run solves on its ramps; gains are a function of the weights alone, so results do not
    // change, only the time.
    proto.ctl.prefill_gain_table()?;
    Ok(move || Box::new(proto.clone()) as Box<dyn Controller>)
}
