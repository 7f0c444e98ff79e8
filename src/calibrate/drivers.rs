//! Per-driver calibration (`ndrisk calibrate --by driver`; docs/statistics.md "Drivers: a mixed model").
//!
//! For 1/TTC (eq. 4) and TM (eq. 6) at the dangerous car-following onsets of trips that name their driver, the
//! random-intercept model y_ij = a + b·v_ij + u_i + ε_ij is fitted by REML ([`crate::stats::mixed`]). Driver i's
//! thresholds are the percentiles of that driver's **predictive distribution** of y − s·v at a new onset: given
//! the data, y = a + ûᵢ + b·v + e with e ~ N(0, sdᵢ²), sdᵢ = √(σ² + cond_sdᵢ²) (cond_sdᵢ = √(τ²σ²/(σ² + nᵢτ²)),
//! the conditional SD of uᵢ: a driver with few onsets gets wider percentiles, ≈ 10 % wider at nᵢ = 1), and v
//! drawn from the onsets' speeds:
//!
//! c_p,i = a + ûᵢ + Q_p(M_i),   PR_k,i = a + ûᵢ + Q_{1−p_k}(M_i),   M_i = (1/n) Σ_j N((b − s)·v_j, sdᵢ²),
//!
//! with s the slope the calibration's eq. 4 (eq. 6) line uses (the population's OLS slope when that measure is
//! speed dependent, else 0). When s ≠ b — above all the flat line s = 0 of a measure that is not speed
//! dependent — the mixture over the onset speeds keeps the spread (b − s)·v_j that the controller's line
//! c_p,i + s·v does not follow, as the population's flat percentiles Q_p(y) keep it; with s = b it is the
//! normal percentile a + ûᵢ + sdᵢ·z_p. Q_p(M_i) is found by safeguarded Newton steps between the components'
//! percentiles (which bracket it). A driver with few onsets is shrunk toward the population by the BLUP
//! (ûᵢ = nᵢλ/(1 + nᵢλ)·r̄ᵢ) and widened by cond_sdᵢ: there is no cut-off on nᵢ. The 5th/95th percentiles rest on σ
//! estimated from all the model's onsets: fewer than 20 of them and they are not estimable
//! ([`takeover::estimable`]).
//!
//! Intervals: parametric bootstrap. B replicates y* = â + b̂·v + u* + ε* with u*ᵢ ~ N(0, τ̂²) and ε* ~ N(0, σ̂²) on
//! the observed speeds and drivers, refitted; per driver the error e* = c*_p,i − c†_p,i of the replicate's
//! estimate (the same estimator: predictive percentiles with the refit's a*, b*, û*ᵢ, σ*, τ*) against its
//! target, the same functional at the generating values (â + u*ᵢ + Q_p of the mixture with b̂ and sdᵢ of the
//! fit), and the interval [ĉ − Q_{1−α/2}(e*), ĉ − Q_{α/2}(e*)]. Because u*ᵢ is drawn anew in each replicate, the
//! interval holds the prediction error of ûᵢ besides the uncertainty of a, b and σ.
//!
//! The eq. 5 floors (thr1–thr3), slopes, kinematics and handover stay the population's; [`RiskLevelChanges`]
//! says how often a driver's own thresholds give another risk level than the population's at that driver's
//! onsets.

use super::{CalibrateError, CalibrateSettings, OnsetPoint};
use crate::events::EventTables;
use crate::stats::mixed::{self, MixedFit};
use crate::stats::{self, Interval};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use takeover::calibration::Calibration;
use takeover::calibration::SCHEMA_VERSION;
use takeover::drivers::{DriverThresholds, PopulationModel};
use takeover::risk;

/// Intervals of one driver's thresholds (parametric bootstrap; `None` when fewer than half of the replicates
/// could be refitted).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DriverIntervals {
    /// c_5, c_50, c_95 of eq. 4, s⁻¹.
    pub intercept_p5: Option<Interval>,
    pub intercept_p50: Option<Interval>,
    pub intercept_p95: Option<Interval>,
    /// PR1–PR3 of eq. 6, s.
    pub tm_pr1: Option<Interval>,
    pub tm_pr2: Option<Interval>,
    pub tm_pr3: Option<Interval>,
}

