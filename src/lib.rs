//! # ndrisk — naturalistic-driving-data risk pipeline
//!
//! Implements the method of Liu, Zhu, Zhao, Ma, "A Gradual Takeover Strategy of the Active Safety System" on
//! field-operational-test logs. The data's path is the module path:
//!
//! logs ([`ingest`]) → events ([`events`]) → statistics → calibration → controller (`takeover` crate) →
//! closed loop → report. Each stage is a pure library module; [`commands`] wires stages to files.

pub mod alarms;
pub mod atomic;
pub mod calibrate;
pub mod cli;
pub mod commands;
pub mod config;
pub mod error;
pub mod event_set;
pub mod events;
pub mod format;
pub mod import;
pub mod ingest;
pub mod output_set;
pub mod progress;
pub mod replay;
pub mod report;
pub mod roc;
pub mod schema;
pub mod stats;
pub mod synth;
pub mod warnings;

pub use warnings::Outcome;
