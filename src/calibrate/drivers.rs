//! Per-driver calibration (`ndrisk calibrate --by driver`; docs/statistics.md "Drivers: a mixed model").
//!
//! For 1/TTC (eq. 4) and TM (eq. 6) at the dangerous car-following onsets of trips that name their driver, the
//! random-intercept model y_ij = a + b·v_ij + u_i + ε_ij is fitted by REML ([`crate::stats::mixed`]). Driver i's
//! thresholds are the model's line for that driver plus the quantiles of the *within-driver* residuals
//! r_ij = y_ij − a − b·v_ij − ûᵢ (pooled over drivers: one driver has too few onsets for its own quantiles), not
//! the population's marginal percentiles shifted by ûᵢ, which also hold the spread between drivers:
//!
//! c_p,i = a + ûᵢ + (b − s)·v̄ + Q_p(r),   and for TM   PR_k,i = a + ûᵢ + (b − s)·v̄ + Q_{1−p_k}(r),
//!
//! with s the slope the calibration's eq. 4 (eq. 6) line uses (the population's OLS slope when that measure is
//! speed dependent, else 0) and v̄ the mean onset speed: the controller's line c_p,i + s·v meets the model's
//! line a + ûᵢ + b·v + Q_p at v̄. A driver with few onsets is shrunk toward the population by the BLUP itself
//! (ûᵢ = nᵢλ/(1 + nᵢλ)·r̄ᵢ): there is no cut-off on nᵢ.
//!
//! Intervals: parametric bootstrap. B replicates y* = â + b̂·v + u* + ε* with u*ᵢ ~ N(0, τ̂²) and ε* ~ N(0, σ̂²) on
//! the observed speeds and drivers, refitted; per driver the error e* = c*_p,i − (â + u*ᵢ + (b̂ − s)·v̄ + σ̂·z_p)
//! of the refitted threshold against that replicate's true one, and the interval [ĉ − Q_{1−α/2}(e*),
//! ĉ − Q_{α/2}(e*)]. Because u*ᵢ is drawn anew in each replicate, the interval holds the prediction error of ûᵢ
//! (its conditional variance) besides the uncertainty of a, b and the residual quantile.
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
use takeover::drivers::{DriverThresholds, PopulationModel, SCHEMA_VERSION_DRIVERS};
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
fn quantiles(buf: &mut [f64], ps: &[f64; 3]) -> Option<[f64; 3]> {
    let mut out = [0.0; 3];
    for (o, &p) in out.iter_mut().zip(ps) {
        *o = stats::quantile::quantile_select(buf, p).ok()?;
    }
    Some(out)
}

/// The onsets of one measure: speeds, values and each one's group.
#[derive(Clone, Copy)]
struct Data<'a> {
    v: &'a [f64],
    y: &'a [f64],
    group: &'a [usize],
}

