//! Calibration: dangerous car-following braking onsets → Table 1 fits → eq. 4 lines and eq. 6 TM thresholds →
//! [`takeover::Calibration`], plus percentile-bootstrap confidence intervals for every threshold.
//!
//! Steps (docs/statistics.md "Regression", "Percentiles"):
//! 1. Onsets: one per dangerous car-following event (join `onsets` with `events` on (trip, event_id), the onset
//!    at the event's `onset_t`, else its earliest onset). Onsets with non-finite speed, 1/TTC or TM are dropped and
//!    counted. Points are put in event time order, (trip, onset_t), for the Durbin–Watson statistic.
//! 2. OLS of 1/TTC on v and of TM on v ([`crate::stats::ols`]). A measure is speed dependent when its slope's
//!    cluster-robust p < `alpha` (0.05): the larger of the CR1 (Liang–Zeger) standard error over the `cluster_by`
//!    clusters (the recording by default) and the naive one (with few clusters CR1 is noisy and biased low: it
//!    may widen the naive SE, never narrow it; Angrist & Pischke 2009, §8.2), t with G − 1 df ([`crate::stats::cluster_robust_slope`]; onsets of one recording are
//!    not independent). With fewer than [`crate::stats::MIN_CLUSTERS`] (5) clusters the sandwich rests on 2–4
//!    cluster scores (with 2 they are one number and its negative, and the SE can be near 0): the naive OLS p
//!    decides, `[speed_test] method` and a report note say so, and the CR1 numbers are written for information.
//!    The 5th/95th percentile thresholds (c_5, c_95, PR1, PR3) need
//!    [`takeover::calibration::MIN_PERCENTILE_ONSETS`] = 20 onsets; with fewer they are written as not estimable
//!    (`[not_estimable]`, [`takeover::estimable`]) and get no interval.
//! 3. Eq. 4: for p ∈ {5, 50, 95} (percent), c_p = Q_{p/100}(1/TTCᵢ − b·vᵢ) (type 7) when speed dependent, else Q_p(1/TTCᵢ)
//!    and the TOML slope is 0 (the fitted slope stays in `[fit.ittc]`).
//! 4. Eq. 6: TM falls as danger grows, so the paper's p-th percentile is the (100 − p)/100-quantile:
//!    tm_pr1 = Q_0.95, tm_pr2 = Q_0.50, tm_pr3 = Q_0.05 (of TMᵢ − b·vᵢ when TM is speed dependent).
//! 5. Floors thr1..3 (eq. 5), kinematics (eq. 3) and handover (eqs. 8–10) come from [`CalibrateSettings`].
//! 6. Bootstrap: resample the onsets' clusters (`cluster_by`, default the recording) B times with replacement
//!    (seeded, [`crate::stats::bootstrap_clustered`]: every onset of a drawn cluster enters), redo steps 2–4 with
//!    the speed-dependence decisions of the full sample held fixed, and take the percentile interval of each
//!    value. With one onset per cluster this is the ordinary onset bootstrap. With fewer than
//!    [`crate::stats::MIN_CLUSTERS`] (5) clusters a cluster bootstrap is not run (its interval from 2–4 clusters
//!    does not cover): the onsets are resampled one by one, and the report, its `bootstrap_method.label` and the
//!    CLI say "onset bootstrap, N recordings: clusters ignored".
//!
//! Degenerate input is a [`CalibrateError`], never a NaN in the TOML.

pub mod drivers;
pub mod provenance;
pub mod stage;

use crate::event_set::ONSETS_CSV;
use crate::events::{EventKind, EventTables, Label};
use crate::format::Num;
use crate::stats::{self, BootstrapSettings, ClusterBy, ClusterError, ClusterRobust, Interval, OlsError, OlsFit};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use takeover::calibration::{
    Calibration, ClusterRobustFit, Fit, Fits, Handover, Kinematics, MIN_PERCENTILE_ONSETS, ObviousRisk, PotentialRisk,
    Provenance, SCHEMA_VERSION, SpeedTest,
};

