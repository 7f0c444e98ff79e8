//! Seeded percentile bootstrap (Efron): B replicates of a statistic on resamples drawn with replacement; the
//! (1 − level)/2 and (1 + level)/2 type-7 quantiles of the replicate values are the interval.
//!
//! Determinism: replicate b draws from its own ChaCha8 stream (`seed`, stream b), and replicates are collected in
//! index order, so the result is the same for any number of rayon threads. A replicate whose statistic fails
//! (e.g. a resample with all speeds equal) is dropped and counted; the interval is `None` if fewer than half of
//! the replicates succeed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Bootstrap settings (defaults: 2000 replicates, 95 % level, seed 20240607).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct BootstrapSettings {
    /// Number of replicates B.
    pub replicates: usize,
    /// Confidence level of the percentile interval.
    pub level: f64,
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
}

impl Default for BootstrapSettings {
    fn default() -> Self {
        Self { replicates: 2000, level: 0.95, seed: 20240607 }
    }
}

/// A percentile interval of one statistic.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Interval {
    /// The statistic on the full sample.
    pub estimate: f64,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Replicates that gave a finite value.
    pub replicates_ok: usize,
}

impl Interval {
    /// Whether `x` lies in [lo, hi].
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// Indices of one resample of `n` items for replicate `b` (with replacement).
pub fn resample_indices(n: usize, seed: u64, b: u64) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(b);
    (0..n).map(|_| rng.random_range(0..n)).collect()
}

/// Stratified version: resamples each group of `sizes[g]` items separately (indices within the group), so
/// that every replicate keeps the group sizes (ROC: dangerous and normal events). Replicate b uses ChaCha8
/// stream b, drawing group 0 first, then group 1, …
pub fn bootstrap_groups<F>(
    sizes: &[usize],
    estimate: &[f64],
    settings: &BootstrapSettings,
    stat: F,
) -> Vec<Option<Interval>>
where
    F: Fn(&[Vec<usize>]) -> Option<Vec<f64>> + Sync,
{
    if sizes.contains(&0) || sizes.is_empty() || settings.replicates == 0 {
        return vec![None; estimate.len()];
    }
    let reps: Vec<Option<Vec<f64>>> = (0..settings.replicates as u64)
        .into_par_iter()
        .map(|b| {
            let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
            rng.set_stream(b);
            let idx: Vec<Vec<usize>> =
                sizes.iter().map(|&n| (0..n).map(|_| rng.random_range(0..n)).collect()).collect();
            stat(&idx)
        })
        .collect();
    intervals(&reps, estimate, settings)
}

/// Runs `stat` on `settings.replicates` resamples of `n` items (it receives the resampled indices) and
/// returns, per component of the statistic's output vector, the percentile interval around `estimate[k]`.
/// `stat` returns `None` for a replicate it cannot evaluate; non-finite components are dropped per component.
pub fn bootstrap<F>(n: usize, estimate: &[f64], settings: &BootstrapSettings, stat: F) -> Vec<Option<Interval>>
where
    F: Fn(&[usize]) -> Option<Vec<f64>> + Sync,
{
    let k = estimate.len();
    if n == 0 || settings.replicates == 0 {
        return vec![None; k];
    }
    let reps: Vec<Option<Vec<f64>>> =
        (0..settings.replicates as u64).into_par_iter().map(|b| stat(&resample_indices(n, settings.seed, b))).collect();
    intervals(&reps, estimate, settings)
}

/// The item indices of one cluster resample for replicate `b`: I = `members.len()` clusters drawn with
/// replacement from ChaCha8 (`seed`, stream b), each drawn cluster contributing all its items (`members[c]`) in
/// draw order. With one item per cluster (item i = cluster i) this is [`resample_indices`].
pub fn cluster_resample(members: &[Vec<usize>], seed: u64, b: u64) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(b);
    let k = members.len();
    let mut idx = Vec::new();
    for _ in 0..k {
        idx.extend_from_slice(&members[rng.random_range(0..k)]);
    }
    idx
}

/// The items of each cluster from the cluster index of every item (`cluster_of[i]` < `clusters`).
pub fn members(cluster_of: &[usize], clusters: usize) -> Vec<Vec<usize>> {
    let mut m = vec![Vec::new(); clusters];
    for (i, &c) in cluster_of.iter().enumerate() {
        if let Some(v) = m.get_mut(c) {
            v.push(i);
        }
    }
    m
}

/// The replicate values of `stat` on `settings.replicates` cluster resamples ([`cluster_resample`]), in
/// replicate order (independent of the thread count); `None` for a replicate `stat` cannot evaluate.
pub fn clustered_replicates<F>(members: &[Vec<usize>], settings: &BootstrapSettings, stat: F) -> Vec<Option<Vec<f64>>>
where
    F: Fn(&[usize]) -> Option<Vec<f64>> + Sync,
{
    if members.is_empty() {
        return vec![None; settings.replicates];
    }
    (0..settings.replicates as u64)
        .into_par_iter()
        .map(|b| stat(&cluster_resample(members, settings.seed, b)))
        .collect()
}

/// Cluster bootstrap (resampling whole clusters, the items of a drawn cluster all enter): percentile intervals
/// of each component of `stat` around `estimate`, as [`bootstrap`].
pub fn bootstrap_clustered<F>(
    members: &[Vec<usize>],
    estimate: &[f64],
    settings: &BootstrapSettings,
    stat: F,
) -> Vec<Option<Interval>>
where
    F: Fn(&[usize]) -> Option<Vec<f64>> + Sync,
{
    if members.is_empty() || settings.replicates == 0 {
        return vec![None; estimate.len()];
    }
    intervals(&clustered_replicates(members, settings, stat), estimate, settings)
}

