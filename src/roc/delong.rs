//! DeLong test of the difference of two correlated (paired) ROC AUCs.
//!
//! E. R. DeLong, D. M. DeLong, D. L. Clarke-Pearson (1988), "Comparing the areas under two or more correlated
//! receiver operating characteristic curves: a nonparametric approach", *Biometrics* 44(3), 837–845.
//!
//! Two detectors a and b score the same m positives X₁…X_m (dangerous events) and n negatives Y₁…Y_n (normal
//! events); a higher score means "more likely positive". With the kernel ψ(x, y) = 1 if x > y, ½ if x = y,
//! 0 otherwise, for each detector r:
//!
//! - AUC  Â = (1/mn) Σᵢ Σⱼ ψ(Xᵢ, Yⱼ) (Mann–Whitney, ties ½),
//! - structural components V₁₀(Xᵢ) = (1/n) Σⱼ ψ(Xᵢ, Yⱼ) and V₀₁(Yⱼ) = (1/m) Σᵢ ψ(Xᵢ, Yⱼ),
//! - S₁₀ = 1/(m−1) Σᵢ (V₁₀ᵃ(Xᵢ) − Âᵃ)(V₁₀ᵇ(Xᵢ) − Âᵇ) (2 × 2 over r, s ∈ {a, b}), S₀₁ likewise with n − 1,
//! - Cov(Â) = S = S₁₀/m + S₀₁/n.
//!
//! The difference D = Âᵃ − Âᵇ has Var(D) = S_aa + S_bb − 2 S_ab (computed here as the sample variances of the
//! component differences V₁₀ᵃ − V₁₀ᵇ and V₀₁ᵃ − V₀₁ᵇ, algebraically the same), z = D / √Var(D), two-sided
//! p = 2 Φ(−|z|) (standard normal, `statrs`), CI = D ∓ Φ⁻¹((1 + level)/2) √Var(D).
//!
//! The components are counted from sorted copies of the scores (binary search, O((m + n) log(m + n))); the
//! tests compare with the brute-force double sum and with an independent numpy implementation of the
//! midrank algorithm of Sun & Xu (2014, IEEE Signal Processing Letters 21(11), 1389–1393),
//! `scripts/delong_reference.py` → `fixtures/stats/delong_reference.json`.
//!
//! Degenerate cases give a [`DelongStatus`] and `None` instead of NaN: fewer than 2 positives or negatives
//! (the sample covariances need m − 1, n − 1 ≥ 1), or a zero variance of the difference (e.g. identical scores,
//! or both detectors separating perfectly).

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal};

/// Whether the test could be carried out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum DelongStatus {
    /// z, p and the CI are defined.
    Ok,
    /// Fewer than 2 positives or 2 negatives: no variance estimate.
    TooFewEvents,
    /// The variance of the AUC difference is zero (to rounding): z undefined.
    ZeroVariance,
}

/// Result of [`delong_paired`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DelongTest {
    /// Positives (dangerous events).
    pub m: usize,
    /// Negatives (normal events).
    pub n: usize,
    /// AUC of detector a.
    pub auc_a: f64,
    /// AUC of detector b.
    pub auc_b: f64,
    /// auc_a − auc_b.
    pub diff: f64,
    /// DeLong variance of auc_a (S_aa); `None` when m or n < 2.
    pub var_a: Option<f64>,
    /// DeLong variance of auc_b (S_bb).
    pub var_b: Option<f64>,
    /// DeLong covariance of auc_a and auc_b (S_ab).
    pub cov_ab: Option<f64>,
    /// Variance of the difference, S_aa + S_bb − 2 S_ab.
    pub var_diff: Option<f64>,
    /// Standard error of the difference.
    pub se: Option<f64>,
    /// z = diff / se (status `ok` only).
    pub z: Option<f64>,
    /// Two-sided p of H₀: AUC_a = AUC_b (status `ok` only).
    pub p: Option<f64>,
    /// Confidence interval of the difference at `level` (status `ok` only).
    pub ci: Option<[f64; 2]>,
    /// Confidence level of `ci`.
    pub level: f64,
    /// Whether z, p and the CI are defined.
    pub status: DelongStatus,
}

/// Invalid input of [`delong_paired`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DelongError {
    /// a and b do not score the same events.
    #[error(
        "DeLong test needs the same events for both detectors: a has {a_pos} positives and {a_neg} negatives, \
         b has {b_pos} and {b_neg}"
    )]
    NotPaired {
        /// Positives scored by a.
        a_pos: usize,
        /// Negatives scored by a.
        a_neg: usize,
        /// Positives scored by b.
        b_pos: usize,
        /// Negatives scored by b.
        b_neg: usize,
    },
    /// No positives or no negatives: the AUC is undefined.
    #[error("DeLong test needs at least one positive and one negative event (got {m} and {n})")]
    Empty {
        /// Positives.
        m: usize,
        /// Negatives.
        n: usize,
    },
    /// A score is NaN.
    #[error("DeLong test: a score is NaN")]
    NaN,
    /// `level` is not in (0, 1).
    #[error("DeLong test: confidence level {0} is not in (0, 1)")]
    Level(f64),
}