/// Settings of `ndrisk calibrate` (`[calibrate]` in the pipeline config); defaults are the paper's
/// (docs/statistics.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrateSettings {
    /// Significance level of the slope test for speed dependence (default p < 0.05).
    pub alpha: f64,
    /// Minimum number of usable dangerous onsets (a regression with df = n − 2 ≥ 1 needs 3).
    pub min_onsets: usize,
    /// Percentiles in percent of eq. 4 / eq. 6: low, middle, high (paper: 5, 50, 95). In percent so that the
    /// TM mapping p → (100 − p)/100 is exact (1 − 0.95 ≠ 0.05 in floating point).
    pub percentiles: [f64; 3],
    /// thr1, thr2, thr3 of eq. 5 in s⁻¹ (paper: 0.33, 0.66, 1.0).
    pub floors: [f64; 3],
    /// Decelerations of eq. 3 (paper: 7 and 7 m/s²) recorded in the calibration. Not a key of `[calibrate]`: set
    /// from `[kinematics]` ([`crate::config::PipelineConfig::share_kinematics`]), the pair extraction used.
    #[serde(skip_deserializing)]
    #[schemars(skip)]
    pub kinematics: Kinematics,
    /// Handover durations and Λ (paper: 3, 1, 0.5, 2, 6 s; Λ = 0.1).
    pub handover: Handover,
    /// Bootstrap of the thresholds.
    pub bootstrap: BootstrapSettings,
    /// Clusters the bootstrap resamples (onsets of one recording are not independent): `recording` (default,
    /// the trip id up to its last `/`), `trip`, or `driver` (every onset's trip must name its driver).
    pub cluster_by: ClusterBy,
    /// Free text copied to `[provenance] notes`.
    pub notes: String,
    /// `population` (default): one set of thresholds; `driver`: also the mixed model and each driver's
    /// thresholds (`[population_model]`, `[drivers]`; `ndrisk calibrate --by driver`).
    pub by: CalibrateBy,
    /// Parametric-bootstrap replicates of the per-driver intervals (`by = "driver"`; 0 = no intervals).
    pub driver_replicates: usize,
}

/// Whose thresholds `calibrate` computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum CalibrateBy {
    /// The population's (Table 1, eqs. 4 and 6).
    #[default]
    Population,
    /// The population's and each driver's (random-intercept model, docs/statistics.md).
    Driver,
}

impl Default for CalibrateSettings {
    fn default() -> Self {
        let paper = Calibration::paper();
        let o = paper.obvious_risk;
        Self {
            alpha: 0.05,
            min_onsets: 3,
            percentiles: [5.0, 50.0, 95.0],
            floors: [o.floor_or1, o.floor_or2, o.floor_or3],
            kinematics: paper.kinematics,
            handover: paper.handover,
            bootstrap: BootstrapSettings::default(),
            cluster_by: ClusterBy::Recording,
            notes: String::new(),
            by: CalibrateBy::Population,
            driver_replicates: 400,
        }
    }
}

