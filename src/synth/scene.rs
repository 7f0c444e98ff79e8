//! The scene at a dangerous car-following braking onset, solved from drawn (v, 1/TTC, TM), the population the
//! scenes are drawn from, and the small distributions and curves the generator uses.
//!
//! With a_h = a_t = a (eq. 3, 7 m/s²), given the ego speed v, the signed inverse TTC `ittc` = (v − v_t)/D and
//! the time margin TM = (D + v_t²/2a − v²/2a)/v, the lead speed is v_t = v − ittc·D and D solves
//!
//! ```text
//! (ittc²/2a)·D² + (1 − v·ittc/a)·D − TM·v = 0
//! ```
//!
//! Not every (v, 1/TTC, TM) has a scene: the gap must lie in the [`SceneDomain`] (≥ 2 m, v_t ≥ 0, a lead that
//! could have pulled away that fast, within sensor range), and TM(D) for fixed (v, 1/TTC) is a parabola, so the
//! reachable TMs are an interval that depends on (v, c). Drawing v, c and TM independently and redrawing the
//! unreachable triples reshapes the marginals (the realised 1/TTC slope was −0.056 instead of −0.0717). The
//! [`ScenePopulation`] instead is a joint density on the reachable set whose marginals and conditional means
//! are the targets, so the *realised* onsets follow eqs. 4 and 6 (docs/synth.md).

pub use super::settings::OnsetSettings;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use statrs::distribution::{ContinuousCDF, Normal};
use std::sync::{Arc, Mutex};

/// z of the 95 % point of the standard normal (Φ⁻¹(0.95)).
pub const Z95: f64 = 1.644_853_626_951_472_2;

/// A split (two-piece) normal: median `median`, left σ `sigma_lo`, right σ `sigma_hi`; half the mass each side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplitNormal {
    /// Median.
    pub median: f64,
    /// σ below the median.
    pub sigma_lo: f64,
    /// σ above the median.
    pub sigma_hi: f64,
}

impl SplitNormal {
    /// The split normal whose 5 %, 50 % and 95 % quantiles are `q05 ≤ q50 ≤ q95`.
    pub fn from_quantiles(q05: f64, q50: f64, q95: f64) -> Self {
        Self { median: q50, sigma_lo: (q50 - q05).max(0.0) / Z95, sigma_hi: (q95 - q50).max(0.0) / Z95 }
    }
    /// The distribution function.
    pub fn cdf(&self, x: f64) -> f64 {
        let sigma = if x < self.median { self.sigma_lo } else { self.sigma_hi };
        if sigma > 0.0 {
            std_normal().cdf((x - self.median) / sigma)
        } else if x < self.median {
            0.0
        } else {
            1.0
        }
    }
    /// The quantile function (±∞ at 0 and 1).
    pub fn quantile(&self, u: f64) -> f64 {
        let z = std_normal().inverse_cdf(u.clamp(0.0, 1.0));
        if z < 0.0 { self.median + z * self.sigma_lo } else { self.median + z * self.sigma_hi }
    }
    /// The value at normal score `z` (the quantile at Φ(z)): median + σ·z with σ the side's.
    pub fn at_z(&self, z: f64) -> f64 {
        if z < 0.0 { self.median + z * self.sigma_lo } else { self.median + z * self.sigma_hi }
    }
    /// One draw.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let z: f64 = StandardNormal.sample(rng);
        if z < 0.0 { self.median + z * self.sigma_lo } else { self.median + z * self.sigma_hi }
    }
}

fn std_normal() -> Normal {
    Normal::standard()
}

/// The tilt of one driver in the normal scores of c and TM: z_c ~ N(`mu_c`, `s_c`²), z_t ~ N(`mu_t`, `s_t`²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tilt {
    /// Mean of the c score (ρ_c·η).
    pub mu_c: f64,
    /// SD of the c score (√(1 − ρ_c²)).
    pub s_c: f64,
    /// Mean of the TM score (ρ_t·ξ).
    pub mu_t: f64,
    /// SD of the TM score.
    pub s_t: f64,
}

impl Tilt {
    /// No tilt (the population itself).
    pub fn is_none(&self) -> bool {
        self.mu_c == 0.0 && self.s_c == 1.0 && self.mu_t == 0.0 && self.s_t == 1.0
    }
}

/// The onset settings' distributions (the settings are `settings.rs`'s).
impl OnsetSettings {
    /// Distribution of the 1/TTC intercept c.
    pub fn ittc_intercept(&self) -> SplitNormal {
        SplitNormal::from_quantiles(self.ittc_c_p5, self.ittc_c_p50, self.ittc_c_p95)
    }
    /// Distribution of TM at onset (quantiles reversed: the paper's 95th percentile is the 5 % quantile).
    pub fn tm(&self) -> SplitNormal {
        SplitNormal::from_quantiles(self.tm_paper_p95, self.tm_paper_p50, self.tm_paper_p5)
    }
}

