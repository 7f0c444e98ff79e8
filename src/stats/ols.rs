//! Ordinary least squares of y on one regressor x with the statistics of the paper's Table 1.
//!
//! With x̄, ȳ the means, Sxx = Σ(xᵢ − x̄)², Sxy = Σ(xᵢ − x̄)(yᵢ − ȳ):
//! slope b = Sxy/Sxx, intercept a = ȳ − b·x̄, residuals eᵢ = yᵢ − a − b·xᵢ, s² = Σeᵢ²/(n − 2),
//! se(b) = √(s²/Sxx), se(a) = √(s²·(1/n + x̄²/Sxx)), t = b/se(b), two-sided p = 2·P(T_{n−2} > |t|)
//! (Student t, statrs), R² = 1 − Σeᵢ²/Σ(yᵢ − ȳ)², Durbin–Watson d = Σ(eᵢ − eᵢ₋₁)²/Σeᵢ² over the residuals
//! in the order given (the caller passes event time order).
//!
//! Degenerate input is an error, never a NaN: n < 3, zero variance of x, non-finite values. A perfect fit
//! (all residuals 0) has se = 0 and |t| = ∞, which is reported as an error too, because t, p and DW are then
//! undefined.

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Why a regression could not be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OlsError {
    /// x and y differ in length.
    #[error("regression: x has {x} values but y has {y}")]
    Length {
        /// Length of x.
        x: usize,
        /// Length of y.
        y: usize,
    },
    /// Fewer than 3 points (df = n − 2 would be < 1).
    #[error("regression needs at least 3 points, got {0}")]
    TooFew(usize),
    /// A value is NaN or infinite.
    #[error("regression: {which}[{index}] = {value} is not finite")]
    NotFinite {
        /// `x` or `y`.
        which: &'static str,
        /// Position.
        index: usize,
        /// Value.
        value: f64,
    },
    /// All x equal: the slope is undefined.
    #[error("regression: all {n} x values equal {value} (zero variance), the slope is undefined")]
    ZeroVariance {
        /// Number of points.
        n: usize,
        /// The common value.
        value: f64,
    },
    /// Residuals are all zero: t, p and Durbin–Watson are undefined.
    #[error("regression: the {n} points lie exactly on a line (zero residual variance); t, p and DW are undefined")]
    PerfectFit {
        /// Number of points.
        n: usize,
    },
}

/// One OLS fit with its tests.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct OlsFit {
    /// Number of points.
    pub n: usize,
    /// Slope b.
    pub slope: f64,
    /// Intercept a.
    pub intercept: f64,
    /// Standard error of the slope.
    pub se_slope: f64,
    /// Standard error of the intercept.
    pub se_intercept: f64,
    /// t statistic of the slope, df = n − 2.
    pub t: f64,
    /// Two-sided p value of the slope.
    pub p: f64,
    /// Coefficient of determination (0 when y has no variance).
    pub r2: f64,
    /// Durbin–Watson statistic of the residuals in input order.
    pub durbin_watson: f64,
}

impl OlsFit {
    /// Slope significantly different from 0 at level `alpha` (docs/statistics.md: speed dependent when p < 0.05).
    pub fn significant(&self, alpha: f64) -> bool {
        self.p < alpha
    }
}

/// Slope and intercept only (used inside the bootstrap); same checks as [`ols`] except the residual test.
pub fn ols_line(x: &[f64], y: &[f64]) -> Result<(f64, f64), OlsError> {
    let (slope, intercept, _, _) = moments(x, y)?;
    Ok((slope, intercept))
}

/// Checks and the sufficient statistics: (slope, intercept, x̄, Sxx).
fn moments(x: &[f64], y: &[f64]) -> Result<(f64, f64, f64, f64), OlsError> {
    if x.len() != y.len() {
        return Err(OlsError::Length { x: x.len(), y: y.len() });
    }
    let n = x.len();
    if n < 3 {
        return Err(OlsError::TooFew(n));
    }
    for (which, v) in [("x", x), ("y", y)] {
        if let Some((index, &value)) = v.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(OlsError::NotFinite { which, index, value });
        }
    }
    let nf = n as f64;
    let mx = x.iter().sum::<f64>() / nf;
    let my = y.iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (&xi, &yi) in x.iter().zip(y) {
        sxx += (xi - mx) * (xi - mx);
        sxy += (xi - mx) * (yi - my);
    }
    // Zero variance, also when rounding leaves a tiny positive Sxx for identical values.
    let spread = x.iter().fold(0.0f64, |m, &xi| m.max((xi - x[0]).abs()));
    // (x values are finite here, so Sxx is a number; `<= 0.0` covers an exact zero.)
    if sxx <= 0.0 || spread == 0.0 {
        return Err(OlsError::ZeroVariance { n, value: x[0] });
    }
    let slope = sxy / sxx;
    Ok((slope, my - slope * mx, mx, sxx))
}