/// Twice the structural components of one detector: for each positive 2·#{neg < x} + #{neg = x}, for each
/// negative 2·#{pos > y} + #{pos = y} (integers, so exact), and their total 2·Σψ.
fn components(pos: &[f64], neg: &[f64]) -> (Vec<u64>, Vec<u64>, u64) {
    let sorted = |v: &[f64]| {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s
    };
    let (sp, sn) = (sorted(pos), sorted(neg));
    let v10: Vec<u64> = pos
        .iter()
        .map(|&x| {
            let below = sn.partition_point(|&y| y < x);
            let not_above = sn.partition_point(|&y| y <= x);
            (2 * below + (not_above - below)) as u64
        })
        .collect();
    let v01: Vec<u64> = neg
        .iter()
        .map(|&y| {
            let below = sp.partition_point(|&x| x < y);
            let not_above = sp.partition_point(|&x| x <= y);
            (2 * (sp.len() - not_above) + (not_above - below)) as u64
        })
        .collect();
    let total = v10.iter().sum();
    (v10, v01, total)
}

/// Structural components from the doubled counts: count / (2 · size of the other group).
fn halves(v: &[u64], other: usize) -> Vec<f64> {
    v.iter().map(|&c| c as f64 / (2.0 * other as f64)).collect()
}

/// DeLong covariance S₁₀/m + S₀₁/n of two detectors' AUCs from their components (m = `x10.len()`,
/// n = `x01.len()`).
fn cov_auc(x10: &[f64], y10: &[f64], x01: &[f64], y01: &[f64]) -> f64 {
    cov(x10, y10) / x10.len() as f64 + cov(x01, y01) / x01.len() as f64
}

/// Sample covariance (divisor k − 1) of two equally long sequences.
fn cov(a: &[f64], b: &[f64]) -> f64 {
    let k = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / k, b.iter().sum::<f64>() / k);
    a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum::<f64>() / (k - 1.0)
}

/// DeLong test of AUC(a) − AUC(b) on paired scores: `a_pos[i]` and `b_pos[i]` score the same positive event i,
/// `a_neg[j]` and `b_neg[j]` the same negative j. Higher score = more likely positive; ±∞ are allowed (ordinary
/// extreme scores), NaN is an error. `level` is the confidence level of the CI (0.95).
pub fn delong_paired(
    a_pos: &[f64],
    a_neg: &[f64],
    b_pos: &[f64],
    b_neg: &[f64],
    level: f64,
) -> Result<DelongTest, DelongError> {
    let (m, n) = (a_pos.len(), a_neg.len());
    if b_pos.len() != m || b_neg.len() != n {
        return Err(DelongError::NotPaired { a_pos: m, a_neg: n, b_pos: b_pos.len(), b_neg: b_neg.len() });
    }
    if m == 0 || n == 0 {
        return Err(DelongError::Empty { m, n });
    }
    if a_pos.iter().chain(a_neg).chain(b_pos).chain(b_neg).any(|x| x.is_nan()) {
        return Err(DelongError::NaN);
    }
    if !(level > 0.0 && level < 1.0) {
        return Err(DelongError::Level(level));
    }
    let (a10, a01, ta) = components(a_pos, a_neg);
    let (b10, b01, tb) = components(b_pos, b_neg);
    let mn2 = 2.0 * m as f64 * n as f64;
    let (auc_a, auc_b) = (ta as f64 / mn2, tb as f64 / mn2);
    let diff = auc_a - auc_b;
    let mut out = DelongTest {
        m,
        n,
        auc_a,
        auc_b,
        diff,
        var_a: None,
        var_b: None,
        cov_ab: None,
        var_diff: None,
        se: None,
        z: None,
        p: None,
        ci: None,
        level,
        status: DelongStatus::TooFewEvents,
    };
    if m < 2 || n < 2 {
        return Ok(out);
    }
    let (a10, b10) = (halves(&a10, n), halves(&b10, n));
    let (a01, b01) = (halves(&a01, m), halves(&b01, m));
    let var_a = cov_auc(&a10, &a10, &a01, &a01);
    let var_b = cov_auc(&b10, &b10, &b01, &b01);
    let cov_ab = cov_auc(&a10, &b10, &a01, &b01);
    let d10: Vec<f64> = a10.iter().zip(&b10).map(|(x, y)| x - y).collect();
    let d01: Vec<f64> = a01.iter().zip(&b01).map(|(x, y)| x - y).collect();
    let var_diff = cov_auc(&d10, &d10, &d01, &d01).max(0.0);
    let se = var_diff.sqrt();
    out.var_a = Some(var_a);
    out.var_b = Some(var_b);
    out.cov_ab = Some(cov_ab);
    out.var_diff = Some(var_diff);
    out.se = Some(se);
    // Relative to the single-AUC variances: what is left of a difference of identical components is rounding.
    if var_diff <= 1e-12 * (var_a + var_b) || !var_diff.is_finite() {
        out.status = DelongStatus::ZeroVariance;
        return Ok(out);
    }
    let normal = Normal::standard();
    let z = diff / se;
    let q = normal.inverse_cdf(0.5 + level / 2.0);
    out.z = Some(z);
    out.p = Some((2.0 * normal.sf(z.abs())).min(1.0));
    out.ci = Some([diff - q * se, diff + q * se]);
    out.status = DelongStatus::Ok;
    Ok(out)
}

