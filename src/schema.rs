//! JSON Schemas generated from the serde types (schemars): the pipeline config and every JSON summary the tool
//! writes. [`generated`] lists them with their file names under `data-schema/`; the test
//! `committed_schemas_are_the_generated_ones` fails when a committed file differs from what the types give, and
//! `NDRISK_WRITE_SCHEMAS=1 cargo test --lib schema::` rewrites them (docs/data-format.md, "Schemas").
//!
//! Two sections of the pipeline config, `[ingest]` and `[import]`, are described from their serialised defaults
//! ([`from_default`]: every key with its JSON type and default, no other key) rather than derived, so that their
//! modules need no schema derive; value ranges and relations of every section are checked when the config is
//! loaded (docs/reliability.md), not by the schema.

use schemars::{JsonSchema, Schema, SchemaGenerator};
use serde::Serialize;
use serde_json::{Map, Value, json};

/// Folder of the schemas, relative to the crate root.
pub const SCHEMA_DIR: &str = "data-schema";

/// One generated schema: file name, title, description and the generating function.
#[derive(Debug, Clone, Copy)]
pub struct Generated {
    /// File name under `data-schema/`.
    pub file: &'static str,
    /// `title`.
    pub title: &'static str,
    /// `description`: which files it describes and who writes / reads them.
    pub description: &'static str,
    generate: fn() -> Schema,
}

fn root<T: JsonSchema>() -> Schema {
    SchemaGenerator::default().into_root_schema_for::<T>()
}

/// Every generated schema.
pub const GENERATED: [Generated; 11] = [
    Generated {
        file: "pipeline-config.schema.json",
        title: "Pipeline settings (--config FILE, TOML)",
        description: "The settings of every stage; every key is optional (defaults shown), unknown keys are errors. \
                      TOML, described as the JSON object it parses to. Ranges are checked at load (docs/reliability.md).",
        generate: root::<crate::config::PipelineConfig>,
    },
    Generated {
        file: "alarms-summary.schema.json",
        title: "alarms_summary.json",
        description: "Written by ndrisk alarms: per calibration the car-following exposure and the RL >= 1/2/3 \
                      alarm counts and rates per hour and per 100 km, by speed band and driver (docs/statistics.md).",
        generate: root::<crate::alarms::AlarmsSummary>,
    },
    Generated {
        file: "extract-summary.schema.json",
        title: "summary.json of an extract / merge output folder",
        description: "Written by ndrisk extract and ndrisk merge beside the event tables (docs/events.md).",
        generate: root::<crate::event_set::Summary>,
    },
    Generated {
        file: "calibration-report.schema.json",
        title: "Calibration report JSON (<stem>.report.json beside calibration.toml)",
        description: "Written by ndrisk calibrate: Table 1 fits, thresholds with bootstrap CIs, counts, the onsets \
                      used, and the calibration itself (docs/statistics.md).",
        generate: root::<crate::calibrate::CalibrationReport>,
    },
    Generated {
        file: "roc-summary.schema.json",
        title: "roc_summary.json",
        description: "Written by ndrisk roc: AUCs with CIs, operating points, DeLong tests, cut-in sections \
                      (docs/statistics.md).",
        generate: root::<crate::roc::RocSummary>,
    },
    Generated {
        file: "replay-summary.schema.json",
        title: "replay_summary.json",
        description: "Written by ndrisk replay: outcomes per driver variant, settings, skipped events \
                      (docs/replay.md).",
        generate: root::<crate::replay::stage::SummaryFile>,
    },
    Generated {
        file: "controller-settings.schema.json",
        title: "controller.toml of ndrisk replay",
        description: "Written (TOML) by ndrisk replay: the longitudinal controller settings it validated, read by \
                      takeover::LongitudinalSettings::load (docs/replay.md).",
        generate: root::<takeover::LongitudinalSettings>,
    },
    Generated {
        file: "simulate-summary.schema.json",
        title: "summary.json of ndrisk simulate",
        description: "Written by ndrisk simulate: settings and the metrics of every scenario run \
                      (docs/controller.md).",
        generate: root::<crate::replay::simulate::Summary>,
    },
    Generated {
        file: "simulate-metrics.schema.json",
        title: "metrics.json of one simulated scenario",
        description: "Written by ndrisk simulate into DIR/<scenario>/: the scenario and the metrics of both runs.",
        generate: root::<crate::replay::simulate::ScenarioReport>,
    },
    Generated {
        file: "run-summary.schema.json",
        title: "summary.json of ndrisk run",
        description: "Written by ndrisk run beside report.html: stages, trips, event counts, calibration and ROC \
                      headlines, figures, warnings.",
        generate: root::<crate::report::run::RunSummaryFile>,
    },
    Generated {
        file: "output-set-marker.schema.json",
        title: ".ndrisk-set of an output folder",
        description: "Written (TOML) by every command with a folder --out into it: the command that wrote the set and \
                      what it holds; a command replaces only a folder whose marker names it (docs/reliability.md).",
        generate: root::<crate::output_set::Marker>,
    },
];