/// The scene at onset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnsetScene {
    /// Ego speed, m/s.
    pub v: f64,
    /// Lead speed, m/s.
    pub v_t: f64,
    /// Gap, m.
    pub gap: f64,
    /// 1/TTC, s⁻¹.
    pub ittc: f64,
    /// TM, s.
    pub tm: f64,
}

/// Solve the scene from (v, ittc, TM); `None` when it has no valid solution.
pub fn solve_scene(v: f64, ittc: f64, tm: f64, a: f64, min_gap: f64) -> Option<OnsetScene> {
    if !(v > 0.0 && a > 0.0 && ittc.is_finite() && tm.is_finite()) {
        return None;
    }
    let qa = ittc * ittc / (2.0 * a);
    let qb = 1.0 - v * ittc / a;
    let qc = -tm * v;
    let roots: Vec<f64> = if qa.abs() < 1e-12 {
        if qb.abs() < 1e-12 { vec![] } else { vec![-qc / qb] }
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            vec![]
        } else {
            let s = disc.sqrt();
            // Numerically stable pair of roots.
            let q = -0.5 * (qb + qb.signum() * s);
            let mut r = vec![q / qa];
            if q.abs() > 1e-15 {
                r.push(qc / q);
            }
            r
        }
    };
    let gap = roots.into_iter().filter(|d| d.is_finite() && *d > 0.0).fold(f64::INFINITY, f64::min);
    if !gap.is_finite() || gap < min_gap {
        return None;
    }
    let v_t = v - ittc * gap;
    if v_t < 0.0 {
        return None;
    }
    Some(OnsetScene { v, v_t, gap, ittc, tm })
}

/// The kinematic domain of an onset scene: the gaps the generator accepts for a given (v, 1/TTC), i.e. the
/// scenes for which the history before onset can be built (see `world::build_dangerous_cf`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneDomain {
    /// a_h = a_t of eq. 3, m/s².
    pub a: f64,
    /// Smallest gap at onset, m.
    pub min_gap: f64,
    /// Largest gap at onset, m.
    pub max_gap: f64,
    /// Opening scenes (v_t > v): the lead has pulled away from a gap ≥ `opening_gap` with at most this mean
    /// relative acceleration, so (v_t − v)² ≤ 2·`opening_accel`·(D − `opening_gap`), m/s².
    pub opening_accel: f64,
    /// See `opening_accel`, m.
    pub opening_gap: f64,
}

