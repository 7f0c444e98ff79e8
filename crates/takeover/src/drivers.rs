//! Per-driver thresholds in the calibration (`ndrisk calibrate --by driver`, docs/statistics.md "Drivers: a
//! mixed model"): the random-intercept model of 1/TTC and TM at braking onset (`[population_model]`) and, per
//! driver id, that driver's thresholds (`[drivers."<id>"]`). A file with them has `schema_version = 2`.
//!
//! [`Calibration::for_driver`] gives the calibration a controller should use for one driver: the driver's own
//! eq. 4 intercepts and eq. 6 TM thresholds when the file has that driver, the population's otherwise, and says
//! which. The eq. 5 floors (thr1–thr3), the slopes, kinematics and handover stay the population's: they are
//! settings or population fits, not properties of one driver. Driver ids are pseudonyms: map names to ids outside
//! the logs and the calibration.

use crate::calibration::{Calibration, CalibrationError};
use serde::{Deserialize, Serialize};

/// The schema version that introduced `[population_model]` and `[drivers]`; a file of this version or later
/// (3, [`crate::calibration::SCHEMA_VERSION`]) may hold them.
pub const SCHEMA_VERSION_DRIVERS: u32 = 2;

/// The random-intercept model y = a + b·v + uᵢ + ε fitted by REML, for 1/TTC (s⁻¹) and TM (s) at the dangerous
/// car-following onsets (`_ittc`, `_tm`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PopulationModel {
    /// Drivers with at least one onset.
    pub n_drivers: u64,
    /// Fixed intercept a (s⁻¹) and slope b (s⁻¹ per m/s) of 1/TTC, with standard errors.
    pub a_ittc: f64,
    pub b_ittc: f64,
    pub se_a_ittc: f64,
    pub se_b_ittc: f64,
    /// Between-driver SD τ and within-driver SD σ of 1/TTC, s⁻¹.
    pub tau_ittc: f64,
    pub sigma_ittc: f64,
    /// τ²/(τ² + σ²) of 1/TTC, with its 95 % profile-likelihood interval.
    pub icc_ittc: f64,
    pub icc_ittc_ci: [f64; 2],
    /// p of the likelihood-ratio test of τ² = 0 (50:50 χ²₀/χ²₁ mixture).
    pub lrt_p_ittc: f64,
    /// The same for TM: intercept (s), slope (s per m/s), SDs (s).
    pub a_tm: f64,
    pub b_tm: f64,
    pub se_a_tm: f64,
    pub se_b_tm: f64,
    pub tau_tm: f64,
    pub sigma_tm: f64,
    pub icc_tm: f64,
    pub icc_tm_ci: [f64; 2],
    pub lrt_p_tm: f64,
}

/// One driver's thresholds: the BLUP offsets of the model and the thresholds they give, under the names of the
/// population's (`[obvious_risk]` intercepts, `[potential_risk]` TM thresholds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct DriverThresholds {
    /// Dangerous car-following onsets of this driver.
    pub n_onsets: u64,
    /// BLUP ûᵢ of the driver's 1/TTC intercept offset (s⁻¹) and its conditional SD.
    pub ittc_offset: f64,
    pub ittc_offset_sd: f64,
    /// BLUP of the driver's TM offset (s) and its conditional SD.
    pub tm_offset: f64,
    pub tm_offset_sd: f64,
    /// Eq. 4 intercepts of this driver, s⁻¹: (a + ûᵢ) + the within-driver residual quantiles.
    pub intercept_p5: f64,
    pub intercept_p50: f64,
    pub intercept_p95: f64,
    /// Eq. 6 TM thresholds of this driver, s.
    pub tm_pr1: f64,
    pub tm_pr2: f64,
    pub tm_pr3: f64,
}

/// Whose thresholds [`Calibration::for_driver`] gave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThresholdsSource {
    /// The driver's own (`[drivers."<id>"]`).
    Driver,
    /// The population's: the file has no thresholds for this driver (or no driver was given).
    Population,
}

impl Calibration {
    /// The calibration to use for driver `id`: the population's with the driver's eq. 4 intercepts and eq. 6
    /// TM thresholds when the file has them, else the population's as it is.
    pub fn for_driver(&self, id: Option<&str>) -> (Calibration, ThresholdsSource) {
        let Some(d) = id.and_then(|id| self.drivers.get(id)) else {
            return (self.clone(), ThresholdsSource::Population);
        };
        (self.clone().with_thresholds_of(d), ThresholdsSource::Driver)
    }