/// Why no calibration could be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrateError {
    /// Not enough dangerous car-following onsets.
    #[error(
        "calibration needs at least {min} dangerous car-following braking onsets, found {found} usable \
         ({dangerous_events} dangerous car-following events, {without_onset} without an onset row, \
         {non_finite} with non-finite speed/1/TTC/TM)"
    )]
    TooFewOnsets {
        /// Usable onsets.
        found: usize,
        /// Required.
        min: usize,
        /// Dangerous car-following events in the input.
        dangerous_events: usize,
        /// Of those, without an onset.
        without_onset: usize,
        /// Onsets dropped for non-finite values.
        non_finite: usize,
    },
    /// All onsets at one speed.
    #[error("all {n} dangerous onsets have the same ego speed {v} m/s: the speed regression of Table 1 is undefined")]
    ZeroSpeedVariance {
        /// Onsets.
        n: usize,
        /// The common speed.
        v: f64,
    },
    /// A regression failed for another reason.
    #[error("regression of {measure} at braking onset on ego speed failed: {source}")]
    Fit {
        /// `1/TTC` or `TM`.
        measure: &'static str,
        /// Cause.
        source: OlsError,
    },
    /// A setting is out of range.
    #[error("calibrate setting {name} = {value} is invalid: {why}")]
    Setting {
        /// Setting name.
        name: &'static str,
        /// Value.
        value: f64,
        /// Expected.
        why: &'static str,
    },
    /// The onsets cannot be clustered for the bootstrap.
    #[error(transparent)]
    Cluster(#[from] ClusterError),
    /// The per-driver model cannot be fitted (`--by driver`).
    #[error("{0}")]
    Drivers(String),
    /// The result failed `takeover`'s checks (should not happen for valid input; reported, not hidden).
    #[error("the computed calibration is invalid: {0}")]
    Invalid(String),
}

/// One onset used by the fits (for plots: Fig. 6 and 7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct OnsetPoint {
    /// Trip id.
    pub trip: String,
    /// Event id.
    pub event_id: u32,
    /// Onset time, s.
    pub onset_t: f64,
    /// Ego speed, m/s.
    pub v: f64,
    /// 1/TTC, s⁻¹.
    pub ittc: f64,
    /// TM, s.
    pub tm: f64,
    /// The trip's driver id; `None` when unknown.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driver: Option<String>,
}

/// Input counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Counts {
    /// Events of every kind and label.
    pub events: usize,
    /// Onset rows.
    pub onsets: usize,
    /// Dangerous car-following events.
    pub dangerous_car_following: usize,
    /// Of those, without any onset row.
    pub dangerous_without_onset: usize,
    /// Onsets dropped for non-finite or implausible v, 1/TTC or TM.
    pub dropped_non_finite: usize,
    /// Onsets used by the fits.
    pub used: usize,
}

/// Bootstrap percentile intervals of every threshold; `None` when too many replicates were degenerate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Confidence {
    /// Slope of 1/TTC on speed.
    pub ittc_slope: Option<Interval>,
    /// c_5 of eq. 4.
    pub intercept_p5: Option<Interval>,
    /// c_50.
    pub intercept_p50: Option<Interval>,
    /// c_95.
    pub intercept_p95: Option<Interval>,
    /// Slope of TM on speed.
    pub tm_slope: Option<Interval>,
    /// PR1 threshold.
    pub tm_pr1: Option<Interval>,
    /// PR2 threshold.
    pub tm_pr2: Option<Interval>,
    /// PR3 threshold.
    pub tm_pr3: Option<Interval>,
}

/// Which bootstrap gave the intervals.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BootstrapMethod {
    /// Whether whole clusters were resampled (at least [`stats::MIN_CLUSTERS`] of them).
    pub clustered: bool,
    /// Clusters of the onsets (`cluster_by`).
    pub clusters: usize,
    /// What a cluster is: `recording`, `trip` or `driver`.
    pub cluster_by: String,
    /// In words, for the report and the CLI: "cluster bootstrap over 7 recordings" or "onset bootstrap,
    /// 2 recordings: clusters ignored".
    pub label: String,
}

