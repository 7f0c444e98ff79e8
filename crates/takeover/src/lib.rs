//! # takeover — the gradual takeover controller
//!
//! The crate a vehicle team embeds (no Parquet, no plotters): it implements sections 3.4–5 of Liu, Zhu, Zhao, Ma,
//! "A Gradual Takeover Strategy of the Active Safety System".
//!
//! - [`calibration`]: the calibration TOML written by the `ndrisk` pipeline (schema version 3; 1 and 2 are read),
//!   with the per-driver tables of [`drivers`] ([`Calibration::for_driver`]);
//! - [`estimable`]: 5th/95th percentile thresholds of fewer than 20 onsets are omitted from the file
//!   (`[not_estimable]`); this crate then **falls back to named defaults and says so**
//!   ([`Calibration::fallbacks`], to log), or refuses the file where the caller asks
//!   ([`Calibration::require_estimable`], [`CalibrationError::NotEstimable`] naming the keys);
//! - [`risk`]: TTC, 1/TTC, THW, time margin (eq. 3) and risk levels OR/PR/RL (eqs. 5–7), online;
//! - [`privilege`]: the κ₁/κ₂ driving-privilege state machine and scripted ramps (eqs. 8–10);
//! - [`model`]: lateral (eq. 12) and longitudinal (eq. 14) models, exact ZOH discretisation (eqs. 13, 15),
//!   prediction matrices Ψ, Θ₁, Θ₂, Ξ (eq. 11);
//! - [`nash`]: the closed-form Nash equilibrium (eqs. 19–28) and a best-response iteration for validation;
//! - [`controller`]: the two-player MPC step with cached gains, shared settings and outputs;
//! - [`gain_cache`]: the bounded table of Nash gains keyed by the bits of (κ₁, κ₂, λ₁, λ₂);
//! - [`longitudinal`], [`lateral`]: the axis controllers (risk → κ → gains → u_D, u_A → actuator limits);
//! - [`sim`]: plants, the section 5 scenarios, traces and metrics.
//!
//! The derivation and every choice the paper leaves open are in `docs/controller.md`.
//!
//! # Quick start
//!
//! Parse a calibration, build a controller, call `step` every `settings.mpc.dt` seconds (0.01 s by default) and
//! send `StepOutput::u` (m/s² for [`LongitudinalController`], front-wheel angle in rad for
//! [`LateralController`]) to the vehicle; a non-finite measurement is refused with [`ControllerError::Input`].
//! `step` allocates nothing after construction (tests/no_alloc.rs). The crate's README.md holds the complete
//! examples — loading the calibration file `ndrisk calibrate` wrote, a per-driver calibration, the controller
//! settings replay validated — compiled and run as doc tests; in short:
//!
//! ```
//! use takeover::{Calibration, Lead, LongitudinalController, LongitudinalInput, LongitudinalSettings};
//! let cal = Calibration::paper(); // or Calibration::load(path) for the file `ndrisk calibrate` wrote
//! // The settings replay validated: LongitudinalSettings::load(path) of the controller.toml `ndrisk replay` wrote
//! // (README, "Controller settings"); here the same text inline.
//! let settings = LongitudinalSettings::from_toml_str("[limits]\nmin_accel = -9.0\nmax_accel = 4.0\n", "inline")?;
//! let mut ctl = LongitudinalController::new(&cal, settings)?;
//! let input = LongitudinalInput {
//!     lead: Lead::Gap(40.0), // m, bumper to bumper
//!     v_host: 25.0,
//!     v_target: 15.0,
//!     driver_speed: 25.0,
//!     driver_accel: 0.0,
//!     driver_intent: false,
//! };
//! let out = ctl.step(&input)?; // advances the controller by settings.mpc.dt = 0.01 s
//! assert!(out.u.is_finite() && out.u <= 0.0, "a closing lead is not met with throttle: {} m/s²", out.u);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod calibration;
pub mod controller;
pub mod drivers;
pub mod estimable;
pub mod gain_cache;
pub mod lateral;
pub mod longitudinal;
pub mod model;
pub mod nash;
pub mod privilege;
pub mod risk;
pub mod sim;

pub use calibration::{Calibration, CalibrationError};
pub use controller::{ActuatorLimits, ControllerError, MpcSettings, NashMpc, ReferenceMode, SettingsError, StepOutput};
pub use gain_cache::GainCacheStats;
pub use lateral::{LateralController, LateralInput, LateralPlanner, LateralSettings};
pub use longitudinal::{LongitudinalController, LongitudinalInput, LongitudinalSettings};
pub use privilege::{PrivilegeMachine, Schedule};
pub use risk::{Assessment, Lead, Level, RiskAssessor};

/// The README's examples, run as doc tests (`cargo test -p takeover --doc`).
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
