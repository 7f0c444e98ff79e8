//! Thresholds a calibration could not estimate (schema version 3, `[not_estimable]`).
//!
//! The 5th and 95th percentiles (eq. 4's `intercept_p5` / `intercept_p95`, eq. 6's `tm_pr1` = Q₀.₉₅ and
//! `tm_pr3` = Q₀.₀₅ of TM) need at least [`MIN_PERCENTILE_ONSETS`] = 20 dangerous onsets: with n onsets the
//! expected number below the population's 5th percentile is 0.05·n, below one for n < 20, so the sample holds on
//! average no onset beyond that percentile and its type-7 "5th percentile" is an interpolation between the two
//! most extreme onsets (for n ≤ 20, h = 1 + 0.05·(n − 1) < 2) — the sample minimum, not a 5th percentile. The 50th
//! percentiles are estimable from the 3 onsets a regression needs.
//!
//! `ndrisk calibrate` with fewer onsets **omits** those keys from their tables and names them in
//! `[not_estimable]` (TOML has no portable NaN; a key that is absent cannot be read as a number by a reader that
//! does not know this section):
//!
//! ```toml
//! [not_estimable]
//! min_onsets = 20
//! onsets = 12
//! reason = "12 dangerous onsets < 20: ..."
//! obvious_risk = ["intercept_p5", "intercept_p95"]
//! potential_risk = ["tm_pr1", "tm_pr3"]
//! drivers = ["intercept_p5", "intercept_p95", "tm_pr1", "tm_pr3"]   # omitted from every [drivers."<id>"]
//! ```
//!
//! **What this crate does with such a file: it falls back to named defaults and says so.**
//! [`crate::Calibration::load`] / [`crate::Calibration::from_toml_str`] fill each omitted key with its fallback
//! ([`fallback_value`]) and [`crate::Calibration::fallbacks`] lists them (key, value used, why) for the caller to
//! log; a caller that must not run on fallbacks calls [`crate::Calibration::require_estimable`], which refuses the
//! file with [`crate::CalibrationError::NotEstimable`] naming the keys. Fallbacks:
//! - population (`[obvious_risk]`, `[potential_risk]`): the paper's value of that key
//!   ([`crate::Calibration::paper`]: c₅ = 0.49, c₉₅ = 1.73 s⁻¹, PR1 = 1.4 s, PR3 = 0 s), moved to the file's
//!   50th-percentile threshold where it would cross it (so p5 ≤ p50 ≤ p95 and PR1 ≥ PR2 ≥ PR3 hold);
//! - a driver's: the population's threshold (itself perhaps a fallback) shifted by the driver's 50th-percentile
//!   offset (c₅,ᵢ = c₅ + (c₅₀,ᵢ − c₅₀), PR1ᵢ = PR1 + (PR2ᵢ − PR2)).
//!
//! In memory the fields hold the fallback values (a [`crate::Calibration`] is always usable); writing the file
//! omits them again, so a file round-trips.

use crate::calibration::{Calibration, CalibrationError};
use serde::{Deserialize, Serialize};

/// Fewest dangerous onsets for a 5th or 95th percentile threshold (module docs: 0.05·n ≥ 1).
pub const MIN_PERCENTILE_ONSETS: usize = 20;

/// The keys of `[obvious_risk]` that can be not estimable.
pub const OBVIOUS_RISK_KEYS: [&str; 2] = ["intercept_p5", "intercept_p95"];
/// The keys of `[potential_risk]` that can be not estimable.
pub const POTENTIAL_RISK_KEYS: [&str; 2] = ["tm_pr1", "tm_pr3"];
/// The keys of a `[drivers."<id>"]` table that can be not estimable.
pub const DRIVER_KEYS: [&str; 4] = ["intercept_p5", "intercept_p95", "tm_pr1", "tm_pr3"];

/// `[not_estimable]`: which percentile thresholds the data could not give (module docs).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct NotEstimable {
    /// The minimum of onsets a 5th/95th percentile needs ([`MIN_PERCENTILE_ONSETS`]).
    pub min_onsets: u64,
    /// Onsets the calibration had (the population's; the driver model's for `drivers`).
    pub onsets: u64,
    /// Why, in words.
    pub reason: String,
    /// Keys omitted from `[obvious_risk]` (of [`OBVIOUS_RISK_KEYS`]).
    #[serde(default)]
    pub obvious_risk: Vec<String>,
    /// Keys omitted from `[potential_risk]` (of [`POTENTIAL_RISK_KEYS`]).
    #[serde(default)]
    pub potential_risk: Vec<String>,
    /// Keys omitted from every `[drivers."<id>"]` table (of [`DRIVER_KEYS`]).
    #[serde(default)]
    pub drivers: Vec<String>,
}