impl SceneDomain {
    /// The gaps D ∈ [lo, hi] allowed for ego speed `v` and 1/TTC `ittc` (v_t = v − ittc·D ≥ 0, the opening
    /// bound, [min_gap, max_gap]); `None` when empty.
    pub fn gap_range(&self, v: f64, ittc: f64) -> Option<(f64, f64)> {
        if !(v > 0.0 && ittc.is_finite()) {
            return None;
        }
        let (mut lo, mut hi) = (self.min_gap, self.max_gap);
        if ittc > 0.0 {
            hi = hi.min(v / ittc);
        } else if ittc < 0.0 {
            // (ittc·D)² ≤ 2·ao·(D − go): D between the roots of ittc²·D² − 2·ao·D + 2·ao·go.
            let (i2, ao, go) = (ittc * ittc, self.opening_accel, self.opening_gap);
            let disc = ao * ao - 2.0 * i2 * ao * go;
            if ao.is_nan() || ao <= 0.0 || disc < 0.0 {
                return None;
            }
            let r = disc.sqrt();
            lo = lo.max(2.0 * ao * go / (ao + r));
            hi = hi.min((ao + r) / i2);
        }
        (hi > lo).then_some((lo, hi))
    }
    /// TM of the scene (v, ittc, D): (D·(1 − v·ittc/a) + ittc²·D²/2a)/v.
    pub fn tm_at(&self, v: f64, ittc: f64, d: f64) -> f64 {
        (d * (1.0 - v * ittc / self.a) + ittc * ittc * d * d / (2.0 * self.a)) / v
    }
    /// The TMs reachable for (v, ittc): the image of [`Self::gap_range`] under [`Self::tm_at`] (an interval:
    /// TM(D) is a parabola in D).
    pub fn tm_range(&self, v: f64, ittc: f64) -> Option<(f64, f64)> {
        let (lo, hi) = self.gap_range(v, ittc)?;
        let (t1, t2) = (self.tm_at(v, ittc, lo), self.tm_at(v, ittc, hi));
        let (b, q) = (1.0 - v * ittc / self.a, ittc * ittc / (2.0 * self.a));
        let mut t_min = t1.min(t2);
        if q > 0.0 && b < 0.0 {
            let d_star = -b / (2.0 * q);
            if d_star > lo && d_star < hi {
                t_min = t_min.min(self.tm_at(v, ittc, d_star));
            }
        }
        Some((t_min, t1.max(t2)))
    }
    /// The scene (v, ittc, TM) with the smallest gap in [`Self::gap_range`]; `None` when TM is not reachable.
    pub fn solve(&self, v: f64, ittc: f64, tm: f64) -> Option<OnsetScene> {
        let (lo, hi) = self.gap_range(v, ittc)?;
        if !tm.is_finite() {
            return None;
        }
        let (qa, qb, qc) = (ittc * ittc / (2.0 * self.a), 1.0 - v * ittc / self.a, -tm * v);
        let mut roots = Vec::with_capacity(2);
        if qa.abs() < 1e-12 {
            if qb.abs() > 1e-12 {
                roots.push(-qc / qb);
            }
        } else {
            let disc = qb * qb - 4.0 * qa * qc;
            let s = disc.max(0.0).sqrt();
            if disc >= -1e-12 * qb * qb {
                let q = -0.5 * (qb + if qb < 0.0 { -s } else { s });
                roots.push(q / qa);
                if q.abs() > 1e-15 {
                    roots.push(qc / q);
                }
            }
        }
        let tol = 1e-9 * hi.max(1.0);
        let gap = roots
            .into_iter()
            .filter(|d| d.is_finite() && *d >= lo - tol && *d <= hi + tol)
            .fold(f64::INFINITY, f64::min);
        if !gap.is_finite() {
            return None;
        }
        let gap = gap.clamp(lo, hi);
        let v_t = (v - ittc * gap).max(0.0);
        Some(OnsetScene { v, v_t, gap, ittc, tm })
    }
}

/// Sub-points per bin of v and of c for the reachable shares of the population fit.
const SUB: usize = 3;

/// The population of dangerous-following onset scenes: a joint density of (v, c, TM), c = 1/TTC − slope·v,
/// on the reachable set whose marginals are the targets (v uniform, c and TM the split normals of eqs. 4 and 6)
/// and in which E[c | v] and E[TM | v] do not depend on v (so the OLS slopes of 1/TTC and TM on v are the
/// target slope and 0). It is the I-projection (closest in Kullback–Leibler divergence) of the product of the
/// targets, restricted to the reachable set, onto those constraints, fitted by iterative proportional fitting
/// on a grid of equal-probability cells (docs/synth.md). Drawing picks a cell and then a point uniformly in the
/// reachable part of the cell, so every drawn scene is valid and nothing is redrawn.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenePopulation {
    settings: OnsetSettings,
    domain: SceneDomain,
    bins: [usize; 3],
    /// Cumulative cell weights (cell (iv, ic, it) at (iv·nc + ic)·nt + it), last = 1.
    cum: Vec<f64>,
    /// Per (iv, ic): the conditional distribution function of the TM cell given (iv, ic), at the nt + 1 cell
    /// edges (0 … 1), at (iv·nc + ic)·(nt + 1) + it; used by the drivers' tilt.
    fcond: Vec<f64>,
    /// Mean TM of each TM cell (16 points in u), s.
    tm_cell: Vec<f64>,
    /// Mean c of each c cell (16 points in u), s⁻¹.
    c_cell: Vec<f64>,
    /// Largest error of the fitted constraints (marginal shares relative to their target, conditional means
    /// in units of the target's sd).
    pub fit_error: f64,
    /// Share of the (v, c, TM) target volume (product measure) that is reachable.
    pub reachable_share: f64,
    /// Iterations of the fit.
    pub iterations: usize,
}

