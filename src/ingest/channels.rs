//! The three channels of a trip ([`Channel`]: `ego`, `targets`, `lanes`) with their canonical columns, CSV file
//! names, MCAP topics, and the JSON Schemas of `data-schema/` (embedded, one source).
//!
//! [`Channel::columns`] is what the CSV and MCAP readers and writers use; a test checks it against the
//! embedded JSON Schema files so that the documentation, the files written and the code cannot drift apart.

/// JSON Schema of one `/ego` MCAP message (`data-schema/ego.schema.json`).
pub const EGO_SCHEMA: &str = include_str!("../../data-schema/ego.schema.json");
/// JSON Schema of one `/targets` MCAP message, one frame (`data-schema/targets.schema.json`).
pub const TARGETS_SCHEMA: &str = include_str!("../../data-schema/targets.schema.json");
/// JSON Schema of one `/lanes` MCAP message (`data-schema/lanes.schema.json`).
pub const LANES_SCHEMA: &str = include_str!("../../data-schema/lanes.schema.json");
/// JSON Schema of the CSV files' rows (`data-schema/csv.schema.json`).
pub const CSV_SCHEMA: &str = include_str!("../../data-schema/csv.schema.json");
/// JSON Schema of `trip.toml` (`data-schema/trip.schema.json`).
pub const TRIP_SCHEMA: &str = include_str!("../../data-schema/trip.schema.json");
/// JSON Schema of the mapping TOML (`data-schema/mapping.schema.json`).
pub const MAPPING_SCHEMA: &str = include_str!("../../data-schema/mapping.schema.json");
/// JSON Schema of the calibration TOML (`data-schema/calibration.schema.json`).
pub const CALIBRATION_SCHEMA: &str = include_str!("../../data-schema/calibration.schema.json");

/// Value type of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// 64-bit float; empty cell / JSON null = NaN.
    F64,
    /// 0/1 flag (also `true`/`false`).
    Bool,
    /// Integer.
    I64,
    /// Target class name.
    Class,
}

/// One canonical column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// Canonical name (CSV header, JSON field).
    pub name: &'static str,
    /// Value type.
    pub kind: Kind,
    /// Required in every trip.
    pub required: bool,
    /// SI unit (empty for dimensionless).
    pub unit: &'static str,
}

const fn col(name: &'static str, kind: Kind, required: bool, unit: &'static str) -> Column {
    Column { name, kind, required, unit }
}

/// Ego columns in file order.
pub const EGO_COLUMNS: &[Column] = &[
    col("t", Kind::F64, true, "s"),
    col("speed", Kind::F64, true, "m/s"),
    col("accel", Kind::F64, false, "m/s^2"),
    col("brake", Kind::Bool, false, ""),
    col("brake_pressure", Kind::F64, false, "bar"),
    col("yaw_rate", Kind::F64, false, "rad/s"),
    col("steer", Kind::F64, false, "rad"),
    col("adas", Kind::Bool, false, ""),
];

/// Target columns in file order.
pub const TARGET_COLUMNS: &[Column] = &[
    col("t", Kind::F64, true, "s"),
    col("id", Kind::I64, true, ""),
    col("class", Kind::Class, true, ""),
    col("dx", Kind::F64, true, "m"),
    col("dy", Kind::F64, true, "m"),
    col("vx_rel", Kind::F64, true, "m/s"),
    col("ax_rel", Kind::F64, false, "m/s^2"),
    col("width", Kind::F64, false, "m"),
    col("length", Kind::F64, false, "m"),
];

/// Lane columns in file order.
pub const LANE_COLUMNS: &[Column] = &[
    col("t", Kind::F64, true, "s"),
    col("left", Kind::F64, true, "m"),
    col("right", Kind::F64, true, "m"),
    col("quality", Kind::F64, false, ""),
];

/// The three channels of a trip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Channel {
    /// Ego CAN signals.
    Ego,
    /// Tracked targets.
    Targets,
    /// Lane lines.
    Lanes,
}

impl Channel {
    /// All channels.
    pub const ALL: [Channel; 3] = [Channel::Ego, Channel::Targets, Channel::Lanes];

