//! Lateral gradual-takeover controller: risk of the car approaching in the target lane → κ → Nash MPC on eq. 12
//! → front-wheel angle u_D + u_A → limits.
//!
//! Target trajectories (rows z = [d_y, ψ] for k+1…k+N_p; docs/controller.md):
//! - driver intent t_D: supplied by the caller (`driver_path`, the driver's desired d_y and yaw over the horizon),
//!   e.g. the quintic lane change of section 5.2;
//! - system plan t_A: [`LateralPlanner::LaneKeeping`] is the paper's literal d_y = 0, ψ = 0;
//!   [`LateralPlanner::Pursuit`] (default) keeps d_y = 0 on the κ row and asks, on the λ row, for the heading
//!   that points at the lane centre L ahead, ψ_A = −atan(d_y/L) — lane keeping said where the weight is;
//!   [`LateralPlanner::Return`] plans once, when the system first gets privilege (κ₂ > 0), a quintic path in
//!   travelled distance from the current d_y and heading back to d_y = 0 (tried; see docs/controller.md);
//! - T₁ = t_D, T₂ = [`crate::controller::ReferenceMode::blend`] with σ = κ₂/Λ passed through
//!   [`ShareFilter`].
//!
//! Risk: the approaching car behind in the target lane is the "host" of the TTC/TM definitions
//! (it closes on the ego): `assess(Lead::Gap(rear_gap), v_rear, v_ego)`; a rear gap ≤ 0 (drawn level) is no lead.

use crate::calibration::Calibration;
use crate::controller::{
    ActuatorLimits, ControllerError, MpcSettings, NashMpc, PrivilegeSource, ReferenceMode, ShareFilter, StepOutput,
    finite,
};
use crate::model::{VehicleParams, discretise, lateral_continuous};
use crate::privilege::{PrivilegeMachine, Schedule};
use crate::risk::{Lead, RiskAssessor};
use serde::{Deserialize, Serialize};

/// The system's lateral plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum LateralPlanner {
    /// d_y = 0, ψ = 0 throughout (section 5.2 read literally).
    LaneKeeping,
    /// A quintic return path to d_y = 0 over `distance_m` of travel, planned once when κ₂ first becomes > 0.
    Return {
        /// Length of the return path, m.
        distance_m: f64,
    },
    /// Lane keeping expressed in the λ-weighted yaw row: the system wants the heading that points at the lane
    /// centre `lookahead_m` ahead of where it will be after `damping_s`,
    /// ψ_A = −atan((d_y + T_d·ḋ_y)/L) with ḋ_y = v_y + v·ψ, and d_y = 0 on the κ row.
    Pursuit {
        /// Look-ahead distance L, m.
        lookahead_m: f64,
        /// Lead time T_d of the lateral-velocity term (damping), s.
        damping_s: f64,
    },
}

impl Default for LateralPlanner {
    fn default() -> Self {
        Self::Pursuit { lookahead_m: 30.0, damping_s: 0.6 }
    }
}

/// Settings of the lateral controller (defaults: the paper's lane change, section 5.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct LateralSettings {
    /// Horizons, sample time, input weights.
    pub mpc: MpcSettings,
    /// λ₁, λ₂ on the yaw row (section 5.2: 2, 2).
    pub lambda: [f64; 2],
    /// Actuator limits on u_D + u_A.
    pub limits: ActuatorLimits,
    /// How T₂ is formed.
    pub reference: ReferenceMode,
    /// Vehicle parameters (Table 4).
    pub vehicle: VehicleParams,
    /// System plan.
    pub planner: LateralPlanner,
    /// RL must stay 0 this long before the privilege returns, s.
    pub return_hold_s: f64,
    /// Time constant of each of the two smoothing stages of σ in the reference blend, s (0: off).
    pub share_smoothing_s: f64,
}

impl Default for LateralSettings {
    fn default() -> Self {
        Self {
            mpc: MpcSettings::default(),
            lambda: [2.0, 2.0],
            limits: ActuatorLimits::default(),
            reference: ReferenceMode::default(),
            vehicle: VehicleParams::default(),
            planner: LateralPlanner::default(),
            return_hold_s: 0.0,
            share_smoothing_s: 0.3,
        }
    }
}

