//! Does a driver's own threshold warn better than the population's? (`roc --by driver`, docs/statistics.md
//! "Does personalisation help?")
//!
//! The cases of the main ROC whose trip names a driver are dealt into K folds **stratified by driver**
//! ([`super::folds::fold_of_cases_by_stratum`]): each driver's dangerous cases are spread over the folds, and
//! so are its normal ones, so a driver with at least K dangerous onsets has onsets in the training folds of every
//! fold and never falls back to the population in both arms (dealing whole trips did: a driver with one trip, or
//! whose trips fell in one fold, had no thresholds when scored). The unit is the event: a held-out event's
//! neighbours in the same trip may train its driver's thresholds — that is what a driver's own thresholds are.
//! For each fold the calibration is fitted on the other folds with `by = "driver"` (no bootstrap), and every
//! held-out case is scored twice along the combined risk algorithm's thr1 sweep (`risk_thr1`, Fig. 13): with the
//! fold's population thresholds and with its driver's own ([`takeover::Calibration::for_driver`]; a driver
//! without onsets in the training folds falls back to the population's and is counted). Both arms are paired on
//! the same held-out cases; their AUCs are compared by the cluster-robust DeLong test with one cluster per
//! driver (a driver's cases are not independent), and their TPR is read at equal FPR.

use super::RocError;
use super::cases::Prepared;
use super::curves::{CaseScore, Curve, Sweeps, score_cases};
use super::delong::{ClusteredTest, delong_clustered};
use super::folds::{fit_without_events, fold_of_cases_by_stratum};
use crate::calibrate::{CalibrateBy, CalibrateSettings};
use crate::events::EventTables;
use crate::stats::{self, BootstrapSettings, ClusterBy, cluster_ids};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};

/// TPR of both arms at one FPR (each curve's TPR at its largest FPR ≤ `fpr`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TprAtFpr {
    /// The FPR.
    pub fpr: f64,
    /// TPR with the population's thresholds.
    pub population: f64,
    /// TPR with each driver's own.
    pub driver: f64,
}

/// The personalisation comparison (`roc_summary.json` key `personalisation`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Personalisation {
    /// How the arms are fitted and compared.
    pub method: String,
    /// Folds K (of events, stratified by driver) and their seed.
    pub folds: usize,
    pub seed: u64,
    /// Dangerous and normal cases scored (those of the main ROC whose trip names a driver).
    pub dangerous: usize,
    pub normal: usize,
    /// Cases of the main ROC left out because their trip names no driver.
    pub without_driver: usize,
    /// Drivers (clusters of the test).
    pub drivers: usize,
    /// Held-out cases whose driver had no thresholds in the training folds (scored with the population's in
    /// both arms).
    pub fallback_cases: usize,
    /// AUC of `risk_thr1` with the population's and with the drivers' thresholds.
    pub auc_population: f64,
    pub auc_driver: f64,
    /// Cluster-robust DeLong test of AUC(driver) − AUC(population), clusters = drivers.
    pub delong: ClusteredTest,
    /// TPR at FPR 0.05, 0.1, 0.2.
    pub tpr_at_fpr: Vec<TprAtFpr>,
    /// The answer in words.
    pub verdict: String,
}

/// The `risk_thr1` curve of the scores.
fn thr1_curve(d: &[CaseScore], n: &[CaseScore], sweeps_thr1: &[f64]) -> Curve {
    Curve {
        name: "risk_thr1",
        description: String::new(),
        thresholds: sweeps_thr1.to_vec(),
        first_d: d.iter().map(|c| c.thr1).collect(),
        first_n: n.iter().map(|c| c.thr1).collect(),
    }
}

fn tpr_at(curve: &Curve, fpr: f64) -> f64 {
    let pts = curve.points(&vec![1; curve.first_d.len()], &vec![1; curve.first_n.len()]);
    pts.iter().filter(|p| p.fpr <= fpr + 1e-12).map(|p| p.tpr).fold(0.0, f64::max)
}

/// Scores of `cases` (indices `idx`) by the fold calibration `cal`: population arm and driver arm.
fn score_fold(
    cases: &[&Prepared],
    idx: &[usize],
    cal: &takeover::Calibration,
    settings: &super::RocSettings,
    fallback: &mut usize,
) -> (Vec<CaseScore>, Vec<CaseScore>) {
    let sel: Vec<&Prepared> = idx.iter().map(|&i| cases[i]).collect();
    let pop = score_cases(&sel, &Sweeps::new(cal, settings), &cal.kinematics);
    let mut own = pop.clone();
    let mut by_driver: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (j, p) in sel.iter().enumerate() {
        match p.event.driver.as_deref().filter(|d| cal.drivers.contains_key(*d)) {
            Some(d) => by_driver.entry(d).or_default().push(j),
            None => *fallback += 1,
        }
    }
    for (d, js) in by_driver {
        let (dcal, _) = cal.for_driver(Some(d));
        let group: Vec<&Prepared> = js.iter().map(|&j| sel[j]).collect();
        for (j, s) in js.iter().zip(score_cases(&group, &Sweeps::new(&dcal, settings), &dcal.kinematics)) {
            own[*j] = s;
        }
    }
    (pop, own)
}