/// Percentile intervals per component of the replicate values.
pub fn intervals(reps: &[Option<Vec<f64>>], estimate: &[f64], settings: &BootstrapSettings) -> Vec<Option<Interval>> {
    let k = estimate.len();
    let alpha = ((1.0 - settings.level) / 2.0).clamp(0.0, 0.5);
    (0..k)
        .map(|j| {
            let mut vals: Vec<f64> = reps
                .iter()
                .filter_map(|r| r.as_ref().and_then(|v| v.get(j).copied()))
                .filter(|v| v.is_finite())
                .collect();
            if vals.len() * 2 < settings.replicates || !estimate[j].is_finite() {
                return None;
            }
            vals.sort_by(f64::total_cmp);
            let lo = super::quantile_sorted(&vals, alpha).ok()?;
            let hi = super::quantile_sorted(&vals, 1.0 - alpha).ok()?;
            Some(Interval { estimate: estimate[j], lo, hi, replicates_ok: vals.len() })
        })
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn mean_ci(jobs: usize) -> Option<Interval> {
        let x: Vec<f64> = (0..50).map(|i| (i as f64 * 0.37).sin()).collect();
        let m = x.iter().sum::<f64>() / 50.0;
        let s = BootstrapSettings { replicates: 500, level: 0.95, seed: 7 };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().unwrap();
        pool.install(|| {
            bootstrap(50, &[m], &s, |idx| Some(vec![idx.iter().map(|&i| x[i]).sum::<f64>() / idx.len() as f64]))[0]
        })
    }

    #[test]
    fn same_result_for_any_thread_count() {
        let a = mean_ci(1).unwrap();
        let b = mean_ci(2).unwrap();
        let c = mean_ci(5).unwrap();
        assert_eq!(a, b);
        assert_eq!(a, c);
        assert!(a.lo < a.estimate && a.estimate < a.hi, "{a:?}");
        assert_eq!(a.replicates_ok, 500);
    }

    #[test]
    fn interval_of_normal_mean_matches_theory() {
        // Mean of 400 draws of N(0,1) via Box–Muller on a fixed stream: CI half-width ≈ 1.96/√400 = 0.098.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let x: Vec<f64> = (0..400)
            .map(|_| {
                let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
                (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            })
            .collect();
        let m = x.iter().sum::<f64>() / 400.0;
        let s = BootstrapSettings { replicates: 1000, level: 0.95, seed: 3 };
        let ci = bootstrap(400, &[m], &s, |idx| Some(vec![idx.iter().map(|&i| x[i]).sum::<f64>() / 400.0]))[0].unwrap();
        let half = (ci.hi - ci.lo) / 2.0;
        assert!((half - 0.098).abs() < 0.02, "half-width {half}");
    }

    #[test]
    fn groups_keep_sizes_and_single_group_equals_plain() {
        let x: Vec<f64> = (0..30).map(|i| i as f64).collect();
        let s = BootstrapSettings { replicates: 200, level: 0.9, seed: 9 };
        let mean = |idx: &[usize]| idx.iter().map(|&i| x[i]).sum::<f64>() / idx.len() as f64;
        let plain = bootstrap(30, &[14.5], &s, |idx| Some(vec![mean(idx)]));
        let grouped = bootstrap_groups(&[30], &[14.5], &s, |g| Some(vec![mean(&g[0])]));
        assert_eq!(plain, grouped);
        let sizes = bootstrap_groups(&[3, 5], &[3.0, 5.0], &s, |g| Some(vec![g[0].len() as f64, g[1].len() as f64]));
        assert_eq!(sizes[0].unwrap().lo, 3.0);
        assert_eq!(sizes[1].unwrap().hi, 5.0);
        assert_eq!(bootstrap_groups(&[3, 0], &[1.0], &s, |_| Some(vec![1.0])), vec![None]);
    }

    #[test]
    fn singleton_clusters_equal_the_plain_bootstrap_and_clusters_stay_whole() {
        let x: Vec<f64> = (0..40).map(|i| (i as f64 * 0.7).cos()).collect();
        let s = BootstrapSettings { replicates: 300, level: 0.9, seed: 5 };
        let mean = |idx: &[usize]| Some(vec![idx.iter().map(|&i| x[i]).sum::<f64>() / idx.len() as f64]);
        let single: Vec<Vec<usize>> = (0..40).map(|i| vec![i]).collect();
        assert_eq!(bootstrap(40, &[0.0], &s, mean), bootstrap_clustered(&single, &[0.0], &s, mean));
        // Clusters {0,1,2}, {3}, {4,5}: every resample holds whole clusters, 3 draws.
        let m = members(&[0, 0, 0, 1, 2, 2], 3);
        assert_eq!(m, vec![vec![0, 1, 2], vec![3], vec![4, 5]]);
        for b in 0..50 {
            let idx = cluster_resample(&m, 1, b);
            let whole = m.iter().all(|c| {
                let k = idx.iter().filter(|i| c.contains(i)).count();
                k % c.len() == 0
            });
            assert!(whole, "{idx:?}");
        }
    }

    #[test]
    fn failing_replicates_give_none() {
        let s = BootstrapSettings { replicates: 100, level: 0.95, seed: 1 };
        assert_eq!(bootstrap(10, &[1.0], &s, |_| None), vec![None]);
        assert_eq!(bootstrap(0, &[1.0], &s, |_| Some(vec![1.0])), vec![None]);
    }
}