impl ScenePopulation {
    /// Fit the population; `None` when no scene is reachable.
    // One iterative fit on a flattened (v, c, TM) grid: its steps share a dozen local arrays and index them by
    // (iv, ic, it), so the loops index rather than zip, and splitting it would pass all of them around.
    #[allow(clippy::too_many_lines, clippy::needless_range_loop)]
    pub fn fit(s: &OnsetSettings, domain: &SceneDomain) -> Option<Self> {
        let [nv, nc, nt] = s.fit_bins.map(|b| b.max(2));
        let (cd, td) = (s.ittc_intercept(), s.tm());
        let v_of = |u: f64| s.v_min_mps + u * (s.v_max_mps - s.v_min_mps);
        // Reachable share of each cell, from SUB × SUB points in (v, c) and the exact TM interval in u-space.
        let mut fr = vec![0.0; nv * nc * nt];
        for iv in 0..nv {
            for jv in 0..SUB {
                let v = v_of((iv as f64 + (jv as f64 + 0.5) / SUB as f64) / nv as f64);
                for ic in 0..nc {
                    for jc in 0..SUB {
                        let c = cd.quantile((ic as f64 + (jc as f64 + 0.5) / SUB as f64) / nc as f64);
                        let Some((t_lo, t_hi)) = domain.tm_range(v, s.ittc_slope * v + c) else { continue };
                        let (u_lo, u_hi) = (td.cdf(t_lo), td.cdf(t_hi));
                        let (a, b) =
                            ((u_lo * nt as f64).floor() as usize, ((u_hi * nt as f64).ceil() as usize).min(nt));
                        for it in a..b {
                            let (e0, e1) = (it as f64 / nt as f64, (it + 1) as f64 / nt as f64);
                            let f = (u_hi.min(e1) - u_lo.max(e0)).max(0.0) * nt as f64;
                            fr[(iv * nc + ic) * nt + it] += f / (SUB * SUB) as f64;
                        }
                    }
                }
            }
        }
        let reachable_share = fr.iter().sum::<f64>() / fr.len() as f64;
        if reachable_share.is_nan() || reachable_share <= 0.0 {
            return None;
        }
        // Cell means of c and TM (16 points per cell in u), centred on the target means.
        let cell_mean = |d: &SplitNormal, i: usize, n: usize| {
            (0..16).map(|j| d.quantile((i as f64 + (j as f64 + 0.5) / 16.0) / n as f64)).sum::<f64>() / 16.0
        };
        let mut cm: Vec<f64> = (0..nc).map(|i| cell_mean(&cd, i, nc)).collect();
        let mut tm: Vec<f64> = (0..nt).map(|i| cell_mean(&td, i, nt)).collect();
        let (c_bar, t_bar) = (cm.iter().sum::<f64>() / nc as f64, tm.iter().sum::<f64>() / nt as f64);
        cm.iter_mut().for_each(|x| *x -= c_bar);
        tm.iter_mut().for_each(|x| *x -= t_bar);
        let sd = |x: &[f64]| (x.iter().map(|x| x * x).sum::<f64>() / x.len() as f64).sqrt().max(1e-12);
        let (c_sd, t_sd) = (sd(&cm), sd(&tm));
        // Factors: w = fr · al[iv] · be[ic] · ga[it] · exp(lc[iv]·cm[ic]) · exp(lt[iv]·tm[it]).
        let (mut al, mut be, mut ga) = (vec![1.0; nv], vec![1.0; nc], vec![1.0; nt]);
        let (mut lc, mut lt) = (vec![0.0; nv], vec![0.0; nv]);
        let mut fit_error = f64::INFINITY;
        let mut iterations = 0;
        let mut w = vec![0.0; fr.len()];
        let fill = |w: &mut [f64], al: &[f64], be: &[f64], ga: &[f64], lc: &[f64], lt: &[f64]| {
            for iv in 0..nv {
                let ec: Vec<f64> = cm.iter().zip(be).map(|(c, b)| b * (lc[iv] * c).exp()).collect();
                let et: Vec<f64> = tm.iter().zip(ga).map(|(t, g)| g * (lt[iv] * t).exp()).collect();
                for ic in 0..nc {
                    let base = (iv * nc + ic) * nt;
                    let f = al[iv] * ec[ic];
                    for it in 0..nt {
                        w[base + it] = fr[base + it] * f * et[it];
                    }
                }
            }
        };
        for iter in 0..s.fit_max_iterations {
            iterations = iter + 1;
            // v marginal.
            fill(&mut w, &al, &be, &ga, &lc, &lt);
            let tot: f64 = w.iter().sum();
            let mut err: f64 = 0.0;
            for iv in 0..nv {
                let m: f64 = w[iv * nc * nt..(iv + 1) * nc * nt].iter().sum::<f64>() / tot;
                err = err.max((m * nv as f64 - 1.0).abs());
                if m > 0.0 {
                    al[iv] /= m * nv as f64;
                }
            }
            // c marginal.
            fill(&mut w, &al, &be, &ga, &lc, &lt);
            let tot: f64 = w.iter().sum();
            let mut mc = vec![0.0; nc];
            let mut mt = vec![0.0; nt];
            for (k, x) in w.iter().enumerate() {
                mc[(k / nt) % nc] += x;
            }
            for ic in 0..nc {
                let m = mc[ic] / tot;
                err = err.max((m * nc as f64 - 1.0).abs());
                if m > 0.0 {
                    be[ic] /= m * nc as f64;
                }
            }
            // TM marginal.
            fill(&mut w, &al, &be, &ga, &lc, &lt);
            let tot: f64 = w.iter().sum();
            for (k, x) in w.iter().enumerate() {
                mt[k % nt] += x;
            }
            for it in 0..nt {
                let m = mt[it] / tot;
                err = err.max((m * nt as f64 - 1.0).abs());
                if m > 0.0 {
                    ga[it] /= m * nt as f64;
                }
            }
            // E[c | v] = E[TM | v] = target means: one Newton step on each tilt per v bin.
            fill(&mut w, &al, &be, &ga, &lc, &lt);
            for iv in 0..nv {
                let (mut s0, mut sc, mut scc, mut st, mut stt) = (0.0, 0.0, 0.0, 0.0, 0.0);
                for ic in 0..nc {
                    let base = (iv * nc + ic) * nt;
                    for it in 0..nt {
                        let x = w[base + it];
                        s0 += x;
                        sc += x * cm[ic];
                        scc += x * cm[ic] * cm[ic];
                        st += x * tm[it];
                        stt += x * tm[it] * tm[it];
                    }
                }
                if s0 > 0.0 {
                    let (ec, et) = (sc / s0, st / s0);
                    err = err.max((ec / c_sd).abs()).max((et / t_sd).abs());
                    let (vc, vt) = (scc / s0 - ec * ec, stt / s0 - et * et);
                    if vc > 1e-12 {
                        lc[iv] -= ec / vc;
                    }
                    if vt > 1e-12 {
                        lt[iv] -= et / vt;
                    }
                }
            }
            fit_error = err;
            if err < s.fit_tolerance {
                break;
            }
        }
        fill(&mut w, &al, &be, &ga, &lc, &lt);
        let tot: f64 = w.iter().sum();
        if !(tot > 0.0 && tot.is_finite()) {
            return None;
        }
        let mut acc = 0.0;
        let cum = w
            .iter()
            .map(|x| {
                acc += x / tot;
                acc
            })
            .collect();
        let mut fcond = Vec::with_capacity(nv * nc * (nt + 1));
        for cell in w.chunks(nt) {
            let sum: f64 = cell.iter().sum();
            let mut f = 0.0;
            fcond.push(0.0);
            for (it, x) in cell.iter().enumerate() {
                f += if sum > 0.0 { x / sum } else { 0.0 };
                fcond.push(if it + 1 == nt { 1.0 } else { f.min(1.0) });
            }
        }
        Some(Self {
            settings: s.clone(),
            domain: *domain,
            bins: [nv, nc, nt],
            cum,
            fcond,
            tm_cell: (0..nt).map(|i| cell_mean(&td, i, nt)).collect(),
            c_cell: (0..nc).map(|i| cell_mean(&cd, i, nc)).collect(),
            fit_error,
            reachable_share,
            iterations,
        })
    }

