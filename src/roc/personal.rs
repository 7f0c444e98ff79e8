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
//! the same held-out cases. A sweep ends where its most lenient threshold does (often at a small FPR), so the arms
//! are compared only over their **common support** FPR ≤ s, s the smaller of the two curves' last FPRs: the mean
//! TPR over [0, s] of each (the step area over the support, no chord to (1, 1); docs/statistics.md "Support"),
//! their difference with a cluster-bootstrap interval and test over drivers (a driver's cases are not
//! independent; t with I − 1 df, [`super::compare::boot_test`]); no test when s is narrower than
//! [`super::compare::MIN_SUPPORT_FPR`] or below [`super::MIN_CLUSTERS`] drivers. TPR is read at equal FPR inside
//! both supports. The full-range AUCs (which close each sweep with a chord) are reported for reference only, beside
//! the clustered DeLong test of them, and decide nothing.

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
    /// TPR with the population's thresholds; `None` beyond that curve's support.
    pub population: Option<f64>,
    /// TPR with each driver's own; `None` beyond that curve's support.
    pub driver: Option<f64>,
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
    /// Where each arm's `risk_thr1` sweep ends: population, own.
    pub support_population: super::Support,
    pub support_driver: super::Support,
    /// The comparison that decides: mean TPR over the common support, own (`a`) − population (`b`), paired
    /// cluster bootstrap over drivers.
    pub support: super::SupportTest,
    /// Full-range AUC of `risk_thr1` with the population's and with the drivers' thresholds, each closed by a
    /// chord beyond its support: for reference, not for the verdict.
    pub auc_population: f64,
    pub auc_driver: f64,
    /// Cluster-robust DeLong test of those full-range AUCs (for reference, chord included; not for the verdict).
    pub delong: ClusteredTest,
    /// TPR at FPR 0.01, 0.05, 0.1, inside each curve's support.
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

/// A curve's TPR at `fpr` (its last point with FPR ≤ `fpr`), `None` beyond its support.
fn tpr_at(pts: &[stats::RocPoint], fpr: f64) -> Option<f64> {
    let last = pts.last()?;
    (fpr <= last.fpr + 1e-12).then(|| super::compare::tpr_at(pts, fpr))
}