/// One sample for the lateral controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralInput<'a> {
    /// State [d_y, v_y, ψ, ω] of eq. 12.
    pub x: [f64; 4],
    /// Longitudinal speed, m/s (the model is rebuilt when it changes; that rebuild allocates).
    pub speed: f64,
    /// Driver's desired [d_y, ψ] at k+1…k+N_p, stacked (2·N_p values).
    pub driver_path: &'a [f64],
    /// Gap to the car approaching from behind in the target lane, m (non-finite: none).
    pub rear_gap: f64,
    /// Its speed, m/s.
    pub v_rear: f64,
    /// DMS takeover intent.
    pub driver_intent: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct ReturnPlan {
    x0: f64,
    y0: f64,
    slope0: f64,
    length: f64,
}

impl ReturnPlan {
    /// (d_y, slope) at travelled distance `x`: quintic Hermite y(ξ) = y₀(1 − 10ξ³ + 15ξ⁴ − 6ξ⁵)
    /// + s(ξ − 6ξ³ + 8ξ⁴ − 3ξ⁵) with s = slope₀·L, ξ = (x − x₀)/L.
    fn at(&self, x: f64) -> (f64, f64) {
        let xi = ((x - self.x0) / self.length).clamp(0.0, 1.0);
        if xi >= 1.0 {
            return (0.0, 0.0);
        }
        let s = self.slope0 * self.length;
        let (x2, x3, x4, x5) = (xi * xi, xi.powi(3), xi.powi(4), xi.powi(5));
        let y = self.y0 * (1.0 - 10.0 * x3 + 15.0 * x4 - 6.0 * x5) + s * (xi - 6.0 * x3 + 8.0 * x4 - 3.0 * x5);
        let dy = self.y0 * (-30.0 * x2 + 60.0 * x3 - 30.0 * x4) + s * (1.0 - 18.0 * x2 + 32.0 * x3 - 15.0 * x4);
        (y, dy / self.length)
    }
}

/// The lateral controller.
#[derive(Debug, Clone)]
pub struct LateralController {
    settings: LateralSettings,
    mpc: NashMpc,
    speed: f64,
    assessor: RiskAssessor,
    privilege: PrivilegeSource,
    share: ShareFilter,
    t: f64,
    distance: f64,
    plan: Option<ReturnPlan>,
}

impl LateralController {
    /// Online privilege from the calibration, model at `speed`.
    pub fn new(cal: &Calibration, settings: LateralSettings, speed: f64) -> Result<Self, ControllerError> {
        let m = PrivilegeMachine::new(cal, settings.return_hold_s);
        Self::build(cal, settings, speed, PrivilegeSource::Online(m))
    }

    /// Scripted κ (eq. 8 ramp).
    pub fn with_schedule(
        cal: &Calibration,
        settings: LateralSettings,
        speed: f64,
        schedule: Schedule,
    ) -> Result<Self, ControllerError> {
        Self::build(cal, settings, speed, PrivilegeSource::Scripted(schedule))
    }

    fn build(cal: &Calibration, s: LateralSettings, speed: f64, p: PrivilegeSource) -> Result<Self, ControllerError> {
        if let LateralPlanner::Return { distance_m: d } | LateralPlanner::Pursuit { lookahead_m: d, .. } = s.planner
            && !(d.is_finite() && d > 0.0)
        {
            return Err(ControllerError::Setting { name: "planner distance", value: d, why: "must be > 0" });
        }
        let model = discretise(&lateral_continuous(&s.vehicle, speed)?, s.mpc.dt)?;
        Ok(Self {
            settings: s,
            mpc: NashMpc::new(model, s.mpc)?,
            speed,
            assessor: RiskAssessor::new(cal),
            privilege: p,
            share: ShareFilter::new(s.share_smoothing_s, s.mpc.dt),
            t: 0.0,
            distance: 0.0,
            plan: None,
        })
    }