/// Fits y = intercept + slope·x and computes the Table 1 statistics.
pub fn ols(x: &[f64], y: &[f64]) -> Result<OlsFit, OlsError> {
    let (slope, intercept, mx, sxx) = moments(x, y)?;
    let n = x.len();
    let nf = n as f64;
    let my = y.iter().sum::<f64>() / nf;
    let resid: Vec<f64> = x.iter().zip(y).map(|(&xi, &yi)| yi - intercept - slope * xi).collect();
    let sse: f64 = resid.iter().map(|e| e * e).sum();
    let sst: f64 = y.iter().map(|&yi| (yi - my) * (yi - my)).sum();
    let df = nf - 2.0;
    let s2 = sse / df;
    let se_slope = (s2 / sxx).sqrt();
    // sse ≥ 0 and finite for finite input; exactly 0 means a perfect fit.
    if se_slope.is_nan() || se_slope <= 0.0 || sse <= 0.0 {
        return Err(OlsError::PerfectFit { n });
    }
    let se_intercept = (s2 * (1.0 / nf + mx * mx / sxx)).sqrt();
    let t = slope / se_slope;
    let p = two_sided_p(t, df);
    let r2 = if sst > 0.0 { 1.0 - sse / sst } else { 0.0 };
    let dw = resid.windows(2).map(|w| (w[1] - w[0]) * (w[1] - w[0])).sum::<f64>() / sse;
    Ok(OlsFit { n, slope, intercept, se_slope, se_intercept, t, p, r2, durbin_watson: dw })
}

/// 2·P(T_df > |t|) for Student's t with `df` degrees of freedom.
pub fn two_sided_p(t: f64, df: f64) -> f64 {
    match StudentsT::new(0.0, 1.0, df) {
        Ok(dist) => (2.0 * dist.sf(t.abs())).clamp(0.0, 1.0),
        // df is ≥ 1 for every caller (n ≥ 3); keep a defined value anyway.
        Err(_) => 1.0,
    }
}

/// The cluster-robust test of an OLS slope: CR1 (Liang–Zeger sandwich with the small-sample factor
/// G/(G − 1)·(N − 1)/(N − 2), statsmodels' `cov_type="cluster"` default) and t with G − 1 df (G clusters).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct ClusterRobust {
    /// Clusters G.
    pub clusters: usize,
    /// CR1 standard error of the slope.
    pub se_slope: f64,
    /// slope / se_slope.
    pub t: f64,
    /// Degrees of freedom, G − 1.
    pub df: f64,
    /// Two-sided p of t against t(G − 1).
    pub p: f64,
}

