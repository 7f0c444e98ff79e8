//! Where the privilege weights κ come from (online machine or scripted ramp) and what one axis-controller
//! step returns.

use crate::privilege::{PrivilegeMachine, Schedule};
use crate::risk::{Assessment, Level};
use serde::{Deserialize, Serialize};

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
    /// Every (κ₁, κ₂) the online machine can produce at sample time `dt` (its lattice; see
    /// [`PrivilegeMachine::lattice_kappas`]); none for a scripted ramp.
    pub fn lattice_kappas(&self, dt: f64) -> impl Iterator<Item = (f64, f64)> + use<> {
        let m = match self {
            Self::Online(m) => Some(*m),
            Self::Scripted(_) => None,
        };
        m.into_iter().flat_map(move |m| m.lattice_kappas(dt))
    }
}

/// What one controller step returns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
pub struct StepOutput {
    /// Driver input u_D (first element of U₁*, eq. 27), before limits: m/s² (longitudinal) or front-wheel angle,
    /// rad (lateral).
    pub u_d: f64,
    /// System input u_A (first element of U₂*, eq. 27), before limits; units as `u_d`.
    pub u_a: f64,
    /// What the vehicle receives: u_D + u_A clipped to the actuator limits; m/s² (longitudinal: an acceleration,
    /// negative brakes) or front-wheel angle, rad (lateral). Valid for one step of `mpc.dt` s.
    pub u: f64,
    /// Driver weight κ₁ (0…1, dimensionless).
    pub kappa1: f64,
    /// System weight κ₂ (0…1, dimensionless).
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