/// Result of [`delong_clustered`]: the cluster-robust (Obuchowski 1997) variance of the paired AUC difference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ClusteredTest {
    /// Clusters I holding at least one case.
    pub clusters: usize,
    /// AUC of a.
    pub auc_a: f64,
    /// AUC of b.
    pub auc_b: f64,
    /// auc_a − auc_b.
    pub diff: f64,
    /// Clustered variance of auc_a.
    pub var_a: Option<f64>,
    /// Clustered variance of auc_b.
    pub var_b: Option<f64>,
    /// Clustered covariance of auc_a and auc_b.
    pub cov_ab: Option<f64>,
    /// Clustered variance of the difference.
    pub var_diff: Option<f64>,
    /// Its square root.
    pub se: Option<f64>,
    /// diff / se.
    pub z: Option<f64>,
    /// Two-sided p.
    pub p: Option<f64>,
    /// CI of the difference at `level`.
    pub ci: Option<[f64; 2]>,
    /// `ok`, `too_few_events` (fewer than 2 clusters, or no positive or negative) or `zero_variance`.
    pub status: DelongStatus,
}

/// Per-cluster influence of one detector: ((V₁₀ sum − mᵢθ)/M + (V₀₁ sum − nᵢθ)/N) for each cluster i.
fn cluster_influence(v10: &[f64], v01: &[f64], cl_pos: &[usize], cl_neg: &[usize], auc: f64, k: usize) -> Vec<f64> {
    let (m, n) = (v10.len() as f64, v01.len() as f64);
    let mut out = vec![0.0; k];
    for (&c, &v) in cl_pos.iter().zip(v10) {
        out[c] += (v - auc) / m;
    }
    for (&c, &v) in cl_neg.iter().zip(v01) {
        out[c] += (v - auc) / n;
    }
    out
}

/// Cluster-robust DeLong test of AUC(a) − AUC(b) (N. A. Obuchowski 1997, "Nonparametric analysis of clustered
/// ROC curve data", *Biometrics* 53, 567–578). `cl_pos[i]`, `cl_neg[j]` are the cluster indices (< K) of
/// positive i and negative j. With the DeLong components V₁₀ (over all M positives) and V₀₁ (over all N
/// negatives), their per-cluster sums V₁₀ᵢ, V₀₁ᵢ over the mᵢ positives and nᵢ negatives of cluster i and the I
/// clusters holding a case:
///
/// Cov(Âʳ, Âˢ) = I/(I−1) Σᵢ [(V₁₀ᵢʳ − mᵢÂʳ)/M + (V₀₁ᵢʳ − nᵢÂʳ)/N]·[(V₁₀ᵢˢ − mᵢÂˢ)/M + (V₀₁ᵢˢ − nᵢÂˢ)/N],
///
/// which is Obuchowski's S₁₀/M + S₀₁/N + (S₁₁ʳˢ + S₁₁ˢʳ)/(MN); Var(Âᵃ − Âᵇ) = Sᵃᵃ + Sᵇᵇ − 2Sᵃᵇ. Scores as in
/// [`delong_paired`].
#[allow(clippy::too_many_arguments)]
pub fn delong_clustered(
    a_pos: &[f64],
    a_neg: &[f64],
    b_pos: &[f64],
    b_neg: &[f64],
    cl_pos: &[usize],
    cl_neg: &[usize],
    level: f64,
) -> Result<ClusteredTest, DelongError> {
    let plain = delong_paired(a_pos, a_neg, b_pos, b_neg, level)?;
    let (m, n) = (a_pos.len(), a_neg.len());
    if cl_pos.len() != m || cl_neg.len() != n {
        return Err(DelongError::NotPaired { a_pos: m, a_neg: n, b_pos: cl_pos.len(), b_neg: cl_neg.len() });
    }
    let k = cl_pos.iter().chain(cl_neg).max().map_or(0, |&c| c + 1);
    let mut used = vec![false; k];
    for &c in cl_pos.iter().chain(cl_neg) {
        used[c] = true;
    }
    let clusters = used.iter().filter(|&&u| u).count();
    let mut out = ClusteredTest {
        clusters,
        auc_a: plain.auc_a,
        auc_b: plain.auc_b,
        diff: plain.diff,
        var_a: None,
        var_b: None,
        cov_ab: None,
        var_diff: None,
        se: None,
        z: None,
        p: None,
        ci: None,
        status: DelongStatus::TooFewEvents,
    };
    if clusters < 2 {
        return Ok(out);
    }
    let (a10, a01, _) = components(a_pos, a_neg);
    let (b10, b01, _) = components(b_pos, b_neg);
    let (a10, b10) = (halves(&a10, n), halves(&b10, n));
    let (a01, b01) = (halves(&a01, m), halves(&b01, m));
    let ia = cluster_influence(&a10, &a01, cl_pos, cl_neg, plain.auc_a, k);
    let ib = cluster_influence(&b10, &b01, cl_pos, cl_neg, plain.auc_b, k);
    let f = clusters as f64 / (clusters as f64 - 1.0);
    let dot = |x: &[f64], y: &[f64]| f * x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
    let d: Vec<f64> = ia.iter().zip(&ib).map(|(x, y)| x - y).collect();
    let (var_a, var_b, cov_ab, var_diff) = (dot(&ia, &ia), dot(&ib, &ib), dot(&ia, &ib), dot(&d, &d).max(0.0));
    let se = var_diff.sqrt();
    out.var_a = Some(var_a);
    out.var_b = Some(var_b);
    out.cov_ab = Some(cov_ab);
    out.var_diff = Some(var_diff);
    out.se = Some(se);
    if var_diff <= 1e-12 * (var_a + var_b) || !var_diff.is_finite() {
        out.status = DelongStatus::ZeroVariance;
        return Ok(out);
    }
    let normal = Normal::standard();
    let z = plain.diff / se;
    let q = normal.inverse_cdf(0.5 + level / 2.0);
    out.z = Some(z);
    out.p = Some((2.0 * normal.sf(z.abs())).min(1.0));
    out.ci = Some([plain.diff - q * se, plain.diff + q * se]);
    out.status = DelongStatus::Ok;
    Ok(out)
}