/// One driver in the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DriverRow {
    /// Driver id.
    pub driver: String,
    /// The thresholds written to `[drivers."<id>"]`.
    pub thresholds: DriverThresholds,
    /// Their intervals.
    pub intervals: DriverIntervals,
}

/// How often a driver's thresholds give another risk level (eq. 7) than the population's, over the onsets of
/// drivers with thresholds (every onset row, dangerous or not, at its measured v, 1/TTC and TM).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RiskLevelChanges {
    /// Onsets compared.
    pub onsets: usize,
    /// Of those, where the driver's thresholds give a higher level.
    pub higher: usize,
    /// … a lower level.
    pub lower: usize,
}

/// The per-driver part of the calibration report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DriverReport {
    /// The population model (also `[population_model]` of the TOML).
    pub model: PopulationModel,
    /// 95 % profile-likelihood intervals of τ for 1/TTC (s⁻¹) and TM (s).
    pub tau_ittc_ci: [f64; 2],
    pub tau_tm_ci: [f64; 2],
    /// Onsets used by the model, and dangerous onsets left out because their trip names no driver.
    pub onsets: usize,
    pub onsets_without_driver: usize,
    /// Parametric-bootstrap replicates asked for and the interval level.
    pub replicates: usize,
    pub level: f64,
    /// Per driver, in id order.
    pub drivers: Vec<DriverRow>,
    /// Risk levels with the driver's thresholds against the population's.
    pub risk_level_changes: RiskLevelChanges,
}

/// Which percentile each threshold is: eq. 4's c_p is the p/100-quantile; eq. 6's PR_k the (100 − p_k)/100-one.
fn levels(pct: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
    (pct.map(|p| p / 100.0), pct.map(|p| (100.0 - p) / 100.0))
}

/// Type-7 quantiles of `buf` (reordered) at the probabilities `ps`, by selection (no full sort).
#[cfg(test)]
fn quantiles(buf: &mut [f64], ps: &[f64; 3]) -> Option<[f64; 3]> {
    let mut out = [0.0; 3];
    for (o, &p) in out.iter_mut().zip(ps) {
        *o = stats::quantile::quantile_select(buf, p).ok()?;
    }
    Some(out)
}

/// Standard normal CDF and density.
fn phi_cdf(x: f64) -> f64 {
    0.5 * statrs::function::erf::erfc(-x / std::f64::consts::SQRT_2)
}
fn phi_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// The p-quantile of the equal-weight mixture (1/n) Σ_j N(d_j, sd²): safeguarded Newton inside the bracket
/// [min d + sd·z_p, max d + sd·z_p] (each component's p-quantile; the mixture's lies between them).
fn mixture_quantile(d: &[f64], sd: f64, p: f64) -> f64 {
    let zp = z(p);
    let (lo_d, hi_d) = d.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let (mut lo, mut hi) = (lo_d + sd * zp, hi_d + sd * zp);
    if hi - lo <= 1e-12 * sd.max(1.0) || sd <= 0.0 {
        return 0.5 * (lo + hi);
    }
    let n = d.len() as f64;
    let mut x = d.iter().sum::<f64>() / n + sd * zp;
    for _ in 0..100 {
        let (mut f, mut dens) = (0.0, 0.0);
        for &dj in d {
            let u = (x - dj) / sd;
            f += phi_cdf(u);
            dens += phi_pdf(u);
        }
        let (f, dens) = (f / n - p, dens / (n * sd));
        if f > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        let newton = x - f / dens;
        let next = if dens > 0.0 && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if (next - x).abs() <= 1e-13 * (1.0 + x.abs()) || hi - lo <= 1e-13 * (1.0 + x.abs()) {
            return next;
        }
        x = next;
    }
    x
}

