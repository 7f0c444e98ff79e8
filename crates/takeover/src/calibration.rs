//! The calibration TOML shared by the `ndrisk` pipeline (which writes it) and the controller (which reads it).
//!
//! Keys are fixed by docs/data-format.md "Calibration TOML". This build writes `schema_version = 3` and reads 1
//! (population thresholds), 2 (with the per-driver tables of [`crate::drivers`]) and 3 (2 plus `[not_estimable]`,
//! [`crate::estimable`]: 5th/95th percentile thresholds of fewer than
//! [`crate::estimable::MIN_PERCENTILE_ONSETS`] onsets are omitted, and this crate falls back to named defaults
//! for them, saying so in [`Calibration::fallbacks`]). [`Calibration::paper`] returns
//! the values
//! of Liu, Zhu, Zhao, Ma, "A Gradual Takeover Strategy of the Active Safety System": eq. 4 (1/TTC percentile
//! lines), eq. 5 floors, eq. 6 TM thresholds, eq. 3 decelerations and eqs. 9–10 handover durations.
//!
//! Unknown keys are rejected (`deny_unknown_fields`) so that a typo in a vehicle team's file is an error, not a
//! silently ignored setting.

pub use crate::drivers::{DriverThresholds, PopulationModel, SCHEMA_VERSION_DRIVERS, ThresholdsSource};
pub use crate::estimable::{Fallback, MIN_PERCENTILE_ONSETS, NotEstimable};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The schema version this build writes (3: `[not_estimable]` added). It reads [`READ_VERSIONS`].
pub const SCHEMA_VERSION: u32 = 3;

/// The schema versions this build reads: 1 (population thresholds only), 2 ([`SCHEMA_VERSION_DRIVERS`], with
/// `[population_model]` / `[drivers]`), 3 (also `[not_estimable]`).
pub const READ_VERSIONS: [u32; 3] = [1, SCHEMA_VERSION_DRIVERS, SCHEMA_VERSION];

/// Errors reading or checking a calibration.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// The file could not be read.
    #[error("cannot read calibration {path}: {source}")]
    Io {
        /// File that failed.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The TOML did not parse or did not match the schema.
    #[error("calibration {path} is not valid: {message}")]
    Parse {
        /// File (or `<string>`).
        path: String,
        /// Parser message, with line and column.
        message: String,
    },
    /// The schema version is not one this build understands.
    #[error("calibration {path}: schema_version {found} is not supported (this build reads 1, 2 and 3)")]
    Version {
        /// File (or `<string>`).
        path: String,
        /// Version found in the file.
        found: u32,
    },
    /// A value is out of its meaningful range.
    #[error("calibration {path}: {field} = {value} is invalid: {why}")]
    Invalid {
        /// File (or `<string>`).
        path: String,
        /// Dotted key, e.g. `obvious_risk.floor_or1`.
        field: &'static str,
        /// Offending value.
        value: f64,
        /// What is expected.
        why: &'static str,
    },
    /// The file marks thresholds not estimable and the caller asked for a file without fallbacks
    /// ([`Calibration::require_estimable`]).
    #[error(
        "calibration {path}: {} not estimable ({reason}); this caller does not run on fallback thresholds",
        keys.join(", ")
    )]
    NotEstimable {
        /// File (or `<string>`).
        path: String,
        /// Dotted keys, e.g. `obvious_risk.intercept_p5`.
        keys: Vec<String>,
        /// The file's `[not_estimable] reason`.
        reason: String,
    },
    /// A per-driver table is invalid.
    #[error("calibration {path}: [drivers.\"{driver}\"] {why}")]
    Driver {
        /// File (or `<string>`).
        path: String,
        /// Driver id (empty: the tables as a whole).
        driver: String,
        /// What is wrong.
        why: String,
    },
}

