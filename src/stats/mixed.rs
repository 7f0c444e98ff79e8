//! Linear mixed model with a random intercept per group (docs/statistics.md "Drivers: a mixed model"):
//!
//! y_ij = a + b·x_ij + u_i + ε_ij,   u_i ~ N(0, τ²),   ε_ij ~ N(0, σ²),
//!
//! for onsets j of driver i — 1/TTC or TM at braking onset (eqs. 4 and 6) against ego speed x. Fitted by REML
//! (restricted maximum likelihood: the likelihood of the residual contrasts, which makes σ² and τ² unbiased for
//! the loss of the two fixed effects). With λ = τ²/σ² and H_i = I + λ·11ᵀ for group i, the REML log-likelihood
//! with σ² profiled out is
//!
//! ℓ(λ) = −½ [ (N − 2)(ln 2πσ̂² + 1) + Σᵢ ln(1 + nᵢλ) + ln det XᵀH⁻¹X ],   σ̂² = rᵀH⁻¹r / (N − 2),
//!
//! r = y − Xβ̂ with β̂ the GLS estimate; H_i⁻¹ = I − λ/(1 + nᵢλ)·11ᵀ, so every term is a sum over groups of
//! their sufficient statistics and one evaluation costs O(groups). ℓ is maximised over λ ≥ 0 on a grid, then by
//! golden-section search. Reported: a, b with their standard errors (σ̂²(XᵀH⁻¹X)⁻¹), τ, σ, the intraclass
//! correlation ICC = τ²/(τ² + σ²) = λ/(1 + λ), per group the BLUP ûᵢ = nᵢλ/(1 + nᵢλ)·(r̄ᵢ) with its conditional
//! SD √(τ²σ²/(σ² + nᵢτ²)), and:
//!
//! - the likelihood-ratio test of τ² = 0, LR = 2(ℓ(λ̂) − ℓ(0)), against the 50:50 mixture of χ²₀ and χ²₁ (the
//!   null value lies on the boundary of the parameter space: Self & Liang, JASA 82, 1987): p = ½·P(χ²₁ ≥ LR);
//! - profile-likelihood 95 % intervals: of the ICC from the profile of λ, {λ: 2(ℓ(λ̂) − ℓ(λ)) ≤ χ²₁,₀.₉₅}, and of
//!   τ from the REML likelihood maximised over σ² at each τ², both closed at 0 when the bound is reached there.

use statrs::function::erf::erfc;

/// χ²₁ 95 % quantile: the profile-likelihood drop of a 95 % interval.
const CHI2_1_95: f64 = 3.841_458_820_694_124;
/// Largest λ searched (τ = 100σ): beyond it the drivers' means are taken as fixed.
const LAMBDA_MAX: f64 = 1e4;

/// Why a mixed model was not fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MixedError {
    /// Inputs of different lengths.
    #[error("x has {x} values, y {y} and the groups {g}")]
    Lengths { x: usize, y: usize, g: usize },
    /// A value that is not finite.
    #[error("value {index} is not finite (x = {x}, y = {y})")]
    NotFinite { index: usize, x: f64, y: f64 },
    /// Too few observations or groups.
    #[error("needs at least 2 groups and 4 observations, got {groups} groups and {n} observations")]
    TooFew { n: usize, groups: usize },
    /// The speeds do not vary (the slope is not estimable) or the residuals vanish.
    #[error("the fixed effects are not estimable: x does not vary, or y is fitted exactly")]
    Degenerate,
}

/// One group's (driver's) random effect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupEffect {
    /// Observations of the group.
    pub n: usize,
    /// Best linear unbiased predictor ûᵢ of its intercept offset.
    pub blup: f64,
    /// Conditional SD of uᵢ given the data, √(τ²σ²/(σ² + nᵢτ²)).
    pub cond_sd: f64,
}