/// Everything `calibrate` computes; serialised as the report JSON next to the TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CalibrationReport {
    /// The calibration TOML content.
    pub calibration: Calibration,
    /// Full fit of 1/TTC (with the intercept's standard error).
    pub fit_ittc: OlsFit,
    /// Full fit of TM.
    pub fit_tm: OlsFit,
    /// Percentile-bootstrap intervals.
    pub confidence: Confidence,
    /// Bootstrap settings used.
    pub bootstrap: BootstrapSettings,
    /// The bootstrap that ran (clustered, or onsets when there are too few clusters).
    pub bootstrap_method: BootstrapMethod,
    /// Counts.
    pub counts: Counts,
    /// The onsets, in the event time order used for Durbin–Watson.
    pub points: Vec<OnsetPoint>,
    /// The per-driver model and thresholds (`by = "driver"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drivers: Option<drivers::DriverReport>,
    /// Non-fatal remarks (dropped onsets, events without onset).
    pub warnings: Vec<String>,
    /// What the reader should know that the rules decided, not a problem of a row: the naive speed test of fewer
    /// than 5 clusters, 5th/95th percentiles not estimable from fewer than 20 onsets.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// Largest |v_host| of an onset the fits use, m/s (as replay's `MAX_REPLAY_SPEED_MPS`).
pub const MAX_ONSET_SPEED_MPS: f64 = 1000.0;
/// Largest |1/TTC| of an onset the fits use, 1/s (a TTC of 1 ms).
pub const MAX_ONSET_ITTC: f64 = 1000.0;
/// Largest |TM| of an onset the fits use, s.
pub const MAX_ONSET_TM_S: f64 = 1e5;

/// Why an onset row cannot enter the fits: a non-finite value (any of v_host, 1/TTC, TM, onset time), or one
/// beyond the plausibility limits above, which a hand-edited `onsets.csv` may hold and which would dominate a
/// least-squares fit; `None` for a usable row.
fn implausible(o: &crate::events::Onset) -> Option<String> {
    let checks = [
        ("v_host", o.v_host, MAX_ONSET_SPEED_MPS, "m/s"),
        ("ittc", o.ittc, MAX_ONSET_ITTC, "1/s"),
        ("tm", o.tm, MAX_ONSET_TM_S, "s"),
        ("onset_t", o.onset_t, f64::MAX, "s"),
    ];
    checks.iter().find(|(_, x, max, _)| !x.is_finite() || x.abs() > *max).map(|(name, x, max, unit)| {
        if x.is_finite() {
            format!("{name} = {} {unit} is not plausible (|{name}| <= {} {unit})", Num(*x), Num(*max))
        } else {
            format!("{name} = {x} is not finite")
        }
    })
}

/// Selects the dangerous car-following onsets (step 1 of the module docs).
pub fn dangerous_onsets(tables: &EventTables) -> (Vec<OnsetPoint>, Counts, Vec<String>) {
    let mut by_event: HashMap<(&str, u32), Vec<&crate::events::Onset>> = HashMap::new();
    for o in &tables.onsets {
        by_event.entry((o.trip.as_str(), o.event_id)).or_default().push(o);
    }
    let mut counts = Counts {
        events: tables.events.len(),
        onsets: tables.onsets.len(),
        dangerous_car_following: 0,
        dangerous_without_onset: 0,
        dropped_non_finite: 0,
        used: 0,
    };
    let mut warnings = Vec::new();
    let mut points = Vec::new();
    for e in tables.events.iter().filter(|e| e.kind == EventKind::CarFollowing && e.label == Label::Dangerous) {
        counts.dangerous_car_following += 1;
        let Some(list) = by_event.get(&(e.trip.as_str(), e.event_id)) else {
            counts.dangerous_without_onset += 1;
            warnings.push(format!(
                "trip {} event {}: dangerous car-following event without an onset row",
                e.trip, e.event_id
            ));
            continue;
        };
        let at_event_onset = e.onset_t.and_then(|t| list.iter().find(|o| (o.onset_t - t).abs() <= 1e-9));
        let earliest = list.iter().min_by(|a, b| a.onset_t.total_cmp(&b.onset_t));
        let Some(o) = at_event_onset.or(earliest) else { continue };
        if let Some(why) = implausible(o) {
            counts.dropped_non_finite += 1;
            warnings.push(format!(
                "{ONSETS_CSV}: trip {} event {} onset {}: dropped, {why}",
                o.trip,
                o.event_id,
                Num(o.onset_t)
            ));
            continue;
        }
        points.push(OnsetPoint {
            trip: o.trip.clone(),
            event_id: o.event_id,
            onset_t: o.onset_t,
            v: o.v_host,
            ittc: o.ittc,
            tm: o.tm,
            driver: o.driver.clone().or_else(|| e.driver.clone()),
        });
    }
    points.sort_by(|a, b| a.trip.cmp(&b.trip).then(a.onset_t.total_cmp(&b.onset_t)).then(a.event_id.cmp(&b.event_id)));
    counts.used = points.len();
    (points, counts, warnings)
}