/// The schema text of `g` as committed: `$schema`, `$id`, `title`, `description` first, 2-space indented, one
/// trailing newline.
pub fn render(g: &Generated) -> String {
    let generated = (g.generate)().to_value();
    let mut m = Map::new();
    m.insert("$schema".into(), json!("https://json-schema.org/draft/2020-12/schema"));
    m.insert("$id".into(), json!(format!("https://ndrisk.example/data-schema/{}", g.file)));
    m.insert("title".into(), json!(g.title));
    m.insert("description".into(), json!(g.description));
    if let Value::Object(rest) = generated {
        for (k, v) in rest {
            if !m.contains_key(&k) {
                m.insert(k, v);
            }
        }
    }
    let mut text = serde_json::to_string_pretty(&Value::Object(m)).unwrap_or_default();
    text.push('\n');
    text
}

/// Every generated schema as (file name, text).
pub fn generated() -> Vec<(&'static str, String)> {
    GENERATED.iter().map(|g| (g.file, render(g))).collect()
}

/// A schema of `T` from its serialised default: objects with exactly the default's keys, each leaf with its
/// JSON type and the default value. For types whose modules carry no schema derive (see the module doc).
pub fn from_default<T: Default + Serialize>(_: &mut SchemaGenerator) -> Schema {
    let v = serde_json::to_value(T::default()).unwrap_or(Value::Null);
    Schema::try_from(shape(&v)).unwrap_or_else(|_| Schema::from(true))
}

fn shape(v: &Value) -> Value {
    match v {
        Value::Object(m) => json!({
            "type": "object",
            "additionalProperties": false,
            "properties": m.iter().map(|(k, x)| (k.clone(), shape(x))).collect::<Map<_, _>>(),
            "default": v,
        }),
        Value::Number(n) if n.is_f64() => json!({ "type": "number", "default": v }),
        Value::Number(_) => json!({ "type": "integer", "default": v }),
        Value::Bool(_) => json!({ "type": "boolean", "default": v }),
        Value::String(_) => json!({ "type": "string", "default": v }),
        Value::Array(_) => json!({ "type": "array", "default": v }),
        // An optional setting without default: any value of the key's type (checked at load).
        Value::Null => json!({}),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn committed_schemas_are_the_generated_ones() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(SCHEMA_DIR);
        let write = std::env::var_os("NDRISK_WRITE_SCHEMAS").is_some();
        let mut stale = Vec::new();
        for (file, text) in generated() {
            let p = dir.join(file);
            if write {
                std::fs::write(&p, &text).unwrap();
            } else if std::fs::read_to_string(&p).ok().as_deref() != Some(text.as_str()) {
                stale.push(file);
            }
        }
        assert!(
            stale.is_empty(),
            "{stale:?} differ from the schemas the types give: run `NDRISK_WRITE_SCHEMAS=1 cargo test --lib schema::` \
             and commit data-schema/"
        );
    }

    #[test]
    fn default_shape_lists_keys_types_and_defaults() {
        #[derive(Default, Serialize)]
        struct S {
            a: f64,
            n: u32,
            on: bool,
            inner: Inner,
        }
        #[derive(Default, Serialize)]
        struct Inner {
            name: String,
        }
        let s = from_default::<S>(&mut SchemaGenerator::default()).to_value();
        assert_eq!(s["additionalProperties"], json!(false));
        assert_eq!(s["properties"]["a"]["type"], json!("number"));
        assert_eq!(s["properties"]["n"]["type"], json!("integer"));
        assert_eq!(s["properties"]["on"]["type"], json!("boolean"));
        assert_eq!(s["properties"]["inner"]["properties"]["name"]["type"], json!("string"));
        assert_eq!(s["properties"]["inner"]["additionalProperties"], json!(false));
    }
}