/// Where the calibration came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// Tool and version that wrote the file, e.g. `ndrisk 0.1.0`.
    pub tool: String,
    /// Hex SHA-256 over the input event tables (or a description for hand-made files).
    pub input_digest: String,
    /// Dangerous car-following onsets used for the fits.
    pub n_dangerous_onsets: u64,
    /// Events of every kind and label seen in the input.
    pub n_events: u64,
    /// RFC 3339 UTC creation time; `SOURCE_DATE_EPOCH` fixes it for reproducible builds.
    pub created: String,
    /// Free text (data set, source of the values).
    #[serde(default)]
    pub notes: String,
}

/// Obvious-risk (1/TTC) thresholds: eq. 4 lines and eq. 5 floors, all in s⁻¹ (slope in s⁻¹ per m/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ObviousRisk {
    /// Slope of 1/TTC at braking onset on ego speed (paper: −0.0717).
    pub slope: f64,
    /// Whether the slope is used (its regression p < 0.05). When false the thresholds are the intercepts alone.
    pub speed_dependent: bool,
    /// Intercept of the 5th-percentile line (paper: 0.49).
    pub intercept_p5: f64,
    /// Intercept of the 50th-percentile line (paper: 1.18).
    pub intercept_p50: f64,
    /// Intercept of the 95th-percentile line (paper: 1.73).
    pub intercept_p95: f64,
    /// thr1, minimum 1/TTC of OR1 (paper: 0.33).
    pub floor_or1: f64,
    /// thr2, minimum 1/TTC of OR2 (paper: 0.66).
    pub floor_or2: f64,
    /// thr3, minimum 1/TTC of OR3 (paper: 1.0).
    pub floor_or3: f64,
}

/// Potential-risk (time margin) thresholds of eq. 6, in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PotentialRisk {
    /// PR1 starts at TM ≤ tm_pr1 (paper: 1.4 s, the 95th-percentile of braking drivers).
    pub tm_pr1: f64,
    /// PR2 starts at TM ≤ tm_pr2 (paper: 0.5 s).
    pub tm_pr2: f64,
    /// PR3 starts at TM ≤ tm_pr3 (paper: 0 s).
    pub tm_pr3: f64,
    /// Whether TM thresholds move with speed (paper: no, p = 0.237).
    pub speed_dependent: bool,
    /// Slope of TM at onset on speed, used only when `speed_dependent` (s per m/s).
    pub slope: f64,
}

/// Decelerations assumed by the time margin (eq. 3), m/s², positive numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Kinematics {
    /// a_h, host braking capability (paper: 7).
    pub a_host: f64,
    /// a_t, assumed target braking (paper: 7).
    pub a_target: f64,
}

/// Driving-privilege handover durations (eqs. 9–10) in seconds and the total privilege Λ (eq. 8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Handover {
    /// Driver → system ramp on entering RL1 (paper: 3 s).
    pub rl1_s: f64,
    /// Ramp on entering RL2 (paper: 1 s).
    pub rl2_s: f64,
    /// Ramp on entering RL3 (paper: 0.5 s).
    pub rl3_s: f64,
    /// System → driver return with takeover intent, Mode 1 (paper: 2 s).
    pub return_intent_s: f64,
    /// Return without takeover intent, Mode 2 (paper: 6 s).
    pub return_no_intent_s: f64,
    /// Λ, the total assignable privilege (paper's simulations: 0.1).
    pub total_privilege: f64,
}

/// One ordinary-least-squares fit of Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Fit {
    /// Number of onsets.
    pub n: u64,
    /// Slope on ego speed.
    pub slope: f64,
    /// Intercept.
    pub intercept: f64,
    /// Standard error of the slope.
    pub se_slope: f64,
    /// t statistic of the slope (df = n − 2).
    pub t: f64,
    /// Two-sided p value of the slope.
    pub p: f64,
    /// Coefficient of determination.
    pub r2: f64,
    /// Durbin–Watson statistic of the residuals in event time order.
    pub durbin_watson: f64,
}

