//! The report's "Drivers" section (`[calibrate] by = "driver"`; docs/statistics.md "Per-driver thresholds"):
//! the mixed model of each measure in words and as a table, the forest plot, every driver's thresholds, how often
//! they change the risk level, and the personalisation ROC when `roc` compared the arms.

use super::figures::Figures;
use crate::calibrate::CalibrationReport;
use crate::calibrate::drivers::DriverReport;
use crate::report::html::{Section, Table, interval, num, pval};
use crate::roc::RocSummary;

/// Rows of the per-driver table shown (the report JSON holds every driver).
const MAX_ROWS: usize = 60;

/// The model of one measure in words.
fn in_words(measure: &str, unit: &str, tau: f64, tau_ci: [f64; 2], icc: f64, icc_ci: [f64; 2], p: f64) -> String {
    let differ = if p < 0.05 {
        "drivers differ: the likelihood-ratio test rejects τ² = 0"
    } else {
        "no evidence that drivers differ: the likelihood-ratio test does not reject τ² = 0"
    };
    format!(
        "{measure} at braking onset: {differ} (p {}, 50:50 χ²₀/χ²₁ mixture). The between-driver SD is τ = {} {unit} \
         (95 % profile interval {} to {}); the share of the variance between drivers is ICC = {} ({} to {}).",
        if p < 0.001 { "< 0.001".to_string() } else { format!("= {}", num(p, 3)) },
        num(tau, 3),
        num(tau_ci[0], 3),
        num(tau_ci[1], 3),
        num(icc, 2),
        num(icc_ci[0], 2),
        num(icc_ci[1], 2)
    )
}

fn model_table(d: &DriverReport) -> Table {
    let m = &d.model;
    let row = |name: &str, a: f64, b: f64, tau: f64, tci: [f64; 2], sigma: f64, icc: f64, ici: [f64; 2], p: f64| {
        vec![
            name.to_string(),
            num(a, 3),
            num(b, 4),
            format!("{} {}", num(tau, 3), interval(Some((tci[0], tci[1])), 3)),
            num(sigma, 3),
            format!("{} {}", num(icc, 2), interval(Some((ici[0], ici[1])), 2)),
            pval(p),
        ]
    };
    Table {
        caption: format!("Random-intercept model by REML ({} drivers, {} onsets)", m.n_drivers, d.onsets),
        header: ["measure", "a", "b (per m/s)", "τ [95 %]", "σ", "ICC [95 %]", "LR test p"].map(String::from).to_vec(),
        rows: vec![
            row(
                "1/TTC (1/s)",
                m.a_ittc,
                m.b_ittc,
                m.tau_ittc,
                d.tau_ittc_ci,
                m.sigma_ittc,
                m.icc_ittc,
                m.icc_ittc_ci,
                m.lrt_p_ittc,
            ),
            row("TM (s)", m.a_tm, m.b_tm, m.tau_tm, d.tau_tm_ci, m.sigma_tm, m.icc_tm, m.icc_tm_ci, m.lrt_p_tm),
        ],
    }
}

fn drivers_table(d: &DriverReport) -> Table {
    let ci = |i: Option<crate::stats::Interval>| interval(i.map(|i| (i.lo, i.hi)), 3);
    let shown = d.drivers.len().min(MAX_ROWS);
    Table {
        caption: if shown < d.drivers.len() {
            format!("The first {shown} of {} drivers (all in the calibration report JSON)", d.drivers.len())
        } else {
            format!("Each driver's thresholds ({} drivers)", d.drivers.len())
        },
        header: ["driver", "onsets", "1/TTC offset ± SD", "c50 [95 %] (1/s)", "TM offset ± SD", "PR2 [95 %] (s)"]
            .map(String::from)
            .to_vec(),
        rows: d
            .drivers
            .iter()
            .take(MAX_ROWS)
            .map(|r| {
                let t = &r.thresholds;
                vec![
                    r.driver.clone(),
                    t.n_onsets.to_string(),
                    format!("{} ± {}", num(t.ittc_offset, 3), num(t.ittc_offset_sd, 3)),
                    format!("{} {}", num(t.intercept_p50, 3), ci(r.intervals.intercept_p50)),
                    format!("{} ± {}", num(t.tm_offset, 3), num(t.tm_offset_sd, 3)),
                    format!("{} {}", num(t.tm_pr2, 3), ci(r.intervals.tm_pr2)),
                ]
            })
            .collect(),
    }
}