/// Two-sided p of a statistic `z` referred to Student's t with `clusters` − 1 degrees of freedom (the
/// small-sample reference of a cluster-robust variance from I clusters); 1 below 2 clusters.
pub fn t_p(z: f64, clusters: usize) -> f64 {
    use statrs::distribution::StudentsT;
    if clusters < 2 || !z.is_finite() {
        return 1.0;
    }
    match StudentsT::new(0.0, 1.0, (clusters - 1) as f64) {
        Ok(t) => (2.0 * t.sf(z.abs())).min(1.0),
        Err(_) => 1.0,
    }
}

/// A p value in words: `p < 0.001` below 0.001, else `p = 0.xyz`.
fn p_text(p: f64) -> String {
    if p < 0.001 { "p < 0.001".into() } else { format!("p = {p:.3}") }
}

/// Plain-words verdict of a two-sided test at significance `alpha`, e.g. "risk_thr1 AUC higher than ttc
/// (0.912 vs 0.801), p = 0.003" or "no significant difference between risk_thr1 and ttc at 5 % (…)".
pub fn verdict(a: &str, b: &str, t: &DelongTest, alpha: f64) -> String {
    let aucs = format!("AUC {:.3} vs {:.3}", t.auc_a, t.auc_b);
    match (t.status, t.p) {
        (DelongStatus::Ok, Some(p)) if p < alpha => {
            let dir = if t.diff > 0.0 { "higher" } else { "lower" };
            format!("{a} AUC {dir} than {b} ({aucs}), {}", p_text(p))
        }
        (DelongStatus::Ok, Some(p)) => {
            format!("no significant difference between {a} and {b} at {} % ({aucs}, {})", alpha * 100.0, p_text(p))
        }
        (DelongStatus::TooFewEvents, _) => format!(
            "no test: {} dangerous and {} normal events, the DeLong variance needs at least 2 of each ({aucs})",
            t.m, t.n
        ),
        _ => format!("no test: the DeLong variance of the difference is zero ({aucs})"),
    }
}