/// The cluster-robust test of one Table 1 slope: CR1 (Liang–Zeger) standard error over the clusters of
/// [`SpeedTest`] and t with G − 1 df.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ClusterRobustFit {
    /// CR1 standard error of the slope.
    pub se_slope: f64,
    /// slope / se_slope, against t(G − 1).
    pub t: f64,
    /// Two-sided p.
    pub p: f64,
    /// The p that decided `speed_dependent` (with at least 5 clusters): slope / max(CR1 SE, naive SE) against
    /// t(G − 1) — with few clusters the CR1 SE is itself noisy and biased low, so it may only widen the naive one.
    pub p_decision: f64,
}

/// `[speed_test]` (schema 3): how `speed_dependent` of `[obvious_risk]` and `[potential_risk]` was decided. The
/// onsets of one recording are not independent, so the naive OLS p of `[fit]` is not the test: with at least
/// 2 clusters the cluster-robust p of `ittc` / `tm` below decides (p < 0.05), with one the naive p (`method`
/// says which).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct SpeedTest {
    /// `cluster-robust CR1, t(G - 1)` or `naive OLS t-test (one cluster)`.
    pub method: String,
    /// What a cluster is (`recording`, `trip`, `driver`).
    pub cluster_by: String,
    /// Clusters G.
    pub clusters: u64,
    /// The test of the 1/TTC slope (absent with one cluster).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ittc: Option<ClusterRobustFit>,
    /// The test of the TM slope (absent with one cluster).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tm: Option<ClusterRobustFit>,
}

/// Table 1 fits for 1/TTC and TM at braking onset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Fits {
    /// Fit of 1/TTC at onset on ego speed.
    pub ittc: Fit,
    /// Fit of TM at onset on ego speed.
    pub tm: Fit,
}

/// The whole calibration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// [`SCHEMA_VERSION`] (3) as written; 1 and 2 are read ([`READ_VERSIONS`]).
    pub schema_version: u32,
    /// Where the values came from.
    pub provenance: Provenance,
    /// 1/TTC thresholds (eqs. 4–5).
    pub obvious_risk: ObviousRisk,
    /// TM thresholds (eq. 6).
    pub potential_risk: PotentialRisk,
    /// Decelerations of eq. 3.
    pub kinematics: Kinematics,
    /// Handover ramps (eqs. 8–10).
    pub handover: Handover,
    /// Regression results behind the thresholds (Table 1). Absent in hand-written files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<Fits>,
    /// How speed dependence was decided (schema 3; absent in hand-written and older files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_test: Option<SpeedTest>,
    /// The mixed model behind per-driver thresholds (`calibrate --by driver`); needs `schema_version = 2`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub population_model: Option<PopulationModel>,
    /// Per driver id (a pseudonym): that driver's thresholds ([`Calibration::for_driver`]).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub drivers: BTreeMap<String, DriverThresholds>,
    /// Thresholds the data could not give, omitted from the file and held here at their fallbacks
    /// ([`crate::estimable`]); needs `schema_version = 3`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub not_estimable: Option<NotEstimable>,
}

/// Largest calibration file read, bytes (the file holds about 60 numbers; 1 MiB leaves room for comments).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

