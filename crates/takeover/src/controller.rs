//! One step of the non-cooperative MPC (section 4): costs of eq. 17 with q_i = diag(κ_i, λ_i) repeated over the
//! horizon, R_i = r_i·I, the Nash equilibrium of eq. 25 with F_i of eq. 28, and the first inputs of eq. 27.
//!
//! [`NashMpc`] is axis-agnostic (lateral or longitudinal model); its gains are cached and recomputed only when
//! (κ₁, κ₂, λ₁, λ₂) or the model change. Every buffer is allocated in [`NashMpc::new`]; [`NashMpc::step`]
//! allocates nothing, with or without a gain recomputation.
//!
//! The axis controllers a vehicle team calls — risk → κ → gains → (u_D, u_A) → actuator limits — are
//! [`crate::longitudinal::LongitudinalController`] and [`crate::lateral::LateralController`]. This module holds
//! what they share: settings, the privilege source, the reference blending of docs/controller.md, the output.

use crate::model::{BeyondHorizon, DiscreteModel, ModelError, Prediction, prediction};
use crate::nash::{NashError, NashSolver};
use crate::privilege::{PrivilegeMachine, Schedule};
use crate::risk::{Assessment, Level};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Errors of a controller step or construction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    /// Model or horizon problem.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// No unique Nash equilibrium (I − L singular) or bad weights.
    #[error(transparent)]
    Nash(#[from] NashError),
    /// A measured input is not finite.
    #[error("input {name} = {value} is not a finite number")]
    Input {
        /// Input name.
        name: &'static str,
        /// Value.
        value: f64,
    },
    /// A setting is out of range.
    #[error("setting {name} = {value} is invalid: {why}")]
    Setting {
        /// Setting name.
        name: &'static str,
        /// Value.
        value: f64,
        /// Expected.
        why: &'static str,
    },
}

/// MPC settings (section 5.1 defaults: N_p = N_u = 10, T = 0.01 s, r₁ = r₂ = 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcSettings {
    /// Preview horizon N_p.
    pub np: usize,
    /// Control horizon N_u.
    pub nu: usize,
    /// Sample time T, s.
    pub dt: f64,
    /// Driver input weight r₁.
    pub r1: f64,
    /// System input weight r₂.
    pub r2: f64,
    /// Inputs after N_u (eq. 11 reading, see [`crate::model`]).
    pub beyond_horizon: BeyondHorizon,
    /// I − L is reported singular above this 1-norm condition number.
    pub max_condition: f64,
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self { np: 10, nu: 10, dt: 0.01, r1: 1.0, r2: 1.0, beyond_horizon: BeyondHorizon::Zero, max_condition: 1e12 }
    }
}

/// Actuator limits applied to u_D + u_A before it reaches the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorLimits {
    /// |front-wheel angle| limit, rad.
    pub max_front_wheel_angle: f64,
    /// Lowest acceleration (strongest braking), m/s² (default −7, the a_h of eq. 3).
    pub min_accel: f64,
    /// Highest acceleration, m/s².
    pub max_accel: f64,
}

impl Default for ActuatorLimits {
    fn default() -> Self {
        Self { max_front_wheel_angle: 0.5, min_accel: -7.0, max_accel: 3.0 }
    }
}

/// How player 2's target T₂ is formed from the driver-intent trajectory t_D and the system plan t_A
/// (docs/controller.md, "Making the handover real"). σ = κ₂/Λ is the system's privilege share.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceMode {
    /// T₂ = t_A always (the paper read literally; κ then barely moves the λ rows).
    Literal,
    /// T₂ = t_D + σ (t_A − t_D) on both rows (the system agrees with the driver at RL0).
    Gated,
    /// κ row: T₂ = t_A; λ row: T₂ = t_D + σ (λ₁+λ₂)/λ₂ (t_A − t_D), so the λ-weighted mean of both targets —
    /// where the equilibrium puts the output — is (1−σ) t_D + σ t_A.
    #[default]
    AuthorityConsistent,
}

impl ReferenceMode {
    /// Player 2's target for one output: `position_row` is the κ-weighted row.
    pub fn blend(self, t_d: f64, t_a: f64, sigma: f64, lambda: (f64, f64), position_row: bool) -> f64 {
        match self {
            Self::Literal => t_a,
            Self::Gated => t_d + sigma * (t_a - t_d),
            Self::AuthorityConsistent => {
                if position_row || lambda.1 <= 0.0 {
                    t_a
                } else {
                    t_d + sigma * (lambda.0 + lambda.1) / lambda.1 * (t_a - t_d)
                }
            }
        }
    }
}