/// The thresholds computed from points: [ittc slope, c_lo, c_mid, c_hi, tm slope, tm_pr1, tm_pr2, tm_pr3].
/// `slopes` = Some((b_ittc, b_tm)) uses those slopes; `dependent` says which lines are speed dependent.
fn thresholds(
    v: &[f64],
    ittc: &[f64],
    tm: &[f64],
    slopes: (f64, f64),
    dependent: (bool, bool),
    pct: &[f64; 3],
) -> Option<[f64; 8]> {
    let detrend = |y: &[f64], b: f64, on: bool| -> Vec<f64> {
        y.iter().zip(v).map(|(&yi, &vi)| if on { yi - b * vi } else { yi }).collect()
    };
    let (mut ri, mut rt) = (detrend(ittc, slopes.0, dependent.0), detrend(tm, slopes.1, dependent.1));
    // Selection, not a sort (the same type-7 values bit for bit; the bootstrap calls this B times).
    let q = |s: &mut [f64], percent: f64| stats::quantile::quantile_select(s, percent / 100.0).ok();
    Some([
        slopes.0,
        q(&mut ri, pct[0])?,
        q(&mut ri, pct[1])?,
        q(&mut ri, pct[2])?,
        slopes.1,
        // TM: the paper's p-th percentile is the (100 − p)-quantile.
        q(&mut rt, 100.0 - pct[0])?,
        q(&mut rt, 100.0 - pct[1])?,
        q(&mut rt, 100.0 - pct[2])?,
    ])
}

fn check_settings(s: &CalibrateSettings) -> Result<(), CalibrateError> {
    let bad = |name, value, why| Err(CalibrateError::Setting { name, value, why });
    if !(s.alpha > 0.0 && s.alpha < 1.0) {
        return bad("alpha", s.alpha, "must be in (0, 1)");
    }
    if s.min_onsets < 3 {
        return bad("min_onsets", s.min_onsets as f64, "must be at least 3 (df = n - 2 >= 1)");
    }
    let p = s.percentiles;
    if !(p.iter().all(|x| (0.0..=100.0).contains(x)) && p[0] <= p[1] && p[1] <= p[2]) {
        return bad("percentiles", p[1], "must be percents in [0, 100] with low <= mid <= high");
    }
    if !(s.bootstrap.level > 0.0 && s.bootstrap.level < 1.0) {
        return bad("bootstrap.level", s.bootstrap.level, "must be in (0, 1)");
    }
    Ok(())
}

/// The TOML's record of one CR1 test, with the p that decides: slope / max(CR1 SE, naive SE) against t(G − 1).
fn robust_fit(r: &ClusterRobust, naive: &OlsFit) -> ClusterRobustFit {
    let se = r.se_slope.max(naive.se_slope);
    ClusterRobustFit {
        se_slope: r.se_slope,
        t: r.t,
        p: r.p,
        p_decision: stats::ols::two_sided_p(naive.slope / se, r.df),
    }
}

fn to_fit(f: &OlsFit) -> Fit {
    Fit {
        n: f.n as u64,
        slope: f.slope,
        intercept: f.intercept,
        se_slope: f.se_slope,
        t: f.t,
        p: f.p,
        r2: f.r2,
        durbin_watson: f.durbin_watson,
    }
}

