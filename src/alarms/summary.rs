//! `alarms_summary.json` ([`AlarmsSummary`]): per calibration, the exposure (hours and km of counted car
//! following), the RL ≥ 1/2/3 alarm counts and rates per hour and per 100 km — overall, per speed band and per
//! driver — and, where the clusters allow it, cluster-bootstrap intervals of the overall rates.
//!
//! **Intervals.** Alarms of one trip (or one driver) are not independent, so a rate's interval resamples whole
//! clusters: drivers when every trip names one, else trips (the ratio estimator Σ alarms / Σ exposure on each
//! resample; percentile interval, `[calibrate.bootstrap]` replicates, level and seed). With fewer than
//! [`MIN_CLUSTERS_FOR_CI`] clusters no interval is given, and `interval_note` says why: a percentile interval from
//! a handful of clusters is far narrower than the truth.

use super::BAND_EDGES_MPS;
use super::TripAlarms;
use crate::stats::{BootstrapSettings, Interval};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Fewest clusters for a cluster-bootstrap interval of a rate: the project's one minimum of clusters
/// ([`crate::roc::compare::MIN_CLUSTERS`], docs/statistics.md "Few clusters"; from 5 clusters a cluster bootstrap
/// has more than 100 distinct resamples).
pub const MIN_CLUSTERS_FOR_CI: usize = crate::stats::MIN_CLUSTERS;

/// The whole summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct AlarmsSummary {
    /// `ndrisk <version>`.
    pub tool: String,
    /// Trips found under LOGS.
    pub trips_found: usize,
    /// Trips read and counted.
    pub trips_read: usize,
    /// Lower edges of the speed bands, m/s.
    pub band_edges_mps: Vec<f64>,
    /// Samples below this ego speed are not counted, m/s.
    pub min_speed_mps: f64,
    /// Runs of a level closer than this are one alarm, s (`[events] bridge_s`).
    pub bridge_s: f64,
    /// What a cluster is for the intervals: `driver` or `trip`.
    pub cluster_by: String,
    /// Number of clusters.
    pub clusters: usize,
    /// Why there are no intervals (too few clusters), when there are none.
    pub interval_note: Option<String>,
    /// One entry per calibration, in the order given.
    pub calibrations: Vec<CalibrationAlarms>,
}

/// The alarms of one calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CalibrationAlarms {
    /// The calibration's file, or `paper`.
    pub calibration: String,
    /// Counted car-following time, h.
    pub exposure_h: f64,
    /// Counted distance, km.
    pub distance_km: f64,
    /// RL ≥ 1, 2, 3.
    pub levels: Vec<LevelRates>,
    /// Per speed band (the bands of `band_edges_mps`).
    pub bands: Vec<BandRates>,
    /// Per driver (empty when no trip names one).
    pub drivers: Vec<DriverRates>,
}

/// Count and rates of RL ≥ `level` alarms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LevelRates {
    /// k of RL ≥ k.
    pub level: usize,
    /// Alarms.
    pub alarms: usize,
    /// Per hour of counted car following (NaN → null without exposure).
    pub per_hour: Option<f64>,
    /// Per 100 km.
    pub per_100km: Option<f64>,
    /// Cluster-bootstrap interval of `per_hour` (none with too few clusters).
    pub per_hour_ci: Option<Interval>,
    /// Cluster-bootstrap interval of `per_100km`.
    pub per_100km_ci: Option<Interval>,
}

/// One speed band.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BandRates {
    /// Lower edge, m/s.
    pub from_mps: f64,
    /// Upper edge, m/s (none for the last band).
    pub to_mps: Option<f64>,
    /// Counted time in the band, h.
    pub exposure_h: f64,
    /// RL ≥ 1, 2, 3 alarms starting in the band.
    pub alarms: [usize; 3],
    /// Per hour of the band's exposure.
    pub per_hour: [Option<f64>; 3],
}

/// One driver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DriverRates {
    /// Driver id.
    pub driver: String,
    /// Trips of the driver.
    pub trips: usize,
    /// Counted time, h.
    pub exposure_h: f64,
    /// RL ≥ 1, 2, 3 alarms.
    pub alarms: [usize; 3],
    /// Per hour.
    pub per_hour: [Option<f64>; 3],
}

fn rate(n: f64, d: f64) -> Option<f64> {
    (d > 0.0).then(|| n / d)
}

