//! [`Mapping`]: read a team's own CSV columns or MCAP topics and fields without converting them first.
//!
//! ```toml
//! [ego]
//! file = "can.csv"            # CSV file in the trip folder (default ego.csv)
//! topic = "/vehicle/can"      # MCAP topic (default /ego)
//! [ego.fields]                # canonical name = source name
//! t = "timestamp"
//! speed = "VehicleSpeed"
//! [ego.units]                 # canonical name = unit of the source values
//! t = "ms"
//! speed = "km/h"
//! [ego.scale]                 # canonical name = extra factor (after the unit)
//! brake_pressure = 0.01
//! [targets]
//! array = "objects"           # MCAP: field holding a frame's target array (default "targets")
//! [classes]                   # source class name (or integer code) = canonical class
//! "Passenger Car" = "car"
//! ```
//!
//! Foreign MCAP (ROS 2 CDR, nested JSON): fields are dotted paths into the decoded message (`twist.linear.x`),
//! `time` names a stamp field (`header.stamp`: `{sec, nanosec}`, `{seconds, nanos}` or float seconds; default
//! the message's `log_time`), and an ego/lanes field may come from another topic
//! (`accel = { topic = "/imu", field = "linear_acceleration.x", time = "header.stamp" }`), aligned onto the
//! channel's rows by the nearest sample within `align_tolerance_s` (default 0.15 s).
//!
//! SI value = source value × unit factor × scale. The schema is `data-schema/mapping.schema.json`.

pub mod presets;

use super::channels::{Channel, Kind};
use super::error::IngestError;
use super::trip::TargetClass;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// A field given as a table: from another MCAP topic, a sum or norm of several fields, a flag from a number.
///
/// Exactly one of `field`, `sum`, `norm` says what is read; `topic` (ego and lanes columns other than `t`) takes
/// it from another topic, aligned onto the channel's rows; `above` turns a number into a flag (`value > above`);
/// `offset` is added to a number (before the unit). MCAP only.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldSpec {
    /// Another topic (default: the channel's own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub topic: Option<String>,
    /// Dotted path into the messages.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// Sum of dotted paths times their factors (`{ "position.x" = 1.0, "size.x" = -0.5 }`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sum: Option<BTreeMap<String, f64>>,
    /// Euclidean norm of the values at these paths (a speed from a velocity vector).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub norm: Option<Vec<String>>,
    /// Added to the number (source units).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    /// Flag columns: the flag is `value > above` (a pedal position or pressure as a brake switch).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub above: Option<f64>,
    /// With `topic`: dotted path to that topic's stamp (default: the message's `log_time`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
}

impl FieldSpec {
    /// What the spec reads, for messages (`position.x`, `sum(position.x*1, size.x*-0.5)`, `norm(v.x, v.y)`).
    pub fn describe(&self) -> String {
        if let Some(f) = &self.field {
            return f.clone();
        }
        if let Some(s) = &self.sum {
            let terms: Vec<String> = s.iter().map(|(p, k)| format!("{p}*{k}")).collect();
            return format!("sum({})", terms.join(", "));
        }
        format!("norm({})", self.norm.as_deref().unwrap_or_default().join(", "))
    }
}

/// Where a canonical column comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum FieldSource {
    /// A column (CSV) or dotted field path (MCAP) of the channel's own file or topic.
    Path(String),
    /// A field of another MCAP topic, a sum or norm of fields, or a flag from a number ([`FieldSpec`]).
    Spec(FieldSpec),
}

impl FieldSource {
    /// The column name or field path (for a sum or norm: its description).
    pub fn path(&self) -> String {
        match self {
            Self::Path(p) => p.clone(),
            Self::Spec(s) => s.describe(),
        }
    }

    /// The other topic this field comes from.
    pub fn topic(&self) -> Option<&str> {
        match self {
            Self::Path(_) => None,
            Self::Spec(s) => s.topic.as_deref(),
        }
    }
}

/// Default of [`Mapping::align_tolerance_s`], the same as `ingest.align_tolerance_s`.
pub const DEFAULT_ALIGN_TOLERANCE_S: f64 = 0.15;