    /// Time of the next step, s.
    pub fn time(&self) -> f64 {
        self.t
    }
    /// The underlying MPC.
    pub fn mpc(&self) -> &NashMpc {
        &self.mpc
    }
    /// The system's planned [d_y, ψ] at travelled distance `x` (None before it has privilege).
    pub fn system_plan_at(&self, x: f64) -> Option<(f64, f64)> {
        self.plan.map(|p| {
            let (y, s) = p.at(x);
            (y, s.atan())
        })
    }
    /// Distance travelled since construction or the last [`LateralController::reset`], m.
    pub fn distance(&self) -> f64 {
        self.distance
    }
    /// [`NashMpc::prefill_lattice`] for this controller's privilege machine and λ: after it no step solves.
    pub fn prefill_gain_table(&mut self) -> Result<usize, ControllerError> {
        self.mpc.prefill_lattice(&self.privilege, (self.settings.lambda[0], self.settings.lambda[1]))
    }
    /// Back to t = 0, distance 0, κ₁ = Λ, σ = 0 and no return plan, ready for a new run. The model (at the last
    /// speed) and its Nash-gain table are kept — a new speed at the next step rebuilds the model and clears the
    /// table, as during a run.
    pub fn reset(&mut self) {
        self.t = 0.0;
        self.distance = 0.0;
        self.plan = None;
        self.privilege.reset();
        self.share.reset();
    }

