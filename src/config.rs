//! Pipeline settings (TOML, `--config FILE`). Every default is documented in docs/; unknown keys are errors.
//! Each stage owns its own settings struct; this file only composes them, and [`validate`] checks every value
//! when the file is loaded.
//!
//! Errors: any problem with `--config` (unreadable, not a regular file, invalid TOML, unknown key, a key that
//! moved, a value out of range) is a [`ConfigError`], whatever the section; the message starts with the file and
//! names the `[table] key` (docs/reliability.md). The CLI exits 2 on it (a usage error: nothing has been processed
//! yet and the fix is in how the command was called; `crate::cli::exit`).

use serde::{Deserialize, Serialize};
use std::path::Path;

pub mod validate;

pub use validate::{ConfigInvalid, SettingError};

/// Why a settings file cannot be used. Every message starts with the file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("{file}: cannot read config: {source}")]
    Read {
        /// The config file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The path is not a regular file (a folder, FIFO, device: it is not opened).
    #[error("{file}: cannot read config: {kind}")]
    NotAFile {
        /// The config file.
        file: String,
        /// What it is instead.
        kind: String,
    },
    /// Not TOML, or a key that is not a setting, or a value of the wrong type.
    #[error("{file}: config is not valid: {message}{}", hint.as_ref().map(|h| format!("\n{file}: {h}")).unwrap_or_default())]
    Syntax {
        /// The config file.
        file: String,
        /// The TOML reader's message.
        message: String,
        /// For a key that is not a setting: the nearest key (`[events] dangerous_decel is not a setting; did you
        /// mean dangerous_decel_g?`).
        hint: Option<String>,
    },
    /// Keys that are not settings: every one, one line each, with the nearest key of its table when one is
    /// close (`[events] dangerous_decel is not a setting; did you mean dangerous_decel_g?`).
    #[error("{}", unknown_lines(file, keys))]
    Unknown {
        /// The config file.
        file: String,
        /// One line per key, without the file.
        keys: Vec<String>,
    },
    /// A key of an old config that moved to `[kinematics]`.
    #[error(
        "{file}: [{table}] {key} has moved: set {new} in the [kinematics] table (one pair of eq. 3 decelerations \
         used by extraction and calibration; docs/events.md)"
    )]
    Moved {
        /// The config file.
        file: String,
        /// The old table.
        table: &'static str,
        /// The old key.
        key: &'static str,
        /// The key(s) of `[kinematics]` that replace it.
        new: &'static str,
    },
    /// Values out of range or contradicting each other (every one listed, one line each).
    #[error(transparent)]
    Invalid(#[from] ConfigInvalid),
}

/// All settings of the pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Reading and aligning logs.
    #[schemars(schema_with = "crate::schema::from_default::<crate::ingest::IngestSettings>")]
    pub ingest: crate::ingest::IngestSettings,
    /// Event extraction and labels.
    pub events: crate::events::EventSettings,
    /// The decelerations of eq. 3, one pair for extraction and calibration.
    pub kinematics: KinematicsSettings,
    /// Calibration: Table 1 fits, thresholds, bootstrap (`ndrisk calibrate`).
    pub calibrate: crate::calibrate::CalibrateSettings,
    /// ROC sweeps and bootstrap (`ndrisk roc`).
    pub roc: crate::roc::RocSettings,
    /// Importers of real public datasets (`ndrisk import`).
    #[schemars(schema_with = "crate::schema::from_default::<crate::import::ImportSettings>")]
    pub import: crate::import::ImportSettings,
    /// Closed-loop replay of recorded events (`ndrisk replay`).
    pub replay: crate::replay::ReplaySettings,
    /// Controller settings of the section 5 scenarios (`ndrisk simulate`; see docs/controller.md).
    pub simulate: takeover::sim::SimSettings,
    /// Synthetic FOT generator (`ndrisk synth`; see docs/synth.md).
    pub synth: crate::synth::SynthSettings,
    /// When a stage that skipped inputs counts as failed (exit 1) rather than finished with warnings (exit 3).
    pub outcome: OutcomeSettings,
}

/// When a stage that skipped some of its inputs has failed (`[outcome]`; README.md "Exit codes").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct OutcomeSettings {
    /// Largest share of a stage's inputs (trips of `extract` and `merge`, files of `import`) that may be skipped
    /// for the stage to finish (exit 3); more is a failure (exit 1) and nothing is published. Reading none of
    /// N > 0 inputs is always a failure. Default 0.5.
    pub max_skipped_share: f64,
}

