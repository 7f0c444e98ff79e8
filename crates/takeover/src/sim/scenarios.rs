//! The paper's section 5 scenarios with the parameters of issue 5.
//!
//! - Lane change (5.2): v = 20 m/s; from t = 2 s the driver wants the quintic
//!   d_y = 3.5·(10s³ − 15s⁴ + 6s⁵), s = (distance since the manoeuvre start)/80 m, yaw = atan(d d_y/dx); the
//!   system wants the initial lane; λ₁ = λ₂ = 2; κ₁ = Λ = 0.1 falls to 0 within 1 s from 3.2 s (case 1, rear car
//!   30 m behind at 23 m/s) or 4.9 s (case 2, 40 m behind). 12 s.
//! - Cut-in (5.3): a car cuts in 10 m ahead; case 1 ego 8 m/s, target 5 m/s, RL1 at 0.5 s, ramp 3 s; case 2
//!   ego 12 m/s, target 10 m/s, RL2 at 0.6 s, ramp 1 s; λ₁ = λ₂ = 100; the driver keeps his speed. 12 s.

use super::plant::{LateralPlant, LongitudinalPlant};
use super::{KappaMode, Sample, Trace};
use crate::calibration::Calibration;
use crate::controller::ControllerError;
use crate::lateral::{LateralController, LateralInput, LateralSettings};
use crate::longitudinal::{LongitudinalController, LongitudinalInput, LongitudinalSettings};
use crate::privilege::Schedule;
use crate::risk::Lead;
use serde::{Deserialize, Serialize};

/// Lane-change scenario parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
pub struct LaneChange {
    /// Scenario name.
    pub name: String,
    /// Ego speed, m/s.
    pub speed: f64,
    /// Start of the driver's manoeuvre, s.
    pub t_start: f64,
    /// Length of the lane change, m.
    pub length: f64,
    /// Lateral offset of the lane change, m.
    pub width: f64,
    /// Initial gap of the car approaching from behind in the target lane, m.
    pub rear_gap: f64,
    /// Its speed, m/s.
    pub v_rear: f64,
    /// Scripted start of the handover, s.
    pub takeover_t: f64,
    /// Scripted handover duration, s.
    pub ramp_s: f64,
    /// Simulated time, s.
    pub duration: f64,
}

impl LaneChange {
    /// The driver's desired (d_y, yaw) after travelling `x` metres since the start of the run.
    pub fn driver_path(&self, x: f64) -> (f64, f64) {
        let x0 = self.speed * self.t_start;
        let s = ((x - x0) / self.length).clamp(0.0, 1.0);
        let y = self.width * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
        let dyds = self.width * (30.0 * s * s - 60.0 * s.powi(3) + 30.0 * s.powi(4));
        (y, (dyds / self.length).atan())
    }
}

/// Cut-in scenario parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
pub struct CutIn {
    /// Scenario name.
    pub name: String,
    /// Initial ego speed (the driver keeps it), m/s.
    pub v0: f64,
    /// Speed of the car cutting in, m/s.
    pub v_target: f64,
    /// Gap at the cut-in, m.
    pub gap: f64,
    /// Scripted start of the handover, s.
    pub takeover_t: f64,
    /// Scripted handover duration, s.
    pub ramp_s: f64,
    /// Simulated time, s.
    pub duration: f64,
}

/// One of the section 5 scenarios.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
pub enum Scenario {
    /// Section 5.2.
    LaneChange(LaneChange),
    /// Section 5.3.
    CutIn(CutIn),
}

/// Names accepted by [`Scenario::paper`].
pub const SCENARIO_NAMES: [&str; 4] = ["lane-change-1", "lane-change-2", "cut-in-1", "cut-in-2"];

impl Scenario {
    /// The paper's scenario by name (`lane-change-1|lane-change-2|cut-in-1|cut-in-2`).
    pub fn paper(name: &str) -> Option<Self> {
        let lc = |rear_gap: f64, takeover_t: f64| LaneChange {
            name: name.into(),
            speed: 20.0,
            t_start: 2.0,
            length: 80.0,
            width: 3.5,
            rear_gap,
            v_rear: 23.0,
            takeover_t,
            ramp_s: 1.0,
            duration: 12.0,
        };
        let ci = |v0: f64, v_target: f64, takeover_t: f64, ramp_s: f64| CutIn {
            name: name.into(),
            v0,
            v_target,
            gap: 10.0,
            takeover_t,
            ramp_s,
            duration: 12.0,
        };
        match name {
            "lane-change-1" => Some(Self::LaneChange(lc(30.0, 3.2))),
            "lane-change-2" => Some(Self::LaneChange(lc(40.0, 4.9))),
            "cut-in-1" => Some(Self::CutIn(ci(8.0, 5.0, 0.5, 3.0))),
            "cut-in-2" => Some(Self::CutIn(ci(12.0, 10.0, 0.6, 1.0))),
            _ => None,
        }
    }