    /// One step; advances time by T.
    pub fn step(&mut self, input: &LateralInput<'_>) -> Result<StepOutput, ControllerError> {
        let speed = finite("speed", input.speed)?;
        let np = self.settings.mpc.np;
        if input.driver_path.len() != 2 * np {
            return Err(ControllerError::Setting {
                name: "driver_path length",
                value: input.driver_path.len() as f64,
                why: "must be 2·Np",
            });
        }
        if speed != self.speed {
            let model = discretise(&lateral_continuous(&self.settings.vehicle, speed)?, self.settings.mpc.dt)?;
            self.mpc.set_model(model)?;
            self.speed = speed;
        }
        // The car behind in the target lane: once its gap is ≤ 0 it has drawn level and passes, which this
        // scenario model treats as no risk (docs/controller.md); overlap-as-danger is the longitudinal lead's.
        let assessment = if input.rear_gap.is_finite() && input.rear_gap > 0.0 {
            self.assessor.assess(Lead::Gap(input.rear_gap), finite("v_rear", input.v_rear)?, speed)
        } else {
            self.assessor.assess(Lead::None, 0.0, speed)
        };
        let dt = self.settings.mpc.dt;
        let (k1, k2) = self.privilege.step(self.t, assessment.rl, input.driver_intent, dt);
        let total = self.privilege.total();
        let sigma = self.share.step(if total > 0.0 { (k2 / total).clamp(0.0, 1.0) } else { 0.0 });
        let [dy, vy, psi, _] = input.x;
        match self.settings.planner {
            LateralPlanner::Return { distance_m } if k2 > 0.0 && self.plan.is_none() => {
                let slope = psi.tan() + vy / speed;
                self.plan = Some(ReturnPlan { x0: self.distance, y0: dy, slope0: slope, length: distance_m });
            }
            _ if k2 <= 0.0 => self.plan = None,
            _ => {}
        }
        let lambda = (self.settings.lambda[0], self.settings.lambda[1]);
        let mode = self.settings.reference;
        let plan = self.plan;
        let pursuit = match self.settings.planner {
            LateralPlanner::Pursuit { lookahead_m, damping_s } => {
                Some((-(dy + damping_s * (vy + speed * psi)) / lookahead_m).atan())
            }
            _ => None,
        };
        let x_now = self.distance;
        let blend = mode.blender(sigma, lambda);
        {
            let (t1, t2) = self.mpc.targets_mut();
            for j in 1..=np {
                let r = 2 * (j - 1);
                let (yd, pd) = (input.driver_path[r], input.driver_path[r + 1]);
                let (ya, pa) = match (plan, pursuit) {
                    (_, Some(psi_a)) => (0.0, psi_a),
                    (Some(p), None) => {
                        let (y, s) = p.at(x_now + speed * j as f64 * dt);
                        (y, s.atan())
                    }
                    (None, None) => (0.0, 0.0),
                };
                t1[r] = yd;
                t1[r + 1] = pd;
                t2[r] = blend.position.apply(yd, ya);
                t2[r + 1] = blend.velocity.apply(pd, pa);
            }
        }
        let out = self.mpc.step(&input.x, &[], (k1, k2), lambda)?;
        self.t += dt;
        self.distance += speed * dt;
        let lim = self.settings.limits.max_front_wheel_angle;
        Ok(StepOutput {
            u_d: out.u_d,
            u_a: out.u_a,
            u: (out.u_d + out.u_a).clamp(-lim, lim),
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

    #[test]
    fn return_plan_boundary_conditions() {
        let p = ReturnPlan { x0: 10.0, y0: 3.0, slope0: 0.05, length: 80.0 };
        let (y, s) = p.at(10.0);
        assert!((y - 3.0).abs() < 1e-12 && (s - 0.05).abs() < 1e-12);
        let (y, s) = p.at(90.0);
        assert!(y.abs() < 1e-12 && s.abs() < 1e-12);
        // Slope is the derivative of y (central difference).
        let (a, _) = p.at(40.0 - 1e-4);
        let (b, _) = p.at(40.0 + 1e-4);
        let (_, s) = p.at(40.0);
        assert!(((b - a) / 2e-4 - s).abs() < 1e-7);
    }

    #[test]
    fn nan_driver_path_is_an_error_not_nan() {
        let mut c = LateralController::new(&Calibration::paper(), LateralSettings::default(), 20.0).unwrap();
        let mut path = vec![0.0; 20];
        path[3] = f64::NAN;
        let input = LateralInput {
            x: [0.0; 4],
            speed: 20.0,
            driver_path: &path,
            rear_gap: 30.0,
            v_rear: 23.0,
            driver_intent: false,
        };
        assert!(matches!(c.step(&input), Err(ControllerError::Input { .. })));
        assert!(c.step(&LateralInput { driver_path: &path[..10], ..input }).is_err());
    }

    /// 3 s of a car closing from 15 m behind at 3 m/s (RL2–3: online κ escalates), open loop on a fixed state.
    fn closing_run(c: &mut LateralController) -> Vec<[u64; 4]> {
        let path = vec![0.0; 20];
        (0..300)
            .map(|k| {
                let o = c
                    .step(&LateralInput {
                        x: [0.2, 0.0, 0.01, 0.0],
                        speed: 20.0,
                        driver_path: &path,
                        rear_gap: 15.0 - 0.02 * f64::from(k),
                        v_rear: 23.0,
                        driver_intent: false,
                    })
                    .unwrap();
                [o.u_d, o.u_a, o.kappa1, o.condition].map(f64::to_bits)
            })
            .collect()
    }

    #[test]
    fn reset_and_prefill_keep_outputs_bit_identical() {
        let cal = Calibration::paper();
        let mut fresh = LateralController::new(&cal, LateralSettings::default(), 20.0).unwrap();
        let want = closing_run(&mut fresh);
        assert!(want.iter().any(|o| o[2] != 0.1f64.to_bits()), "κ must move in this run");
        let mut c = LateralController::new(&cal, LateralSettings::default(), 20.0).unwrap();
        assert_eq!(c.prefill_gain_table().unwrap(), 601);
        for _ in 0..2 {
            assert_eq!(closing_run(&mut c), want);
            c.reset();
            assert_eq!((c.time(), c.distance()), (0.0, 0.0));
        }
        let st = c.mpc().gain_cache_stats();
        assert_eq!((st.misses, st.entries), (0, 601), "{st:?}");
    }

    #[test]
    fn straight_driving_needs_no_steering() {
        let mut c = LateralController::new(&Calibration::paper(), LateralSettings::default(), 20.0).unwrap();
        let path = vec![0.0; 20];
        let o = c
            .step(&LateralInput {
                x: [0.0; 4],
                speed: 20.0,
                driver_path: &path,
                rear_gap: f64::NAN,
                v_rear: f64::NAN,
                driver_intent: false,
            })
            .unwrap();
        assert!(o.u.abs() < 1e-12 && o.kappa2 == 0.0);
    }
}