    /// [`Self::for_driver`] without the `[drivers]` table in the result: what a controller of one driver needs,
    /// without copying every other driver's thresholds (a replay of many events, each of its trip's driver).
    pub fn for_driver_alone(&self, id: Option<&str>) -> (Calibration, ThresholdsSource) {
        let alone = Calibration {
            schema_version: self.schema_version,
            provenance: self.provenance.clone(),
            obvious_risk: self.obvious_risk,
            potential_risk: self.potential_risk,
            kinematics: self.kinematics,
            handover: self.handover,
            fit: self.fit,
            speed_test: self.speed_test.clone(),
            population_model: self.population_model,
            drivers: std::collections::BTreeMap::new(),
            not_estimable: self.not_estimable.clone(),
        };
        match id.and_then(|id| self.drivers.get(id)) {
            Some(d) => (alone.with_thresholds_of(d), ThresholdsSource::Driver),
            None => (alone, ThresholdsSource::Population),
        }
    }

    /// This calibration with `d`'s eq. 4 intercepts and eq. 6 TM thresholds.
    fn with_thresholds_of(mut self, d: &DriverThresholds) -> Calibration {
        self.obvious_risk.intercept_p5 = d.intercept_p5;
        self.obvious_risk.intercept_p50 = d.intercept_p50;
        self.obvious_risk.intercept_p95 = d.intercept_p95;
        self.potential_risk.tm_pr1 = d.tm_pr1;
        self.potential_risk.tm_pr2 = d.tm_pr2;
        self.potential_risk.tm_pr3 = d.tm_pr3;
        self
    }