/// Critically damped second-order smoothing (two equal exact first-order stages, time constant τ each) of the
/// privilege share σ used in the reference blend, so that a linear κ ramp does not put kinks (acceleration or
/// steering-rate steps) into the targets. τ = 0 passes σ through.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShareFilter {
    alpha: f64,
    s1: f64,
    s2: f64,
}

impl ShareFilter {
    /// Filter with time constant `tau_s` per stage at sample time `dt`.
    pub fn new(tau_s: f64, dt: f64) -> Self {
        let alpha = if tau_s.is_finite() && tau_s > 0.0 { 1.0 - (-dt / tau_s).exp() } else { 1.0 };
        Self { alpha, s1: 0.0, s2: 0.0 }
    }
    /// Next filtered value for input `sigma`.
    pub fn step(&mut self, sigma: f64) -> f64 {
        self.s1 += self.alpha * (sigma - self.s1);
        self.s2 += self.alpha * (self.s1 - self.s2);
        self.s2
    }
    /// Back to 0.
    pub fn reset(&mut self) {
        self.s1 = 0.0;
        self.s2 = 0.0;
    }
}

/// Where κ comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PrivilegeSource {
    /// From the online risk level and the DMS intent (eqs. 8–10).
    Online(PrivilegeMachine),
    /// A scripted eq. 8 ramp (the paper's section 5 times); the risk is still assessed and reported.
    Scripted(Schedule),
}

impl PrivilegeSource {
    /// (κ₁, κ₂) for this step at time `t` (after advancing the machine by `dt`).
    pub fn step(&mut self, t: f64, rl: Level, intent: bool, dt: f64) -> (f64, f64) {
        match self {
            Self::Online(m) => m.step(rl, intent, dt),
            Self::Scripted(s) => s.at(t),
        }
    }
    /// Λ.
    pub fn total(&self) -> f64 {
        match self {
            Self::Online(m) => m.total(),
            Self::Scripted(s) => s.total,
        }
    }
    /// Back to the initial state.
    pub fn reset(&mut self) {
        if let Self::Online(m) = self {
            m.reset();
        }
    }
}

/// What one controller step returns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepOutput {
    /// Driver input u_D (first element of U₁*, eq. 27), before limits.
    pub u_d: f64,
    /// System input u_A (first element of U₂*, eq. 27), before limits.
    pub u_a: f64,
    /// What the vehicle receives: u_D + u_A clipped to the actuator limits.
    pub u: f64,
    /// Driver weight κ₁.
    pub kappa1: f64,
    /// System weight κ₂.
    pub kappa2: f64,
    /// Risk level used this step.
    pub rl: Level,
    /// The full risk assessment.
    pub assessment: Assessment,
    /// 1-norm condition number of I − L for the gains in use.
    pub condition: f64,
    /// Whether the gains were recomputed this step.
    pub recomputed: bool,
}

/// First inputs of both players from one MPC step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcOutput {
    /// u_D(k).
    pub u_d: f64,
    /// u_A(k).
    pub u_a: f64,
    /// Condition number of I − L.
    pub condition: f64,
    /// Whether the gains were recomputed.
    pub recomputed: bool,
}

/// Two-player MPC over one model with cached Nash gains.
#[derive(Debug, Clone)]
pub struct NashMpc {
    settings: MpcSettings,
    model: DiscreteModel,
    pred: Prediction,
    solver: NashSolver,
    q1: Vec<f64>,
    q2: Vec<f64>,
    key: Option<[f64; 4]>,
    t1: Vec<f64>,
    t2: Vec<f64>,
    free: Vec<f64>,
    /// Ξ summed over the horizon blocks per disturbance channel (nz × w): D holds w constant, so ΞD = Ξ̄ w.
    xi_held: DMatrix<f64>,
}

