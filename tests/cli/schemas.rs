//! Every file the fixture pipeline writes matches its schema in `data-schema/` (issue 16, "Must show: JSON
//! Schemas for every file the tool reads or writes, and a test validating each written file against its schema"):
//! - one `ndrisk run` on the bundled fixture (simulation and replay included);
//! - every JSON file is validated with the `boon` validator against its schema, every TOML file as the JSON
//!   object it parses to; the pipeline config of the committed fixture (fixtures/synth.toml) too;
//! - every CSV and Parquet file has exactly the columns of its table in `tables.schema.json`, in that order, and
//!   every cell has the column's type (numbers, integers, enums, empty only where the schema allows null);
//! - a file the test cannot map to a schema fails it, so a new output needs a schema.

use crate::{exit, ndrisk, ndrisk_reproducible, repo, s};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn schema_dir() -> PathBuf {
    repo().join("data-schema")
}

fn load_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display())))
        .unwrap_or_else(|e| panic!("{} is not JSON: {e}", p.display()))
}

/// A TOML file as the JSON object it parses to.
fn load_toml(p: &Path) -> Value {
    let t: toml::Value = toml::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    serde_json::to_value(t).unwrap()
}

/// Validates `instance` (from `file`) against `data-schema/<schema>`.
fn validate(schema: &str, instance: &Value, file: &Path) {
    let mut schemas = boon::Schemas::new();
    let mut c = boon::Compiler::new();
    let doc = load_json(&schema_dir().join(schema));
    let url = doc["$id"].as_str().unwrap().to_string();
    c.add_resource(&url, doc).unwrap();
    let idx = c.compile(&url, &mut schemas).unwrap_or_else(|e| panic!("schema {schema} does not compile: {e:#}"));
    if let Err(e) = schemas.validate(instance, idx) {
        panic!("{} does not match {schema}:\n{e:#}", file.display());
    }
}

/// The schema of a written JSON/TOML file, by its name.
fn document_schema(rel: &str) -> Option<&'static str> {
    let name = rel.rsplit('/').next().unwrap_or(rel);
    Some(match (rel, name) {
        ("summary.json", _) => "run-summary.schema.json",
        ("events/summary.json", _) => "extract-summary.schema.json",
        ("events/manifest.json", _) => "extract-manifest.schema.json",
        ("simulate/summary.json", _) => "simulate-summary.schema.json",
        (_, "metrics.json") if rel.starts_with("simulate/") => "simulate-metrics.schema.json",
        (_, "calibration.report.json") => "calibration-report.schema.json",
        (_, "roc_summary.json") => "roc-summary.schema.json",
        (_, "replay_summary.json") => "replay-summary.schema.json",
        (_, "controller.toml") if rel.contains("replay") => "controller-settings.schema.json",
        (_, "alarms_summary.json") => "alarms-summary.schema.json",
        (_, "calibration.toml" | "paper-calibration.toml") => "calibration.schema.json",
        (_, ".ndrisk-set") => "output-set-marker.schema.json",
        _ => return None,
    })
}

/// The `tables.schema.json` definition of a written table, by its name.
fn table_def(name: &str) -> Option<&'static str> {
    Some(match name {
        "events.csv" | "events.parquet" => "event_row",
        "onsets.csv" => "onset_row",
        "series.parquet" => "series_row",
        "roc.csv" => "roc_row",
        "replay.csv" => "replay_row",
        "alarms.csv" => "alarm_row",
        "trace.csv" | "trace_online.csv" => "trace_row",
        "truth.csv" => "truth_row",
        "truth_drivers.csv" => "truth_driver_row",
        "warnings.csv" => "warning_row",
        _ => return None,
    })
}

/// A column's type in a table definition: the JSON types and (for enums) the allowed values.
struct ColumnType {
    types: Vec<String>,
    values: Option<Vec<Value>>,
}

