//! Figure data for `ndrisk run`: gathers the plain inputs of [`crate::report::plots`] from the stages' results and
//! draws every figure into `DIR/figures/` (SVG + PNG).

use crate::calibrate::CalibrationReport;
use crate::calibrate::drivers::DriverReport;
use crate::events::{EventKind, EventTables};
use crate::report::driver_plots::{ForestFigure, ForestPanel, ForestRow, height};
use crate::report::html::{Figure, FigureContent};
use crate::report::plots::{
    CurveStyle, CutInFigure, FIG_SIZE, IttcFigure, LineFit, OnsetPoint, OperatingPoint, RocCurve, RocFigure, TmFigure,
    render,
};
use crate::report::series_plot::{ExampleSeries, pick_examples};
use crate::roc::{RocRow, RocSummary};
use std::path::{Path, PathBuf};
use takeover::Calibration;

/// Number of example events (the paper's Fig. 9–12).
pub const EXAMPLES: usize = 4;
/// Pixel size of an example time-series figure.
pub const EXAMPLE_SIZE: (u32, u32) = (1000, 1000);

/// Every drawn figure.
#[derive(Debug, Default)]
pub struct Figures {
    /// Fig. 6.
    pub fig06: Option<Figure>,
    /// Fig. 7.
    pub fig07: Option<Figure>,
    /// Fig. 13.
    pub fig13: Option<Figure>,
    /// Fig. 16.
    pub fig16: Option<Figure>,
    /// The per-driver forest plot (`by = "driver"`).
    pub forest: Option<Figure>,
    /// Fig. 9–12.
    pub examples: Vec<Figure>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// Legend name and style of a `roc.csv` detector.
fn detector_name(d: &str, s: &RocSummary) -> (String, CurveStyle) {
    match d {
        "ttc" => ("TTC ≤ θ".into(), CurveStyle::Line),
        "thw" => ("THW ≤ θ".into(), CurveStyle::Line),
        "tm" => ("TM ≤ θ".into(), CurveStyle::Line),
        "risk_thr1" => (format!("RL ≥ 1, thr1 swept (PR1 at TM = {:.3} s)", s.pr1_fixed), CurveStyle::Plus),
        "risk_pr1" => (format!("RL ≥ 1, PR1 swept (thr1 = {:.3} 1/s)", s.thr1_fixed), CurveStyle::Plus),
        other => (other.to_string(), CurveStyle::Line),
    }
}

fn keep(f: &crate::report::plots::FigureFiles, out: &mut Figures) {
    out.files.push(f.svg_path.clone());
    out.files.push(f.png_path.clone());
}

fn svg(caption: String, files: &crate::report::plots::FigureFiles) -> Figure {
    Figure { caption, content: FigureContent::Svg(files.svg.clone()) }
}

/// The forest plot, when the calibration has drivers.
fn draw_forest(dir: &Path, r: &CalibrationReport, out: &mut Figures) -> anyhow::Result<()> {
    let Some(d) = r.drivers.as_ref() else { return Ok(()) };
    let f = render(&forest(d, Some(&r.calibration)), &dir.join("drivers_forest"), (1200, height(d.drivers.len())))?;
    keep(&f, out);
    out.forest = Some(svg(
        "Each driver's own c50 (eq. 4, left) and PR2 threshold (eq. 6, right) with its 95 % parametric-bootstrap \
         interval, sorted; dashed: the population's."
            .into(),
        &f,
    ));
    Ok(())
}

/// The forest plot's data: c50 and PR2 of every driver with their intervals, and the population's.
fn forest(d: &DriverReport, cal: Option<&Calibration>) -> ForestFigure {
    let row = |r: &crate::calibrate::drivers::DriverRow, v: f64, ci: Option<crate::stats::Interval>| ForestRow {
        driver: r.driver.clone(),
        value: v,
        lo: ci.map_or(v, |c| c.lo),
        hi: ci.map_or(v, |c| c.hi),
    };
    let (c50, pr2) = cal.map_or((f64::NAN, f64::NAN), |c| (c.obvious_risk.intercept_p50, c.potential_risk.tm_pr2));
    ForestFigure {
        panels: [
            ForestPanel {
                title: "c50 of eq. 4 per driver".into(),
                x_desc: "1/TTC intercept at braking onset (1/s)".into(),
                rows: d.drivers.iter().map(|r| row(r, r.thresholds.intercept_p50, r.intervals.intercept_p50)).collect(),
                population: c50,
            },
            ForestPanel {
                title: "PR2 of eq. 6 per driver".into(),
                x_desc: "TM threshold (s)".into(),
                rows: d.drivers.iter().map(|r| row(r, r.thresholds.tm_pr2, r.intervals.tm_pr2)).collect(),
                population: pr2,
            },
        ],
    }
}

/// Draws Fig. 6, 7, 13, 16 and the examples that the available data allow.
pub fn draw_all(
    dir: &Path,
    tables: &EventTables,
    cal: &Calibration,
    cal_report: Option<&CalibrationReport>,
    roc: Option<&RocSummary>,
    roc_rows: &[RocRow],
) -> anyhow::Result<Figures> {
    let mut out = Figures::default();
    if let Some(r) = cal_report {
        let onsets: Vec<OnsetPoint> = r.points.iter().map(|p| OnsetPoint { v: p.v, ittc: p.ittc, tm: p.tm }).collect();
        let line = |f: &crate::stats::OlsFit| Some(LineFit { slope: f.slope, intercept: f.intercept, p: f.p });
        let f6 = render(
            &IttcFigure { onsets: onsets.clone(), fit: line(&r.fit_ittc), obvious: r.calibration.obvious_risk },
            &dir.join("fig06_ittc_vs_speed"),
            FIG_SIZE,
        )?;
        keep(&f6, &mut out);
        out.fig06 = Some(svg(
            format!(
                "Fig. 6 — 1/TTC at braking onset of {} dangerous car-following events vs host speed, the OLS line and \
                 the eq. 4 percentile lines (dashed: eq. 5 floors thr1..thr3).",
                onsets.len()
            ),
            &f6,
        ));
        let f7 = render(
            &TmFigure { onsets, fit: line(&r.fit_tm), potential: r.calibration.potential_risk },
            &dir.join("fig07_tm_vs_speed"),
            FIG_SIZE,
        )?;
        keep(&f7, &mut out);
        out.fig07 = Some(svg(
            "Fig. 7 — TM (eq. 3) at braking onset vs host speed with the eq. 6 thresholds PR1–PR3 (dashed: OLS fit)."
                .into(),
            &f7,
        ));
    }
    if let Some(s) = roc {
        let mut names: Vec<&str> = Vec::new();
        for r in roc_rows {
            if !names.contains(&r.detector) {
                names.push(r.detector);
            }
        }
        let curves = names
            .iter()
            .map(|d| {
                let (detector, style) = detector_name(d, s);
                // The legend says where each curve ends (no chord is drawn or summed) and what its numbers are:
                // the curves are roc.csv's, in sample (or with an external calibration).
                let end = s.detectors.iter().find(|x| x.detector == *d).map(|x| x.support.fpr_max);
                let detector = match end {
                    Some(f) if d.starts_with("risk") => {
                        format!("{detector}, ends at FPR {f:.3} ({})", s.delong.evidence)
                    }
                    Some(f) => format!("{detector}, ends at FPR {f:.3}"),
                    None => detector,
                };
                RocCurve {
                    detector,
                    auc: None,
                    points: roc_rows.iter().filter(|r| r.detector == *d).map(|r| (r.fpr, r.tpr)).collect(),
                    style,
                }
            })
            .collect();
        let ops = s
            .operating_points
            .iter()
            .map(|o| OperatingPoint { label: o.name.replace(">=", " ≥ ").to_uppercase(), fpr: o.fpr, tpr: o.tpr })
            .collect();
        let fig =
            RocFigure { curves, operating_points: ops, n_dangerous: s.counts.dangerous, n_normal: s.counts.normal };
        let f13 = render(&fig, &dir.join("fig13_roc"), FIG_SIZE)?;
        keep(&f13, &mut out);
        out.fig13 = Some(svg(fig13_caption(s), &f13));
    }
    draw_fig16(dir, tables, &mut out)?;
    if let Some(r) = cal_report {
        draw_forest(dir, r, &mut out)?;
    }
    let index = super::series_index(tables);
    let cands: Vec<_> = tables
        .events
        .iter()
        .filter(|e| e.kind == EventKind::CarFollowing)
        .filter_map(|e| index.get(&(e.trip.as_str(), e.event_id)).map(|s| (*s, e.label, e.onset_t)))
        .collect();
    for (i, (series, onset)) in pick_examples(&cands, EXAMPLES).into_iter().enumerate() {
        let title = format!("Example {} · {} · event {}", i + 1, series.trip, series.event_id);
        let ex = ExampleSeries::from_event(series, Some(onset), cal, &title);
        let f = render(&ex, &dir.join(format!("fig{:02}_example_{}", 9 + i, i + 1)), EXAMPLE_SIZE)?;
        keep(&f, &mut out);
        let warn = ex.first_warning().map_or("the algorithm did not reach RL ≥ 1 in the window".to_string(), |w| {
            format!("first RL ≥ 1 at {w:+.1} s relative to the driver's braking onset")
        });
        out.examples.push(svg(
            format!(
                "Fig. {} style — {} event {}: host and relative speed, TM with the eq. 6 thresholds, 1/TTC with the \
                 eq. 5 thresholds, and the risk level; {warn}.",
                9 + i,
                series.trip,
                series.event_id
            ),
            &f,
        ));
    }
    Ok(out)
}

/// Fig. 16 from the cut-in events themselves (section 3.3), whether or not an ROC could be made: a set without a
/// dangerous case still has its normal cut-ins.
fn draw_fig16(dir: &Path, tables: &EventTables, out: &mut Figures) -> anyhow::Result<()> {
    let c = crate::roc::cut_in::cut_in_stats(&tables.events);
    let to64 = |a: [usize; 5]| a.map(|x| x as u64);
    if c.normal.events + c.dangerous.events > 0 {
        let f16 = render(
            &CutInFigure { normal: to64(c.normal.by_section), dangerous: to64(c.dangerous.by_section) },
            &dir.join("fig16_cut_in_sections"),
            FIG_SIZE,
        )?;
        keep(&f16, out);
        out.fig16 = Some(svg(
            "Fig. 16 — lateral section of the cutting-in target at the driver's braking onset (y2 = lane line, \
             y0/y1 outside, y3/y4 inside the ego lane), share of each group with the count above each bar."
                .into(),
            &f16,
        ));
    }
    Ok(())
}

/// Fig. 13's caption: where the curves end, what their numbers are, and the headline primary comparison (out of
/// sample wherever folds ran).
fn fig13_caption(s: &RocSummary) -> String {
    let head = s.out_of_sample.as_ref().map_or(&s.delong, |o| &o.delong);
    let p = &head.primary;
    format!(
        "Fig. 13 — ROC of TTC, THW and TM threshold detectors and of the risk algorithm (RL ≥ 1, eq. 7) swept over \
         thr1 and over the PR1 threshold, each curve drawn up to where it ends ({}); the calibrated algorithm's \
         operating points are marked +. Headline ({}): at FPR {:.3}, RL ≥ 1 TPR {:.3}; {}.",
        s.delong.evidence,
        head.evidence,
        p.matched_fpr,
        p.algorithm_tpr,
        p.rows.iter().map(|r| format!("{} {:.3}", r.detector, r.tpr)).collect::<Vec<_>>().join(", ")
    )
}