impl NashMpc {
    /// Builds the prediction matrices and allocates every buffer. The model must have one input per player
    /// and two outputs (position-like row weighted by κ, velocity/yaw row weighted by λ), as eqs. 12 and 14.
    pub fn new(model: DiscreteModel, settings: MpcSettings) -> Result<Self, ControllerError> {
        if model.l() != 1 || model.p() != 2 {
            return Err(ControllerError::Setting {
                name: "model",
                value: model.p() as f64,
                why: "needs one input per player and two outputs",
            });
        }
        for (name, v) in [("mpc.r1", settings.r1), ("mpc.r2", settings.r2), ("mpc.dt", settings.dt)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControllerError::Setting { name, value: v, why: "must be finite and > 0" });
            }
        }
        let pred = prediction(&model, settings.np, settings.nu, settings.beyond_horizon)?;
        let xi_held = held_disturbance(&pred.xi, model.w());
        let nz = settings.np * model.p();
        let m = settings.nu * model.l();
        Ok(Self {
            settings,
            model,
            pred,
            solver: NashSolver::new(nz, m, m, settings.max_condition),
            q1: vec![0.0; nz],
            q2: vec![0.0; nz],
            key: None,
            t1: vec![0.0; nz],
            t2: vec![0.0; nz],
            free: vec![0.0; nz],
            xi_held,
        })
    }

    /// Replaces the model (e.g. the lateral model at a new speed); gains are recomputed at the next step.
    /// This allocates (prediction matrices); the step path does not.
    pub fn set_model(&mut self, model: DiscreteModel) -> Result<(), ControllerError> {
        if model.n() != self.model.n() || model.p() != 2 || model.l() != 1 || model.w() != self.model.w() {
            return Err(ControllerError::Setting { name: "model", value: model.n() as f64, why: "shape changed" });
        }
        self.pred = prediction(&model, self.settings.np, self.settings.nu, self.settings.beyond_horizon)?;
        self.xi_held = held_disturbance(&self.pred.xi, model.w());
        self.model = model;
        self.key = None;
        Ok(())
    }

    /// The discrete model in use.
    pub fn model(&self) -> &DiscreteModel {
        &self.model
    }
    /// The prediction matrices of eq. 11.
    pub fn prediction(&self) -> &Prediction {
        &self.pred
    }
    /// Settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }
    /// The first-input rows of K(k) (eq. 26) for the current weights (after at least one step).
    pub fn gain_rows(&self) -> &DMatrix<f64> {
        self.solver.gain_rows()
    }
    /// The Nash solver (F₁, F₂, [I − L]⁻¹, condition number).
    pub fn solver(&self) -> &NashSolver {
        &self.solver
    }

    /// T₁ and T₂ (N_p·p each, stacked z(k+1)…z(k+N_p)) to fill before [`NashMpc::step`].
    pub fn targets_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.t1, &mut self.t2)
    }

    /// Drops the cached gains (next step recomputes).
    pub fn invalidate(&mut self) {
        self.key = None;
    }

    /// One step: state `x`, measured disturbance `w` (held over the horizon), weights; targets from
    /// [`NashMpc::targets_mut`]. Returns the first inputs of U₁*, U₂* (eqs. 25–27).
    pub fn step(
        &mut self,
        x: &[f64],
        w: &[f64],
        kappa: (f64, f64),
        lambda: (f64, f64),
    ) -> Result<MpcOutput, ControllerError> {
        let (n, p, nw) = (self.model.n(), self.model.p(), self.model.w());
        if x.len() != n || w.len() != nw {
            return Err(ControllerError::Setting { name: "state length", value: x.len() as f64, why: "model size" });
        }
        if let Some(v) = x.iter().chain(w).find(|v| !v.is_finite()) {
            return Err(ControllerError::Input { name: "state", value: *v });
        }
        if let Some(v) = self.t1.iter().chain(&self.t2).find(|v| !v.is_finite()) {
            return Err(ControllerError::Input { name: "target trajectory", value: *v });
        }
        let key = [kappa.0, kappa.1, lambda.0, lambda.1];
        let mut recomputed = false;
        if self.key != Some(key) {
            self.key = None;
            for j in 0..self.settings.np {
                self.q1[j * p] = kappa.0;
                self.q1[j * p + 1] = lambda.0;
                self.q2[j * p] = kappa.1;
                self.q2[j * p + 1] = lambda.1;
            }
            self.solver.solve(
                &self.pred.theta1,
                &self.pred.theta2,
                &self.q1,
                &self.q2,
                self.settings.r1,
                self.settings.r2,
            )?;
            self.key = Some(key);
            recomputed = true;
        }
        // Free response Ψx + ΞD with D = [w, …, w].
        let nz = self.free.len();
        for r in 0..nz {
            let mut s = 0.0;
            for (c, xc) in x.iter().enumerate() {
                s += self.pred.psi[(r, c)] * xc;
            }
            for (c, wc) in w.iter().enumerate() {
                s += self.xi_held[(r, c)] * wc;
            }
            self.free[r] = s;
        }
        let k = self.solver.gain_rows();
        let (mut u_d, mut u_a) = (0.0, 0.0);
        for r in 0..nz {
            let e1 = self.t1[r] - self.free[r];
            let e2 = self.t2[r] - self.free[r];
            u_d += k[(0, r)] * e1 + k[(0, nz + r)] * e2;
            u_a += k[(1, r)] * e1 + k[(1, nz + r)] * e2;
        }
        Ok(MpcOutput { u_d, u_a, condition: self.solver.condition(), recomputed })
    }
}

/// Ξ̄ with Ξ̄[r, c] = Σ_j Ξ[r, j·w + c].
fn held_disturbance(xi: &DMatrix<f64>, w: usize) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(xi.nrows(), w);
    for c in 0..xi.ncols() {
        for r in 0..xi.nrows() {
            out[(r, c % w)] += xi[(r, c)];
        }
    }
    out
}