/// The speed test, the decisions (1/TTC, TM), and a warning.
type SpeedDecision = (SpeedTest, (bool, bool), Option<String>);

impl Confidence {
    /// From the bootstrap's intervals in [`thresholds`] order; none for the 5th/95th percentile thresholds
    /// unless `percentiles_ok`.
    fn from_replicates(boot: &[Option<Interval>], percentiles_ok: bool) -> Self {
        let ci = |k: usize| boot.get(k).copied().flatten().filter(|_| percentiles_ok || ![1, 3, 5, 7].contains(&k));
        Confidence {
            ittc_slope: ci(0),
            intercept_p5: ci(1),
            intercept_p50: ci(2),
            intercept_p95: ci(3),
            tm_slope: ci(4),
            tm_pr1: ci(5),
            tm_pr2: ci(6),
            tm_pr3: ci(7),
        }
    }
}

/// Step 2's tests of speed dependence: the [`SpeedTest`] (CR1 over the clusters), the decisions for 1/TTC and
/// TM, and a warning when the naive OLS test had to decide (one cluster).
fn speed_test(
    v: &[f64],
    measures: [(&[f64], &OlsFit); 2],
    cluster_of: &[usize],
    clusters: usize,
    settings: &CalibrateSettings,
) -> Result<SpeedDecision, CalibrateError> {
    let names = ["1/TTC", "TM"];
    let mut robust = [None, None];
    for (k, (y, _)) in measures.iter().enumerate() {
        robust[k] = stats::cluster_robust_slope(v, y, cluster_of)
            .map_err(|source| CalibrateError::Fit { measure: names[k], source })?;
    }
    // Below MIN_CLUSTERS the sandwich rests on 2–4 cluster scores (with 2 they are ± one number: the SE can be
    // near 0) and t(G − 1) does not rescue it: the naive test decides there, labelled.
    let naive = robust.iter().any(Option::is_none) || clusters < stats::MIN_CLUSTERS;
    let fits = [
        robust[0].as_ref().map(|r| robust_fit(r, measures[0].1)),
        robust[1].as_ref().map(|r| robust_fit(r, measures[1].1)),
    ];
    let decide = |k: usize| {
        let robust_p = fits[k].as_ref().filter(|_| !naive).map(|r| r.p_decision);
        robust_p.unwrap_or(measures[k].1.p) < settings.alpha
    };
    let plural = if clusters == 1 { "" } else { "s" };
    let by = settings.cluster_by.name();
    let warning = naive.then(|| {
        format!(
            "speed dependence: decided by the naive OLS t-test (onsets treated as independent): {clusters} {by}{plural}, \
             fewer than the {} a cluster-robust test needs",
            stats::MIN_CLUSTERS
        )
    });
    let test = SpeedTest {
        method: if naive {
            format!(
                "naive OLS t-test: {clusters} {by}{plural}, fewer than {} for the cluster-robust test",
                stats::MIN_CLUSTERS
            )
        } else {
            "cluster-robust: the larger of the CR1 and naive SE, t(G - 1)".into()
        },
        cluster_by: settings.cluster_by.name().into(),
        clusters: clusters as u64,
        ittc: fits[0],
        tm: fits[1],
    };
    Ok((test, (decide(0), decide(1)), warning))
}

/// Which bootstrap runs with `clusters` clusters ([`stats::MIN_CLUSTERS`]), and its label.
fn bootstrap_method(clusters: usize, by: ClusterBy) -> BootstrapMethod {
    let clustered = clusters >= stats::MIN_CLUSTERS;
    let plural = format!("{clusters} {}{}", by.name(), if clusters == 1 { "" } else { "s" });
    BootstrapMethod {
        clustered,
        clusters,
        cluster_by: by.name().to_string(),
        label: if clustered {
            format!("cluster bootstrap over {plural}")
        } else {
            format!("onset bootstrap, {plural}: clusters ignored (a cluster bootstrap needs {})", stats::MIN_CLUSTERS)
        },
    }
}

