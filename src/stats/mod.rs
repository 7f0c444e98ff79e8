//! Statistics used by calibration and ROC: ordinary least squares with the tests of Table 1 ([`ols`]),
//! Hyndman–Fan type-7 quantiles ([`quantile`]), the seeded percentile bootstrap ([`bootstrap`]), the
//! random-intercept mixed model fitted by REML ([`mixed`]) and ROC helpers ([`roc`]). Pure functions over slices; every result is checked to be finite or reported as an error.
//!
//! Reference values in the tests come from `scripts/stats_reference.py` (numpy/scipy/statsmodels), committed as
//! `fixtures/stats/reference.json`; the tests read that file at compile time and need no Python.

pub mod bootstrap;
pub mod cluster;
pub mod mixed;
pub mod ols;
pub mod quantile;
pub mod roc;

pub use bootstrap::{
    BootstrapSettings, Interval, bootstrap, bootstrap_clustered, bootstrap_groups, clustered_replicates,
};
pub use cluster::{ClusterBy, ClusterError, MIN_CLUSTERS, cluster_ids};
pub use mixed::{GroupEffect, MixedError, MixedFit, fit_random_intercept};
pub use ols::{ClusterRobust, OlsError, OlsFit, cluster_robust_slope, ols};
pub use quantile::{QuantileError, quantile, quantile_sorted};
pub use roc::{RocPoint, auc_trapezoid, partial_auc_trapezoid, score_roc, tpr_at_fpr};

/// The committed reference vectors (see module docs), for tests in this crate.
#[cfg(test)]
pub(crate) const REFERENCE_JSON: &str = include_str!("../../fixtures/stats/reference.json");
