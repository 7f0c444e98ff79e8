//! Simulated vehicles: the same continuous models (eqs. 12, 14) stepped exactly under a zero-order hold, so
//! the closed loop has no model mismatch and any deviation comes from the game, not from the plant.

use crate::controller::ControllerError;
use crate::model::{DiscreteModel, VehicleParams, discretise, lateral_continuous, longitudinal_continuous};

/// Lateral plant: state [d_y, v_y, ψ, ω] at constant speed.
#[derive(Debug, Clone)]
pub struct LateralPlant {
    model: DiscreteModel,
    /// Current state.
    pub x: [f64; 4],
    next: [f64; 4],
}

impl LateralPlant {
    /// At speed `speed` with sample time `dt`, starting from rest in the lane centre.
    pub fn new(p: &VehicleParams, speed: f64, dt: f64) -> Result<Self, ControllerError> {
        Ok(Self { model: discretise(&lateral_continuous(p, speed)?, dt)?, x: [0.0; 4], next: [0.0; 4] })
    }
    /// Applies the front-wheel angle `delta` (rad) for one step.
    pub fn step(&mut self, delta: f64) {
        self.model.step(&self.x, &[delta], &[0.0], &[], &mut self.next);
        self.x = self.next;
    }
}

/// Longitudinal plant: state [gap, v] behind a lead at speed `v_target`.
#[derive(Debug, Clone)]
pub struct LongitudinalPlant {
    model: DiscreteModel,
    /// Current state [gap, v].
    pub x: [f64; 2],
    next: [f64; 2],
}

impl LongitudinalPlant {
    /// Starting at `gap` and speed `v`.
    pub fn new(gap: f64, v: f64, dt: f64) -> Result<Self, ControllerError> {
        Ok(Self { model: discretise(&longitudinal_continuous(), dt)?, x: [gap, v], next: [0.0; 2] })
    }
    /// Applies the acceleration `accel` for one step with the lead at `v_target`.
    pub fn step(&mut self, accel: f64, v_target: f64) {
        self.model.step(&self.x, &[accel], &[0.0], &[v_target], &mut self.next);
        self.x = self.next;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn longitudinal_plant_is_exact_kinematics() {
        // Constant deceleration 2 m/s² for 1 s from 10 m/s behind a 5 m/s lead, gap 20 m:
        // v = 8, gap = 20 + 5 − (10 − 1) = 16.
        let mut p = LongitudinalPlant::new(20.0, 10.0, 0.01).unwrap();
        for _ in 0..100 {
            p.step(-2.0, 5.0);
        }
        assert!((p.x[1] - 8.0).abs() < 1e-12 && (p.x[0] - 16.0).abs() < 1e-10, "{:?}", p.x);
    }
}
