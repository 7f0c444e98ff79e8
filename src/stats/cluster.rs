//! Clusters of dependent cases for the cluster-robust tests and the cluster bootstrap (docs/statistics.md
//! "Clusters").
//!
//! Cases from one recording are not independent (one braking wave runs through every car of a platoon, or every
//! ego of one CommonRoad window), so variances and resamples work on clusters:
//! - `recording` (default): the trip id up to its last `/` (the import input file or window, e.g.
//!   `openacc/ASta_040719_platoon5/car2` → `openacc/ASta_040719_platoon5`); a trip id without `/` is its own
//!   cluster;
//! - `trip`: every trip is a cluster;
//! - `driver`: one cluster per driver (the `driver` of the trip metadata, carried by the event tables); a case
//!   whose trip names no driver is an error that names the trip.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How cases are grouped into clusters (`[roc] cluster_by`, `[calibrate] cluster_by`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ClusterBy {
    /// The trip id up to its last `/` (a trip without `/` is its own cluster).
    #[default]
    Recording,
    /// Each trip.
    Trip,
    /// Each driver (every trip must name its driver).
    Driver,
}

impl ClusterBy {
    /// The setting's value as written in the config.
    pub fn name(self) -> &'static str {
        match self {
            Self::Recording => "recording",
            Self::Trip => "trip",
            Self::Driver => "driver",
        }
    }
}

/// Why cases cannot be clustered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ClusterError {
    /// `driver` was asked for, but a trip carries no driver.
    #[error(
        "{key} = \"driver\" needs a driver per trip, and trip `{trip}` names none (trip.toml `driver`, the MCAP \
         trip metadata, or `ndrisk extract --drivers FILE`); use \"recording\" or \"trip\""
    )]
    NoDrivers {
        /// The config key.
        key: &'static str,
        /// The first trip without a driver.
        trip: String,
    },
}

/// The cluster name of a case of trip `trip` driven by `driver`.
pub fn cluster_key<'a>(
    trip: &'a str,
    driver: Option<&'a str>,
    by: ClusterBy,
    key: &'static str,
) -> Result<&'a str, ClusterError> {
    match by {
        ClusterBy::Recording => Ok(trip.rsplit_once('/').map_or(trip, |(recording, _)| recording)),
        ClusterBy::Trip => Ok(trip),
        ClusterBy::Driver => driver.ok_or_else(|| ClusterError::NoDrivers { key, trip: trip.to_string() }),
    }
}

/// Dense cluster indices 0..I of the given cases, each (trip, driver) (numbered in sorted cluster-name order, so
/// independent of the case order), and the cluster names.
pub fn cluster_ids<'a>(
    cases: impl IntoIterator<Item = (&'a str, Option<&'a str>)>,
    by: ClusterBy,
    key: &'static str,
) -> Result<(Vec<usize>, Vec<String>), ClusterError> {
    let keys: Vec<&str> = cases.into_iter().map(|(t, d)| cluster_key(t, d, by, key)).collect::<Result<_, _>>()?;
    let mut names: BTreeMap<&str, usize> = keys.iter().map(|&k| (k, 0)).collect();
    for (i, v) in names.values_mut().enumerate() {
        *v = i;
    }
    let ids = keys.iter().map(|k| names[k]).collect();
    Ok((ids, names.into_keys().map(str::to_string).collect()))
}

/// Fewest clusters for a cluster bootstrap interval or a clustered significance verdict, the one minimum of the
/// crate (`roc::compare::MIN_CLUSTERS` re-exports it; its null simulations chose it; docs/statistics.md "Few
/// clusters").
pub const MIN_CLUSTERS: usize = 5;

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn recording_is_the_trip_up_to_its_last_slash() {
        let k = |t| cluster_key(t, None, ClusterBy::Recording, "roc.cluster_by").unwrap();
        assert_eq!(k("openacc/ASta_040719_platoon5/car2"), "openacc/ASta_040719_platoon5");
        assert_eq!(k("trip_0001"), "trip_0001");
        assert_eq!(cluster_key("a/b", None, ClusterBy::Trip, "roc.cluster_by").unwrap(), "a/b");
        let e = cluster_key("a/b", None, ClusterBy::Driver, "roc.cluster_by").unwrap_err();
        assert!(e.to_string().contains("roc.cluster_by = \"driver\"") && e.to_string().contains("`a/b`"), "{e}");
        assert_eq!(cluster_key("a/b", Some("d7"), ClusterBy::Driver, "k").unwrap(), "d7");
        let cases = ["w2/e1", "w1/e1", "w2/e2", "solo"].map(|t| (t, None));
        let (ids, names) = cluster_ids(cases, ClusterBy::Recording, "k").unwrap();
        assert_eq!(names, ["solo", "w1", "w2"]);
        assert_eq!(ids, [2, 1, 2, 0]);
    }
}