/// The summary of the trips' counts (`names` the calibrations, in the order of each trip's `counts`).
pub fn summarise(
    trips: &[TripAlarms],
    names: &[&str],
    found: usize,
    bridge_s: f64,
    boot: &BootstrapSettings,
) -> AlarmsSummary {
    let by_driver = !trips.is_empty() && trips.iter().all(|t| t.driver.is_some());
    let key = |t: &TripAlarms| if by_driver { t.driver.clone().unwrap_or_default() } else { t.trip.clone() };
    let mut ids: BTreeMap<String, usize> = BTreeMap::new();
    for t in trips {
        let n = ids.len();
        ids.entry(key(t)).or_insert(n);
    }
    let cluster_of: Vec<usize> = trips.iter().map(|t| ids[&key(t)]).collect();
    let members = crate::stats::bootstrap::members(&cluster_of, ids.len());
    let enough = ids.len() >= MIN_CLUSTERS_FOR_CI;
    let calibrations = names
        .iter()
        .enumerate()
        .map(|(c, name)| calibration(trips, c, name, enough.then_some(&members[..]), boot))
        .collect();
    AlarmsSummary {
        tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
        trips_found: found,
        trips_read: trips.len(),
        band_edges_mps: BAND_EDGES_MPS.to_vec(),
        min_speed_mps: super::MIN_SPEED_MPS,
        bridge_s,
        cluster_by: if by_driver { "driver" } else { "trip" }.into(),
        clusters: ids.len(),
        interval_note: (!enough).then(|| {
            format!(
                "no intervals: {} {}{} (at least {MIN_CLUSTERS_FOR_CI} are needed for a cluster bootstrap)",
                ids.len(),
                if by_driver { "driver" } else { "trip" },
                if ids.len() == 1 { "" } else { "s" }
            )
        }),
        calibrations,
    }
}

fn calibration(
    trips: &[TripAlarms],
    c: usize,
    name: &str,
    members: Option<&[Vec<usize>]>,
    boot: &BootstrapSettings,
) -> CalibrationAlarms {
    let count = |idx: &mut dyn Iterator<Item = usize>| -> (f64, f64, [f64; 3]) {
        let (mut h, mut km, mut n) = (0.0, 0.0, [0.0; 3]);
        for i in idx {
            let tc = &trips[i].counts[c];
            h += tc.exposure_s / 3600.0;
            km += tc.distance_m / 1000.0;
            for a in &tc.alarms {
                n[a.level - 1] += 1.0;
            }
        }
        (h, km, n)
    };
    let (h, km, n) = count(&mut (0..trips.len()));
    let estimate: Vec<f64> =
        (0..3).flat_map(|k| [rate(n[k], h).unwrap_or(f64::NAN), rate(n[k], km / 100.0).unwrap_or(f64::NAN)]).collect();
    let cis = match members {
        Some(m) => crate::stats::bootstrap::bootstrap_clustered(m, &estimate, boot, |idx| {
            let (h, km, n) = count(&mut idx.iter().copied());
            let mut v = Vec::with_capacity(6);
            for k in n {
                v.push(rate(k, h)?);
                v.push(rate(k, km / 100.0)?);
            }
            Some(v)
        }),
        None => vec![None; 6],
    };
    let levels = (0..3)
        .map(|k| LevelRates {
            level: k + 1,
            alarms: n[k] as usize,
            per_hour: rate(n[k], h),
            per_100km: rate(n[k], km / 100.0),
            per_hour_ci: cis[2 * k],
            per_100km_ci: cis[2 * k + 1],
        })
        .collect();
    CalibrationAlarms {
        calibration: name.to_string(),
        exposure_h: h,
        distance_km: km,
        levels,
        bands: bands(trips, c),
        drivers: drivers(trips, c),
    }
}

fn bands(trips: &[TripAlarms], c: usize) -> Vec<BandRates> {
    let e = &BAND_EDGES_MPS;
    (0..e.len())
        .map(|b| {
            let h: f64 =
                trips.iter().map(|t| t.counts[c].band_exposure_s.get(b).copied().unwrap_or(0.0)).sum::<f64>() / 3600.0;
            let mut alarms = [0usize; 3];
            for t in trips {
                for a in &t.counts[c].alarms {
                    if super::band_of(a.v, e) == b {
                        alarms[a.level - 1] += 1;
                    }
                }
            }
            BandRates {
                from_mps: e[b],
                to_mps: e.get(b + 1).copied(),
                exposure_h: h,
                alarms,
                per_hour: alarms.map(|n| rate(n as f64, h)),
            }
        })
        .collect()
}

fn drivers(trips: &[TripAlarms], c: usize) -> Vec<DriverRates> {
    let mut m: BTreeMap<&str, (usize, f64, [usize; 3])> = BTreeMap::new();
    for t in trips {
        let Some(d) = t.driver.as_deref() else { continue };
        let e = m.entry(d).or_default();
        e.0 += 1;
        e.1 += t.counts[c].exposure_s / 3600.0;
        for a in &t.counts[c].alarms {
            e.2[a.level - 1] += 1;
        }
    }
    m.into_iter()
        .map(|(d, (trips, h, alarms))| DriverRates {
            driver: d.to_string(),
            trips,
            exposure_h: h,
            alarms,
            per_hour: alarms.map(|n| rate(n as f64, h)),
        })
        .collect()
}