    /// Draw one scene: a cell by its weight, then (v, c, TM) uniformly in the cell's reachable part (points of
    /// the cell outside it are drawn again, in the same cell). `None` only if a cell's reachable part is not hit
    /// in many tries (then another cell is drawn; `None` after that fails too).
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Option<OnsetScene> {
        let s = &self.settings;
        let [nv, nc, nt] = self.bins;
        let (cd, td) = (s.ittc_intercept(), s.tm());
        for _ in 0..100 {
            let r: f64 = rng.random();
            let k = self.cum.partition_point(|&c| c <= r).min(self.cum.len() - 1);
            let (iv, ic, it) = (k / (nc * nt), (k / nt) % nc, k % nt);
            for _ in 0..2000 {
                let u = |rng: &mut R, i: usize, n: usize| (i as f64 + rng.random::<f64>()) / n as f64;
                let v = s.v_min_mps + u(rng, iv, nv) * (s.v_max_mps - s.v_min_mps);
                let c = cd.quantile(u(rng, ic, nc));
                let tm = td.quantile(u(rng, it, nt));
                let ittc = s.ittc_slope * v + c;
                if !(c.is_finite() && tm.is_finite()) {
                    continue;
                }
                let Some((lo, hi)) = self.domain.tm_range(v, ittc) else { continue };
                if tm < lo || tm > hi {
                    continue;
                }
                if let Some(sc) = self.domain.solve(v, ittc, tm) {
                    return Some(sc);
                }
            }
        }
        None
    }