/// A REML fit of the random-intercept model.
#[derive(Debug, Clone, PartialEq)]
pub struct MixedFit {
    /// Observations and groups.
    pub n: usize,
    pub groups: usize,
    /// Fixed effects: intercept a and slope b, with standard errors.
    pub a: f64,
    pub b: f64,
    pub se_a: f64,
    pub se_b: f64,
    /// Between-group SD τ and within-group SD σ.
    pub tau: f64,
    pub sigma: f64,
    /// τ²/(τ² + σ²), with its 95 % profile-likelihood interval.
    pub icc: f64,
    pub icc_ci: (f64, f64),
    /// 95 % profile-likelihood interval of τ.
    pub tau_ci: (f64, f64),
    /// LR statistic of τ² = 0 and its p-value against the 50:50 χ²₀/χ²₁ mixture.
    pub lrt: f64,
    pub lrt_p: f64,
    /// Maximised REML log-likelihood (with the 2π constant).
    pub reml_loglik: f64,
    /// Per group, in group index order.
    pub effects: Vec<GroupEffect>,
}

/// Sufficient statistics of one group: n, Σx, Σx², Σy, Σxy, Σy².
#[derive(Debug, Clone, Copy, Default)]
struct Suff {
    n: f64,
    sx: f64,
    sxx: f64,
    sy: f64,
    sxy: f64,
    syy: f64,
}

/// What one λ gives: the GLS fixed effects, XᵀH⁻¹X and rᵀH⁻¹r.
#[derive(Debug, Clone, Copy)]
struct AtLambda {
    beta: [f64; 2],
    /// XᵀH⁻¹X as [[a00, a01], [a01, a11]].
    a: [f64; 3],
    rss: f64,
    log_det_h: f64,
}

/// The groups of one size nᵢ, summed: H_i⁻¹ = I − c(nᵢ)·11ᵀ depends on the group only through nᵢ, so every term
/// of the likelihood is a sum over the distinct sizes (one evaluation costs O(sizes), not O(groups)).
#[derive(Debug, Clone, Copy, Default)]
struct SizeClass {
    /// nᵢ and the number of groups of that size.
    n: f64,
    count: f64,
    /// Σ over those groups of Σx, Σy, (Σx)², Σx·Σy, (Σy)².
    sx: f64,
    sy: f64,
    sx_sx: f64,
    sx_sy: f64,
    sy_sy: f64,
}

#[derive(Debug)]
struct Model {
    groups: Vec<Suff>,
    n: f64,
    /// Σ over all groups.
    total: Suff,
    /// Groups by size (sizes ascending; empty groups left out).
    sizes: Vec<SizeClass>,
}

impl Model {
    fn new(groups: Vec<Suff>, n: f64) -> Self {
        let mut total = Suff::default();
        let mut by_size: std::collections::BTreeMap<u64, SizeClass> = std::collections::BTreeMap::new();
        for g in groups.iter().filter(|g| g.n > 0.0) {
            total.n += g.n;
            total.sx += g.sx;
            total.sxx += g.sxx;
            total.sy += g.sy;
            total.sxy += g.sxy;
            total.syy += g.syy;
            // Counts are whole numbers below 2⁵³.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let c = by_size.entry(g.n as u64).or_insert(SizeClass { n: g.n, ..SizeClass::default() });
            c.count += 1.0;
            c.sx += g.sx;
            c.sy += g.sy;
            c.sx_sx += g.sx * g.sx;
            c.sx_sy += g.sx * g.sy;
            c.sy_sy += g.sy * g.sy;
        }
        Self { groups, n, total, sizes: by_size.into_values().collect() }
    }

    fn at(&self, lambda: f64) -> Option<AtLambda> {
        let t = &self.total;
        let (mut a, mut bv, mut q, mut log_det_h) = ([t.n, t.sx, t.sxx], [t.sy, t.sxy], t.syy, 0.0);
        for s in &self.sizes {
            let c = lambda / (1.0 + s.n * lambda);
            a[0] -= c * s.n * s.n * s.count;
            a[1] -= c * s.n * s.sx;
            a[2] -= c * s.sx_sx;
            bv[0] -= c * s.n * s.sy;
            bv[1] -= c * s.sx_sy;
            q -= c * s.sy_sy;
            log_det_h += s.count * s.n.mul_add(lambda, 1.0).ln();
        }
        let det = a[0].mul_add(a[2], -a[1] * a[1]);
        if !(det > 0.0 && det.is_finite()) {
            return None;
        }
        let beta = [(a[2] * bv[0] - a[1] * bv[1]) / det, (a[0] * bv[1] - a[1] * bv[0]) / det];
        let rss = q - beta[0] * bv[0] - beta[1] * bv[1];
        (rss > 0.0).then_some(AtLambda { beta, a, rss, log_det_h })
    }