/// The arms' comparison over their common support (module docs): the `own` curve against the `pop` curve on the
/// same cases, dangerous cases' clusters `cd` and normal cases' `cn` (drivers); returns (population support, own
/// support, the test with own = a).
pub(crate) fn compare_over_support(
    own: &Curve,
    pop: &Curve,
    cd: &[usize],
    cn: &[usize],
    bootstrap: &BootstrapSettings,
) -> (super::Support, super::Support, super::SupportTest) {
    use super::compare::{cap, support_means, weights};
    let (nd, nn) = (own.first_d.len(), own.first_n.len());
    let full = [own.points(&vec![1; nd], &vec![1; nn]), pop.points(&vec![1; nd], &vec![1; nn])];
    let sup = super::compare::supports(&full);
    let s = sup[0].fpr_max.min(sup[1].fpr_max);
    let (ko, kp) = (cap(&full[0], s), cap(&full[1], s));
    let statistic = |wd: &[usize], wn: &[usize]| -> Vec<f64> {
        support_means(&own.points(wd, wn), &pop.points(wd, wn), s, (ko, kp)).to_vec()
    };
    let est = statistic(&vec![1; nd], &vec![1; nn]);
    let cluster_of: Vec<usize> = cd.iter().chain(cn).copied().collect();
    let k = cluster_of.iter().max().map_or(0, |&c| c + 1);
    let groups: Vec<Vec<usize>> =
        stats::bootstrap::members(&cluster_of, k).into_iter().filter(|m| !m.is_empty()).collect();
    let evaluable = s >= super::compare::MIN_SUPPORT_FPR;
    let reps = if evaluable {
        stats::clustered_replicates(&groups, bootstrap, |idx| {
            let (wd, wn) = weights(idx, nd, nn);
            (wd.iter().any(|&w| w > 0) && wn.iter().any(|&w| w > 0)).then(|| statistic(&wd, &wn))
        })
    } else {
        Vec::new()
    };
    let ci = stats::bootstrap::intervals(&reps, &est, bootstrap);
    let diffs: Vec<f64> = reps.iter().flatten().map(|r| r[2]).collect();
    let test =
        super::compare::support_test("own", "population", s, &est, ci.get(2).copied().flatten(), &diffs, groups.len());
    (sup[1], sup[0], test)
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
    let (support_population, support_driver, support) = compare_over_support(&oc, &pc, cd, cn, &settings.bootstrap);
    let (ppts, opts) = (
        pc.points(&vec![1; pc.first_d.len()], &vec![1; pc.first_n.len()]),
        oc.points(&vec![1; oc.first_d.len()], &vec![1; oc.first_n.len()]),
    );
    let tpr_at_fpr = super::compare::FIXED_FPRS
        .map(|f| TprAtFpr { fpr: f, population: tpr_at(&ppts, f), driver: tpr_at(&opts, f) })
        .to_vec();
    let verdict = if fallback == d.len() + n.len() {
        format!(
            "not testable: no held-out case's driver has onsets in the training folds (each of the {} drivers \
             drove one trip?), so both arms used the population's thresholds",
            driver_names.len()
        )
    } else {
        verdict(&support, &tpr_at_fpr, driver_names.len())
    };
    Ok(Personalisation {
        method: format!(
            "risk_thr1 (Fig. 13) scored out of sample on {k} folds of events stratified by driver (seed {}): each fold's \
             population thresholds vs each driver's own (calibrate --by driver on the training folds); mean TPR \
             over the sweeps' common support FPR <= s, paired cluster bootstrap over drivers, t with I - 1 df (I \
             drivers), no significance verdict below {} drivers; the full-range AUCs close each sweep with a chord \
             and are for reference only",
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
        support_population,
        support_driver,
        support,
        auc_population: ap,
        auc_driver: ao,
        delong,
        tpr_at_fpr,
        verdict,
    })
}

/// The answer in words from the support comparison `t` (own = a, population = b): a gain, a loss, no difference
/// at this sample size, or why there is no test (with the TPRs `at` fixed FPRs inside both supports, untested) — no significance verdict below [`super::MIN_CLUSTERS`] drivers
/// (docs/statistics.md "Few clusters") nor over a support narrower than `MIN_SUPPORT_FPR`.
fn verdict(t: &super::SupportTest, at: &[TprAtFpr], drivers: usize) -> String {
    let s = t.support_fpr;
    let what = match (t.mean_tpr_a, t.mean_tpr_b, t.diff_ci) {
        (Some(a), Some(b), Some(ci)) => format!(
            "mean TPR over FPR <= {s:.3}: own {a:.3} vs population {b:.3} (difference {:+.3}, CI {:+.3} to {:+.3})",
            a - b,
            ci.lo,
            ci.hi
        ),
        (Some(a), Some(b), None) => format!("mean TPR over FPR <= {s:.3}: own {a:.3} vs population {b:.3}"),
        _ => {
            let at: Vec<String> = at
                .iter()
                .filter_map(|x| {
                    Some(format!("at FPR {}: own {:.3} vs population {:.3}", x.fpr, x.driver?, x.population?))
                })
                .collect();
            let read = if at.is_empty() { String::new() } else { format!("; TPR {} (untested)", at.join(", ")) };
            return format!(
                "not evaluable: the sweeps' common support ends at FPR {s:.3}, narrower than {}{read}",
                super::compare::MIN_SUPPORT_FPR
            );
        }
    };
    if drivers < super::MIN_CLUSTERS {
        return format!(
            "not testable: {} (a significance verdict needs at least {}): {what}",
            crate::format::plural(drivers, "driver"),
            super::MIN_CLUSTERS
        );
    }
    let p = |p: f64| if p < 0.001 { "p < 0.001".to_string() } else { format!("p = {p:.3}") };
    match (t.p, t.diff) {
        (Some(pv), Some(d)) if pv < super::compare::ALPHA && d > 0.0 => {
            format!("drivers' own thresholds warn better: {what}, clustered {}, {drivers} drivers", p(pv))
        }
        (Some(pv), Some(_)) if pv < super::compare::ALPHA => format!(
            "drivers' own thresholds warn worse than the population's: {what}, clustered {}, {drivers} drivers",
            p(pv)
        ),
        (Some(pv), _) => {
            format!("no gain from personalisation at this sample size: {what}, clustered {}, {drivers} drivers", p(pv))
        }
        _ => format!("not testable (no bootstrap spread): {what}, {drivers} drivers"),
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

    /// A `risk_thr1`-like sweep of 40 thresholds over scores: a case first fires at index ⌊(2.5 − score)·8⌋
    /// (clamped), and never (index 40) when that is beyond the sweep, so the curve ends below FPR 1 as the real
    /// sweeps do.
    fn sweep(d: &[f64], n: &[f64]) -> Curve {
        let first = |v: &[f64]| v.iter().map(|x| ((2.5 - x) * 8.0).floor().clamp(0.0, 40.0) as usize).collect();
        Curve {
            name: "risk_thr1",
            description: String::new(),
            thresholds: (0..40).map(f64::from).collect(),
            first_d: first(d),
            first_n: first(n),
        }
    }

    /// Share of `reps` null data sets on which the personalisation verdict claims a difference ("drivers' own
    /// thresholds warn better/worse"): `drivers` drivers with 8 dangerous and 8 normal cases each, both arms
    /// scoring every case alike up to noise (τ = 0: no driver effect on the thresholds; a driver effect on the
    /// scores shared by both arms and one per arm), compared over the common support by
    /// [`compare_over_support`] (200 cluster-bootstrap replicates) and [`verdict`].
    fn null_claims(drivers: usize, reps: usize, seed: u64) -> f64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cl: Vec<usize> = (0..drivers).flat_map(|c| std::iter::repeat_n(c, 8)).collect();
        let mut claims = 0usize;
        for r in 0..reps {
            let shared: Vec<f64> = (0..drivers).map(|_| gauss(&mut rng)).collect();
            let mut arm = |shift: f64| -> Vec<f64> {
                let own: Vec<f64> = (0..drivers).map(|_| 0.5 * gauss(&mut rng)).collect();
                cl.iter().map(|&c| shared[c] + own[c] + gauss(&mut rng) + shift).collect()
            };
            let (od, on, pd, pn) = (arm(1.0), arm(0.0), arm(1.0), arm(0.0));
            let boot = BootstrapSettings { replicates: 200, seed: seed * 100_000 + r as u64, ..Default::default() };
            let (_, _, t) = compare_over_support(&sweep(&od, &on), &sweep(&pd, &pn), &cl, &cl, &boot);
            claims += usize::from(verdict(&t, &[], drivers).starts_with("drivers' own thresholds warn"));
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

    /// The comparison reads no chord: an own-thresholds sweep that ends at FPR 0.1 and a population sweep that
    /// goes on are compared over FPR ≤ 0.1 only, so moving the population's cases that fire beyond FPR 0.1
    /// changes nothing of the test.
    #[test]
    fn support_comparison_ignores_the_population_sweep_beyond_the_common_support() {
        let cl: Vec<usize> = (0..40).map(|i| i % 10).collect();
        // Own: 10 % of the normal cases fire (at index 5), the rest never; 30 dangerous cases fire by index 4.
        let own = Curve {
            name: "risk_thr1",
            description: String::new(),
            thresholds: (0..40).map(f64::from).collect(),
            first_d: (0..40).map(|i| if i < 30 { i % 5 } else { 40 }).collect(),
            first_n: (0..40).map(|i| if i < 4 { 5 } else { 40 }).collect(),
        };
        let pop = |late: usize| Curve {
            first_d: (0..40).map(|i| if i < 25 { i % 20 } else { late }).collect(),
            first_n: (0..40).map(|i| if i < 4 { 6 } else { late }).collect(),
            ..own.clone()
        };
        let boot = BootstrapSettings { replicates: 200, ..Default::default() };
        let (_, s_own, a) = compare_over_support(&own, &pop(30), &cl, &cl, &boot);
        let (_, _, b) = compare_over_support(&own, &pop(39), &cl, &cl, &boot);
        assert!((s_own.fpr_max - 0.1).abs() < 1e-12, "{s_own:?}");
        assert!((a.support_fpr - 0.1).abs() < 1e-12, "{a:?}");
        assert_eq!(a, b);
        assert!(a.evaluable && a.diff.is_some_and(|d| d > 0.0), "{a:?}");
    }
}