/// Marks the 5th/95th percentile thresholds not estimable when the population (`onsets`) or the driver model
/// (`driver_onsets`) has fewer than [`MIN_PERCENTILE_ONSETS`]; the warning that says so.
fn mark_short(cal: &mut Calibration, onsets: usize, driver_onsets: Option<usize>) -> Option<String> {
    let population = onsets < MIN_PERCENTILE_ONSETS;
    let drivers = population || driver_onsets.is_some_and(|n| n < MIN_PERCENTILE_ONSETS);
    if !drivers {
        return None;
    }
    let (n, whose) = match driver_onsets {
        Some(d) if !population => (d, " in the driver model"),
        _ => (onsets, ""),
    };
    let reason = format!(
        "{n} dangerous onsets{whose} < {MIN_PERCENTILE_ONSETS}: a 5th/95th percentile needs 0.05·n >= 1 onset beyond \
         it (docs/statistics.md \"Percentiles\")"
    );
    let warning = format!(
        "not estimable: the 5th/95th percentile thresholds ({reason}); omitted from the TOML, a reader falls back to \
         named defaults ([not_estimable])"
    );
    cal.mark_not_estimable(population, drivers, n as u64, reason);
    Some(warning)
}

/// [`calibrate_at`] with the creation time from `SOURCE_DATE_EPOCH` or the clock.
pub fn calibrate(tables: &EventTables, settings: &CalibrateSettings) -> Result<CalibrationReport, CalibrateError> {
    calibrate_at(tables, settings, &provenance::creation_time())
}

