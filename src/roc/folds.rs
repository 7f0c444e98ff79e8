//! Out-of-sample scoring by K-fold cross-validation over clusters (`roc --folds K`, docs/statistics.md
//! "Out-of-sample ROC").
//!
//! The risk thresholds are fitted on the dangerous onsets, which are the ROC's positives; scored in sample they
//! favour the risk algorithm (TTC, THW and TM have no fitted parameter). So the clusters are dealt into K folds
//! (shuffled with ChaCha8 seeded by `fold_seed`, then dealt in turn: fold sizes differ by at most one cluster),
//! the calibration is fitted K times on the events of the other K − 1 folds (the `[calibrate]` settings, no
//! bootstrap), and every case is scored by the calibration of the fold it was left out of. The pooled scores give
//! the out-of-sample curves of the risk sweeps and operating points; the threshold detectors are unchanged.

use super::RocError;
use super::cases::Prepared;
use super::curves::{CaseScore, Sweeps, score_cases};
use crate::calibrate::{CalibrateSettings, calibrate_at};
use crate::events::EventTables;
use crate::stats::{BootstrapSettings, ClusterBy, cluster_ids};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// One fold's calibration (`out_of_sample.folds` in `roc_summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FoldCalibration {
    /// Fold index 0..K.
    pub fold: usize,
    /// Clusters left out (scored by this fold's calibration).
    pub held_out_clusters: Vec<String>,
    /// Dangerous onsets the fold's calibration was fitted on.
    pub onsets_used: usize,
    /// Fitted c₅ of eq. 4 (s⁻¹).
    pub intercept_p5: f64,
    /// Fitted PR1 threshold tm_pr1 (s).
    pub tm_pr1: f64,
}

/// The fold of every case, stratified by `stratum` (the case's driver): each stratum's cases, in a seeded
/// shuffle, are dealt into the `k` folds in turn, the deal going on from stratum to stratum (fold sizes differ by
/// at most one case, and within a stratum by at most one). A stratum of at least `k` cases so has cases in the
/// training folds of every fold: a driver with ≥ k dangerous onsets always has thresholds of its own.
pub fn fold_of_cases_by_stratum(stratum: &[usize], k: usize, seed: u64) -> Vec<usize> {
    let k = k.max(1);
    let strata = stratum.iter().max().map_or(0, |m| m + 1);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); strata];
    for (i, &s) in stratum.iter().enumerate() {
        members[s].push(i);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut fold = vec![0; stratum.len()];
    let mut next = 0usize;
    for m in &mut members {
        for i in (1..m.len()).rev() {
            m.swap(i, rng.random_range(0..=i));
        }
        for &i in m.iter() {
            fold[i] = next % k;
            next += 1;
        }
    }
    fold
}

/// Out-of-sample scores of the dangerous and normal cases, and each fold's calibration.
pub(crate) type Scored = (Vec<CaseScore>, Vec<CaseScore>, Vec<FoldCalibration>);
/// Cluster ids of the dangerous and normal cases, and the cluster names.
pub(crate) type Clusters = (Vec<usize>, Vec<usize>, Vec<String>);

/// The fold of every cluster 0..`clusters`: a seeded shuffle dealt into `k` folds.
pub fn fold_of_clusters(clusters: usize, k: usize, seed: u64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..clusters).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for i in (1..clusters).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let mut fold = vec![0; clusters];
    for (j, &c) in order.iter().enumerate() {
        fold[c] = j % k.max(1);
    }
    fold
}

/// Out-of-sample scores of the dangerous (`d`, clusters `cd`) and normal (`n`, `cn`) cases: case i is scored by
/// the calibration fitted without its fold. `names` are the cluster names (index = cluster id).
#[allow(clippy::too_many_arguments)]
pub(crate) fn out_of_sample(
    tables: &EventTables,
    d: &[&Prepared],
    n: &[&Prepared],
    (cd, cn): (&[usize], &[usize]),
    names: &[String],
    settings: &super::RocSettings,
    calibrate: &CalibrateSettings,
    cluster_by: ClusterBy,
) -> Result<Scored, RocError> {
    let k = settings.folds;
    if k < 2 || k > names.len() {
        return Err(RocError::Folds { folds: k, clusters: names.len(), cluster_by: cluster_by.name() });
    }
    let fold = fold_of_clusters(names.len(), k, settings.fold_seed);
    let mut sd: Vec<Option<CaseScore>> = vec![None; d.len()];
    let mut sn: Vec<Option<CaseScore>> = vec![None; n.len()];
    let mut fits = Vec::with_capacity(k);
    let quiet = CalibrateSettings {
        bootstrap: BootstrapSettings { replicates: 0, ..calibrate.bootstrap },
        ..calibrate.clone()
    };
    for f in 0..k {
        let held: HashSet<&str> =
            names.iter().enumerate().filter(|(c, _)| fold[*c] == f).map(|(_, s)| s.as_str()).collect();
        let report = fit_without(tables, &quiet, (f, k), |trip, driver| {
            crate::stats::cluster::cluster_key(trip, driver, cluster_by, "roc.cluster_by")
                .is_ok_and(|c| held.contains(c))
        })?;
        let cal = &report.calibration;
        let sweeps = Sweeps::new(cal, settings);
        let pick = |cases: &[&Prepared], cl: &[usize]| -> (Vec<usize>, Vec<CaseScore>) {
            let idx: Vec<usize> = (0..cases.len()).filter(|&i| fold[cl[i]] == f).collect();
            let sel: Vec<&Prepared> = idx.iter().map(|&i| cases[i]).collect();
            let scores = score_cases(&sel, &sweeps, &cal.kinematics);
            (idx, scores)
        };
        for (target, (idx, scores)) in [(&mut sd, pick(d, cd)), (&mut sn, pick(n, cn))] {
            for (i, s) in idx.into_iter().zip(scores) {
                target[i] = Some(s);
            }
        }
        let mut held_out: Vec<String> = held.iter().map(|s| s.to_string()).collect();
        held_out.sort();
        fits.push(FoldCalibration {
            fold: f,
            held_out_clusters: held_out,
            onsets_used: report.points.len(),
            intercept_p5: cal.obvious_risk.intercept_p5,
            tm_pr1: cal.potential_risk.tm_pr1,
        });
    }
    // Every case's cluster is in exactly one fold, so every case was scored.
    let all = |v: Vec<Option<CaseScore>>| v.into_iter().collect::<Option<Vec<CaseScore>>>();
    match (all(sd), all(sn)) {
        (Some(a), Some(b)) => Ok((a, b, fits)),
        _ => Err(RocError::FoldCalibration { fold: 0, folds: k, why: "a case was not scored".into() }),
    }
}