impl Default for OutcomeSettings {
    fn default() -> Self {
        Self { max_skipped_share: 0.5 }
    }
}

/// The decelerations of eq. 3 (`[kinematics]`), m/s², positive: the TM of every sample and onset at extraction
/// (docs/events.md) and the kinematics a calibration records for the controller (docs/statistics.md) — one pair,
/// so a calibration never records kinematics its TM thresholds were not computed with. Defaults: the paper's 7
/// and 7. (Before, `[events] a_host_mps2` / `a_target_mps2` and `[calibrate.kinematics]` held them; a config with
/// those keys is refused with a message saying where they moved, [`moved_keys`].)
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct KinematicsSettings {
    /// a_h, the host's braking capability, m/s² (paper: 7).
    pub a_host: f64,
    /// a_t, the target's assumed braking, m/s² (paper: 7).
    pub a_target: f64,
}

impl Default for KinematicsSettings {
    fn default() -> Self {
        let k = takeover::Calibration::paper().kinematics;
        Self { a_host: k.a_host, a_target: k.a_target }
    }
}

impl KinematicsSettings {
    /// As the `takeover` type.
    pub fn get(&self) -> takeover::calibration::Kinematics {
        takeover::calibration::Kinematics { a_host: self.a_host, a_target: self.a_target }
    }
}

/// Keys that moved to `[kinematics]`: (old place, new key).
const MOVED: [(&str, &str, &str); 3] = [
    ("events", "a_host_mps2", "a_host"),
    ("events", "a_target_mps2", "a_target"),
    ("calibrate", "kinematics", "a_host and a_target"),
];

/// An error naming `file` and the first key of an old config that moved to `[kinematics]`.
pub fn moved_keys(raw: &toml::Table, file: &str) -> Result<(), ConfigError> {
    for (table, key, new) in MOVED {
        if raw.get(table).and_then(toml::Value::as_table).is_some_and(|t| t.contains_key(key)) {
            return Err(ConfigError::Moved { file: file.to_string(), table, key, new });
        }
    }
    Ok(())
}

/// The text of [`ConfigError::Unknown`]: each line prefixed with the file, as every config message is.
fn unknown_lines(file: &str, keys: &[String]) -> String {
    let lines: Vec<String> = keys.iter().map(|k| format!("{file}: {k}")).collect();
    if keys.len() == 1 {
        return lines.join("");
    }
    format!(
        "{file}: {} keys are not settings (data-schema/pipeline-config.schema.json lists the settings):\n{}",
        keys.len(),
        lines.join("\n")
    )
}

/// Every key of `raw` that is not a setting, as serde finds them (one unknown field at a time: each is taken
/// out and the rest read again, so none hides another), each named with its table and the nearest key of that
/// table when one is close (`[events] dangerous_decel is not a setting; did you mean dangerous_decel_g?`). The
/// keys that moved ([`MOVED`]) are never offered. Empty when the error is not about unknown keys.
fn unknown_keys(raw: &toml::Table) -> Vec<String> {
    let Ok(mut known) = toml::Table::try_from(PipelineConfig::default()) else { return Vec::new() };
    for (table, key, _) in MOVED {
        if let Some(toml::Value::Table(t)) = known.get_mut(table) {
            t.remove(key);
        }
    }
    // Keys absent from the defaults' table (an optional setting left out) but known to serde are found by
    // serde's errors only; the defaults give the table of each key and the nearest-key hint.
    let mut raw = raw.clone();
    let mut out = Vec::new();
    for _ in 0..256 {
        let Err(e) = toml::Value::Table(raw.clone()).try_into::<PipelineConfig>() else { break };
        let msg = e.to_string();
        let Some(name) = msg.split("unknown field `").nth(1).and_then(|r| r.split('`').next()).map(str::to_string)
        else {
            break;
        };
        let Some(path) = find_key(&raw, &known, &name, &mut Vec::new()) else {
            out.push(format!("{name} is not a setting"));
            break;
        };
        let (leaf, tables) = path.split_last().map(|(l, t)| (l.clone(), t.to_vec())).unwrap_or_default();
        remove_at(&mut raw, &tables, &leaf);
        let known_here = tables.iter().try_fold(&known, |k, t| match k.get(t) {
            Some(toml::Value::Table(n)) => Some(n),
            _ => None,
        });
        let at = if tables.is_empty() { String::new() } else { format!("[{}] ", tables.join(".")) };
        let near = known_here.and_then(|k| {
            // Close: at most 2 edits (a third of a long key), and at most half of what was typed.
            k.keys()
                .map(|c| (edit_distance(&leaf, c), c))
                .filter(|(d, c)| *d <= 2.max(c.len() / 3) && 2 * d <= leaf.len())
                .min()
        });
        out.push(match near {
            Some((_, c)) => format!("{at}{leaf} is not a setting; did you mean {c}?"),
            None => format!("{at}{leaf} is not a setting"),
        });
    }
    out
}

