//! # takeover — the gradual takeover controller
//!
//! The crate a vehicle team embeds (no polars, no plotters): it implements sections 3.4–5 of Liu, Zhu, Zhao, Ma,
//! "A Gradual Takeover Strategy of the Active Safety System".
//!
//! - [`calibration`]: the calibration TOML written by the `ndrisk` pipeline (schema version 1);
//! - [`risk`]: TTC, 1/TTC, THW, time margin (eq. 3) and risk levels OR/PR/RL (eqs. 5–7), online;

pub mod calibration;
pub mod risk;

pub use calibration::{Calibration, CalibrationError};
pub use risk::{Assessment, Level, RiskAssessor};