    /// The driver's cells: the population re-weighted by the copula kernel of `t` (`synth::drivers`). The c
    /// kernel acts on the marginal normal score of c (cell ic: P(z_c ∈ its score interval)·nc), the TM kernel on
    /// the normal score of TM *conditional on the (v, c) cell* (Rosenblatt), so the driver's (v, c) cells are
    /// the population's times the c kernel alone and its total weight is 1 for every tilt: the c offset depends
    /// on η only, and averaged over the drivers' scores every cell keeps its population weight.
    fn driver_cells(&self, t: &Tilt) -> DriverCells {
        let [nv, nc, nt] = self.bins;
        let zc = score_edges(nc);
        let pc: Vec<f64> = (0..nc).map(|i| interval_prob(zc[i], zc[i + 1], t.mu_c, t.s_c) * nc as f64).collect();
        let zt: Vec<f64> = self.fcond.iter().map(|&f| z_of(f)).collect();
        let mut acc = 0.0;
        let mut cum = Vec::with_capacity(self.cum.len());
        for iv in 0..nv {
            for (ic, pc_ic) in pc.iter().enumerate() {
                let base = (iv * nc + ic) * nt;
                let w_vc = (self.cum[base + nt - 1] - if base > 0 { self.cum[base - 1] } else { 0.0 }).max(0.0);
                let e = (iv * nc + ic) * (nt + 1);
                for it in 0..nt {
                    acc += w_vc * pc_ic * interval_prob(zt[e + it], zt[e + it + 1], t.mu_t, t.s_t);
                    cum.push(acc);
                }
            }
        }
        DriverCells { tilt: *t, zc, zt, cum, total: acc }
    }

    /// The cells of driver tilt `t`, computed once per process and population (a bounded cache).
    fn cells_for(&self, t: &Tilt) -> Arc<DriverCells> {
        type Cache = Vec<(OnsetSettings, SceneDomain, Arc<DriverCells>)>;
        static CACHE: Mutex<Cache> = Mutex::new(Vec::new());
        let mut cache = CACHE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some((_, _, c)) = cache.iter().find(|(s, d, c)| c.tilt == *t && *d == self.domain && *s == self.settings)
        {
            return c.clone();
        }
        let c = Arc::new(self.driver_cells(t));
        if cache.len() >= 1024 {
            cache.remove(0);
        }
        cache.push((self.settings.clone(), self.domain, c.clone()));
        c
    }

    /// The expected shifts of the 1/TTC intercept c (s⁻¹) and of TM (s) of driver tilt `t` against the
    /// population, from the cell weights and the cells' mean c and TM (to the grid: within a cell the tilt's
    /// shape is not resolved).
    pub fn driver_shifts(&self, t: &Tilt) -> (f64, f64) {
        let [_, nc, nt] = self.bins;
        let cells = self.cells_for(t);
        let (mut pc0, mut pt0, mut pc1, mut pt1, mut prev0, mut prev1) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for (k, (&c0, &c1)) in self.cum.iter().zip(&cells.cum).enumerate() {
            let (w0, w1) = ((c0 - prev0).max(0.0), (c1 - prev1).max(0.0) / cells.total.max(f64::MIN_POSITIVE));
            (prev0, prev1) = (c0, c1);
            let (c, tm) = (self.c_cell[(k / nt) % nc], self.tm_cell[k % nt]);
            pc0 += w0 * c;
            pt0 += w0 * tm;
            pc1 += w1 * c;
            pt1 += w1 * tm;
        }
        (pc1 - pc0, pt1 - pt0)
    }

    /// Draw one scene for a driver: without a tilt (or a neutral one) exactly [`Self::sample`]; with one, a cell
    /// of the driver's cells ([`Self::driver_cells`]), then v uniformly in the cell and the normal scores of c
    /// and of TM (conditional) from the driver's score distributions truncated to the cell, in the cell's
    /// reachable part as in [`Self::sample`]. The driver's density is the population's times a positive weight,
    /// so every scene is reachable and nothing outside the population is drawn.
    pub fn sample_for<R: Rng + ?Sized>(&self, rng: &mut R, tilt: Option<&Tilt>) -> Option<OnsetScene> {
        let Some(t) = tilt.filter(|t| !t.is_none()) else { return self.sample(rng) };
        let s = &self.settings;
        let [nv, nc, nt] = self.bins;
        let (cd, td) = (s.ittc_intercept(), s.tm());
        let cells = self.cells_for(t);
        if !(cells.total > 0.0 && cells.total.is_finite()) {
            return None;
        }
        for _ in 0..100 {
            let r: f64 = rng.random::<f64>() * cells.total;
            let k = cells.cum.partition_point(|&c| c <= r).min(cells.cum.len() - 1);
            let (iv, ic, it) = (k / (nc * nt), (k / nt) % nc, k % nt);
            let e = (iv * nc + ic) * (nt + 1) + it;
            let (f_lo, f_hi) = (self.fcond[e], self.fcond[e + 1]);
            if f_hi <= f_lo {
                continue;
            }
            for _ in 0..2000 {
                let uv = (iv as f64 + rng.random::<f64>()) / nv as f64;
                let v = s.v_min_mps + uv * (s.v_max_mps - s.v_min_mps);
                let Some(zc) = truncated_normal(rng, cells.zc[ic], cells.zc[ic + 1], t.mu_c, t.s_c) else { continue };
                let Some(zt) = truncated_normal(rng, cells.zt[e], cells.zt[e + 1], t.mu_t, t.s_t) else { continue };
                let frac = ((phi(zt) - f_lo) / (f_hi - f_lo)).clamp(0.0, 1.0);
                let (c, tm) = (cd.at_z(zc), td.quantile((it as f64 + frac) / nt as f64));
                let ittc = s.ittc_slope * v + c;
                if !(c.is_finite() && tm.is_finite()) {
                    continue;
                }
                let Some((lo, hi)) = self.domain.tm_range(v, ittc) else { continue };
                if tm < lo || tm > hi {
                    continue;
                }
                if let Some(sc) = self.domain.solve(v, ittc, tm) {
                    return Some(sc);
                }
            }
        }
        None
    }
}

