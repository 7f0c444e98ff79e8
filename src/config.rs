//! Pipeline settings (TOML, `--config FILE`). Every default is documented in docs/; unknown keys are errors.
//! Each stage owns its own settings struct; this file only composes them, and [`validate`] checks every value
//! when the file is loaded.
//!
//! Exit code: any problem with `--config` (unreadable, not a regular file, invalid TOML, unknown key, a value
//! out of range) is a usage error, exit 2 (`crate::error::EXIT_USAGE`), whatever the section: nothing has been
//! processed yet and the fix is in how the command was called. The message starts with the file and names the
//! dotted key (docs/reliability.md).

use crate::error::UsageError;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub mod validate;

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
    /// Read a settings file and [`validate`](validate::validate) it. Every error is a [`UsageError`] (exit 2).
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let file = path.display().to_string();
        let usage = |m: String| anyhow::Error::from(UsageError(m));
        // Check the type first: a FIFO or device must not block the read.
        let meta = std::fs::metadata(path).map_err(|e| usage(format!("{file}: cannot read config: {e}")))?;
        if !meta.is_file() {
            return Err(usage(format!("{file}: cannot read config: {}", crate::log::discover::kind_of(&meta))));
        }
        let text = std::fs::read_to_string(path).map_err(|e| usage(format!("{file}: cannot read config: {e}")))?;
        let cfg: Self = toml::from_str(&text).map_err(|e| usage(format!("{file}: config is not valid: {e}")))?;
        validate::validate(&cfg, &file).map_err(|e| usage(e.to_string()))?;
        Ok(cfg)
    }
}