/// The comparison over the main ROC's cases `d` (dangerous) and `n` (normal).
pub(crate) fn personalisation(
    tables: &EventTables,
    d: &[&Prepared],
    n: &[&Prepared],
    settings: &super::RocSettings,
    calibrate: &CalibrateSettings,
) -> Result<Personalisation, RocError> {
    let named = |v: &[&Prepared]| -> Vec<usize> { (0..v.len()).filter(|&i| v[i].event.driver.is_some()).collect() };
    let (di, ni) = (named(d), named(n));
    let without_driver = d.len() + n.len() - di.len() - ni.len();
    let d: Vec<&Prepared> = di.iter().map(|&i| d[i]).collect();
    let n: Vec<&Prepared> = ni.iter().map(|&i| n[i]).collect();
    let fail = |why: String| RocError::Personalisation(why);
    if d.is_empty() || n.is_empty() {
        return Err(fail(format!(
            "the comparison needs dangerous and normal cases whose trips name a driver; found {} and {}",
            d.len(),
            n.len()
        )));
    }
    let k = if settings.folds >= 2 { settings.folds } else { 5 };
    if d.len() < k {
        return Err(fail(format!("the comparison deals the cases into {k} folds and has {} dangerous cases", d.len())));
    }
    let drivers = d.iter().chain(&n).map(|p| (p.event.trip.as_str(), p.event.driver.as_deref()));
    let (driver_of, driver_names) =
        cluster_ids(drivers, ClusterBy::Driver, "roc.cluster_by").map_err(|e| RocError::Cluster(e.to_string()))?;
    let (cd, cn) = driver_of.split_at(d.len());
    // Dangerous and normal cases dealt apart (two streams of the seed), each stratified by driver.
    let (fd, fn_) = (
        fold_of_cases_by_stratum(cd, k, settings.fold_seed),
        fold_of_cases_by_stratum(cn, k, settings.fold_seed.wrapping_add(1)),
    );
    let fold_of_event: HashMap<(&str, u32), usize> = d
        .iter()
        .zip(&fd)
        .chain(n.iter().zip(&fn_))
        .map(|(p, &f)| ((p.event.trip.as_str(), p.event.event_id), f))
        .collect();
    let quiet = CalibrateSettings {
        bootstrap: BootstrapSettings { replicates: 0, ..calibrate.bootstrap },
        by: CalibrateBy::Driver,
        driver_replicates: 0,
        ..calibrate.clone()
    };
    let mut arms: [[Vec<Option<CaseScore>>; 2]; 2] =
        [[vec![None; d.len()], vec![None; n.len()]], [vec![None; d.len()], vec![None; n.len()]]];
    let mut fallback = 0;
    for f in 0..k {
        let report = fit_without_events(tables, &quiet, (f, k), |trip, id| fold_of_event.get(&(trip, id)) == Some(&f))?;
        let cal = &report.calibration;
        for (which, (cases, folds)) in [(&d, &fd), (&n, &fn_)].into_iter().enumerate() {
            let idx: Vec<usize> = (0..cases.len()).filter(|&i| folds[i] == f).collect();
            let (pop, own) = score_fold(cases, &idx, cal, settings, &mut fallback);
            for ((&i, p), o) in idx.iter().zip(pop).zip(own) {
                arms[0][which][i] = Some(p);
                arms[1][which][i] = Some(o);
            }
        }
    }
    let all = |v: &[Option<CaseScore>]| v.iter().copied().collect::<Option<Vec<CaseScore>>>();
    let scored = |arm: &[Vec<Option<CaseScore>>; 2]| -> Result<(Vec<CaseScore>, Vec<CaseScore>), RocError> {
        all(&arm[0]).zip(all(&arm[1])).ok_or_else(|| fail("a case was not scored".into()))
    };
    let (pd, pn) = scored(&arms[0])?;
    let (od, on) = scored(&arms[1])?;
    let thr1 = Sweeps::new(&takeover::Calibration::paper(), settings).thr1;
    let (pc, oc) = (thr1_curve(&pd, &pn, &thr1), thr1_curve(&od, &on, &thr1));
    let auc = |c: &Curve| stats::auc_trapezoid(&c.points(&vec![1; c.first_d.len()], &vec![1; c.first_n.len()]));
    let (ap, ao) = (auc(&pc), auc(&oc));
    let ((op, on_), (pp, pn_)) = (oc.scores(), pc.scores());
    let level = settings.bootstrap.level;
    let delong = delong_clustered(&op, &on_, &pp, &pn_, cd, cn, level).map_err(|e| fail(e.to_string()))?;
    let tpr_at_fpr =
        [0.05, 0.1, 0.2].map(|f| TprAtFpr { fpr: f, population: tpr_at(&pc, f), driver: tpr_at(&oc, f) }).to_vec();
    let verdict = if fallback == d.len() + n.len() {
        format!(
            "not testable: no held-out case's driver has onsets in the training folds (each of the {} drivers \
             drove one trip?), so both arms used the population's thresholds",
            driver_names.len()
        )
    } else {
        verdict(&delong, 1.0 - level, driver_names.len())
    };
    Ok(Personalisation {
        method: format!(
            "risk_thr1 (Fig. 13) scored out of sample on {k} folds of events stratified by driver (seed {}): each fold's \
             population thresholds vs each driver's own (calibrate --by driver on the training folds); \
             cluster-robust DeLong (Obuchowski 1997) with one cluster per driver, z referred to t with I - 1 df (I \
             drivers), no significance verdict below {} drivers",
            settings.fold_seed,
            super::MIN_CLUSTERS
        ),
        folds: k,
        seed: settings.fold_seed,
        dangerous: d.len(),
        normal: n.len(),
        without_driver,
        drivers: driver_names.len(),
        fallback_cases: fallback,
        auc_population: ap,
        auc_driver: ao,
        delong,
        tpr_at_fpr,
        verdict,
    })
}