/// A driver's re-weighted cells ([`ScenePopulation::driver_cells`]).
#[derive(Debug, Clone, PartialEq)]
struct DriverCells {
    tilt: Tilt,
    /// Marginal normal-score edges of the c cells.
    zc: Vec<f64>,
    /// Conditional normal-score edges of the TM cells per (v, c) cell (as `fcond`).
    zt: Vec<f64>,
    /// Cumulative driver weights.
    cum: Vec<f64>,
    /// Their total (1 up to the fit's tolerance and the grid).
    total: f64,
}

/// Φ⁻¹ with ±∞ at 0 and 1.
fn z_of(p: f64) -> f64 {
    if p <= 0.0 {
        f64::NEG_INFINITY
    } else if p >= 1.0 {
        f64::INFINITY
    } else {
        std_normal().inverse_cdf(p)
    }
}

/// Φ with exact limits at ±∞.
fn phi(x: f64) -> f64 {
    if x == f64::INFINITY {
        1.0
    } else if x == f64::NEG_INFINITY {
        0.0
    } else {
        std_normal().cdf(x)
    }
}

/// Normal-score edges of `n` equal-probability cells: −∞, Φ⁻¹(1/n), …, +∞.
fn score_edges(n: usize) -> Vec<f64> {
    (0..=n).map(|i| if i == n { f64::INFINITY } else { z_of(i as f64 / n as f64) }).collect()
}

/// P(z ∈ [a, b]) for z ~ N(mu, s²) (computed in the lower tail for accuracy).
fn interval_prob(a: f64, b: f64, mu: f64, s: f64) -> f64 {
    let (a, b) = ((a - mu) / s, (b - mu) / s);
    if a > 0.0 { phi(-a) - phi(-b) } else { phi(b) - phi(a) }.max(0.0)
}

/// One draw of z ~ N(mu, s²) truncated to [a, b] (inverse CDF, in the lower tail); `None` when the interval's
/// probability underflows.
fn truncated_normal<R: Rng + ?Sized>(rng: &mut R, a: f64, b: f64, mu: f64, s: f64) -> Option<f64> {
    let (mut lo, mut hi) = ((a - mu) / s, (b - mu) / s);
    let flip = lo > 0.0;
    if flip {
        (lo, hi) = (-hi, -lo);
    }
    let (pa, pb) = (phi(lo), phi(hi));
    // Also refuses NaN (an empty or underflowing interval).
    if pb.partial_cmp(&pa) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let p = pa + rng.random::<f64>() * (pb - pa);
    let x = std_normal().inverse_cdf(p);
    if !x.is_finite() {
        return None;
    }
    Some((mu + s * if flip { -x } else { x }).clamp(a, b))
}

/// The fitted population of `s` in `domain`, computed once per process and distinct settings (the fit takes
/// a fraction of a second in an optimised build).
pub fn population(s: &OnsetSettings, domain: &SceneDomain) -> Option<Arc<ScenePopulation>> {
    type Cache = Vec<(OnsetSettings, SceneDomain, Option<Arc<ScenePopulation>>)>;
    static CACHE: Mutex<Cache> = Mutex::new(Vec::new());
    let mut cache = CACHE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((_, _, p)) = cache.iter().find(|(cs, cd, _)| cs == s && cd == domain) {
        return p.clone();
    }
    let p = ScenePopulation::fit(s, domain).map(Arc::new);
    cache.push((s.clone(), *domain, p.clone()));
    p
}