/// The model's three thresholds of every group: a + ûᵢ + (b − s)·v̄ + Q_p(r).
fn group_thresholds(
    (a, b, blups): (f64, f64, &[f64]),
    Data { v, y, group }: Data<'_>,
    s: f64,
    v_mean: f64,
    ps: &[f64; 3],
    scratch: &mut Vec<f64>,
) -> Option<Vec<[f64; 3]>> {
    scratch.clear();
    scratch.extend(v.iter().zip(y).zip(group).map(|((&vi, &yi), &g)| yi - a - b * vi - blups[g]));
    let q = quantiles(scratch, ps)?;
    Some(blups.iter().map(|u| q.map(|qp| a + u + (b - s) * v_mean + qp)).collect())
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
    let v_mean = v.iter().sum::<f64>() / v.len() as f64;
    let blups: Vec<f64> = fit.effects.iter().map(|e| e.blup).collect();
    let mut scratch = Vec::with_capacity(v.len());
    let thresholds = group_thresholds((fit.a, fit.b, &blups), Data { v, y, group }, s, v_mean, ps, &mut scratch)
        .ok_or_else(|| CalibrateError::Drivers(format!("{name}: no residuals")))?;
    let groups = fit.effects.len();
    let zp = ps.map(z);
    let b = settings.driver_replicates;
    let (seed, tau, sigma) = (settings.bootstrap.seed, fit.tau, fit.sigma);
    // Per replicate: per group, the three errors e* (refitted minus true threshold).
    let errors: Vec<Option<Vec<[f64; 3]>>> = (0..b as u64)
        .into_par_iter()
        .map_init(
            || (Vec::with_capacity(v.len()), Vec::with_capacity(v.len())),
            |(ys, scratch), r| {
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
                let got = group_thresholds((p.a, p.b, &p.blups), Data { v, y: ys, group }, s, v_mean, ps, scratch)?;
                Some(
                    got.iter()
                        .zip(&u)
                        .map(|(g, ui)| {
                            let base = fit.a + ui + (fit.b - s) * v_mean;
                            [0, 1, 2].map(|k| g[k] - (base + sigma * zp[k]))
                        })
                        .collect(),
                )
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
/// `[population_model]` and `[drivers]` into `cal` (schema version 2) and returns the report section.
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
    cal.schema_version = SCHEMA_VERSION_DRIVERS;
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
        assert_eq!(cal.schema_version, SCHEMA_VERSION_DRIVERS);
        assert_eq!(cal.drivers.len(), DRIVERS);
        for (tau, ci, truth) in [(d.model.tau_ittc, d.tau_ittc_ci, ITTC.2), (d.model.tau_tm, d.tau_tm_ci, TM.2)] {
            let se = (ci[1] - ci[0]) / (2.0 * 1.96);
            assert!((tau - truth).abs() <= 3.0 * se, "τ = {tau} (CI {ci:?}) vs {truth}");
        }
        let blup: Vec<f64> = d.drivers.iter().map(|r| r.thresholds.ittc_offset).collect();
        let truth: Vec<f64> = offsets.iter().map(|o| o.0).collect();
        assert!(corr(&blup, &truth) >= 0.9, "BLUP correlation {}", corr(&blup, &truth));

        // The formula, recomputed: residuals of the fit, their type-7 quantiles, the line at v̄.
        let pts = &rep.points;
        let v: Vec<f64> = pts.iter().map(|p| p.v).collect();
        let v_mean = v.iter().sum::<f64>() / v.len() as f64;
        let g: Vec<usize> = pts.iter().map(|p| p.driver.as_deref().unwrap()[1..].parse().unwrap()).collect();
        let y: Vec<f64> = pts.iter().map(|p| p.ittc).collect();
        let fit = mixed::fit_random_intercept(&v, &y, &g).unwrap();
        let mut r: Vec<f64> = (0..v.len()).map(|k| y[k] - fit.a - fit.b * v[k] - fit.effects[g[k]].blup).collect();
        r.sort_by(f64::total_cmp);
        let q50 = stats::quantile_sorted(&r, 0.5).unwrap();
        let s = cal.obvious_risk.slope;
        for (i, row) in d.drivers.iter().enumerate() {
            let want = fit.a + fit.effects[i].blup + (fit.b - s) * v_mean + q50;
            assert!(
                (row.thresholds.intercept_p50 - want).abs() < 1e-12,
                "{}: {} vs {want}",
                row.driver,
                row.thresholds.intercept_p50
            );
        }

        // Coverage over the 40 drivers: ≥ 34 of 40 (the 95 % intervals' expected 38, binomial SD 1.4).
        let z = [-1.644_853_626_951_472_2, 0.0, 1.644_853_626_951_472_2];
        let mut covered = [0usize; 2];
        for (row, (u, w)) in d.drivers.iter().zip(&offsets) {
            let c50 = ITTC.0 + u + (ITTC.1 - s) * v_mean + ITTC.3 * z[1];
            let pr2 = TM.0 + w + (TM.1 - cal.potential_risk.slope) * v_mean + TM.3 * z[1];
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