    /// REML log-likelihood at (σ², λ).
    fn loglik(&self, s2: f64, at: &AtLambda) -> f64 {
        let dof = self.n - 2.0;
        let det = at.a[0].mul_add(at.a[2], -at.a[1] * at.a[1]);
        -0.5 * (dof * (2.0 * std::f64::consts::PI * s2).ln() + at.log_det_h + det.ln() + at.rss / s2)
    }

    /// REML log-likelihood with σ² profiled out.
    fn profiled(&self, lambda: f64) -> f64 {
        self.at(lambda).map_or(f64::NEG_INFINITY, |at| self.loglik(at.rss / (self.n - 2.0), &at))
    }

    /// The REML log-likelihood maximised over σ² at a fixed τ² (golden section on ln σ²).
    fn profile_tau2(&self, tau2: f64, s2_hint: f64) -> f64 {
        let f = |ls: f64| {
            let s2 = ls.exp();
            self.at(tau2 / s2).map_or(f64::NEG_INFINITY, |at| self.loglik(s2, &at))
        };
        let c = s2_hint.max(1e-300).ln();
        let (x, fx) = golden_max(f, c - 4.0, c + 4.0, 1e-9);
        fx.max(f(x))
    }
}

/// The maximum of a unimodal `f` on [lo, hi] by golden-section search to `tol` (absolute in x).
fn golden_max(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, tol: f64) -> (f64, f64) {
    const R: f64 = 0.618_033_988_749_894_9;
    let (mut x1, mut x2) = (hi - R * (hi - lo), lo + R * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..200 {
        if (hi - lo).abs() <= tol {
            break;
        }
        if f1 < f2 {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + R * (hi - lo);
            f2 = f(x2);
        } else {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - R * (hi - lo);
            f1 = f(x1);
        }
    }
    if f1 >= f2 { (x1, f1) } else { (x2, f2) }
}

/// The point of [lo, hi] where a function falling from above `level` at `lo` to below it at `hi` (or rising, the
/// other way round) crosses `level`, by bisection.
fn crossing(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, level: f64) -> f64 {
    let above_lo = f(lo) >= level;
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) >= level) == above_lo {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-9 * (1.0 + hi.abs()) {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The λ maximising the profiled REML likelihood on [0, `LAMBDA_MAX`].
fn argmax_lambda(m: &Model) -> f64 {
    let grid: Vec<f64> = std::iter::once(0.0).chain((-32..=16).map(|k| 10f64.powf(f64::from(k) / 4.0))).collect();
    let values: Vec<f64> = grid.iter().map(|&l| m.profiled(l)).collect();
    let best = (0..grid.len()).max_by(|&i, &j| values[i].total_cmp(&values[j])).unwrap_or(0);
    let lo = grid[best.saturating_sub(1)];
    let hi = grid[(best + 1).min(grid.len() - 1)];
    let (x, fx) = golden_max(|l| m.profiled(l), lo, hi, 1e-13 * (1.0 + grid[best]));
    if fx >= values[best] { x } else { grid[best] }
}

/// The point estimates of the model only — fixed effects, τ, σ and the BLUPs — for resampling loops (a
/// parametric bootstrap refits thousands of times): no LR test, no profile intervals.
#[derive(Debug, Clone, PartialEq)]
pub struct PointFit {
    /// Fixed intercept a and slope b.
    pub a: f64,
    pub b: f64,
    /// Between-group SD τ and within-group SD σ.
    pub tau: f64,
    pub sigma: f64,
    /// Per group (in group index order), the BLUP ûᵢ; 0 for a group without observations.
    pub blups: Vec<f64>,
}

/// The model's sufficient statistics, checked.
fn model(x: &[f64], y: &[f64], group: &[usize]) -> Result<Model, MixedError> {
    if x.len() != y.len() || x.len() != group.len() {
        return Err(MixedError::Lengths { x: x.len(), y: y.len(), g: group.len() });
    }
    if let Some(i) = (0..x.len()).find(|&i| !x[i].is_finite() || !y[i].is_finite()) {
        return Err(MixedError::NotFinite { index: i, x: x[i], y: y[i] });
    }
    let n_groups = group.iter().max().map_or(0, |&g| g + 1);
    let mut groups = vec![Suff::default(); n_groups];
    for ((&xi, &yi), &g) in x.iter().zip(y).zip(group) {
        let s = &mut groups[g];
        s.n += 1.0;
        s.sx += xi;
        s.sxx += xi * xi;
        s.sy += yi;
        s.sxy += xi * yi;
        s.syy += yi * yi;
    }
    let present = groups.iter().filter(|g| g.n > 0.0).count();
    if present < 2 || x.len() < 4 {
        return Err(MixedError::TooFew { n: x.len(), groups: present });
    }
    Ok(Model::new(groups, x.len() as f64))
}

impl Model {
    /// ûᵢ = nᵢλ/(1 + nᵢλ)·r̄ᵢ of every group at the GLS estimate of λ.
    fn blups(&self, lambda: f64, at: &AtLambda) -> impl Iterator<Item = (f64, f64)> + '_ {
        let beta = at.beta;
        self.groups.iter().map(move |g| {
            let r = g.sy - beta[0] * g.n - beta[1] * g.sx;
            let shrink = lambda / g.n.mul_add(lambda, 1.0);
            (shrink * r, shrink)
        })
    }
}

/// [`PointFit`] of the random-intercept model (the estimates of [`fit_random_intercept`], bit for bit).
pub fn fit_point(x: &[f64], y: &[f64], group: &[usize]) -> Result<PointFit, MixedError> {
    let m = model(x, y, group)?;
    let lambda = argmax_lambda(&m);
    let at = m.at(lambda).ok_or(MixedError::Degenerate)?;
    let s2 = at.rss / (m.n - 2.0);
    let blups = m.blups(lambda, &at).map(|(u, _)| u).collect();
    Ok(PointFit { a: at.beta[0], b: at.beta[1], tau: (lambda * s2).sqrt(), sigma: s2.sqrt(), blups })
}

/// Fits the random-intercept model to `y` against `x` with `group[k]` the group (0-based) of observation k.
/// Groups without observations are left out of the counts; their effects are reported with n = 0.
pub fn fit_random_intercept(x: &[f64], y: &[f64], group: &[usize]) -> Result<MixedFit, MixedError> {
    let m = model(x, y, group)?;
    let present = m.groups.iter().filter(|g| g.n > 0.0).count();
    let lambda = argmax_lambda(&m);
    let at = m.at(lambda).ok_or(MixedError::Degenerate)?;
    let s2 = at.rss / (m.n - 2.0);
    let best = m.loglik(s2, &at);
    let det = at.a[0].mul_add(at.a[2], -at.a[1] * at.a[1]);
    let (se_a, se_b) = ((s2 * at.a[2] / det).sqrt(), (s2 * at.a[0] / det).sqrt());
    let at0 = m.at(0.0).ok_or(MixedError::Degenerate)?;
    let null = m.loglik(at0.rss / (m.n - 2.0), &at0);
    let lrt = (2.0 * (best - null)).max(0.0);
    let lrt_p = if lrt > 0.0 { 0.5 * erfc((lrt / 2.0).sqrt()) } else { 1.0 };
    let level = best - CHI2_1_95 / 2.0;
    let lambda_ci = profile_interval(|l| m.profiled(l), lambda, level, LAMBDA_MAX);
    let tau2 = lambda * s2;
    let tau2_ci = profile_interval(|t2| m.profile_tau2(t2, s2), tau2, level, LAMBDA_MAX * s2);
    let effects = m
        .blups(lambda, &at)
        .zip(&m.groups)
        .map(|((blup, shrink), g)| GroupEffect { n: g.n as usize, blup, cond_sd: (s2 * shrink).sqrt() })
        .collect();
    Ok(MixedFit {
        n: x.len(),
        groups: present,
        a: at.beta[0],
        b: at.beta[1],
        se_a,
        se_b,
        tau: tau2.sqrt(),
        sigma: s2.sqrt(),
        icc: lambda / (1.0 + lambda),
        icc_ci: (lambda_ci.0 / (1.0 + lambda_ci.0), icc_of(lambda_ci.1)),
        tau_ci: (tau2_ci.0.sqrt(), tau2_ci.1.sqrt()),
        lrt,
        lrt_p,
        reml_loglik: best,
        effects,
    })
}

/// λ/(1 + λ), 1 for an unbounded λ.
fn icc_of(lambda: f64) -> f64 {
    if lambda.is_finite() { lambda / (1.0 + lambda) } else { 1.0 }
}

/// The interval {p ≥ 0: f(p) ≥ level} around the maximiser `at` of `f`, closed at 0 when f(0) ≥ level and
/// unbounded (∞) beyond `max`.
fn profile_interval(f: impl Fn(f64) -> f64, at: f64, level: f64, max: f64) -> (f64, f64) {
    let lo = if f(0.0) >= level { 0.0 } else { crossing(&f, 0.0, at, level) };
    let mut hi = at.mul_add(2.0, 1e-6 + 1e-3 * at);
    while f(hi) >= level {
        if hi > max {
            return (lo, f64::INFINITY);
        }
        hi *= 4.0;
    }
    (lo, crossing(&f, at, hi, level))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::cast_possible_truncation)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    const ONSETS: &str = include_str!("../../fixtures/stats/mixed_onsets.csv");
    const REFERENCE: &str = include_str!("../../fixtures/stats/mixed_reference.json");

    /// Relative agreement; reference values from `scripts/mixed_reference.py` (fixtures/stats/mixed_reference.json).
    fn close(got: f64, want: f64, rel: f64, what: &str) {
        assert!((got - want).abs() <= rel * want.abs().max(1e-12), "{what}: {got} vs {want} (rel {rel})");
    }

    fn fixture() -> (Vec<f64>, Vec<f64>, Vec<usize>) {
        let (mut x, mut y, mut g) = (Vec::new(), Vec::new(), Vec::new());
        for line in ONSETS.lines().skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            g.push(f[0].parse().unwrap());
            x.push(f[1].parse().unwrap());
            y.push(f[2].parse().unwrap());
        }
        (x, y, g)
    }

    #[test]
    fn reml_equals_the_scipy_reference_to_1e6_and_statsmodels_to_1e4() {
        let (x, y, g) = fixture();
        let fit = fit_random_intercept(&x, &y, &g).unwrap();
        let r: serde_json::Value = serde_json::from_str(REFERENCE).unwrap();
        let num = |v: &serde_json::Value| v.as_f64().unwrap();
        // The profiled REML likelihood maximised by scipy (dense matrices): 1e-6 relative.
        let s = &r["scipy"];
        for (got, key) in [(fit.a, "a"), (fit.b, "b"), (fit.se_a, "se_a"), (fit.se_b, "se_b"), (fit.tau, "tau")] {
            close(got, num(&s[key]), 1e-6, key);
        }
        for (got, key) in [(fit.sigma, "sigma"), (fit.icc, "icc"), (fit.lrt, "lrt"), (fit.lrt_p, "lrt_p")] {
            close(got, num(&s[key]), 1e-6, key);
        }
        close(fit.reml_loglik, num(&s["reml_loglik"]), 1e-9, "REML log-likelihood");
        for (i, e) in fit.effects.iter().enumerate() {
            close(e.blup, num(&s["blups"][i]), 1e-6, &format!("BLUP {i}"));
            close(e.cond_sd, num(&s["cond_sd"][i]), 1e-6, &format!("conditional SD {i}"));
        }
        // Profile-likelihood intervals: endpoints by root finding on both sides, 1e-6.
        close(fit.icc_ci.0, num(&s["icc_ci"][0]), 1e-6, "ICC CI low");
        close(fit.icc_ci.1, num(&s["icc_ci"][1]), 1e-6, "ICC CI high");
        close(fit.tau_ci.0, num(&s["tau_ci"][0]), 1e-6, "tau CI low");
        close(fit.tau_ci.1, num(&s["tau_ci"][1]), 1e-6, "tau CI high");
        // statsmodels MixedLM (REML, its own optimiser and tolerances): 1e-4. Its standard errors of the fixed
        // effects come from the observed information of all parameters, not σ̂²(XᵀV⁻¹X)⁻¹, so they are not compared.
        let m = &r["statsmodels"];
        for (got, key) in [(fit.a, "a"), (fit.b, "b"), (fit.tau, "tau"), (fit.sigma, "sigma")] {
            close(got, num(&m[key]), 1e-4, key);
        }
        for (i, e) in fit.effects.iter().enumerate() {
            close(e.blup, num(&m["blups"][i]), 1e-4, &format!("statsmodels BLUP {i}"));
        }
        assert_eq!((fit.n, fit.groups), (ONSETS.lines().count() - 1, 14));
    }

    /// Onsets of `drivers` × `per` drawn directly: y = 1.1 − 0.07·v + u_i + ε, ε ~ N(0, 0.38²) (Table 1's
    /// residual SD of 1/TTC), u_i ~ N(0, tau²), v ~ U(4, 25) m/s.
    fn simulate(rng: &mut rand_chacha::ChaCha8Rng, drivers: usize, per: usize, tau: f64) -> MixedFit {
        let e = Normal::new(0.0, 0.38).unwrap();
        let (mut x, mut y, mut g) = (Vec::new(), Vec::new(), Vec::new());
        for d in 0..drivers {
            let u = if tau > 0.0 { Normal::new(0.0, tau).unwrap().sample(rng) } else { 0.0 };
            for _ in 0..per {
                let v = rand::Rng::random_range(rng, 4.0..25.0);
                x.push(v);
                y.push(1.1 - 0.07 * v + u + e.sample(rng));
                g.push(d);
            }
        }
        fit_random_intercept(&x, &y, &g).unwrap()
    }

    #[test]
    fn without_a_driver_effect_the_lr_test_keeps_its_level_and_the_icc_interval_covers_zero() {
        // 2,000 replicates of 40 drivers × 30 onsets with τ = 0.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(26);
        let (mut rejected, mut covered) = (0, 0);
        for _ in 0..2000 {
            let fit = simulate(&mut rng, 40, 30, 0.0);
            rejected += usize::from(fit.lrt_p < 0.05);
            covered += usize::from(fit.icc_ci.0 == 0.0);
        }
        let (rate, coverage) = (rejected as f64 / 2000.0, covered as f64 / 2000.0);
        // The mixture's nominal level is 5 %; the bound allows the simulation's SE (≈ 0.5 %) and the REML
        // test's small-sample behaviour.
        assert!(rate <= 0.063, "rejection rate {rate}");
        assert!(rate >= 0.02, "rejection rate {rate}: the test should still reject at about its level");
        assert!(coverage >= 0.93, "ICC interval covers 0 in {coverage}");
    }

    #[test]
    fn with_a_driver_effect_the_tau_interval_covers_the_truth() {
        // 2,000 replicates of 40 drivers × 30 onsets with τ = 0.2.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let (mut covered, mut rejected) = (0, 0);
        for _ in 0..2000 {
            let fit = simulate(&mut rng, 40, 30, 0.2);
            covered += usize::from(fit.tau_ci.0 <= 0.2 && 0.2 <= fit.tau_ci.1);
            rejected += usize::from(fit.lrt_p < 0.05);
        }
        let coverage = covered as f64 / 2000.0;
        assert!(coverage >= 0.93, "tau interval covers 0.2 in {coverage}");
        // τ = 0.2 against σ = 0.38 with 30 onsets per driver is a large effect: the test finds it nearly always.
        assert!(rejected >= 1900, "LR test rejected τ = 0 in {rejected} of 2000");
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        assert!(matches!(fit_random_intercept(&[1.0], &[1.0, 2.0], &[0]), Err(MixedError::Lengths { .. })));
        assert!(matches!(
            fit_random_intercept(&[1.0, f64::NAN, 3.0, 4.0], &[1.0; 4], &[0, 0, 1, 1]),
            Err(MixedError::NotFinite { index: 1, .. })
        ));
        assert!(matches!(
            fit_random_intercept(&[1.0, 2.0, 3.0, 4.0], &[1.0, 2.0, 3.0, 5.0], &[0; 4]),
            Err(MixedError::TooFew { .. })
        ));
        assert_eq!(
            fit_random_intercept(&[2.0; 6], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], &[0, 0, 0, 1, 1, 1]),
            Err(MixedError::Degenerate)
        );
    }
}