/// Plain-words verdict of the clustered test at significance `alpha` (as [`verdict`], naming the clusters).
pub fn clustered_verdict(a: &str, b: &str, t: &ClusteredTest, alpha: f64) -> String {
    let aucs = format!("AUC {:.3} vs {:.3}", t.auc_a, t.auc_b);
    let cl = crate::format::plural(t.clusters, "cluster");
    match (t.status, t.p) {
        (DelongStatus::Ok, Some(p)) if p < alpha => {
            let dir = if t.diff > 0.0 { "higher" } else { "lower" };
            format!("{a} AUC {dir} than {b} ({aucs}), clustered {}, {cl}", p_text(p))
        }
        (DelongStatus::Ok, Some(p)) => format!(
            "no significant difference between {a} and {b} at {} % ({aucs}, clustered {}, {cl})",
            alpha * 100.0,
            p_text(p)
        ),
        (DelongStatus::TooFewEvents, _) => {
            format!("no test: the clustered variance needs at least 2 clusters ({aucs}, {cl})")
        }
        _ => format!("no test: the clustered variance of the difference is zero ({aucs}, {cl})"),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use serde::Deserialize;

    /// Cases of `fixtures/stats/delong_reference.json` (scripts/delong_reference.py, numpy + scipy).
    #[derive(Deserialize, schemars::JsonSchema)]
    struct Case {
        name: String,
        a_pos: Vec<f64>,
        a_neg: Vec<f64>,
        b_pos: Vec<f64>,
        b_neg: Vec<f64>,
        m: usize,
        n: usize,
        auc_a: f64,
        auc_b: f64,
        var_a: f64,
        var_b: f64,
        cov_ab: f64,
        diff: f64,
        var_diff: f64,
        se: f64,
        z: f64,
        p: f64,
        ci95: [f64; 2],
    }
    #[derive(Deserialize, schemars::JsonSchema)]
    struct Reference {
        cases: Vec<Case>,
    }

    const REFERENCE: &str = include_str!("../../fixtures/stats/delong_reference.json");

    #[test]
    fn equals_numpy_fast_delong_reference_to_1e9() {
        let r: Reference = serde_json::from_str(REFERENCE).unwrap();
        assert!(r.cases.len() >= 3);
        let mut with_ties = 0;
        for c in &r.cases {
            let t = delong_paired(&c.a_pos, &c.a_neg, &c.b_pos, &c.b_neg, 0.95).unwrap();
            let close = |what: &str, got: f64, want: f64| {
                assert!((got - want).abs() <= 1e-9, "{}: {what} {got} vs numpy {want}", c.name);
            };
            assert_eq!((t.m, t.n, t.status), (c.m, c.n, DelongStatus::Ok), "{}", c.name);
            close("auc_a", t.auc_a, c.auc_a);
            close("auc_b", t.auc_b, c.auc_b);
            close("diff", t.diff, c.diff);
            close("var_a", t.var_a.unwrap(), c.var_a);
            close("var_b", t.var_b.unwrap(), c.var_b);
            close("cov_ab", t.cov_ab.unwrap(), c.cov_ab);
            close("var_diff", t.var_diff.unwrap(), c.var_diff);
            close("se", t.se.unwrap(), c.se);
            close("z", t.z.unwrap(), c.z);
            close("p", t.p.unwrap(), c.p);
            close("ci lo", t.ci.unwrap()[0], c.ci95[0]);
            close("ci hi", t.ci.unwrap()[1], c.ci95[1]);
            let tied = |p: &[f64], q: &[f64]| p.iter().any(|x| q.contains(x));
            if tied(&c.a_pos, &c.a_neg) || tied(&c.b_pos, &c.b_neg) {
                with_ties += 1;
            }
        }
        assert!(with_ties >= 3, "at least 3 reference cases have ties between positives and negatives");
    }

    /// Cases of `fixtures/stats/clustered_delong_reference.json` (scripts/clustered_delong_reference.py, numpy;
    /// Obuchowski 1997 written out from the paper's S₁₀, S₀₁, S₁₁ terms over the kernel matrix).
    #[derive(Deserialize, schemars::JsonSchema)]
    struct ClusteredCase {
        name: String,
        a_pos: Vec<f64>,
        a_neg: Vec<f64>,
        b_pos: Vec<f64>,
        b_neg: Vec<f64>,
        c_pos: Vec<usize>,
        c_neg: Vec<usize>,
        clusters: usize,
        auc_a: f64,
        auc_b: f64,
        var_a: f64,
        var_b: f64,
        cov_ab: f64,
        var_diff: f64,
        se: f64,
        z: f64,
        p: f64,
        ci95: [f64; 2],
    }
    #[derive(Deserialize, schemars::JsonSchema)]
    struct ClusteredReference {
        cases: Vec<ClusteredCase>,
    }

    #[test]
    fn clustered_equals_numpy_obuchowski_reference_to_1e9() {
        let r: ClusteredReference =
            serde_json::from_str(include_str!("../../fixtures/stats/clustered_delong_reference.json")).unwrap();
        assert!(r.cases.len() >= 4);
        let mut with_ties = 0;
        for c in &r.cases {
            let t = delong_clustered(&c.a_pos, &c.a_neg, &c.b_pos, &c.b_neg, &c.c_pos, &c.c_neg, 0.95).unwrap();
            let close = |what: &str, got: f64, want: f64| {
                assert!((got - want).abs() <= 1e-9, "{}: {what} {got} vs numpy {want}", c.name);
            };
            assert_eq!((t.clusters, t.status), (c.clusters, DelongStatus::Ok), "{}", c.name);
            close("auc_a", t.auc_a, c.auc_a);
            close("auc_b", t.auc_b, c.auc_b);
            close("var_a", t.var_a.unwrap(), c.var_a);
            close("var_b", t.var_b.unwrap(), c.var_b);
            close("cov_ab", t.cov_ab.unwrap(), c.cov_ab);
            close("var_diff", t.var_diff.unwrap(), c.var_diff);
            close("se", t.se.unwrap(), c.se);
            close("z", t.z.unwrap(), c.z);
            close("p", t.p.unwrap(), c.p);
            close("ci lo", t.ci.unwrap()[0], c.ci95[0]);
            close("ci hi", t.ci.unwrap()[1], c.ci95[1]);
            let tied = |p: &[f64], q: &[f64]| p.iter().any(|x| q.contains(x));
            if tied(&c.a_pos, &c.a_neg) || tied(&c.b_pos, &c.b_neg) {
                with_ties += 1;
            }
        }
        assert!(with_ties >= 3, "reference cases with ties between positives and negatives: {with_ties}");
    }

    #[test]
    fn clustered_degenerate_cases() {
        let t = delong_clustered(&[1.0, 2.0], &[0.0, 1.0], &[2.0, 1.0], &[1.0, 0.0], &[0, 0], &[0, 0], 0.95).unwrap();
        assert_eq!((t.clusters, t.status, t.p), (1, DelongStatus::TooFewEvents, None));
        let same =
            delong_clustered(&[1.0, 2.0], &[0.0, 1.0], &[1.0, 2.0], &[0.0, 1.0], &[0, 1], &[0, 1], 0.95).unwrap();
        assert_eq!(same.status, DelongStatus::ZeroVariance);
        assert!(delong_clustered(&[1.0], &[0.0], &[1.0], &[0.0], &[0, 1], &[0], 0.95).is_err());
    }

    /// Standard normal draw (Box–Muller).
    fn gauss(rng: &mut ChaCha8Rng) -> f64 {
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Rejection rates at 5 % (clustered, plain) of a null simulation (H₀ true: both detectors have the same
    /// AUC by symmetry): 80 clusters of 3 positives and 3 negatives, score = effect + e + 1·[positive] with
    /// e ~ N(0, 1) per case and, per detector and cluster, one N(0, 1) effect shared by the cluster's positives
    /// and negatives (`shared`) or separate N(0, 1) effects for its positives and its negatives.
    fn null_rates(shared: bool, reps: usize, seed: u64) -> (f64, f64) {
        let (clusters, per) = (80usize, 3usize);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cl: Vec<usize> = (0..clusters).flat_map(|c| std::iter::repeat_n(c, per)).collect();
        let (mut rej_clustered, mut rej_plain) = (0usize, 0usize);
        for _ in 0..reps {
            let effects = |rng: &mut ChaCha8Rng| -> (Vec<f64>, Vec<f64>) {
                let p: Vec<f64> = (0..clusters).map(|_| gauss(rng)).collect();
                let n = if shared { p.clone() } else { (0..clusters).map(|_| gauss(rng)).collect() };
                (p, n)
            };
            let ((ua_p, ua_n), (ub_p, ub_n)) = (effects(&mut rng), effects(&mut rng));
            let mut draw =
                |u: &[f64], shift: f64| -> Vec<f64> { cl.iter().map(|&c| u[c] + gauss(&mut rng) + shift).collect() };
            let (ap, an) = (draw(&ua_p, 1.0), draw(&ua_n, 0.0));
            let (bp, bn) = (draw(&ub_p, 1.0), draw(&ub_n, 0.0));
            let t = delong_clustered(&ap, &an, &bp, &bn, &cl, &cl, 0.95).unwrap();
            let plain = delong_paired(&ap, &an, &bp, &bn, 0.95).unwrap();
            rej_clustered += usize::from(t.p.unwrap() < 0.05);
            rej_plain += usize::from(plain.p.unwrap() < 0.05);
        }
        (rej_clustered as f64 / reps as f64, rej_plain as f64 / reps as f64)
    }

    /// 2,000 replicates (seeded), separate cluster effects for positives and negatives: the clustered test
    /// rejects within 3.9–6.1 % (the binomial 95 % range around 5 % is ±1 %); the plain DeLong test, which
    /// treats the 480 cases as independent, is reported beside it and is anticonservative (asserted > 10 %).
    #[test]
    fn null_simulation_with_cluster_effects_keeps_the_clustered_level() {
        let (rc, rp) = null_rates(false, 2000, 20261222);
        eprintln!("null simulation, separate effects: clustered rejection {rc:.4}, plain {rp:.4} (2000 replicates)");
        assert!((0.039..=0.061).contains(&rc), "clustered rejection rate {rc}");
        assert!(rp > 0.10, "plain rejection rate {rp}");
    }

    /// The shared-effect design (one effect for a cluster's positives and negatives), 2,000 replicates (seeded):
    /// the clustered test rejects within 3.9–6.1 % as well; the plain test is reported beside it and is
    /// conservative there (within a cluster a high positive comes with a high negative, a negative covariance the
    /// plain variance leaves out; asserted < 5 %). docs/statistics.md "Cluster-robust DeLong test".
    #[test]
    fn null_simulation_with_a_shared_cluster_effect_keeps_the_clustered_level() {
        let (rc, rp) = null_rates(true, 2000, 20261224);
        eprintln!("null simulation, shared effect: clustered rejection {rc:.4}, plain {rp:.4} (2000 replicates)");
        assert!((0.039..=0.061).contains(&rc), "clustered rejection rate {rc}");
        assert!(rp < 0.05, "plain rejection rate {rp}");
    }

    /// Rejection rates at 5 % of the clustered test with few clusters: `clusters` clusters of `per` positives
    /// and `per` negatives, the shared-effect design of [`null_rates`]; (normal reference, t with I − 1 df).
    pub(crate) fn few_cluster_rates(clusters: usize, per: usize, reps: usize, seed: u64) -> (f64, f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cl: Vec<usize> = (0..clusters).flat_map(|c| std::iter::repeat_n(c, per)).collect();
        let (mut rz, mut rt, mut ok) = (0usize, 0usize, 0usize);
        for _ in 0..reps {
            let ua: Vec<f64> = (0..clusters).map(|_| gauss(&mut rng)).collect();
            let ub: Vec<f64> = (0..clusters).map(|_| gauss(&mut rng)).collect();
            let mut draw =
                |u: &[f64], shift: f64| -> Vec<f64> { cl.iter().map(|&c| u[c] + gauss(&mut rng) + shift).collect() };
            let (ap, an) = (draw(&ua, 1.0), draw(&ua, 0.0));
            let (bp, bn) = (draw(&ub, 1.0), draw(&ub, 0.0));
            let t = delong_clustered(&ap, &an, &bp, &bn, &cl, &cl, 0.95).unwrap();
            let Some(z) = t.z else { continue };
            ok += 1;
            rz += usize::from(t.p.unwrap() < 0.05);
            rt += usize::from(t_p(z, clusters) < 0.05);
        }
        (rz as f64 / ok.max(1) as f64, rt as f64 / ok.max(1) as f64)
    }

    /// Asserted: the clustered test referred to t with I − 1 df rejects a true H₀ in at most 7 % of 1,000 data sets
    /// at 4 and at 10 clusters (the normal reference: 13–15 % at 4, 8 % at 10, printed beside it).
    #[test]
    fn clustered_test_with_t_reference_keeps_its_level_at_4_and_10_clusters() {
        for (i, seed) in [(4usize, 44u64), (10, 1010)] {
            let (z, t) = few_cluster_rates(i, 10, 1000, seed);
            eprintln!("clustered null, {i} clusters: t(I-1) rejection {t:.3}, normal reference {z:.3}");
            assert!(t <= 0.07, "{i} clusters: {t}");
        }
    }

    #[test]
    #[ignore = "measurement of the clustered test's level with few clusters (about 20 s in a debug build)"]
    fn few_cluster_levels() {
        for i in [2usize, 3, 4, 5, 6, 8, 10, 15, 20] {
            for per in [3usize, 10] {
                let (z, t) = few_cluster_rates(i, per, 2000, 7 + i as u64);
                eprintln!("clusters {i:>2}, {per:>2}+{per:<2} cases each: z {z:.4}, t(I-1) {t:.4}");
            }
        }
    }

    /// The shared-effect design at 10,000 replicates (binomial SE 0.22 %), printed:
    /// `cargo test --release --lib -- --ignored null_simulation_shared_effect_10000 --nocapture`.
    #[test]
    #[ignore = "measurement, 10,000 replicates (about a minute in a debug build)"]
    fn null_simulation_shared_effect_10000() {
        let (rc, rp) = null_rates(true, 10_000, 20261223);
        eprintln!("null simulation, shared effect: clustered rejection {rc:.4}, plain {rp:.4} (10000 replicates)");
    }

    /// The double sum of the definition, for comparison.
    fn brute(pos: &[f64], neg: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
        let psi = |x: f64, y: f64| {
            if x > y {
                1.0
            } else if x == y {
                0.5
            } else {
                0.0
            }
        };
        let v10: Vec<f64> =
            pos.iter().map(|&x| neg.iter().map(|&y| psi(x, y)).sum::<f64>() / neg.len() as f64).collect();
        let v01: Vec<f64> =
            neg.iter().map(|&y| pos.iter().map(|&x| psi(x, y)).sum::<f64>() / pos.len() as f64).collect();
        (v10.iter().sum::<f64>() / pos.len() as f64, v10, v01)
    }

    #[test]
    fn sorted_counting_equals_the_double_sum_with_ties_and_infinities() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for round in 0..50 {
            let (m, n) = (rng.random_range(2..30), rng.random_range(2..40));
            let draw = |rng: &mut ChaCha8Rng, k: usize, shift: f64| -> Vec<f64> {
                (0..k)
                    .map(|_| match rng.random_range(0..10) {
                        0 => f64::NEG_INFINITY,
                        1 => f64::INFINITY,
                        _ => (rng.random_range(0.0..6.0f64) + shift).round(),
                    })
                    .collect()
            };
            let (ap, an) = (draw(&mut rng, m, 1.0), draw(&mut rng, n, 0.0));
            let (bp, bn) = (draw(&mut rng, m, 0.5), draw(&mut rng, n, 0.0));
            let t = delong_paired(&ap, &an, &bp, &bn, 0.95).unwrap();
            let (aa, a10, a01) = brute(&ap, &an);
            let (ab, b10, b01) = brute(&bp, &bn);
            assert!((t.auc_a - aa).abs() < 1e-12 && (t.auc_b - ab).abs() < 1e-12, "round {round}");
            let d10: Vec<f64> = a10.iter().zip(&b10).map(|(x, y)| x - y).collect();
            let d01: Vec<f64> = a01.iter().zip(&b01).map(|(x, y)| x - y).collect();
            let var = cov(&d10, &d10) / m as f64 + cov(&d01, &d01) / n as f64;
            assert!((t.var_diff.unwrap() - var).abs() < 1e-12, "round {round}");
            let sab = cov(&a10, &b10) / m as f64 + cov(&a01, &b01) / n as f64;
            let recomposed = t.var_a.unwrap() + t.var_b.unwrap() - 2.0 * sab;
            assert!((recomposed - var).abs() < 1e-12, "round {round}");
        }
    }

    #[test]
    fn invariant_under_monotone_transforms_and_antisymmetric() {
        let (ap, an) = (vec![3.0, 2.0, 2.0, 5.0, 1.0], vec![1.0, 2.0, 0.0, 0.0, 2.0, 1.0]);
        let (bp, bn) = (vec![0.4, 0.9, 0.3, 0.8, 0.8], vec![0.3, 0.1, 0.5, 0.2, 0.9, 0.3]);
        let t = delong_paired(&ap, &an, &bp, &bn, 0.95).unwrap();
        let f = |v: &[f64]| v.iter().map(|x| (x * 0.7).exp() - 4.0).collect::<Vec<f64>>();
        let u = delong_paired(&f(&ap), &f(&an), &bp, &bn, 0.95).unwrap();
        assert_eq!(t, u);
        let r = delong_paired(&bp, &bn, &ap, &an, 0.95).unwrap();
        assert!((r.diff + t.diff).abs() < 1e-15 && (r.z.unwrap() + t.z.unwrap()).abs() < 1e-12);
        assert!((r.p.unwrap() - t.p.unwrap()).abs() < 1e-15);
        let ci = t.ci.unwrap();
        assert!(ci[0] < t.diff && t.diff < ci[1]);
    }

    #[test]
    fn degenerate_cases_have_a_status_not_nan() {
        // Identical detectors: zero variance of the difference.
        let (p, n) = (vec![1.0, 2.0, 3.0], vec![0.0, 2.0, 1.0, 0.5]);
        let t = delong_paired(&p, &n, &p, &n, 0.95).unwrap();
        assert_eq!(t.status, DelongStatus::ZeroVariance);
        assert_eq!((t.diff, t.z, t.p, t.ci), (0.0, None, None, None));
        assert!(verdict("a", "b", &t, 0.05).contains("zero"));
        // Both separate perfectly.
        let t = delong_paired(&[5.0, 6.0], &[1.0, 2.0], &[9.0, 8.0], &[0.0, 1.0], 0.95).unwrap();
        assert_eq!((t.status, t.auc_a, t.auc_b), (DelongStatus::ZeroVariance, 1.0, 1.0));
        // One positive.
        let t = delong_paired(&[1.0], &[0.0, 2.0], &[1.0], &[0.0, 0.5], 0.95).unwrap();
        assert_eq!((t.status, t.auc_a, t.auc_b, t.se), (DelongStatus::TooFewEvents, 0.5, 1.0, None));
        assert!(verdict("a", "b", &t, 0.05).contains("at least 2"));
        // Invalid input.
        assert!(matches!(delong_paired(&[1.0], &[0.0], &[1.0, 2.0], &[0.0], 0.95), Err(DelongError::NotPaired { .. })));
        assert!(matches!(delong_paired(&[], &[0.0], &[], &[0.0], 0.95), Err(DelongError::Empty { .. })));
        assert_eq!(delong_paired(&[f64::NAN], &[0.0], &[1.0], &[0.0], 0.95), Err(DelongError::NaN));
        assert_eq!(delong_paired(&[1.0], &[0.0], &[1.0], &[0.0], 1.0), Err(DelongError::Level(1.0)));
    }

    #[test]
    fn verdict_words() {
        let r: Reference = serde_json::from_str(REFERENCE).unwrap();
        let sig = r.cases.iter().find(|c| c.name.starts_with("significant")).unwrap();
        let t = delong_paired(&sig.a_pos, &sig.a_neg, &sig.b_pos, &sig.b_neg, 0.95).unwrap();
        assert_eq!(
            verdict("risk_thr1", "ttc", &t, 0.05),
            "risk_thr1 AUC higher than ttc (AUC 0.811 vs 0.626), p < 0.001"
        );
        let c = &r.cases[0];
        let t = delong_paired(&c.a_pos, &c.a_neg, &c.b_pos, &c.b_neg, 0.95).unwrap();
        assert_eq!(
            verdict("a", "b", &t, 0.05),
            "no significant difference between a and b at 5 % (AUC 0.747 vs 0.660, p = 0.108)"
        );
    }
}