    /// All four, in the paper's order.
    pub fn all() -> Vec<Self> {
        SCENARIO_NAMES.iter().filter_map(|n| Self::paper(n)).collect()
    }

    /// Scenario name.
    pub fn name(&self) -> &str {
        match self {
            Self::LaneChange(s) => &s.name,
            Self::CutIn(s) => &s.name,
        }
    }
}

/// Controller settings for the simulations (defaults: the paper's values, see each settings type).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct SimSettings {
    /// Lane change.
    pub lateral: LateralSettings,
    /// Cut-in.
    pub longitudinal: LongitudinalSettings,
}

/// Runs a scenario in closed loop.
pub fn run(sc: &Scenario, mode: KappaMode, cal: &Calibration, s: &SimSettings) -> Result<Trace, ControllerError> {
    match sc {
        Scenario::LaneChange(lc) => run_lane_change(lc, mode, cal, &s.lateral),
        Scenario::CutIn(ci) => run_cut_in(ci, mode, cal, &s.longitudinal),
    }
}

fn steps(duration: f64, dt: f64) -> usize {
    (duration / dt).round() as usize
}

fn run_lane_change(
    lc: &LaneChange,
    mode: KappaMode,
    cal: &Calibration,
    s: &LateralSettings,
) -> Result<Trace, ControllerError> {
    let dt = s.mpc.dt;
    let np = s.mpc.np;
    let total = cal.handover.total_privilege;
    let mut ctl = match mode {
        KappaMode::Scripted => {
            LateralController::with_schedule(cal, *s, lc.speed, Schedule::takeover(total, lc.takeover_t, lc.ramp_s))?
        }
        KappaMode::Online => LateralController::new(cal, *s, lc.speed)?,
    };
    let mut plant = LateralPlant::new(&s.vehicle, lc.speed, dt)?;
    let mut path = vec![0.0; 2 * np];
    let n = steps(lc.duration, dt);
    let mut samples = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * dt;
        let x_now = lc.speed * t;
        for j in 1..=np {
            let (y, p) = lc.driver_path(x_now + lc.speed * j as f64 * dt);
            path[2 * (j - 1)] = y;
            path[2 * (j - 1) + 1] = p;
        }
        let rear_gap = lc.rear_gap - (lc.v_rear - lc.speed) * t;
        let out = ctl.step(&LateralInput {
            x: plant.x,
            speed: lc.speed,
            driver_path: &path,
            rear_gap,
            v_rear: lc.v_rear,
            driver_intent: false,
        })?;
        samples.push(Sample {
            t,
            dy: plant.x[0],
            psi: plant.x[2],
            delta_d: out.u_d,
            delta_a: out.u_a,
            delta: out.u,
            v: lc.speed,
            accel: 0.0,
            accel_d: 0.0,
            accel_a: 0.0,
            gap: rear_gap,
            v_other: lc.v_rear,
            kappa1: out.kappa1,
            kappa2: out.kappa2,
            rl: out.rl,
            ittc: out.assessment.ittc,
            tm: out.assessment.tm,
            driver_target: lc.driver_path(x_now).0,
            condition: out.condition,
        });
        plant.step(out.u);
    }
    Ok(Trace { scenario: lc.name.clone(), mode, samples })
}

fn run_cut_in(
    ci: &CutIn,
    mode: KappaMode,
    cal: &Calibration,
    s: &LongitudinalSettings,
) -> Result<Trace, ControllerError> {
    let dt = s.mpc.dt;
    let total = cal.handover.total_privilege;
    let mut ctl = match mode {
        KappaMode::Scripted => {
            LongitudinalController::with_schedule(cal, *s, Schedule::takeover(total, ci.takeover_t, ci.ramp_s))?
        }
        KappaMode::Online => LongitudinalController::new(cal, *s)?,
    };
    let mut plant = LongitudinalPlant::new(ci.gap, ci.v0, dt)?;
    let n = steps(ci.duration, dt);
    let mut samples = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * dt;
        let [gap, v] = plant.x;
        let out = ctl.step(&LongitudinalInput {
            lead: Lead::from_gap(gap),
            v_host: v,
            v_target: ci.v_target,
            driver_speed: ci.v0,
            driver_accel: 0.0,
            driver_intent: false,
        })?;
        samples.push(Sample {
            t,
            dy: 0.0,
            psi: 0.0,
            delta_d: 0.0,
            delta_a: 0.0,
            delta: 0.0,
            v,
            accel: out.u,
            accel_d: out.u_d,
            accel_a: out.u_a,
            gap,
            v_other: ci.v_target,
            kappa1: out.kappa1,
            kappa2: out.kappa2,
            rl: out.rl,
            ittc: out.assessment.ittc,
            tm: out.assessment.tm,
            driver_target: ci.v0,
            condition: out.condition,
        });
        plant.step(out.u, ci.v_target);
    }
    Ok(Trace { scenario: ci.name.clone(), mode, samples })
}