/// [`ClusterRobust`] of the OLS slope of y on x, with `cluster[k]` the cluster (0-based) of point k; `None` with
/// fewer than 2 clusters or a zero sandwich (every cluster's score 0).
///
/// V(b) = c · Σ_g (Σ_{i∈g} (xᵢ − x̄)·eᵢ)² / Sxx², c = G/(G − 1)·(N − 1)/(N − 2): the slope element of
/// (X'X)⁻¹ (Σ_g X_g'e_g e_g'X_g) (X'X)⁻¹ for X = [1, x].
pub fn cluster_robust_slope(x: &[f64], y: &[f64], cluster: &[usize]) -> Result<Option<ClusterRobust>, OlsError> {
    let (slope, intercept, mx, sxx) = moments(x, y)?;
    if cluster.len() != x.len() {
        return Err(OlsError::Length { x: x.len(), y: cluster.len() });
    }
    let groups = cluster.iter().max().map_or(0, |m| m + 1);
    let mut score = vec![0.0; groups];
    let mut seen = vec![false; groups];
    for ((&xi, &yi), &g) in x.iter().zip(y).zip(cluster) {
        score[g] += (xi - mx) * (yi - intercept - slope * xi);
        seen[g] = true;
    }
    let g = seen.iter().filter(|&&s| s).count();
    if g < 2 {
        return Ok(None);
    }
    let (gf, nf) = (g as f64, x.len() as f64);
    let c = gf / (gf - 1.0) * (nf - 1.0) / (nf - 2.0);
    let meat: f64 = score.iter().map(|s| s * s).sum();
    let se_slope = (c * meat).sqrt() / sxx;
    if !(se_slope.is_finite() && se_slope > 0.0) {
        return Ok(None);
    }
    let t = slope / se_slope;
    let df = gf - 1.0;
    Ok(Some(ClusterRobust { clusters: g, se_slope, t, df, p: two_sided_p(t, df) }))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Deserialize, schemars::JsonSchema)]
    struct Case {
        name: String,
        x: Vec<f64>,
        y: Vec<f64>,
        intercept: f64,
        slope: f64,
        se_intercept: f64,
        se_slope: f64,
        t: f64,
        p: f64,
        r2: f64,
        durbin_watson: f64,
    }
    #[derive(Deserialize, schemars::JsonSchema)]
    struct Reference {
        ols: Vec<Case>,
    }

    fn close(name: &str, what: &str, got: f64, want: f64) {
        // 1e-9 absolute, or relative for values far from 1 (p = 1e-103, t ≈ 30).
        let tol = 1e-9 * want.abs().max(1.0);
        assert!((got - want).abs() <= tol, "{name} {what}: {got} vs reference {want} (diff {})", got - want);
    }

    /// statsmodels 0.15.0 OLS / durbin_watson (scripts/stats_reference.py → fixtures/stats/reference.json).
    #[test]
    fn equals_statsmodels() {
        let r: Reference = serde_json::from_str(crate::stats::REFERENCE_JSON).unwrap();
        assert_eq!(r.ols.len(), 5);
        for c in &r.ols {
            let f = ols(&c.x, &c.y).unwrap();
            assert_eq!(f.n, c.x.len());
            close(&c.name, "slope", f.slope, c.slope);
            close(&c.name, "intercept", f.intercept, c.intercept);
            close(&c.name, "se_slope", f.se_slope, c.se_slope);
            close(&c.name, "se_intercept", f.se_intercept, c.se_intercept);
            close(&c.name, "t", f.t, c.t);
            close(&c.name, "r2", f.r2, c.r2);
            close(&c.name, "durbin_watson", f.durbin_watson, c.durbin_watson);
            // p: absolute 1e-9, and relative 1e-6 for the tiny ones (t tail through the incomplete beta).
            assert!((f.p - c.p).abs() <= 1e-9, "{} p: {} vs {}", c.name, f.p, c.p);
            if c.p > 0.0 {
                assert!(((f.p - c.p) / c.p).abs() <= 1e-6, "{} p relative: {} vs {}", c.name, f.p, c.p);
            }
        }
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        assert_eq!(ols(&[1.0, 2.0], &[1.0, 2.0]), Err(OlsError::TooFew(2)));
        assert!(matches!(ols(&[3.0, 3.0, 3.0], &[1.0, 2.0, 3.0]), Err(OlsError::ZeroVariance { n: 3, .. })));
        assert!(matches!(ols(&[0.1, 0.1, 0.1, 0.1], &[1.0, 2.0, 3.0, 0.0]), Err(OlsError::ZeroVariance { .. })));
        assert!(matches!(ols(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]), Err(OlsError::PerfectFit { n: 3 })));
        assert!(matches!(ols(&[1.0, f64::NAN, 3.0], &[2.0, 4.0, 6.0]), Err(OlsError::NotFinite { which: "x", .. })));
        assert!(matches!(ols(&[1.0, 2.0], &[2.0]), Err(OlsError::Length { .. })));
    }

    #[derive(Deserialize)]
    struct RobustCase {
        name: String,
        x: Vec<f64>,
        y: Vec<f64>,
        cluster: Vec<usize>,
        clusters: usize,
        se_slope_naive: f64,
        p_naive: f64,
        se_slope_cr1: f64,
        t_cr1: f64,
        df_cr1: f64,
        p_cr1: f64,
    }

    /// statsmodels 0.15.0 `OLS(...).fit(cov_type="cluster", use_t=True)` (scripts/cluster_robust_reference.py →
    /// fixtures/stats/cluster_robust_reference.json): CR1 SE, t, df = G − 1 and p to 1e-9.
    #[test]
    fn cluster_robust_equals_statsmodels_cr1() {
        #[derive(Deserialize)]
        struct Robust {
            cases: Vec<RobustCase>,
        }
        let r: Robust =
            serde_json::from_str(include_str!("../../fixtures/stats/cluster_robust_reference.json")).unwrap();
        assert_eq!(r.cases.len(), 5);
        for c in &r.cases {
            let naive = ols(&c.x, &c.y).unwrap();
            close(&c.name, "naive SE", naive.se_slope, c.se_slope_naive);
            close(&c.name, "naive p", naive.p, c.p_naive);
            let cr = cluster_robust_slope(&c.x, &c.y, &c.cluster).unwrap().unwrap();
            assert_eq!(cr.clusters, c.clusters, "{}", c.name);
            close(&c.name, "CR1 SE", cr.se_slope, c.se_slope_cr1);
            close(&c.name, "CR1 t", cr.t, c.t_cr1);
            close(&c.name, "df", cr.df, c.df_cr1);
            close(&c.name, "CR1 p", cr.p, c.p_cr1);
        }
        // One cluster: no robust SE.
        let c = &r.cases[0];
        assert_eq!(cluster_robust_slope(&c.x, &c.y, &vec![0; c.x.len()]).unwrap(), None);
    }
}