impl Calibration {
    /// The paper's published values (eqs. 3–10, Table 1). Fit rows carry only what Table 1 states
    /// (n = 75, t, DW); the slope of TM is not published, so the TM fit's slope/intercept are NaN-free zeros
    /// and `potential_risk.speed_dependent = false` as the paper concludes (p = 0.237).
    pub fn paper() -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            provenance: Provenance {
                tool: "hand-written".into(),
                input_digest: "paper: Liu, Zhu, Zhao, Ma, A Gradual Takeover Strategy of the Active Safety System"
                    .into(),
                n_dangerous_onsets: 75,
                n_events: 75 + 822 + 77 + 249,
                created: "1970-01-01T00:00:00Z".into(),
                notes: "eq. 4 (1/TTC percentiles), eq. 5 floors, eq. 6 TM thresholds, Table 1 (n = 75, t(73))".into(),
            },
            obvious_risk: ObviousRisk {
                slope: -0.0717,
                speed_dependent: true,
                intercept_p5: 0.49,
                intercept_p50: 1.18,
                intercept_p95: 1.73,
                floor_or1: 0.33,
                floor_or2: 0.66,
                floor_or3: 1.0,
            },
            potential_risk: PotentialRisk { tm_pr1: 1.4, tm_pr2: 0.5, tm_pr3: 0.0, speed_dependent: false, slope: 0.0 },
            kinematics: Kinematics { a_host: 7.0, a_target: 7.0 },
            handover: Handover {
                rl1_s: 3.0,
                rl2_s: 1.0,
                rl3_s: 0.5,
                return_intent_s: 2.0,
                return_no_intent_s: 6.0,
                total_privilege: 0.1,
            },
            fit: None,
            speed_test: None,
            population_model: None,
            drivers: BTreeMap::new(),
            not_estimable: None,
        }
    }

    /// Parses and checks a calibration from TOML text; `origin` names the source in messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, CalibrationError> {
        #[derive(Deserialize)]
        #[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
        struct VersionOnly {
            schema_version: Option<u32>,
        }
        if let Ok(VersionOnly { schema_version: Some(v) }) = toml::from_str::<VersionOnly>(text)
            && !READ_VERSIONS.contains(&v)
        {
            return Err(CalibrationError::Version { path: origin.into(), found: v });
        }
        let parse = |e: toml::de::Error| CalibrationError::Parse { path: origin.into(), message: e.to_string() };
        let mut table: toml::Table = toml::from_str(text).map_err(parse)?;
        let cal: Self = if table.contains_key("not_estimable") {
            crate::estimable::fill(&mut table, origin)?;
            toml::Value::Table(table).try_into().map_err(parse)?
        } else {
            // Straight from the text: parse errors keep their line and column.
            toml::from_str(text).map_err(parse)?
        };
        cal.check(origin)?;
        Ok(cal)
    }

    /// Reads and checks a calibration file: a regular file (a FIFO is never opened, it would block) of at most
    /// [`MAX_FILE_BYTES`].
    pub fn load(path: &Path) -> Result<Self, CalibrationError> {
        let text = read_small_file(path, MAX_FILE_BYTES, "a calibration file")
            .map_err(|source| CalibrationError::Io { path: path.display().to_string(), source })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Serialises to TOML (stable key order: the struct order above); the keys `[not_estimable]` names are
    /// left out (their in-memory values are fallbacks, not estimates).
    pub fn to_toml_string(&self) -> Result<String, CalibrationError> {
        let text = toml::to_string(self)
            .map_err(|e| CalibrationError::Parse { path: "<serialise>".into(), message: e.to_string() })?;
        Ok(match &self.not_estimable {
            Some(ne) => crate::estimable::omit(&text, ne),
            None => text,
        })
    }

    /// Checks ranges: finite values, ordered thresholds, positive decelerations and durations.
    pub fn check(&self, origin: &str) -> Result<(), CalibrationError> {
        let bad = |field: &'static str, value: f64, why: &'static str| {
            Err(CalibrationError::Invalid { path: origin.into(), field, value, why })
        };
        let o = &self.obvious_risk;
        let finite: [(&'static str, f64); 14] = [
            ("obvious_risk.slope", o.slope),
            ("obvious_risk.intercept_p5", o.intercept_p5),
            ("obvious_risk.intercept_p50", o.intercept_p50),
            ("obvious_risk.intercept_p95", o.intercept_p95),
            ("obvious_risk.floor_or1", o.floor_or1),
            ("obvious_risk.floor_or2", o.floor_or2),
            ("obvious_risk.floor_or3", o.floor_or3),
            ("potential_risk.tm_pr1", self.potential_risk.tm_pr1),
            ("potential_risk.tm_pr2", self.potential_risk.tm_pr2),
            ("potential_risk.tm_pr3", self.potential_risk.tm_pr3),
            ("potential_risk.slope", self.potential_risk.slope),
            ("kinematics.a_host", self.kinematics.a_host),
            ("kinematics.a_target", self.kinematics.a_target),
            ("handover.total_privilege", self.handover.total_privilege),
        ];
        for (field, v) in finite {
            if !v.is_finite() {
                return bad(field, v, "must be a finite number");
            }
        }
        if !(o.intercept_p5 <= o.intercept_p50 && o.intercept_p50 <= o.intercept_p95) {
            return bad("obvious_risk.intercept_p50", o.intercept_p50, "intercepts must satisfy p5 <= p50 <= p95");
        }
        if !(o.floor_or1 <= o.floor_or2 && o.floor_or2 <= o.floor_or3) {
            return bad("obvious_risk.floor_or2", o.floor_or2, "floors must satisfy or1 <= or2 <= or3");
        }
        let p = &self.potential_risk;
        if !(p.tm_pr1 >= p.tm_pr2 && p.tm_pr2 >= p.tm_pr3) {
            return bad("potential_risk.tm_pr2", p.tm_pr2, "TM thresholds must satisfy pr1 >= pr2 >= pr3");
        }
        if self.kinematics.a_host <= 0.0 {
            return bad("kinematics.a_host", self.kinematics.a_host, "deceleration must be > 0");
        }
        if self.kinematics.a_target <= 0.0 {
            return bad("kinematics.a_target", self.kinematics.a_target, "deceleration must be > 0");
        }
        let h = &self.handover;
        let durations: [(&'static str, f64); 5] = [
            ("handover.rl1_s", h.rl1_s),
            ("handover.rl2_s", h.rl2_s),
            ("handover.rl3_s", h.rl3_s),
            ("handover.return_intent_s", h.return_intent_s),
            ("handover.return_no_intent_s", h.return_no_intent_s),
        ];
        for (field, v) in durations {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "duration must be a finite number > 0");
            }
        }
        if h.total_privilege <= 0.0 {
            return bad("handover.total_privilege", h.total_privilege, "must be > 0");
        }
        if self.not_estimable.is_some() && self.schema_version < SCHEMA_VERSION {
            return bad("schema_version", f64::from(self.schema_version), "[not_estimable] needs schema_version = 3");
        }
        self.check_drivers(origin)
    }
}