/// One threshold the controller runs on that the data did not give.
#[derive(Debug, Clone, PartialEq)]
pub struct Fallback {
    /// Dotted key, e.g. `obvious_risk.intercept_p5` or `drivers.d01.tm_pr1`.
    pub key: String,
    /// The value used.
    pub value: f64,
    /// Where the value comes from.
    pub source: &'static str,
}

/// The paper's value of a population key, moved to `mid` where it would cross it (`low`: a lower threshold).
fn clamp_to_mid(paper: f64, mid: f64, below: bool) -> f64 {
    if below { paper.min(mid) } else { paper.max(mid) }
}

/// The fallback of population key `section.key` for `cal` (module docs); `None` for a key that cannot be
/// not estimable.
pub fn fallback_value(cal: &Calibration, section: &str, key: &str) -> Option<f64> {
    let p = Calibration::paper();
    let (o, t) = (&cal.obvious_risk, &cal.potential_risk);
    Some(match (section, key) {
        ("obvious_risk", "intercept_p5") => clamp_to_mid(p.obvious_risk.intercept_p5, o.intercept_p50, true),
        ("obvious_risk", "intercept_p95") => clamp_to_mid(p.obvious_risk.intercept_p95, o.intercept_p50, false),
        // TM: PR1 is the upper threshold, PR3 the lower.
        ("potential_risk", "tm_pr1") => clamp_to_mid(p.potential_risk.tm_pr1, t.tm_pr2, false),
        ("potential_risk", "tm_pr3") => clamp_to_mid(p.potential_risk.tm_pr3, t.tm_pr2, true),
        _ => return None,
    })
}

const POPULATION_SOURCE: &str =
    "the paper's value (Calibration::paper), moved to the 50th-percentile threshold where it would cross it";
const DRIVER_SOURCE: &str = "the population's threshold shifted by the driver's 50th-percentile offset";

fn parse_error(origin: &str, message: String) -> CalibrationError {
    CalibrationError::Parse { path: origin.into(), message }
}