/// Renames and unit scales of one channel.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelMapping {
    /// CSV file name inside the trip folder.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// MCAP topic.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub topic: Option<String>,
    /// Targets only: MCAP field (dotted path) holding a frame's target array.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub array: Option<String>,
    /// MCAP: dotted path to the message's time stamp (default: the field `fields.t` names, default `t`, when the
    /// message has it, else the message's `log_time`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
    /// Canonical column → source column / field path, or a field of another topic.
    pub fields: BTreeMap<String, FieldSource>,
    /// Canonical column → unit of the source values (see [`unit_factor`]).
    pub units: BTreeMap<String, String>,
    /// Canonical column → extra factor.
    pub scale: BTreeMap<String, f64>,
}

/// The whole mapping file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mapping {
    /// Ego channel.
    pub ego: ChannelMapping,
    /// Targets channel.
    pub targets: ChannelMapping,
    /// Lanes channel.
    pub lanes: ChannelMapping,
    /// Source class name or integer code → canonical class.
    pub classes: BTreeMap<String, TargetClass>,
    /// Fields from other topics are taken from the nearest sample within this many seconds (default 0.15).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub align_tolerance_s: Option<f64>,
}

/// Factor from a source unit to the SI unit of the column (`None` for an unknown unit).
pub fn unit_factor(unit: &str) -> Option<f64> {
    Some(match unit {
        "1" | "s" | "m/s" | "m/s^2" | "m/s2" | "rad" | "rad/s" | "m" | "bar" => 1.0,
        "ms" => 1e-3,
        "us" => 1e-6,
        "ns" => 1e-9,
        "km/h" | "kph" => 1.0 / 3.6,
        "mph" => 0.44704,
        "g" => 9.80665,
        "deg" | "deg/s" => std::f64::consts::PI / 180.0,
        "cm" => 0.01,
        "mm" => 0.001,
        "ft" => 0.3048,
        "kPa" => 0.01,
        "MPa" => 10.0,
        "psi" => 0.068_947_572_931_683_6,
        _ => return None,
    })
}

/// Checks one field table: one of `field`/`sum`/`norm`, `topic` only for ego/lanes columns other than `t`,
/// `above` only on flags, `sum`/`norm`/`offset` only on numbers.
fn check_spec(ch: Channel, k: &str, spec: &FieldSpec) -> Result<(), String> {
    let kind = ch.column_index(k).map(|i| ch.columns()[i].kind);
    let given = [spec.field.is_some(), spec.sum.is_some(), spec.norm.is_some()].iter().filter(|b| **b).count();
    if given != 1 {
        return Err("give exactly one of `field`, `sum`, `norm`".into());
    }
    if spec.topic.is_some() && (ch == Channel::Targets || k == "t") {
        return Err("a field from another topic applies to ego and lanes columns other than `t`".into());
    }
    if spec.time.is_some() && spec.topic.is_none() {
        return Err("`time` applies to a field from another topic (the channel's own stamp is `[..] time`)".into());
    }
    if spec.above.is_some() && kind != Some(Kind::Bool) {
        return Err("`above` makes a 0/1 flag from a number and applies to flag columns only".into());
    }
    if (spec.sum.is_some() || spec.norm.is_some() || spec.offset.is_some()) && kind != Some(Kind::F64) {
        return Err("`sum`, `norm` and `offset` apply to numeric columns only".into());
    }
    if spec.norm.as_ref().is_some_and(Vec::is_empty) || spec.sum.as_ref().is_some_and(BTreeMap::is_empty) {
        return Err("`sum` and `norm` need at least one path".into());
    }
    let finite = |x: &f64| x.is_finite();
    if !spec.above.iter().chain(spec.offset.iter()).chain(spec.sum.iter().flat_map(|m| m.values())).all(finite) {
        return Err("`above`, `offset` and `sum` factors must be finite numbers".into());
    }
    Ok(())
}