    /// `ego`, `targets`, `lanes`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ego => "ego",
            Self::Targets => "targets",
            Self::Lanes => "lanes",
        }
    }
    /// Canonical CSV file name.
    pub fn csv_file(self) -> &'static str {
        match self {
            Self::Ego => "ego.csv",
            Self::Targets => "targets.csv",
            Self::Lanes => "lanes.csv",
        }
    }
    /// Canonical MCAP topic.
    pub fn topic(self) -> &'static str {
        match self {
            Self::Ego => "/ego",
            Self::Targets => "/targets",
            Self::Lanes => "/lanes",
        }
    }
    /// MCAP schema name.
    pub fn schema_name(self) -> &'static str {
        match self {
            Self::Ego => "ndrisk.Ego",
            Self::Targets => "ndrisk.TargetFrame",
            Self::Lanes => "ndrisk.Lanes",
        }
    }
    /// Embedded JSON Schema of one message.
    pub fn json_schema(self) -> &'static str {
        match self {
            Self::Ego => EGO_SCHEMA,
            Self::Targets => TARGETS_SCHEMA,
            Self::Lanes => LANES_SCHEMA,
        }
    }
    /// Columns in file order.
    pub fn columns(self) -> &'static [Column] {
        match self {
            Self::Ego => EGO_COLUMNS,
            Self::Targets => TARGET_COLUMNS,
            Self::Lanes => LANE_COLUMNS,
        }
    }
    /// Index of a canonical column.
    pub fn column_index(self, name: &str) -> Option<usize> {
        self.columns().iter().position(|c| c.name == name)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use serde_json::Value;

    fn props(v: &Value) -> (Vec<String>, Vec<String>) {
        let p = v["properties"].as_object().map(|o| o.keys().cloned().collect()).unwrap_or_default();
        let r = v["required"]
            .as_array()
            .map(|a| a.iter().filter_map(|x| x.as_str().map(String::from)).collect())
            .unwrap_or_default();
        (p, r)
    }

    fn check(schema: &Value, cols: &[Column], what: &str) {
        let (mut p, mut r) = props(schema);
        let mut names: Vec<String> = cols.iter().map(|c| c.name.to_string()).collect();
        let mut req: Vec<String> = cols.iter().filter(|c| c.required).map(|c| c.name.to_string()).collect();
        p.sort();
        r.sort();
        names.sort();
        req.sort();
        assert_eq!(p, names, "{what}: properties differ from the code's columns");
        assert_eq!(r, req, "{what}: required differs from the code's columns");
    }

    #[test]
    fn message_schemas_agree_with_columns() {
        let ego: Value = serde_json::from_str(EGO_SCHEMA).unwrap();
        check(&ego, EGO_COLUMNS, "ego.schema.json");
        let lanes: Value = serde_json::from_str(LANES_SCHEMA).unwrap();
        check(&lanes, LANE_COLUMNS, "lanes.schema.json");
        let frame: Value = serde_json::from_str(TARGETS_SCHEMA).unwrap();
        let (p, r) = props(&frame);
        assert_eq!(p, vec!["t".to_string(), "targets".to_string()]);
        assert_eq!(r, p);
        // A target inside a frame carries every target column but `t` (the frame's time).
        let item = &frame["properties"]["targets"]["items"];
        let cols: Vec<Column> = TARGET_COLUMNS.iter().copied().filter(|c| c.name != "t").collect();
        check(item, &cols, "targets.schema.json items");
    }

    #[test]
    fn csv_schema_agrees_with_columns() {
        let csv: Value = serde_json::from_str(CSV_SCHEMA).unwrap();
        check(&csv["$defs"]["ego_row"], EGO_COLUMNS, "csv ego_row");
        check(&csv["$defs"]["target_row"], TARGET_COLUMNS, "csv target_row");
        check(&csv["$defs"]["lane_row"], LANE_COLUMNS, "csv lane_row");
    }

    #[test]
    fn every_schema_is_json_with_an_id() {
        for (name, s) in [
            ("ego", EGO_SCHEMA),
            ("targets", TARGETS_SCHEMA),
            ("lanes", LANES_SCHEMA),
            ("csv", CSV_SCHEMA),
            ("trip", TRIP_SCHEMA),
            ("mapping", MAPPING_SCHEMA),
            ("calibration", CALIBRATION_SCHEMA),
        ] {
            let v: Value = serde_json::from_str(s).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(v["$schema"].is_string() && v["$id"].is_string(), "{name}");
        }
    }

    #[test]
    fn trip_schema_agrees_with_trip_meta() {
        let v: Value = serde_json::from_str(TRIP_SCHEMA).unwrap();
        let (mut p, r) = props(&v);
        p.sort();
        assert_eq!(p, ["driver", "id", "notes", "source", "vehicle"]);
        assert_eq!(r, ["id"]);
        assert_eq!(v["additionalProperties"], Value::Bool(false));
    }

    /// Every key the calibration type writes is in the schema, and the schema names no key the type lacks.
    #[test]
    fn calibration_schema_agrees_with_calibration_type() {
        let schema: Value = serde_json::from_str(CALIBRATION_SCHEMA).unwrap();
        let mut cal = takeover::Calibration::paper();
        let fit = takeover::calibration::Fit {
            n: 1,
            slope: 0.0,
            intercept: 0.0,
            se_slope: 0.0,
            t: 0.0,
            p: 1.0,
            r2: 0.0,
            durbin_watson: 2.0,
        };
        cal.fit = Some(takeover::calibration::Fits { ittc: fit, tm: fit });
        // With the per-driver tables of `calibrate --by driver` (schema_version 2).
        cal.schema_version = takeover::calibration::SCHEMA_VERSION_DRIVERS;
        cal.population_model = Some(takeover::calibration::PopulationModel {
            n_drivers: 1,
            a_ittc: 1.0,
            b_ittc: 0.0,
            se_a_ittc: 0.1,
            se_b_ittc: 0.01,
            tau_ittc: 0.2,
            sigma_ittc: 0.4,
            icc_ittc: 0.2,
            icc_ittc_ci: [0.1, 0.3],
            lrt_p_ittc: 0.01,
            a_tm: 0.5,
            b_tm: 0.0,
            se_a_tm: 0.1,
            se_b_tm: 0.01,
            tau_tm: 0.1,
            sigma_tm: 0.5,
            icc_tm: 0.04,
            icc_tm_ci: [0.0, 0.1],
            lrt_p_tm: 0.3,
        });
        let d = takeover::calibration::DriverThresholds {
            n_onsets: 3,
            ittc_offset: 0.1,
            ittc_offset_sd: 0.05,
            tm_offset: 0.0,
            tm_offset_sd: 0.05,
            intercept_p5: 0.5,
            intercept_p50: 1.2,
            intercept_p95: 1.8,
            tm_pr1: 1.4,
            tm_pr2: 0.5,
            tm_pr3: 0.0,
        };
        cal.drivers.insert("d1".into(), d);
        let toml_text = cal.to_toml_string().unwrap();
        let as_json: Value = serde_json::to_value(toml::from_str::<toml::Value>(&toml_text).unwrap()).unwrap();
        fn walk(root: &Value, schema: &Value, value: &Value, path: &str) {
            let Some(obj) = value.as_object() else { return };
            let schema = match schema["$ref"].as_str().and_then(|r| r.strip_prefix("#/$defs/")) {
                Some(name) => &root["$defs"][name],
                None => schema,
            };
            if schema["properties"].is_null() && schema["additionalProperties"].is_object() {
                // A map (drivers by id): every value against the one schema.
                for (k, v) in obj {
                    walk(root, &schema["additionalProperties"], v, &format!("{path}.{k}"));
                }
                return;
            }
            let props = schema["properties"].as_object().unwrap_or_else(|| panic!("{path}: no properties"));
            let mut a: Vec<&String> = obj.keys().collect();
            let mut b: Vec<&String> = props.keys().collect();
            a.sort();
            b.sort();
            assert_eq!(a, b, "calibration schema at {path}");
            for (k, v) in obj {
                walk(root, &props[k], v, &format!("{path}.{k}"));
            }
        }
        walk(&schema, &schema, &as_json, "$");
    }
}