/// Fills the keys `[not_estimable]` names into `table` (the parsed file) with their fallbacks; an error when a
/// named key is also present, is not one that can be not estimable, or the file's version predates the section.
pub(crate) fn fill(table: &mut toml::Table, origin: &str) -> Result<(), CalibrationError> {
    let Some(ne) = table.get("not_estimable").cloned() else { return Ok(()) };
    let ne: NotEstimable =
        ne.try_into().map_err(|e: toml::de::Error| parse_error(origin, format!("[not_estimable]: {e}")))?;
    let version = table.get("schema_version").and_then(toml::Value::as_integer).unwrap_or(0);
    if version < i64::from(crate::calibration::SCHEMA_VERSION) {
        return Err(parse_error(
            origin,
            format!("[not_estimable] needs schema_version = {}", crate::calibration::SCHEMA_VERSION),
        ));
    }
    let allowed = [
        ("obvious_risk", &ne.obvious_risk, &OBVIOUS_RISK_KEYS[..]),
        ("potential_risk", &ne.potential_risk, &POTENTIAL_RISK_KEYS[..]),
    ];
    for (section, keys, ok) in allowed {
        for key in keys {
            if !ok.contains(&key.as_str()) {
                return Err(parse_error(
                    origin,
                    format!("[not_estimable] {section} names {key:?}, which is not one of {ok:?}"),
                ));
            }
            let sec = table.get(section).and_then(toml::Value::as_table);
            if sec.is_some_and(|s| s.contains_key(key)) {
                return Err(parse_error(
                    origin,
                    format!("{section}.{key} is both given and listed in [not_estimable]"),
                ));
            }
        }
    }
    for key in &ne.drivers {
        if !DRIVER_KEYS.contains(&key.as_str()) {
            return Err(parse_error(
                origin,
                format!("[not_estimable] drivers names {key:?}, which is not one of {DRIVER_KEYS:?}"),
            ));
        }
    }
    // Population first (the drivers' fallbacks shift the population's thresholds), with placeholders so that
    // the 50th percentiles can be read from a typed view.
    for (section, keys) in [("obvious_risk", &ne.obvious_risk), ("potential_risk", &ne.potential_risk)] {
        let Some(sec) = table.get_mut(section).and_then(toml::Value::as_table_mut) else { continue };
        let mid_key = if section == "obvious_risk" { "intercept_p50" } else { "tm_pr2" };
        let mid = sec.get(mid_key).and_then(toml::Value::as_float);
        for key in keys {
            sec.insert(key.clone(), toml::Value::Float(mid.unwrap_or(0.0)));
        }
    }
    if let Some(drivers) = table.get_mut("drivers").and_then(toml::Value::as_table_mut) {
        for (id, d) in drivers.iter_mut() {
            let Some(d) = d.as_table_mut() else { continue };
            for key in &ne.drivers {
                if d.contains_key(key) {
                    return Err(parse_error(
                        origin,
                        format!("drivers.{id}.{key} is both given and listed in [not_estimable]"),
                    ));
                }
                d.insert(key.clone(), toml::Value::Float(0.0));
            }
        }
    }
    let placeholder: Calibration = toml::Value::Table(table.clone())
        .try_into()
        .map_err(|e: toml::de::Error| parse_error(origin, e.to_string()))?;
    for (section, keys) in [("obvious_risk", &ne.obvious_risk), ("potential_risk", &ne.potential_risk)] {
        let Some(sec) = table.get_mut(section).and_then(toml::Value::as_table_mut) else { continue };
        for key in keys {
            let v = fallback_value(&placeholder, section, key).unwrap_or(f64::NAN);
            sec.insert(key.clone(), toml::Value::Float(v));
        }
    }
    let population: Calibration = toml::Value::Table(table.clone())
        .try_into()
        .map_err(|e: toml::de::Error| parse_error(origin, e.to_string()))?;
    if let Some(drivers) = table.get_mut("drivers").and_then(toml::Value::as_table_mut) {
        for (_, d) in drivers.iter_mut() {
            let Some(d) = d.as_table_mut() else { continue };
            for key in &ne.drivers {
                let v = driver_fallback(&population, d, key);
                d.insert(key.clone(), toml::Value::Float(v));
            }
        }
    }
    Ok(())
}

/// A driver's fallback of `key` from the population's threshold and the driver's 50th percentile in `d`.
fn driver_fallback(pop: &Calibration, d: &toml::Table, key: &str) -> f64 {
    let (o, t) = (&pop.obvious_risk, &pop.potential_risk);
    let get = |k: &str| d.get(k).and_then(toml::Value::as_float).unwrap_or(f64::NAN);
    match key {
        "intercept_p5" => o.intercept_p5 + (get("intercept_p50") - o.intercept_p50),
        "intercept_p95" => o.intercept_p95 + (get("intercept_p50") - o.intercept_p50),
        "tm_pr1" => t.tm_pr1 + (get("tm_pr2") - t.tm_pr2),
        "tm_pr3" => t.tm_pr3 + (get("tm_pr2") - t.tm_pr2),
        _ => f64::NAN,
    }
}