fn column_types(tables: &Value, def: &str) -> Vec<(String, ColumnType)> {
    let d = &tables["$defs"][def];
    let resolve = |v: &Value| -> Value {
        match v.get("$ref").and_then(Value::as_str) {
            Some(r) => tables["$defs"][r.trim_start_matches("#/$defs/")].clone(),
            None => v.clone(),
        }
    };
    d["required"]
        .as_array()
        .unwrap_or_else(|| panic!("table {def} lists no columns"))
        .iter()
        .map(|c| {
            let name = c.as_str().unwrap().to_string();
            let p = resolve(&d["properties"][&name]);
            let types = match &p["type"] {
                Value::String(t) => vec![t.clone()],
                Value::Array(a) => a.iter().map(|t| t.as_str().unwrap().to_string()).collect(),
                _ => vec![],
            };
            (name, ColumnType { types, values: p.get("enum").and_then(Value::as_array).cloned() })
        })
        .collect()
}

/// Whether one CSV cell has the column's type.
fn cell_ok(cell: &str, t: &ColumnType) -> bool {
    if let Some(values) = &t.values {
        return values.iter().any(|v| match v {
            Value::String(s) => s == cell,
            Value::Number(n) => n.to_string() == cell,
            _ => false,
        });
    }
    if cell.is_empty() {
        return t.types.iter().any(|x| x == "null");
    }
    t.types.iter().any(|x| match x.as_str() {
        "number" => cell.parse::<f64>().is_ok(),
        "integer" => cell.parse::<i64>().is_ok(),
        "string" => true,
        _ => false,
    })
}

fn check_csv(path: &Path, cols: &[(String, ColumnType)]) -> usize {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let want: Vec<&str> = cols.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(header, want, "{}: columns", path.display());
    let mut n = 0;
    for (k, rec) in r.records().enumerate() {
        let rec = rec.unwrap();
        for ((name, t), cell) in cols.iter().zip(rec.iter()) {
            assert!(
                cell_ok(cell, t),
                "{} row {}: column {name} = {cell:?} is not of type {:?}",
                path.display(),
                k + 1,
                t.types
            );
        }
        n += 1;
    }
    n
}

fn check_parquet(path: &Path, cols: &[(String, ColumnType)]) -> usize {
    use parquet::basic::{LogicalType, Type as Physical};
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let r = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
    let descr = r.metadata().file_metadata().schema_descr_ptr();
    let names: Vec<String> = descr.columns().iter().map(|c| c.name().to_string()).collect();
    let want: Vec<&str> = cols.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, want, "{}: columns", path.display());
    for (c, (name, t)) in descr.columns().iter().zip(cols) {
        let json_type = match (c.physical_type(), c.logical_type_ref()) {
            (Physical::DOUBLE | Physical::FLOAT, _) => "number",
            (Physical::INT32 | Physical::INT64, _) => "integer",
            (Physical::BYTE_ARRAY, Some(LogicalType::String)) => "string",
            (p, l) => panic!("{}: column {name} is {p:?} {l:?}, not a type tables.schema.json knows", path.display()),
        };
        let is_enum = t.values.is_some();
        assert!(
            t.types.iter().any(|x| x == json_type) || (is_enum && json_type == "string"),
            "{}: column {name} is {json_type}, the schema says {:?}",
            path.display(),
            t.types
        );
    }
    let mut n = 0;
    for row in r.get_row_iter(None).unwrap() {
        let row = row.unwrap();
        for ((name, field), (_, t)) in row.get_column_iter().zip(cols) {
            match field {
                Field::Null => assert!(
                    t.types.iter().any(|x| x == "null"),
                    "{}: column {name} has nulls, the schema allows none",
                    path.display()
                ),
                Field::Str(v) => {
                    if let Some(values) = &t.values {
                        assert!(
                            values.iter().any(|x| x.as_str() == Some(v.as_str())),
                            "{}: column {name} = {v:?} not in {values:?}",
                            path.display()
                        );
                    }
                }
                _ => {}
            }
        }
        n += 1;
    }
    n
}