/// Checks that a measured input is finite.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, ControllerError> {
    if value.is_finite() { Ok(value) } else { Err(ControllerError::Input { name, value }) }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::model::{discretise, longitudinal_continuous};
    use crate::nash::{Game, best_response};

    #[test]
    fn step_matches_validation_solver_and_caches() {
        let d = discretise(&longitudinal_continuous(), 0.01).unwrap();
        let mut mpc = NashMpc::new(d, MpcSettings::default()).unwrap();
        let nz = 20;
        {
            let (t1, t2) = mpc.targets_mut();
            for j in 0..10 {
                t1[2 * j] = 10.0;
                t1[2 * j + 1] = 8.0;
                t2[2 * j] = 12.0;
                t2[2 * j + 1] = 5.0;
            }
        }
        let x = [10.0, 8.0];
        let out = mpc.step(&x, &[5.0], (0.05, 0.05), (100.0, 100.0)).unwrap();
        assert!(out.recomputed && out.condition.is_finite());
        let again = mpc.step(&x, &[5.0], (0.05, 0.05), (100.0, 100.0)).unwrap();
        assert!(!again.recomputed);
        assert_eq!(out.u_d, again.u_d);
        // Same game through the iterative best response.
        let pr = mpc.prediction().clone();
        let free = &pr.psi * DMatrix::from_column_slice(2, 1, &x) + &pr.xi * DMatrix::from_element(10, 1, 5.0);
        let t1 = DMatrix::from_fn(nz, 1, |r, _| if r % 2 == 0 { 10.0 } else { 8.0 });
        let t2 = DMatrix::from_fn(nz, 1, |r, _| if r % 2 == 0 { 12.0 } else { 5.0 });
        let q = |k: f64| (0..nz).map(|r| if r % 2 == 0 { k } else { 100.0 }).collect::<Vec<_>>();
        let g = Game {
            theta1: pr.theta1.clone(),
            theta2: pr.theta2.clone(),
            q1: q(0.05),
            q2: q(0.05),
            r1: 1.0,
            r2: 1.0,
            e1: &t1 - &free,
            e2: &t2 - &free,
        };
        let (b1, b2, conv) = best_response(&g, 1e-15, 100_000).unwrap();
        assert!(conv);
        assert!(
            (b1[0] - out.u_d).abs() < 1e-9 && (b2[0] - out.u_a).abs() < 1e-9,
            "{} {} {} {}",
            b1[0],
            out.u_d,
            b2[0],
            out.u_a
        );
    }

    #[test]
    fn authority_consistent_blend() {
        let m = ReferenceMode::AuthorityConsistent;
        // λ₁ = λ₂: at σ = 1 the system asks for 2·t_A − t_D so the mean is t_A.
        assert_eq!(m.blend(8.0, 5.0, 1.0, (100.0, 100.0), false), 2.0);
        assert_eq!(m.blend(8.0, 5.0, 0.0, (100.0, 100.0), false), 8.0);
        assert_eq!(m.blend(8.0, 5.0, 0.3, (100.0, 100.0), true), 5.0);
        assert_eq!(ReferenceMode::Gated.blend(8.0, 5.0, 0.5, (1.0, 1.0), false), 6.5);
        assert_eq!(ReferenceMode::Literal.blend(8.0, 5.0, 0.0, (1.0, 1.0), false), 5.0);
    }

    #[test]
    fn share_filter_is_smooth_and_settles() {
        let mut f = ShareFilter::new(0.15, 0.01);
        let mut prev = 0.0;
        let mut prev_rate = 0.0;
        for k in 0..300 {
            let v = f.step(if k > 10 { 1.0 } else { 0.0 });
            let rate = v - prev;
            assert!(rate >= 0.0 && v <= 1.0);
            // the rate itself changes gradually (no step in the derivative larger than α²)
            assert!((rate - prev_rate).abs() <= 0.0045, "{k}: {rate} {prev_rate}");
            prev = v;
            prev_rate = rate;
        }
        assert!((prev - 1.0).abs() < 1e-6);
        let mut pass = ShareFilter::new(0.0, 0.01);
        assert_eq!(pass.step(0.3), 0.3);
    }

    #[test]
    fn rejects_nan_state() {
        let d = discretise(&longitudinal_continuous(), 0.01).unwrap();
        let mut mpc = NashMpc::new(d, MpcSettings::default()).unwrap();
        assert!(matches!(
            mpc.step(&[f64::NAN, 1.0], &[1.0], (0.1, 0.0), (1.0, 1.0)),
            Err(ControllerError::Input { .. })
        ));
    }
}