/// The section, when the calibration has drivers.
pub fn drivers(c: &CalibrationReport, roc: Option<&RocSummary>, figs: &Figures) -> Option<Section> {
    let d = c.drivers.as_ref()?;
    let m = &d.model;
    let ch = &d.risk_level_changes;
    let changed = ch.higher + ch.lower;
    let mut paragraphs = vec![
        in_words("1/TTC", "1/s", m.tau_ittc, d.tau_ittc_ci, m.icc_ittc, m.icc_ittc_ci, m.lrt_p_ittc),
        in_words("TM", "s", m.tau_tm, d.tau_tm_ci, m.icc_tm, m.icc_tm_ci, m.lrt_p_tm),
        format!(
            "A driver's thresholds are the model's line for that driver plus the quantiles of the within-driver \
             residuals; intervals from {} parametric-bootstrap replicates that redraw the driver offsets. At {} of \
             the {} onsets of these drivers ({} %) a driver's own thresholds give another risk level (eq. 7) than \
             the population's: {} higher, {} lower.{}",
            d.replicates,
            changed,
            ch.onsets,
            num(if ch.onsets == 0 { 0.0 } else { 100.0 * changed as f64 / ch.onsets as f64 }, 1),
            ch.higher,
            ch.lower,
            if d.onsets_without_driver > 0 {
                format!(" {} dangerous onsets of trips without a driver are not in the model.", d.onsets_without_driver)
            } else {
                String::new()
            }
        ),
    ];
    let mut tables = vec![model_table(d), drivers_table(d)];
    match roc.and_then(|r| r.personalisation.as_ref()) {
        Some(p) => {
            paragraphs.push(format!("Does personalisation help? {}. {}", p.verdict, p.method));
            let opt = |x: Option<f64>| x.map_or_else(|| "beyond the curve".to_string(), |v| num(v, 3));
            let mean = |x: Option<f64>| x.map_or_else(|| "n/a".to_string(), |v| num(v, 3));
            let mut rows = vec![
                vec![
                    "population".to_string(),
                    num(p.support_population.fpr_max, 3),
                    mean(p.support.mean_tpr_b),
                    num(p.auc_population, 3),
                ],
                vec![
                    "each driver's own".to_string(),
                    num(p.support_driver.fpr_max, 3),
                    mean(p.support.mean_tpr_a),
                    num(p.auc_driver, 3),
                ],
            ];
            for t in &p.tpr_at_fpr {
                rows[0].push(opt(t.population));
                rows[1].push(opt(t.driver));
            }
            let mut header = vec![
                "thresholds".to_string(),
                "curve ends at FPR".to_string(),
                format!("mean TPR over FPR ≤ {}", num(p.support.support_fpr, 3)),
                "full-range AUC (chord included; reference only)".to_string(),
            ];
            header.extend(p.tpr_at_fpr.iter().map(|t| format!("TPR at FPR {}", num(t.fpr, 2))));
            tables.push(Table {
                caption: format!(
                    "Out of sample, {} dangerous and {} normal cases of {} drivers, {} folds stratified by driver",
                    p.dangerous, p.normal, p.drivers, p.folds
                ),
                header,
                rows,
            });
        }
        None => paragraphs.push(
            "The personalisation ROC (population vs each driver's own thresholds, out of sample) is computed by \
             ndrisk run --by driver, ndrisk roc --by driver, or [roc] by = \"driver\"."
                .into(),
        ),
    }
    Some(Section {
        title: "Drivers: do they differ, and do their own thresholds warn better?".into(),
        paragraphs,
        tables,
        figures: figs.forest.iter().cloned().collect(),
    })
}