/// The text of a regular file (a FIFO is never opened, it would block) of at most `max` bytes; `what` names the
/// kind of file in the message of a larger one.
pub(crate) fn read_small_file(path: &Path, max: u64, what: &str) -> std::io::Result<String> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::other("not a regular file (a directory, FIFO or device)"));
    }
    if meta.len() > max {
        return Err(std::io::Error::other(format!("{} bytes, more than {what} can hold ({max})", meta.len())));
    }
    let mut text = String::new();
    let file = std::fs::File::open(path)?;
    std::io::Read::read_to_string(&mut std::io::Read::take(file, max), &mut text)?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_round_trips_through_toml() {
        let cal = Calibration::paper();
        let text = cal.to_toml_string().unwrap();
        let back = Calibration::from_toml_str(&text, "<test>").unwrap();
        assert_eq!(cal, back);
    }

    #[test]
    fn rejects_other_schema_version() {
        let text = Calibration::paper().to_toml_string().unwrap().replace("schema_version = 3", "schema_version = 7");
        let err = Calibration::from_toml_str(&text, "x.toml").unwrap_err();
        assert!(err.to_string().contains("schema_version 7"), "{err}");
    }

    #[test]
    fn rejects_unknown_key_and_names_file() {
        let text = Calibration::paper().to_toml_string().unwrap().replace("floor_or1", "flor_or1");
        let err = Calibration::from_toml_str(&text, "team.toml").unwrap_err().to_string();
        assert!(err.contains("team.toml") && err.contains("flor_or1"), "{err}");
    }

    #[test]
    fn rejects_unordered_thresholds() {
        let mut cal = Calibration::paper();
        cal.potential_risk.tm_pr2 = 2.0;
        assert!(cal.check("<test>").is_err());
    }
}