    /// Checks the per-driver tables: finite numbers, ordered thresholds, the schema version that holds them.
    pub(crate) fn check_drivers(&self, origin: &str) -> Result<(), CalibrationError> {
        let has = self.population_model.is_some() || !self.drivers.is_empty();
        if has && self.schema_version < SCHEMA_VERSION_DRIVERS {
            let why = "[population_model] and [drivers] need schema_version = 2 or later";
            return Err(CalibrationError::Driver { path: origin.into(), driver: String::new(), why: why.into() });
        }
        for (id, d) in &self.drivers {
            let bad = |why: String| Err(CalibrationError::Driver { path: origin.into(), driver: id.clone(), why });
            let values = [
                ("ittc_offset", d.ittc_offset),
                ("ittc_offset_sd", d.ittc_offset_sd),
                ("tm_offset", d.tm_offset),
                ("tm_offset_sd", d.tm_offset_sd),
                ("intercept_p5", d.intercept_p5),
                ("intercept_p50", d.intercept_p50),
                ("intercept_p95", d.intercept_p95),
                ("tm_pr1", d.tm_pr1),
                ("tm_pr2", d.tm_pr2),
                ("tm_pr3", d.tm_pr3),
            ];
            if let Some((key, v)) = values.iter().find(|(_, v)| !v.is_finite()) {
                return bad(format!("{key} = {v} must be a finite number"));
            }
            if !(d.intercept_p5 <= d.intercept_p50 && d.intercept_p50 <= d.intercept_p95) {
                return bad("intercepts must satisfy p5 <= p50 <= p95".into());
            }
            if !(d.tm_pr1 >= d.tm_pr2 && d.tm_pr2 >= d.tm_pr3) {
                return bad("TM thresholds must satisfy pr1 >= pr2 >= pr3".into());
            }
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::risk::{Lead, RiskAssessor};

    fn with_drivers() -> Calibration {
        let mut cal = Calibration::paper();
        cal.schema_version = SCHEMA_VERSION_DRIVERS;
        cal.population_model = Some(PopulationModel {
            n_drivers: 2,
            a_ittc: 1.6,
            b_ittc: -0.0717,
            se_a_ittc: 0.1,
            se_b_ittc: 0.005,
            tau_ittc: 0.2,
            sigma_ittc: 0.38,
            icc_ittc: 0.217,
            icc_ittc_ci: [0.1, 0.35],
            lrt_p_ittc: 1e-6,
            a_tm: 0.6,
            b_tm: 0.0,
            se_a_tm: 0.05,
            se_b_tm: 0.003,
            tau_tm: 0.1,
            sigma_tm: 0.5,
            icc_tm: 0.04,
            icc_tm_ci: [0.0, 0.12],
            lrt_p_tm: 0.2,
        });
        let d = |off: f64| DriverThresholds {
            n_onsets: 30,
            ittc_offset: off,
            ittc_offset_sd: 0.05,
            tm_offset: -off / 2.0,
            tm_offset_sd: 0.07,
            intercept_p5: 0.49 + off,
            intercept_p50: 1.18 + off,
            intercept_p95: 1.73 + off,
            tm_pr1: 1.4 - off / 2.0,
            tm_pr2: 0.5 - off / 2.0,
            tm_pr3: -off / 2.0,
        };
        cal.drivers.insert("d01".into(), d(0.3));
        cal.drivers.insert("d02".into(), d(-0.25));
        cal
    }

    #[test]
    fn drivers_round_trip_through_toml() {
        let cal = with_drivers();
        let text = cal.to_toml_string().unwrap();
        assert!(text.contains("[population_model]") && text.contains("[drivers.d01]"), "{text}");
        assert_eq!(Calibration::from_toml_str(&text, "<test>").unwrap(), cal);
        // A population calibration keeps its version-1 form: no empty tables written.
        let paper = Calibration::paper().to_toml_string().unwrap();
        assert!(!paper.contains("drivers") && !paper.contains("population_model"), "{paper}");
    }

    #[test]
    fn for_driver_gives_the_drivers_thresholds_and_falls_back_for_an_unknown_one() {
        let cal = with_drivers();
        let (d1, source) = cal.for_driver(Some("d01"));
        assert_eq!(source, ThresholdsSource::Driver);
        assert_eq!(d1.obvious_risk.intercept_p50, cal.drivers["d01"].intercept_p50);
        assert_eq!(d1.potential_risk.tm_pr1, cal.drivers["d01"].tm_pr1);
        // Floors, slopes, kinematics and handover stay the population's.
        assert_eq!(d1.obvious_risk.floor_or1, cal.obvious_risk.floor_or1);
        assert_eq!(d1.obvious_risk.slope, cal.obvious_risk.slope);
        for id in [Some("nobody"), None] {
            let (p, source) = cal.for_driver(id);
            assert_eq!((p, source), (cal.clone(), ThresholdsSource::Population));
        }
        // for_driver_alone: the same thresholds, without the drivers' table.
        for id in [Some("d01"), Some("nobody"), None] {
            let (mut full, s1) = cal.for_driver(id);
            let (alone, s2) = cal.for_driver_alone(id);
            assert!(alone.drivers.is_empty());
            full.drivers.clear();
            assert_eq!((full, s1), (alone, s2));
        }
        // A driver who brakes at a larger 1/TTC (offset +0.3) is warned later than the population at the same
        // closing: just above the population's OR2 line (eq. 4, p50) the population is at OR2, this driver at OR1.
        let v = 5.0;
        let line = cal.obvious_risk.intercept_p50 + cal.obvious_risk.slope * v;
        let gap = 30.0;
        let dv = (line.max(cal.obvious_risk.floor_or2) + 0.05) * gap;
        let pop = RiskAssessor::new(&cal).assess(Lead::Gap(gap), v, v - dv);
        let own = RiskAssessor::new(&d1).assess(Lead::Gap(gap), v, v - dv);
        assert!(own.or < pop.or, "driver {:?} vs population {:?}", own.or, pop.or);
    }

    #[test]
    fn driver_tables_need_version_2_and_ordered_thresholds() {
        let mut cal = with_drivers();
        cal.schema_version = 1;
        let e = cal.check("c.toml").unwrap_err().to_string();
        assert!(e.contains("c.toml") && e.contains("schema_version = 2"), "{e}");
        let mut cal = with_drivers();
        cal.drivers.get_mut("d02").unwrap().tm_pr3 = 5.0;
        let e = cal.check("c.toml").unwrap_err().to_string();
        assert!(e.contains("d02") && e.contains("pr1 >= pr2 >= pr3"), "{e}");
    }
}