/// The model's three thresholds of every group (module docs): centre a + ûᵢ (`centres`), predictive SD sdᵢ
/// (`sds`), speed spread (b − s)·v_j.
fn group_thresholds(centres: &[f64], sds: &[f64], b_minus_s: f64, v: &[f64], ps: &[f64; 3]) -> Vec<[f64; 3]> {
    let d: Vec<f64> = v.iter().map(|&vj| b_minus_s * vj).collect();
    // One mixture per distinct SD (drivers with the same nᵢ share it).
    let mut cache: Vec<(u64, [f64; 3])> = Vec::new();
    centres
        .iter()
        .zip(sds)
        .map(|(&c, &sd)| {
            let q = match cache.iter().find(|(bits, _)| *bits == sd.to_bits()) {
                Some((_, q)) => *q,
                None => {
                    let q = ps.map(|p| mixture_quantile(&d, sd, p));
                    cache.push((sd.to_bits(), q));
                    q
                }
            };
            q.map(|qp| c + qp)
        })
        .collect()
}

/// √(σ² + cond_sd²) with cond_sd² = τ²σ²/(σ² + nτ²): the predictive SD of a group of n onsets.
fn predictive_sd(tau: f64, sigma: f64, n: usize) -> f64 {
    let (t2, s2) = (tau * tau, sigma * sigma);
    let cond = if t2 > 0.0 { t2 * s2 / (s2 + n as f64 * t2) } else { 0.0 };
    (s2 + cond).sqrt()
}

/// One measure's fit, its thresholds per group and their intervals.
struct Measure {
    fit: MixedFit,
    thresholds: Vec<[f64; 3]>,
    intervals: Vec<[Option<Interval>; 3]>,
}

/// Standard normal quantile.
fn z(p: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    Normal::new(0.0, 1.0).map_or(f64::NAN, |n| n.inverse_cdf(p.clamp(1e-12, 1.0 - 1e-12)))
}

#[allow(clippy::too_many_arguments)]
fn measure(
    v: &[f64],
    y: &[f64],
    group: &[usize],
    s: f64,
    ps: &[f64; 3],
    settings: &CalibrateSettings,
    stream: u64,
    name: &'static str,
) -> Result<Measure, CalibrateError> {
    let fit = mixed::fit_random_intercept(v, y, group)
        .map_err(|e| CalibrateError::Drivers(format!("the mixed model of {name} cannot be fitted: {e}")))?;
    let centres: Vec<f64> = fit.effects.iter().map(|e| fit.a + e.blup).collect();
    let sds: Vec<f64> = fit.effects.iter().map(|e| (fit.sigma * fit.sigma + e.cond_sd * e.cond_sd).sqrt()).collect();
    let thresholds = group_thresholds(&centres, &sds, fit.b - s, v, ps);
    if thresholds.iter().flatten().any(|t| !t.is_finite()) {
        return Err(CalibrateError::Drivers(format!("{name}: the predictive percentiles are not finite")));
    }
    let groups = fit.effects.len();
    let sizes: Vec<usize> = fit.effects.iter().map(|e| e.n).collect();
    let b = settings.driver_replicates;
    let (seed, tau, sigma) = (settings.bootstrap.seed, fit.tau, fit.sigma);
    let sds_fit = sds;
    // Per replicate: per group, the three errors e* (refitted minus true threshold).
    let errors: Vec<Option<Vec<[f64; 3]>>> = (0..b as u64)
        .into_par_iter()
        .map_init(
            || Vec::with_capacity(v.len()),
            |ys, r| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(stream.wrapping_mul(1 << 32).wrapping_add(r));
                let u: Vec<f64> =
                    (0..groups).map(|_| tau * Distribution::<f64>::sample(&StandardNormal, &mut rng)).collect();
                ys.clear();
                ys.extend(v.iter().zip(group).map(|(&vi, &g)| {
                    let e: f64 = StandardNormal.sample(&mut rng);
                    fit.a + fit.b * vi + u[g] + sigma * e
                }));
                let p = mixed::fit_point(v, ys, group).ok()?;
                let centres: Vec<f64> = p.blups.iter().map(|b| p.a + b).collect();
                let sds: Vec<f64> = sizes.iter().map(|&n| predictive_sd(p.tau, p.sigma, n)).collect();
                let got = group_thresholds(&centres, &sds, p.b - s, v, ps);
                let true_centres: Vec<f64> = u.iter().map(|ui| fit.a + ui).collect();
                let target = group_thresholds(&true_centres, &sds_fit, fit.b - s, v, ps);
                Some(got.iter().zip(&target).map(|(g, t)| [0, 1, 2].map(|k| g[k] - t[k])).collect())
            },
        )
        .collect();
    let usable: Vec<&Vec<[f64; 3]>> = errors.iter().flatten().collect();
    let alpha = 1.0 - settings.bootstrap.level;
    let intervals = (0..groups)
        .map(|g| {
            [0, 1, 2].map(|k| {
                if b == 0 || usable.len() * 2 < b {
                    return None;
                }
                let mut e: Vec<f64> = usable.iter().map(|rep| rep[g][k]).collect();
                e.sort_by(f64::total_cmp);
                let lo_e = stats::quantile_sorted(&e, alpha / 2.0).ok()?;
                let hi_e = stats::quantile_sorted(&e, 1.0 - alpha / 2.0).ok()?;
                let est = thresholds[g][k];
                Some(Interval { estimate: est, lo: est - hi_e, hi: est - lo_e, replicates_ok: usable.len() })
            })
        })
        .collect();
    Ok(Measure { fit, thresholds, intervals })
}