impl Calibration {
    /// Marks the 5th/95th percentile thresholds not estimable (`population`: of `[obvious_risk]` and
    /// `[potential_risk]`; `drivers`: of every driver table) and sets them to their fallbacks (module docs), as
    /// a reader of the written file will; the schema version becomes 3. `onsets` is the count that fell short,
    /// `reason` says so in words.
    pub fn mark_not_estimable(&mut self, population: bool, drivers: bool, onsets: u64, reason: String) {
        let strings = |k: &[&str]| k.iter().map(|s| (*s).to_string()).collect::<Vec<_>>();
        let ne = NotEstimable {
            min_onsets: MIN_PERCENTILE_ONSETS as u64,
            onsets,
            reason,
            obvious_risk: if population { strings(&OBVIOUS_RISK_KEYS) } else { Vec::new() },
            potential_risk: if population { strings(&POTENTIAL_RISK_KEYS) } else { Vec::new() },
            drivers: if drivers && !self.drivers.is_empty() { strings(&DRIVER_KEYS) } else { Vec::new() },
        };
        if population {
            let c = self.clone();
            self.obvious_risk.intercept_p5 = fallback_value(&c, "obvious_risk", "intercept_p5").unwrap_or(f64::NAN);
            self.obvious_risk.intercept_p95 = fallback_value(&c, "obvious_risk", "intercept_p95").unwrap_or(f64::NAN);
            self.potential_risk.tm_pr1 = fallback_value(&c, "potential_risk", "tm_pr1").unwrap_or(f64::NAN);
            self.potential_risk.tm_pr3 = fallback_value(&c, "potential_risk", "tm_pr3").unwrap_or(f64::NAN);
        }
        if !ne.drivers.is_empty() {
            let (o, t) = (self.obvious_risk, self.potential_risk);
            for d in self.drivers.values_mut() {
                d.intercept_p5 = o.intercept_p5 + (d.intercept_p50 - o.intercept_p50);
                d.intercept_p95 = o.intercept_p95 + (d.intercept_p50 - o.intercept_p50);
                d.tm_pr1 = t.tm_pr1 + (d.tm_pr2 - t.tm_pr2);
                d.tm_pr3 = t.tm_pr3 + (d.tm_pr2 - t.tm_pr2);
            }
        }
        let any = !(ne.obvious_risk.is_empty() && ne.potential_risk.is_empty() && ne.drivers.is_empty());
        if any {
            self.schema_version = crate::calibration::SCHEMA_VERSION;
        }
        self.not_estimable = any.then_some(ne);
    }

    /// The thresholds this calibration runs on that the data did not give (empty for a full file): each key,
    /// the fallback value in use and its source. Log them.
    pub fn fallbacks(&self) -> Vec<Fallback> {
        let Some(ne) = &self.not_estimable else { return Vec::new() };
        let mut out = Vec::new();
        let (o, t) = (&self.obvious_risk, &self.potential_risk);
        for k in &ne.obvious_risk {
            let value = if k == "intercept_p5" { o.intercept_p5 } else { o.intercept_p95 };
            out.push(Fallback { key: format!("obvious_risk.{k}"), value, source: POPULATION_SOURCE });
        }
        for k in &ne.potential_risk {
            let value = if k == "tm_pr1" { t.tm_pr1 } else { t.tm_pr3 };
            out.push(Fallback { key: format!("potential_risk.{k}"), value, source: POPULATION_SOURCE });
        }
        for (id, d) in &self.drivers {
            for k in &ne.drivers {
                let value = match k.as_str() {
                    "intercept_p5" => d.intercept_p5,
                    "intercept_p95" => d.intercept_p95,
                    "tm_pr1" => d.tm_pr1,
                    _ => d.tm_pr3,
                };
                out.push(Fallback { key: format!("drivers.{id}.{k}"), value, source: DRIVER_SOURCE });
            }
        }
        out
    }

    /// Refuses a calibration with not-estimable thresholds ([`CalibrationError::NotEstimable`] naming the keys),
    /// for a caller that must not run on fallbacks.
    pub fn require_estimable(&self, origin: &str) -> Result<(), CalibrationError> {
        let f = self.fallbacks();
        let Some(ne) = self.not_estimable.as_ref().filter(|_| !f.is_empty()) else { return Ok(()) };
        Err(CalibrationError::NotEstimable {
            path: origin.into(),
            keys: f.into_iter().map(|f| f.key).collect(),
            reason: ne.reason.clone(),
        })
    }
}

/// Removes the keys `[not_estimable]` names from the serialised `text` (the lines `key = …` of their tables).
pub(crate) fn omit(text: &str, ne: &NotEstimable) -> String {
    let mut out = String::with_capacity(text.len());
    let mut section = String::new();
    for line in text.split_inclusive('\n') {
        let trimmed = line.trim();
        if trimmed.starts_with('[') {
            section = trimmed.trim_matches(|c| c == '[' || c == ']').to_string();
        }
        let key = trimmed.split(" = ").next().unwrap_or("");
        let listed = match section.as_str() {
            "obvious_risk" => ne.obvious_risk.iter().any(|k| k == key),
            "potential_risk" => ne.potential_risk.iter().any(|k| k == key),
            s if s.starts_with("drivers.") => ne.drivers.iter().any(|k| k == key),
            _ => false,
        };
        if !(listed && trimmed.contains(" = ")) {
            out.push_str(line);
        }
    }
    out
}