fn files(dir: &Path, root: &Path, out: &mut Vec<(String, PathBuf)>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, root, out);
        } else {
            let rel = p
                .strip_prefix(root)
                .unwrap()
                .components()
                .map(|c| c.as_os_str().to_string_lossy())
                .collect::<Vec<_>>()
                .join("/");
            out.push((rel, p));
        }
    }
}

#[test]
fn every_file_of_the_fixture_run_matches_its_schema() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    exit(&ndrisk_reproducible(&["run", "--out", &s(&out)]), 0, "run on the fixture");
    let tables = load_json(&schema_dir().join("tables.schema.json"));
    let mut all = Vec::new();
    files(&out, &out, &mut all);
    all.sort();
    let (mut documents, mut table_rows, mut unmapped) = (0, Vec::new(), Vec::new());
    for (rel, p) in &all {
        let name = rel.rsplit('/').next().unwrap();
        let ext = if name == ".ndrisk-set" { "toml" } else { name.rsplit('.').next().unwrap() };
        match ext {
            "json" | "toml" => match document_schema(rel) {
                Some(schema) => {
                    let v = if ext == "json" { load_json(p) } else { load_toml(p) };
                    validate(schema, &v, p);
                    documents += 1;
                }
                None => unmapped.push(rel.clone()),
            },
            "csv" | "parquet" => match table_def(name) {
                Some(def) => {
                    let cols = column_types(&tables, def);
                    let n = if ext == "csv" { check_csv(p, &cols) } else { check_parquet(p, &cols) };
                    table_rows.push((rel.clone(), n));
                }
                None => unmapped.push(rel.clone()),
            },
            // Figures and the report page: images and HTML, no data schema.
            "svg" | "png" | "html" => {}
            _ => unmapped.push(rel.clone()),
        }
    }
    assert!(unmapped.is_empty(), "files without a schema: {unmapped:?}");
    // The run wrote every kind of file (so the checks above ran on each).
    assert!(documents >= 9, "{documents} JSON/TOML files checked");
    for t in [
        "events/events.parquet",
        "events/events.csv",
        "events/onsets.csv",
        "events/series.parquet",
        "roc.csv",
        "replay/replay.csv",
        "alarms/alarms.csv",
        "simulate/cut-in-1/trace.csv",
    ] {
        let n = table_rows.iter().find(|(r, _)| r == t).map(|(_, n)| *n);
        assert!(n.is_some_and(|n| n > 0), "{t}: {n:?} rows checked");
    }
}

#[test]
fn the_committed_configs_and_calibrations_match_their_schemas() {
    let cfg = repo().join("fixtures/synth.toml");
    validate("pipeline-config.schema.json", &load_toml(&cfg), &cfg);
    let cal = repo().join("fixtures/calibration/paper.toml");
    validate("calibration.schema.json", &load_toml(&cal), &cal);
    // And the schema refuses what the loader refuses: an unknown key.
    let mut bad = load_toml(&cfg);
    bad["synth"]["no_such_key"] = Value::from(1);
    let mut schemas = boon::Schemas::new();
    let mut c = boon::Compiler::new();
    let doc = load_json(&schema_dir().join("pipeline-config.schema.json"));
    let url = doc["$id"].as_str().unwrap().to_string();
    c.add_resource(&url, doc).unwrap();
    let idx = c.compile(&url, &mut schemas).unwrap();
    assert!(schemas.validate(&bad, idx).is_err(), "an unknown key must not validate");
}

#[test]
fn help_points_at_a_schema_that_exists() {
    let out = ndrisk(&["--help"]);
    let help = String::from_utf8_lossy(&out.stdout);
    let named: Vec<&str> = help
        .split(|c: char| c.is_whitespace() || c == '(' || c == ')' || c == ';' || c == ',')
        .filter(|w| w.starts_with("data-schema/"))
        .collect();
    assert!(!named.is_empty(), "--help names no schema:\n{help}");
    for n in named {
        assert!(repo().join(n).is_file(), "--help names {n}, which does not exist");
    }
}