/// The whole calibration (module docs), with an explicit RFC 3339 creation time (pure).
pub fn calibrate_at(
    tables: &EventTables,
    settings: &CalibrateSettings,
    created: &str,
) -> Result<CalibrationReport, CalibrateError> {
    check_settings(settings)?;
    let (points, counts, warnings) = dangerous_onsets(tables);
    if points.len() < settings.min_onsets {
        return Err(CalibrateError::TooFewOnsets {
            found: points.len(),
            min: settings.min_onsets,
            dangerous_events: counts.dangerous_car_following,
            without_onset: counts.dangerous_without_onset,
            non_finite: counts.dropped_non_finite,
        });
    }
    let v: Vec<f64> = points.iter().map(|p| p.v).collect();
    let ittc: Vec<f64> = points.iter().map(|p| p.ittc).collect();
    let tm: Vec<f64> = points.iter().map(|p| p.tm).collect();
    let fit = |y: &[f64], measure: &'static str| {
        stats::ols(&v, y).map_err(|e| match e {
            OlsError::ZeroVariance { n, value } => CalibrateError::ZeroSpeedVariance { n, v: value },
            source => CalibrateError::Fit { measure, source },
        })
    };
    let fit_ittc = fit(&ittc, "1/TTC")?;
    let fit_tm = fit(&tm, "TM")?;
    let (cluster_of, names) = stats::cluster_ids(
        points.iter().map(|p| (p.trip.as_str(), p.driver.as_deref())),
        settings.cluster_by,
        "calibrate.cluster_by",
    )?;
    let (speed_test, dependent, naive) =
        speed_test(&v, [(&ittc, &fit_ittc), (&tm, &fit_tm)], &cluster_of, names.len(), settings)?;
    // The naive test's remark is a note of the report (and `[speed_test] method`, the CLI line), not a warning:
    // every calibration of fewer than 5 recordings has it, and it is the documented rule, not a data problem.
    let mut warnings = warnings;
    let notes: Vec<String> = naive.into_iter().collect();
    let pct = settings.percentiles;
    let est = thresholds(&v, &ittc, &tm, (fit_ittc.slope, fit_tm.slope), dependent, &pct)
        .ok_or_else(|| CalibrateError::Invalid("quantile of the onsets failed".into()))?;

    let bootstrap_method = bootstrap_method(names.len(), settings.cluster_by);
    let groups = if bootstrap_method.clustered {
        stats::bootstrap::members(&cluster_of, names.len())
    } else {
        (0..points.len()).map(|i| vec![i]).collect()
    };
    let boot = stats::bootstrap_clustered(&groups, &est, &settings.bootstrap, |idx| {
        let rv: Vec<f64> = idx.iter().map(|&i| v[i]).collect();
        let ri: Vec<f64> = idx.iter().map(|&i| ittc[i]).collect();
        let rt: Vec<f64> = idx.iter().map(|&i| tm[i]).collect();
        let (bi, _) = stats::ols::ols_line(&rv, &ri).ok()?;
        let (bt, _) = stats::ols::ols_line(&rv, &rt).ok()?;
        thresholds(&rv, &ri, &rt, (bi, bt), dependent, &pct).map(|a| a.to_vec())
    });
    // No interval for a threshold that is not estimable (step 2).
    let percentiles_ok = points.len() >= MIN_PERCENTILE_ONSETS;
    let confidence = Confidence::from_replicates(&boot, percentiles_ok);
    if boot.iter().any(Option::is_none) {
        warnings.push(format!(
            "bootstrap: some intervals are missing because fewer than half of the {} replicates were usable",
            settings.bootstrap.replicates
        ));
    }

    let mut calibration = Calibration {
        schema_version: SCHEMA_VERSION,
        provenance: Provenance {
            tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
            input_digest: provenance::input_digest(tables),
            n_dangerous_onsets: points.len() as u64,
            n_events: tables.events.len() as u64,
            created: created.to_string(),
            notes: settings.notes.clone(),
        },
        obvious_risk: ObviousRisk {
            slope: if dependent.0 { est[0] } else { 0.0 },
            speed_dependent: dependent.0,
            intercept_p5: est[1],
            intercept_p50: est[2],
            intercept_p95: est[3],
            floor_or1: settings.floors[0],
            floor_or2: settings.floors[1],
            floor_or3: settings.floors[2],
        },
        potential_risk: PotentialRisk {
            tm_pr1: est[5],
            tm_pr2: est[6],
            tm_pr3: est[7],
            speed_dependent: dependent.1,
            slope: if dependent.1 { est[4] } else { 0.0 },
        },
        kinematics: settings.kinematics,
        handover: settings.handover,
        fit: Some(Fits { ittc: to_fit(&fit_ittc), tm: to_fit(&fit_tm) }),
        speed_test: Some(speed_test),
        population_model: None,
        drivers: std::collections::BTreeMap::new(),
        not_estimable: None,
    };
    let by_driver = match settings.by {
        CalibrateBy::Population => None,
        CalibrateBy::Driver => Some(drivers::calibrate_drivers(&points, tables, &mut calibration, settings)?),
    };
    if let Some(d) = by_driver.as_ref().filter(|d| d.onsets_without_driver > 0) {
        warnings.push(format!(
            "--by driver: {} of {} dangerous onsets are left out of the driver model because their trip names no \
             driver",
            d.onsets_without_driver,
            points.len()
        ));
    }
    // A note like the naive test's: `[not_estimable]`, the CLI's NOT ESTIMABLE line and takeover's fallbacks say
    // it where it matters; as a warning it would make every small calibration exit 3.
    let mut notes = notes;
    notes.extend(mark_short(&mut calibration, points.len(), by_driver.as_ref().map(|d| d.onsets)));
    calibration.check("<calibrate>").map_err(|e| CalibrateError::Invalid(e.to_string()))?;
    Ok(CalibrationReport {
        calibration,
        fit_ittc,
        fit_tm,
        confidence,
        bootstrap: settings.bootstrap,
        bootstrap_method,
        counts,
        points,
        drivers: by_driver,
        warnings,
        notes,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests;
