//! Pipeline settings (TOML, `--config FILE`). Every default is the SPEC value; unknown keys are errors.
//! Each stage owns its own settings struct; this file only composes them.

use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// All settings of the pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Reading and aligning logs.
    pub ingest: crate::log::IngestSettings,
    /// Event extraction and labels.
    pub events: crate::events::EventSettings,
    /// Calibration: Table 1 fits, thresholds, bootstrap (`ndrisk calibrate`).
    pub calibrate: crate::calibrate::CalibrateSettings,
    /// ROC sweeps and bootstrap (`ndrisk roc`).
    pub roc: crate::roc::RocSettings,
    /// Importers of real public datasets (`ndrisk import`).
    pub import: crate::import::ImportSettings,
    /// Closed-loop replay of recorded events (`ndrisk replay`).
    pub replay: crate::replay::ReplaySettings,
    /// Controller settings of the section 5 scenarios (`ndrisk simulate`; see docs/controller.md).
    pub simulate: takeover::sim::SimSettings,
    /// Synthetic FOT generator (`ndrisk synth`; see docs/synth.md).
    pub synth: crate::synth::SynthSettings,
}

impl PipelineConfig {
    /// Read a settings file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read config {}", path.display()))?;
        toml::from_str(&text).with_context(|| format!("config {} is not valid", path.display()))
    }
}
