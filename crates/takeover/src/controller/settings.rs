//! Settings and errors of the two-player MPC ([`super::NashMpc`]) and the actuator limits of the axis
//! controllers.

use crate::model::{BeyondHorizon, ModelError};
use crate::nash::NashError;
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

/// Errors reading a settings file ([`crate::LongitudinalSettings::load`]). Its values are checked when a controller
/// is built from it ([`ControllerError::Setting`]).
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    /// The file could not be read.
    #[error("cannot read controller settings {path}: {source}")]
    Io {
        /// File that failed.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The TOML did not parse, has an unknown key or a value of the wrong type.
    #[error("controller settings {path} are not valid: {message}")]
    Parse {
        /// File (or the origin given to `from_toml_str`).
        path: String,
        /// Parser message, with line and column.
        message: String,
    },
}

/// MPC settings (section 5.1 defaults: N_p = N_u = 10, T = 0.01 s, r₁ = r₂ = 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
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
    /// Slots of the table of solved Nash gains keyed by the bits of (κ₁, κ₂, λ₁, λ₂) ([`crate::gain_cache`]);
    /// 0 disables it. Each slot holds 2 × 2·N_p·p gains (680 bytes at N_p = 10, p = 2).
    pub gain_cache_entries: usize,
}

/// Default of [`MpcSettings::gain_cache_entries`]. With the paper's handover durations (3, 1, 0.5, 2, 6 s) at
/// T = 0.01 s the privilege machine keeps κ₁ on a lattice of Q + 1 = 601 values ([`crate::privilege`]), whatever
/// the risk sequence; with λ fixed that is 601 keys, which 1024 slots hold at a load of 0.59 (measured on 600
/// replay-like runs: 601 entries, 4 evictions, then no miss; `examples/gain_cache.rs`). 0.7 MB per controller.
/// Calibrated durations with a larger Q (e.g. 3.3 s: Q = 3300) want a larger table.
pub const DEFAULT_GAIN_CACHE_ENTRIES: usize = 1024;

/// Largest accepted [`MpcSettings::gain_cache_entries`] (2²⁰ slots ≈ 0.7 GB at N_p = 10): a larger value is a
/// setting error, not an allocation failure.
pub const MAX_GAIN_CACHE_ENTRIES: usize = 1 << 20;

impl Default for MpcSettings {
    fn default() -> Self {
        Self {
            np: 10,
            nu: 10,
            dt: 0.01,
            r1: 1.0,
            r2: 1.0,
            beyond_horizon: BeyondHorizon::Zero,
            max_condition: 1e12,
            gain_cache_entries: DEFAULT_GAIN_CACHE_ENTRIES,
        }
    }
}

/// Actuator limits applied to u_D + u_A before it reaches the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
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