impl Mapping {
    /// Parses and checks a mapping from TOML text; `origin` names it in messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, IngestError> {
        let m: Mapping =
            toml::from_str(text).map_err(|e| IngestError::Mapping { file: origin.into(), message: e.to_string() })?;
        m.check(origin)?;
        Ok(m)
    }

    /// Reads and checks a mapping file, or the shipped preset a path `preset:NAME` names ([`self::presets`]).
    pub fn load(path: &Path) -> Result<Self, IngestError> {
        if let Some(name) = path.to_str().and_then(self::presets::preset_name) {
            return self::presets::preset(name);
        }
        let mut text = String::new();
        std::io::Read::read_to_string(&mut super::open_regular(path, "mapping")?, &mut text)
            .map_err(|e| IngestError::io(path.display(), e))?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The mapping of one channel.
    pub fn channel(&self, ch: Channel) -> &ChannelMapping {
        match ch {
            Channel::Ego => &self.ego,
            Channel::Targets => &self.targets,
            Channel::Lanes => &self.lanes,
        }
    }

    /// Checks that every key names a canonical column and every unit is known.
    pub fn check(&self, origin: &str) -> Result<(), IngestError> {
        let bad = |message: String| Err(IngestError::Mapping { file: origin.into(), message });
        for ch in Channel::ALL {
            let cm = self.channel(ch);
            let keys = cm.fields.keys().chain(cm.units.keys()).chain(cm.scale.keys());
            for k in keys {
                if ch.column_index(k).is_none() {
                    let known: Vec<&str> = ch.columns().iter().map(|c| c.name).collect();
                    return bad(format!("[{}] `{k}` is not a column (known: {})", ch.name(), known.join(", ")));
                }
            }
            for k in cm.units.keys().chain(cm.scale.keys()) {
                let kind = ch.column_index(k).map(|i| ch.columns()[i].kind);
                if let Some(kind @ (Kind::Bool | Kind::I64 | Kind::Class)) = kind {
                    let what = match kind {
                        Kind::Bool => "a 0/1 flag",
                        Kind::I64 => "an integer id",
                        _ => "a class name",
                    };
                    let table = if cm.units.contains_key(k) { "units" } else { "scale" };
                    return bad(format!(
                        "[{}.{table}] {k}: `{k}` is {what}, not a measurement; units and scale apply to numeric \
                         columns only",
                        ch.name()
                    ));
                }
            }
            for (k, u) in &cm.units {
                if unit_factor(u).is_none() {
                    return bad(format!("[{}.units] {k} = {u:?} is not a known unit", ch.name()));
                }
            }
            for (k, s) in &cm.scale {
                if !s.is_finite() || *s == 0.0 {
                    return bad(format!("[{}.scale] {k} = {s} must be a finite non-zero number", ch.name()));
                }
            }
            if cm.array.is_some() && ch != Channel::Targets {
                return bad(format!("[{}] `array` applies to targets only", ch.name()));
            }
            for (k, f) in &cm.fields {
                if let FieldSource::Spec(spec) = f {
                    check_spec(ch, k, spec).or_else(|m| bad(format!("[{}.fields] {k}: {m}", ch.name())))?;
                }
            }
        }
        if let Some(tol) = self.align_tolerance_s
            && !(tol.is_finite() && tol >= 0.0)
        {
            return bad(format!("align_tolerance_s = {tol} must be a finite number >= 0"));
        }
        Ok(())
    }

    /// Tolerance for aligning fields of other topics (s).
    pub fn align_tolerance(&self) -> f64 {
        self.align_tolerance_s.unwrap_or(DEFAULT_ALIGN_TOLERANCE_S)
    }
}

impl ChannelMapping {
    /// Source name of a canonical column.
    pub fn source_name<'a>(&'a self, canonical: &'a str) -> std::borrow::Cow<'a, str> {
        match self.fields.get(canonical) {
            None => std::borrow::Cow::Borrowed(canonical),
            Some(FieldSource::Path(p)) => std::borrow::Cow::Borrowed(p),
            Some(f) => std::borrow::Cow::Owned(f.path()),
        }
    }