/// Removes `leaf` from the table at `tables` of `raw`.
fn remove_at(raw: &mut toml::Table, tables: &[String], leaf: &str) {
    match tables.split_first() {
        None => {
            raw.remove(leaf);
        }
        Some((t, rest)) => {
            if let Some(toml::Value::Table(next)) = raw.get_mut(t) {
                remove_at(next, rest, leaf);
            }
        }
    }
}

/// The path (tables, then the key) of a key `name` of `raw` that the defaults `known` do not have, searching
/// tables the defaults know; the first such in file order.
fn find_key(raw: &toml::Table, known: &toml::Table, name: &str, at: &mut Vec<String>) -> Option<Vec<String>> {
    for (k, v) in raw {
        match (known.get(k), v) {
            (Some(toml::Value::Table(kt)), toml::Value::Table(rt)) => {
                at.push(k.clone());
                if let Some(p) = find_key(rt, kt, name, at) {
                    return Some(p);
                }
                at.pop();
            }
            (None, _) if k == name => {
                let mut p = at.clone();
                p.push(k.clone());
                return Some(p);
            }
            _ => {}
        }
    }
    None
}

/// Levenshtein distance of two keys.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

impl PipelineConfig {
    /// Every setting that differs from its default, as `table.key = value` in key order (TOML values), for the
    /// record: the calibration's provenance, the run's `summary.json` and the report's header.
    pub fn non_default(&self) -> Vec<String> {
        fn walk(prefix: &str, now: &toml::Value, default: Option<&toml::Value>, out: &mut Vec<String>) {
            match now {
                toml::Value::Table(t) => {
                    for (k, v) in t {
                        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                        walk(&key, v, default.and_then(|d| d.get(k)), out);
                    }
                }
                v if Some(v) != default => out.push(format!("{prefix} = {v}")),
                _ => {}
            }
        }
        let (Ok(now), Ok(default)) = (toml::Value::try_from(self), toml::Value::try_from(Self::default())) else {
            return vec!["(settings cannot be listed)".into()];
        };
        let mut out = Vec::new();
        walk("", &now, Some(&default), &mut out);
        out
    }

    /// Parse settings TOML (`file` names it in messages), refuse keys that moved ([`moved_keys`]),
    /// [`validate`](validate::validate) every value and hand `[kinematics]` to the stages that use it
    /// ([`PipelineConfig::share_kinematics`]).
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ConfigError> {
        let syntax =
            |e: toml::de::Error, hint| ConfigError::Syntax { file: file.to_string(), message: e.to_string(), hint };
        let raw: toml::Table = toml::from_str(text).map_err(|e| syntax(e, None))?;
        moved_keys(&raw, file)?;
        let mut cfg: Self = match toml::from_str(text) {
            Ok(c) => c,
            Err(e) => {
                let keys = unknown_keys(&raw);
                if keys.is_empty() {
                    return Err(syntax(e, None));
                }
                return Err(ConfigError::Unknown { file: file.to_string(), keys });
            }
        };
        validate::validate(&cfg, file)?;
        cfg.share_kinematics();
        Ok(cfg)
    }

    /// Copies `[kinematics]` into the settings of extraction and calibration, which read eq. 3's decelerations
    /// from their own settings (`events.a_host_mps2`, `calibrate.kinematics`; neither is a key of the file).
    pub fn share_kinematics(&mut self) {
        let k = self.kinematics.get();
        self.events.a_host_mps2 = k.a_host;
        self.events.a_target_mps2 = k.a_target;
        self.calibrate.kinematics = k;
    }

    /// Read a settings file ([`PipelineConfig::from_toml_str`]).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let read = |source| ConfigError::Read { file: file.clone(), source };
        // Check the type first: a FIFO or device must not block the read.
        let meta = std::fs::metadata(path).map_err(read)?;
        if !meta.is_file() {
            return Err(ConfigError::NotAFile { file, kind: crate::ingest::discover::kind_of(&meta).to_string() });
        }
        let text = std::fs::read_to_string(path).map_err(read)?;
        Self::from_toml_str(&text, &file)
    }
}