/// The answer in words: a gain, a loss, or no difference at this sample size — with the clustered z referred to t
/// with I − 1 df (I = drivers), and no significance verdict below [`super::MIN_CLUSTERS`] drivers
/// (docs/statistics.md "Few clusters").
fn verdict(t: &ClusteredTest, alpha: f64, drivers: usize) -> String {
    if drivers < super::MIN_CLUSTERS {
        return format!(
            "not testable: {drivers} drivers (a significance verdict needs at least {}): AUC {:.3} (own) vs {:.3} \
             (population)",
            super::MIN_CLUSTERS,
            t.auc_a,
            t.auc_b
        );
    }
    let p = t.z.map(|z| super::delong::t_p(z, drivers));
    match (p, t.ci) {
        (Some(p), Some(ci)) if p < alpha && t.diff > 0.0 => format!(
            "drivers' own thresholds warn better: AUC {:.3} vs {:.3} (difference {:+.3}, CI {:+.3} to {:+.3}, \
             clustered p = {p:.3}, {drivers} drivers)",
            t.auc_a, t.auc_b, t.diff, ci[0], ci[1]
        ),
        (Some(p), Some(ci)) if p < alpha => format!(
            "drivers' own thresholds warn worse than the population's: AUC {:.3} vs {:.3} (difference {:+.3}, CI \
             {:+.3} to {:+.3}, clustered p = {p:.3}, {drivers} drivers)",
            t.auc_a, t.auc_b, t.diff, ci[0], ci[1]
        ),
        (Some(p), Some(ci)) => format!(
            "no gain from personalisation at this sample size: AUC {:.3} (own) vs {:.3} (population), difference \
             {:+.3}, CI {:+.3} to {:+.3}, clustered p = {p:.3}, {drivers} drivers",
            t.auc_a, t.auc_b, t.diff, ci[0], ci[1]
        ),
        _ => format!(
            "not testable: AUC {:.3} (own) vs {:.3} (population), {drivers} drivers ({:?})",
            t.auc_a, t.auc_b, t.status
        ),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn gauss(rng: &mut ChaCha8Rng) -> f64 {
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Share of `reps` null data sets on which the personalisation verdict claims a difference ("drivers' own
    /// thresholds warn better/worse"): `drivers` drivers with 8 dangerous and 8 normal cases each, both arms
    /// scoring every case alike up to noise (τ = 0: no driver effect on the thresholds; a driver effect on the
    /// scores shared by both arms and one per arm), compared by the clustered test with one cluster per driver
    /// and [`verdict`] (t with I − 1 df, no verdict below MIN_CLUSTERS drivers).
    fn null_claims(drivers: usize, reps: usize, seed: u64) -> f64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cl: Vec<usize> = (0..drivers).flat_map(|c| std::iter::repeat_n(c, 8)).collect();
        let mut claims = 0usize;
        for _ in 0..reps {
            let shared: Vec<f64> = (0..drivers).map(|_| gauss(&mut rng)).collect();
            let mut arm = |shift: f64| -> Vec<f64> {
                let own: Vec<f64> = (0..drivers).map(|_| 0.5 * gauss(&mut rng)).collect();
                cl.iter().map(|&c| shared[c] + own[c] + gauss(&mut rng) + shift).collect()
            };
            let (od, on, pd, pn) = (arm(1.0), arm(0.0), arm(1.0), arm(0.0));
            let t = delong_clustered(&od, &on, &pd, &pn, &cl, &cl, 0.95).unwrap();
            claims += usize::from(verdict(&t, 0.05, drivers).starts_with("drivers' own thresholds warn"));
        }
        claims as f64 / reps as f64
    }

    /// Asserted: with 3, 5 and 10 drivers and no driver effect the verdict claims a difference in at most 7 % of
    /// 1,000 data sets (3 drivers: "not testable", below MIN_CLUSTERS).
    #[test]
    fn personalisation_null_simulation_at_3_5_and_10_drivers() {
        for (drivers, seed) in [(3usize, 3u64), (5, 5), (10, 10)] {
            let rate = null_claims(drivers, 1000, seed);
            eprintln!("personalisation null, {drivers} drivers: claims {rate:.3} of 1000");
            assert!(rate <= 0.07, "{drivers} drivers: {rate}");
        }
    }
}