    /// Factor turning source values of a canonical column into SI (1.0 when not mapped).
    pub fn factor(&self, canonical: &str) -> f64 {
        let u = self.units.get(canonical).and_then(|u| unit_factor(u)).unwrap_or(1.0);
        let s = self.scale.get(canonical).copied().unwrap_or(1.0);
        u * s
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn parses_example_and_scales() {
        let text = r#"
[ego]
file = "can.csv"
[ego.fields]
speed = "VehicleSpeed"
[ego.units]
speed = "km/h"
t = "ms"
[targets]
array = "objects"
[classes]
"Passenger Car" = "car"
"#;
        let m = Mapping::from_toml_str(text, "m.toml").unwrap();
        assert_eq!(m.ego.source_name("speed"), "VehicleSpeed");
        assert_eq!(m.ego.source_name("t"), "t");
        assert!((m.ego.factor("speed") * 36.0 - 10.0).abs() < 1e-12);
        assert_eq!(m.ego.factor("t"), 1e-3);
        assert_eq!(m.classes["Passenger Car"], TargetClass::Car);
    }

    #[test]
    fn rejects_unknown_column_unit_and_key() {
        let e = Mapping::from_toml_str("[ego.fields]\nsped = \"x\"\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("m.toml") && e.contains("sped"), "{e}");
        let e = Mapping::from_toml_str("[ego.units]\nspeed = \"furlong\"\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("furlong"), "{e}");
        let e = Mapping::from_toml_str("[ego]\nfiel = \"x\"\n", "m.toml").unwrap_err().to_string();
        assert!(e.contains("fiel"), "{e}");
    }

    /// The schema's unit list is exactly the units [`unit_factor`] knows.
    #[test]
    fn schema_units_are_known() {
        let v: serde_json::Value = serde_json::from_str(super::super::channels::MAPPING_SCHEMA).unwrap();
        let units = v["$defs"]["channel"]["properties"]["units"]["additionalProperties"]["enum"].as_array().unwrap();
        for u in units {
            let u = u.as_str().unwrap();
            assert!(unit_factor(u).is_some(), "{u}");
        }
        assert!(unit_factor("furlong").is_none());
    }

    #[test]
    fn field_tables_are_checked() {
        let ok = "[ego.fields]\nspeed = { norm = [\"v.x\", \"v.y\"] }\nbrake = { field = \"p\", above = 0.1 }\n\
                  accel = { topic = \"/imu\", field = \"a.x\", time = \"h.stamp\" }\n\
                  [targets.fields]\ndx = { sum = { \"p.x\" = 1.0, \"s.x\" = -0.5 }, offset = 0.2 }\n";
        let m = Mapping::from_toml_str(ok, "m.toml").unwrap();
        assert_eq!(m.ego.source_name("speed"), "norm(v.x, v.y)");
        assert_eq!(m.targets.source_name("dx"), "sum(p.x*1, s.x*-0.5)");
        for (text, needle) in [
            ("[ego.fields]\nspeed = { field = \"a\", norm = [\"b\"] }\n", "exactly one of"),
            ("[ego.fields]\nspeed = { offset = 1.0 }\n", "exactly one of"),
            ("[ego.fields]\nspeed = { field = \"a\", above = 1.0 }\n", "flag columns only"),
            ("[ego.fields]\nbrake = { sum = { a = 1.0 } }\n", "numeric columns only"),
            ("[ego.fields]\nspeed = { norm = [] }\n", "at least one path"),
            ("[ego.fields]\nspeed = { field = \"a\", time = \"h\" }\n", "`time` applies to a field from another"),
            ("[targets.fields]\ndx = { topic = \"/x\", field = \"a\" }\n", "another topic applies to ego and lanes"),
            ("[ego.fields]\nspeed = { field = \"a\", offset = nan }\n", "finite"),
        ] {
            let e = Mapping::from_toml_str(text, "m.toml").unwrap_err().to_string();
            assert!(e.starts_with("m.toml: mapping: ") && e.contains(needle), "{text}: {e}");
        }
    }

    #[test]
    fn units_on_flag_or_id_columns_are_errors() {
        for (text, needle) in [
            ("[ego.units]\nbrake = \"bar\"\n", "[ego.units] brake: `brake` is a 0/1 flag"),
            ("[targets.scale]\nid = 2.0\n", "[targets.scale] id: `id` is an integer id"),
            ("[targets.units]\nclass = \"m\"\n", "`class` is a class name"),
        ] {
            let e = Mapping::from_toml_str(text, "m.toml").unwrap_err().to_string();
            assert!(e.starts_with("m.toml: mapping: ") && e.contains(needle), "{e}");
        }
    }
}