/// The calibration of fold `f` of `k`: fitted on the event and onset rows of `tables` whose (trip, driver) is
/// not `held_out`.
pub(crate) fn fit_without(
    tables: &EventTables,
    settings: &CalibrateSettings,
    (f, k): (usize, usize),
    held_out: impl Fn(&str, Option<&str>) -> bool,
) -> Result<crate::calibrate::CalibrationReport, RocError> {
    let training = EventTables {
        events: tables.events.iter().filter(|e| !held_out(&e.trip, e.driver.as_deref())).cloned().collect(),
        onsets: tables.onsets.iter().filter(|o| !held_out(&o.trip, o.driver.as_deref())).cloned().collect(),
        series: Vec::new(),
    };
    calibrate_at(&training, settings, "").map_err(|e| RocError::FoldCalibration {
        fold: f,
        folds: k,
        why: e.to_string(),
    })
}

/// [`fit_without`] with the held-out rows picked by (trip, event id).
pub(crate) fn fit_without_events(
    tables: &EventTables,
    settings: &CalibrateSettings,
    (f, k): (usize, usize),
    held_out: impl Fn(&str, u32) -> bool,
) -> Result<crate::calibrate::CalibrationReport, RocError> {
    let training = EventTables {
        events: tables.events.iter().filter(|e| !held_out(&e.trip, e.event_id)).cloned().collect(),
        onsets: tables.onsets.iter().filter(|o| !held_out(&o.trip, o.event_id)).cloned().collect(),
        series: Vec::new(),
    };
    calibrate_at(&training, settings, "").map_err(|e| RocError::FoldCalibration {
        fold: f,
        folds: k,
        why: e.to_string(),
    })
}

/// Cluster ids and names of the cases (dangerous, then normal).
pub(crate) fn clusters_of(d: &[&Prepared], n: &[&Prepared], by: ClusterBy) -> Result<Clusters, RocError> {
    let trips = d.iter().chain(n).map(|p| (p.event.trip.as_str(), p.event.driver.as_deref()));
    let (ids, names) = cluster_ids(trips, by, "roc.cluster_by").map_err(|e| RocError::Cluster(e.to_string()))?;
    let (a, b) = ids.split_at(d.len());
    Ok((a.to_vec(), b.to_vec(), names))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// Every stratum of ≥ k cases has cases outside every fold (so training always has some), its cases spread
    /// over the folds within one of each other, and the folds' sizes within one.
    #[test]
    fn stratified_folds_leave_every_driver_in_training() {
        let k = 5;
        // 12 drivers with 1..=30 cases each, interleaved.
        let sizes = [1usize, 2, 4, 5, 6, 7, 9, 12, 15, 20, 25, 30];
        let mut stratum = Vec::new();
        for round in 0..30 {
            for (d, &n) in sizes.iter().enumerate() {
                if round < n {
                    stratum.push(d);
                }
            }
        }
        let fold = fold_of_cases_by_stratum(&stratum, k, 7);
        assert_eq!(fold, fold_of_cases_by_stratum(&stratum, k, 7), "seeded");
        let mut sizes_of_folds = vec![0usize; k];
        for &f in &fold {
            sizes_of_folds[f] += 1;
        }
        assert!(sizes_of_folds.iter().max().unwrap() - sizes_of_folds.iter().min().unwrap() <= 1, "{sizes_of_folds:?}");
        for (d, &n) in sizes.iter().enumerate() {
            let mut per_fold = vec![0usize; k];
            for (i, &s) in stratum.iter().enumerate() {
                if s == d {
                    per_fold[fold[i]] += 1;
                }
            }
            assert!(per_fold.iter().max().unwrap() - per_fold.iter().min().unwrap() <= 1, "driver {d}: {per_fold:?}");
            if n >= k {
                assert!(per_fold.iter().all(|&c| c < n), "driver {d} ({n} cases) all in one fold: {per_fold:?}");
            }
        }
    }
}