/// The risk level (eq. 7) of one onset under `cal`.
fn level(cal: &Calibration, v: f64, ittc: f64, tm: f64) -> risk::Level {
    let or = risk::obvious_risk(ittc, v, &cal.obvious_risk);
    let pr = risk::potential_risk(tm, v, &cal.potential_risk);
    risk::risk_level(or, pr)
}

/// Fits the per-driver model to `points` (the dangerous onsets of [`super::dangerous_onsets`]), writes
/// `[population_model]` and `[drivers]` into `cal` (schema version 3) and returns the report section.
/// `tables` gives the onsets over which [`RiskLevelChanges`] are counted.
pub fn calibrate_drivers(
    points: &[OnsetPoint],
    tables: &EventTables,
    cal: &mut Calibration,
    settings: &CalibrateSettings,
) -> Result<DriverReport, CalibrateError> {
    let with: Vec<&OnsetPoint> = points.iter().filter(|p| p.driver.is_some()).collect();
    let names: Vec<String> = {
        let mut n: Vec<String> = with.iter().filter_map(|p| p.driver.clone()).collect();
        n.sort();
        n.dedup();
        n
    };
    if names.len() < 2 {
        return Err(CalibrateError::Drivers(format!(
            "--by driver needs dangerous onsets of at least 2 drivers; {} of {} onsets name a driver ({} driver{}): \
             set `driver` in trip.toml / the MCAP trip metadata, or pass `ndrisk extract --drivers FILE`",
            with.len(),
            points.len(),
            names.len(),
            if names.len() == 1 { "" } else { "s" }
        )));
    }
    let index: BTreeMap<&str, usize> = names.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
    let group: Vec<usize> = with.iter().map(|p| p.driver.as_deref().map_or(0, |d| index[d])).collect();
    let v: Vec<f64> = with.iter().map(|p| p.v).collect();
    let ittc: Vec<f64> = with.iter().map(|p| p.ittc).collect();
    let tm: Vec<f64> = with.iter().map(|p| p.tm).collect();
    let (pi, pt) = levels(&settings.percentiles);
    let mi = measure(&v, &ittc, &group, cal.obvious_risk.slope, &pi, settings, 1, "1/TTC")?;
    let mt = measure(&v, &tm, &group, cal.potential_risk.slope, &pt, settings, 2, "TM")?;
    let (fi, ft) = (&mi.fit, &mt.fit);
    let model = PopulationModel {
        n_drivers: names.len() as u64,
        a_ittc: fi.a,
        b_ittc: fi.b,
        se_a_ittc: fi.se_a,
        se_b_ittc: fi.se_b,
        tau_ittc: fi.tau,
        sigma_ittc: fi.sigma,
        icc_ittc: fi.icc,
        icc_ittc_ci: [fi.icc_ci.0, fi.icc_ci.1],
        lrt_p_ittc: fi.lrt_p,
        a_tm: ft.a,
        b_tm: ft.b,
        se_a_tm: ft.se_a,
        se_b_tm: ft.se_b,
        tau_tm: ft.tau,
        sigma_tm: ft.sigma,
        icc_tm: ft.icc,
        icc_tm_ci: [ft.icc_ci.0, ft.icc_ci.1],
        lrt_p_tm: ft.lrt_p,
    };
    let mut rows = Vec::with_capacity(names.len());
    for (g, name) in names.iter().enumerate() {
        let (ei, et) = (&fi.effects[g], &ft.effects[g]);
        let (ti, tt) = (mi.thresholds[g], mt.thresholds[g]);
        let thresholds = DriverThresholds {
            n_onsets: ei.n as u64,
            // `+ 0.0` writes a zero offset (τ̂ = 0) as 0.0, not -0.0.
            ittc_offset: ei.blup + 0.0,
            ittc_offset_sd: ei.cond_sd,
            tm_offset: et.blup + 0.0,
            tm_offset_sd: et.cond_sd,
            intercept_p5: ti[0],
            intercept_p50: ti[1],
            intercept_p95: ti[2],
            tm_pr1: tt[0],
            tm_pr2: tt[1],
            tm_pr3: tt[2],
        };
        let (ci, ct) = (mi.intervals[g], mt.intervals[g]);
        let intervals = DriverIntervals {
            intercept_p5: ci[0],
            intercept_p50: ci[1],
            intercept_p95: ci[2],
            tm_pr1: ct[0],
            tm_pr2: ct[1],
            tm_pr3: ct[2],
        };
        rows.push(DriverRow { driver: name.clone(), thresholds, intervals });
    }
    cal.schema_version = SCHEMA_VERSION;
    cal.population_model = Some(model);
    cal.drivers = rows.iter().map(|r| (r.driver.clone(), r.thresholds)).collect();
    let mut changes = RiskLevelChanges { onsets: 0, higher: 0, lower: 0 };
    // Each driver's calibration once, without the other drivers' tables (not one copy of them per onset).
    let base = cal.for_driver_alone(None).0;
    let own: BTreeMap<&str, Calibration> =
        rows.iter().map(|r| (r.driver.as_str(), cal.for_driver_alone(Some(&r.driver)).0)).collect();
    for o in &tables.onsets {
        let Some(own) = o.driver.as_deref().and_then(|d| own.get(d)) else { continue };
        if !(o.v_host.is_finite() && o.ittc.is_finite() && o.tm.is_finite()) {
            continue;
        }
        let (a, b) = (level(&base, o.v_host, o.ittc, o.tm), level(own, o.v_host, o.ittc, o.tm));
        changes.onsets += 1;
        match b.index().cmp(&a.index()) {
            std::cmp::Ordering::Greater => changes.higher += 1,
            std::cmp::Ordering::Less => changes.lower += 1,
            std::cmp::Ordering::Equal => {}
        }
    }
    Ok(DriverReport {
        model,
        tau_ittc_ci: [fi.tau_ci.0, fi.tau_ci.1],
        tau_tm_ci: [ft.tau_ci.0, ft.tau_ci.1],
        onsets: with.len(),
        onsets_without_driver: points.len() - with.len(),
        replicates: settings.driver_replicates,
        level: settings.bootstrap.level,
        drivers: rows,
        risk_level_changes: changes,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::cast_precision_loss)]
mod tests {
    use super::*;
    use crate::events::{Event, EventKind, Label, Onset};
    use rand::Rng;

    const DRIVERS: usize = 40;
    const PER_DRIVER: usize = 30;
    /// The simulated truth: 1/TTC = 1.2 − 0.07·v + uᵢ + ε (τ 0.2, σ 0.38 s⁻¹: the paper's residual SD, issue's
    /// τ), TM = 0.6 − 0.01·v + wᵢ + ε (τ 0.15, σ 0.4 s).
    const ITTC: (f64, f64, f64, f64) = (1.2, -0.07, 0.2, 0.38);
    const TM: (f64, f64, f64, f64) = (0.6, -0.01, 0.15, 0.4);

    /// Event tables of `DRIVERS` drivers with `PER_DRIVER` dangerous onsets each (one trip per driver), and the
    /// true offsets (uᵢ, wᵢ).
    fn simulated(seed: u64) -> (EventTables, Vec<(f64, f64)>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut n = || -> f64 { rng.sample(StandardNormal) };
        let offsets: Vec<(f64, f64)> = (0..DRIVERS).map(|_| (ITTC.2 * n(), TM.2 * n())).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(seed + 1);
        let mut t = EventTables::default();
        for (i, (u, w)) in offsets.iter().enumerate() {
            let (trip, driver) = (format!("trip{i:02}"), Some(format!("d{i:02}")));
            for j in 0..PER_DRIVER {
                let v: f64 = rng.random_range(4.0..20.0);
                let e1: f64 = rng.sample(StandardNormal);
                let e2: f64 = rng.sample(StandardNormal);
                let ittc = ITTC.0 + ITTC.1 * v + u + ITTC.3 * e1;
                let tm = TM.0 + TM.1 * v + w + TM.3 * e2;
                let (id, ot) = (j as u32 + 1, 30.0 * j as f64 + 20.0);
                t.events.push(Event {
                    trip: trip.clone(),
                    event_id: id,
                    kind: EventKind::CarFollowing,
                    label: Label::Dangerous,
                    t_start: ot - 15.0,
                    t_end: ot + 5.0,
                    lead_id: 1,
                    onset_t: Some(ot),
                    peak_decel: 5.0,
                    min_ttc: 1.0,
                    min_tm: 0.1,
                    min_thw: 0.8,
                    crossing_t: None,
                    section_at_onset: None,
                    entry_t: None,
                    truncated: None,
                    alarm_start_t: ot - 15.0,
                    exposure_s: 15.0,
                    driver: driver.clone(),
                });
                t.onsets.push(Onset {
                    trip: trip.clone(),
                    event_id: id,
                    label: Label::Dangerous,
                    onset_t: ot,
                    v_host: v,
                    v_target: v - 3.0,
                    gap: 10.0,
                    ittc,
                    tm,
                    thw: 1.0,
                    driver: driver.clone(),
                });
            }
        }
        (t, offsets)
    }

    fn corr(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
        let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
        cov / (va * vb).sqrt()
    }

    /// τ recovered within 3 SE, BLUPs correlated with the truth, each driver's thresholds equal to the formula of
    /// the module docs recomputed here from the fit, and the intervals covering the simulated drivers' true
    /// thresholds at about their level (the truth of c_p,i is a + uᵢ + (b − s)·v̄ + σ·z_p).
    #[test]
    fn drivers_are_recovered_and_their_intervals_cover_the_truth() {
        let (tables, offsets) = simulated(11);
        let settings =
            CalibrateSettings { by: super::super::CalibrateBy::Driver, driver_replicates: 300, ..Default::default() };
        let rep = super::super::calibrate_at(&tables, &settings, "2024-01-01T00:00:00Z").unwrap();
        let d = rep.drivers.as_ref().unwrap();
        let cal = &rep.calibration;
        assert_eq!((d.model.n_drivers, d.onsets, d.onsets_without_driver), (DRIVERS as u64, DRIVERS * PER_DRIVER, 0));
        assert_eq!(cal.schema_version, SCHEMA_VERSION);
        assert_eq!(cal.drivers.len(), DRIVERS);
        for (tau, ci, truth) in [(d.model.tau_ittc, d.tau_ittc_ci, ITTC.2), (d.model.tau_tm, d.tau_tm_ci, TM.2)] {
            let se = (ci[1] - ci[0]) / (2.0 * 1.96);
            assert!((tau - truth).abs() <= 3.0 * se, "τ = {tau} (CI {ci:?}) vs {truth}");
        }
        let blup: Vec<f64> = d.drivers.iter().map(|r| r.thresholds.ittc_offset).collect();
        let truth: Vec<f64> = offsets.iter().map(|o| o.0).collect();
        assert!(corr(&blup, &truth) >= 0.9, "BLUP correlation {}", corr(&blup, &truth));

        // The formula, recomputed: the predictive percentile a + ûᵢ + Q_p of the mixture over the onset speeds
        // of N((b − s)·v_j, σ² + cond_sdᵢ²), here by bisection on its CDF (not the Newton steps of the code).
        let pts = &rep.points;
        let v: Vec<f64> = pts.iter().map(|p| p.v).collect();
        let g: Vec<usize> = pts.iter().map(|p| p.driver.as_deref().unwrap()[1..].parse().unwrap()).collect();
        let y: Vec<f64> = pts.iter().map(|p| p.ittc).collect();
        let fit = mixed::fit_random_intercept(&v, &y, &g).unwrap();
        let s = cal.obvious_risk.slope;
        let bisect = |d: &[f64], sd: f64, p: f64| {
            let (mut lo, mut hi) = (-50.0, 50.0);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                let f = d.iter().map(|&dj| phi_cdf((mid - dj) / sd)).sum::<f64>() / d.len() as f64;
                if f < p { lo = mid } else { hi = mid }
            }
            0.5 * (lo + hi)
        };
        let spread: Vec<f64> = v.iter().map(|&vj| (fit.b - s) * vj).collect();
        for (i, row) in d.drivers.iter().enumerate() {
            let e = &fit.effects[i];
            let sd = (fit.sigma.powi(2) + e.cond_sd.powi(2)).sqrt();
            assert!((sd - predictive_sd(fit.tau, fit.sigma, e.n)).abs() < 1e-12);
            for (k, p) in [(0, 0.05), (1, 0.5)] {
                let want = fit.a + e.blup + bisect(&spread, sd, p);
                let got = [row.thresholds.intercept_p5, row.thresholds.intercept_p50][k];
                assert!((got - want).abs() < 1e-9, "{} p {p}: {got} vs {want}", row.driver);
            }
            let want = fit.a + fit.effects[i].blup + bisect(&spread, sd, 0.5);
            assert!(
                (row.thresholds.intercept_p50 - want).abs() < 1e-12,
                "{}: {} vs {want}",
                row.driver,
                row.thresholds.intercept_p50
            );
        }

        // Coverage over the 40 drivers: ≥ 34 of 40 (the 95 % intervals' expected 38, binomial SD 1.4). The truth
        // is the same functional at the simulated values: a + uᵢ + the median of the mixture with the true b, σ, τ.
        let mut covered = [0usize; 2];
        let s_tm = cal.potential_risk.slope;
        let spread_i: Vec<f64> = v.iter().map(|&vj| (ITTC.1 - s) * vj).collect();
        let spread_t: Vec<f64> = v.iter().map(|&vj| (TM.1 - s_tm) * vj).collect();
        let (sd_i, sd_t) = (predictive_sd(ITTC.2, ITTC.3, PER_DRIVER), predictive_sd(TM.2, TM.3, PER_DRIVER));
        let (m_i, m_t) = (mixture_quantile(&spread_i, sd_i, 0.5), mixture_quantile(&spread_t, sd_t, 0.5));
        for (row, (u, w)) in d.drivers.iter().zip(&offsets) {
            let c50 = ITTC.0 + u + m_i;
            let pr2 = TM.0 + w + m_t;
            let (ci, ct) = (row.intervals.intercept_p50.unwrap(), row.intervals.tm_pr2.unwrap());
            assert!(ci.lo <= ci.estimate && ci.estimate <= ci.hi, "{ci:?}");
            covered[0] += usize::from(ci.contains(c50));
            covered[1] += usize::from(ct.contains(pr2));
        }
        assert!(covered.iter().all(|&c| c >= 34), "covered {covered:?} of {DRIVERS}");
        assert_eq!(d.risk_level_changes.onsets, DRIVERS * PER_DRIVER);

        // The TOML round trip keeps every driver, and for_driver picks the driver's thresholds.
        let text = cal.to_toml_string().unwrap();
        let back = Calibration::from_toml_str(&text, "<test>").unwrap();
        assert_eq!(&back, cal);
        let (own, source) = back.for_driver(Some("d07"));
        assert_eq!(source, takeover::drivers::ThresholdsSource::Driver);
        assert_eq!(own.obvious_risk.intercept_p50, d.drivers[7].thresholds.intercept_p50);
    }

    #[test]
    fn too_few_drivers_is_an_error_that_says_how_to_name_them() {
        let (mut tables, _) = simulated(3);
        for e in &mut tables.events {
            e.driver = None;
        }
        for o in &mut tables.onsets {
            o.driver = (o.trip == "trip00").then(|| "d00".to_string());
        }
        let settings =
            CalibrateSettings { by: super::super::CalibrateBy::Driver, driver_replicates: 0, ..Default::default() };
        let e = super::super::calibrate_at(&tables, &settings, "2024-01-01T00:00:00Z").unwrap_err().to_string();
        assert!(e.contains("at least 2 drivers; 30 of 1200 onsets name a driver (1 driver)"), "{e}");
        assert!(e.contains("--drivers FILE"), "{e}");
    }

    /// The flat-line spread: with s = 0 and b ≠ 0 the mixture's 5th–95th percentile span is wider than the normal
    /// one (the speeds' spread is kept); with s = b it is the normal percentile; a driver with one onset gets a
    /// wider span than one with 30 (cond_sd).
    #[test]
    fn predictive_percentiles_keep_the_speed_spread_and_widen_for_few_onsets() {
        let v: Vec<f64> = (0..50).map(|j| 4.0 + 0.4 * j as f64).collect();
        let ps = [0.05, 0.5, 0.95];
        let flat = group_thresholds(&[1.0], &[0.38], -0.07, &v, &ps)[0];
        let line = group_thresholds(&[1.0], &[0.38], 0.0, &v, &ps)[0];
        assert!((line[2] - (1.0 + 0.38 * 1.644_853_626_951_472_2)).abs() < 1e-9, "{line:?}");
        assert!(flat[2] - flat[0] > line[2] - line[0] + 0.1, "flat {flat:?} vs line {line:?}");
        // The mixture's median sits at the spread's centre when the speeds are symmetric.
        assert!((flat[1] - (1.0 - 0.07 * 13.8)).abs() < 1e-6, "{flat:?}");
        let (one, many) = (predictive_sd(0.2, 0.38, 1), predictive_sd(0.2, 0.38, 30));
        assert!(one > many && one / 0.38 > 1.09 && one / 0.38 < 1.12, "{one} {many}");
        let t = group_thresholds(&[1.0, 1.0], &[one, many], 0.0, &v, &ps);
        assert!(t[0][2] - t[0][0] > t[1][2] - t[1][0]);
    }

    #[test]
    fn selection_quantiles_equal_the_sorted_ones() {
        let x: Vec<f64> = (0..101).map(|i| ((i * 37) % 101) as f64 * 0.5 - 3.0).collect();
        let mut sorted = x.clone();
        sorted.sort_by(f64::total_cmp);
        for ps in [[0.05, 0.5, 0.95], [0.0, 0.333, 1.0]] {
            let mut buf = x.clone();
            let got = quantiles(&mut buf, &ps).unwrap();
            for (g, p) in got.iter().zip(ps) {
                assert_eq!(*g, stats::quantile_sorted(&sorted, p).unwrap(), "p = {p}");
            }
        }
        assert!(quantiles(&mut [], &[0.5; 3]).is_none());
    }
}