/// A quintic on [0, T] with given value, slope and curvature at both ends (minimum-jerk boundary problem).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quintic {
    c: [f64; 6],
    /// Duration.
    pub t_end: f64,
}

impl Quintic {
    /// p(0)=x0, p'(0)=v0, p''(0)=a0, p(T)=x1, p'(T)=v1, p''(T)=a1.
    pub fn new(x0: f64, v0: f64, a0: f64, x1: f64, v1: f64, a1: f64, t: f64) -> Self {
        let t = t.max(1e-6);
        let (t2, t3) = (t * t, t * t * t);
        let (t4, t5) = (t3 * t, t3 * t2);
        let c0 = x0;
        let c1 = v0;
        let c2 = a0 / 2.0;
        let h = x1 - (c0 + c1 * t + c2 * t2);
        let hv = v1 - (c1 + 2.0 * c2 * t);
        let ha = a1 - 2.0 * c2;
        let c3 = (10.0 * h - 4.0 * hv * t + 0.5 * ha * t2) / t3;
        let c4 = (-15.0 * h + 7.0 * hv * t - ha * t2) / t4;
        let c5 = (6.0 * h - 3.0 * hv * t + 0.5 * ha * t2) / t5;
        Self { c: [c0, c1, c2, c3, c4, c5], t_end: t }
    }
    /// Value, first and second derivative at `t` (clamped to [0, T]).
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let t = t.clamp(0.0, self.t_end);
        let c = &self.c;
        let p = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
        let d = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
        let dd = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
        (p, d, dd)
    }
}

/// The time in [0, T] at which a monotone quintic reaches `target` (bisection); `None` if it does not.
pub fn quintic_crossing(q: &Quintic, target: f64) -> Option<f64> {
    let f = |t: f64| q.eval(t).0 - target;
    let (mut lo, mut hi) = (0.0, q.t_end);
    let (flo, fhi) = (f(lo), f(hi));
    if flo == 0.0 {
        return Some(lo);
    }
    if flo.signum() == fhi.signum() {
        return None;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid).signum() == flo.signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
#[allow(clippy::expect_used)] // tests may use expect (workspace lints warn on it elsewhere)
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn solved_scene_reproduces_ittc_and_tm() {
        // Example from the notes file: v = 5, ittc = 0.82, TM = 0.5 (hand check D ≈ 4.09 m).
        let s = solve_scene(5.0, 0.82, 0.5, 7.0, 2.0).expect("valid scene");
        assert!((s.gap - 4.09).abs() < 0.01, "{s:?}");
        assert!(((s.v - s.v_t) / s.gap - 0.82).abs() < 1e-12);
        let tm = (s.gap + s.v_t * s.v_t / 14.0 - s.v * s.v / 14.0) / s.v;
        assert!((tm - 0.5).abs() < 1e-12);
        // Opening scene (negative 1/TTC) is valid when TM > 0.
        let o = solve_scene(20.0, -0.3, 0.5, 7.0, 2.0).expect("valid opening scene");
        assert!(o.v_t > 20.0);
        // TM ≤ 0 with opening has no positive root.
        assert!(solve_scene(20.0, -0.3, -0.2, 7.0, 2.0).is_none());
    }

    #[test]
    fn split_normal_quantiles() {
        let d = SplitNormal::from_quantiles(0.49, 1.18, 1.73);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut x: Vec<f64> = (0..40_000).map(|_| d.sample(&mut rng)).collect();
        x.sort_by(f64::total_cmp);
        let q = |p: f64| x[(p * (x.len() - 1) as f64) as usize];
        assert!((q(0.05) - 0.49).abs() < 0.02 && (q(0.5) - 1.18).abs() < 0.02 && (q(0.95) - 1.73).abs() < 0.02);
    }

    #[test]
    fn quintic_meets_boundary_conditions() {
        let q = Quintic::new(30.0, 0.0, 0.0, 8.0, -3.0, -4.0, 5.0);
        let (p0, d0, a0) = q.eval(0.0);
        let (p1, d1, a1) = q.eval(5.0);
        assert!((p0 - 30.0).abs() < 1e-9 && d0.abs() < 1e-9 && a0.abs() < 1e-9);
        assert!((p1 - 8.0).abs() < 1e-9 && (d1 + 3.0).abs() < 1e-9 && (a1 + 4.0).abs() < 1e-9);
        let lat = Quintic::new(3.5, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0);
        let t = quintic_crossing(&lat, 2.6).expect("crosses");
        assert!((lat.eval(t).0 - 2.6).abs() < 1e-9);
    }
}
