//! The ROC per negative stratum (docs/statistics.md "Negatives in strata"): the same dangerous cases against
//! each kind of non-dangerous case, so that a verdict does not rest on negatives that are easy by construction
//! (spectrum bias, Ransohoff & Feinstein 1978).
//!
//! - `calm_following`: normal windows without onset, scored at a random offset ([`super::cases`]) — the main
//!   ROC's negatives, the paper's;
//! - `light_braking`: normal events with an onset (braking below `[events] normal_max_decel_g`, 0.25 g),
//!   scored like a dangerous case over the window ending `min_lead_s` before the onset;
//! - `moderate_braking`: ambiguous car-following events with an onset whose peak deceleration lies between
//!   `normal_max_decel_g` and `dangerous_decel_g` (0.25–0.4 g), scored the same way;
//! - `all_non_dangerous`: the union of the three.
//!
//! Every stratum gets the curves' supports, the primary comparison at the calibrated algorithm's RL ≥ 1 FPR in
//! that stratum (floor, re-matching and paired cluster bootstrap as in [`super::compare`]), the claim in words
//! and the counts; [`overall_verdict`] names the strata where the claim holds and where it does not. Pure: scores
//! and cluster ids in, summaries out.

use super::cases::{Cases, Prepared};
use super::compare::{self, MIN_SUPPORT_FPR, PrimaryComparison, Support};
use super::curves::{self, CaseScore, Sweeps};
use super::{RocError, RocSettings, folds};
use crate::calibrate::CalibrateSettings;
use crate::events::EventTables;
use serde::{Deserialize, Serialize};

/// A stratum of the negatives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Stratum {
    /// Normal windows without onset (the main ROC's negatives).
    CalmFollowing,
    /// Normal events with an onset (light braking).
    LightBraking,
    /// Ambiguous events with an onset in the 0.25–0.4 g band.
    ModerateBraking,
    /// The union of the three.
    AllNonDangerous,
}

impl Stratum {
    /// Every stratum, in report order.
    pub const ALL: [Stratum; 4] =
        [Stratum::CalmFollowing, Stratum::LightBraking, Stratum::ModerateBraking, Stratum::AllNonDangerous];

    /// Its name in `roc_summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            Self::CalmFollowing => "calm_following",
            Self::LightBraking => "light_braking",
            Self::ModerateBraking => "moderate_braking",
            Self::AllNonDangerous => "all_non_dangerous",
        }
    }

    /// What it holds and how it is scored.
    pub fn definition(self, band_g: (f64, f64)) -> String {
        match self {
            Self::CalmFollowing => "normal car-following windows without onset, each scored over one \
                                    alarm_window_s stretch at a random offset inside it (the main ROC's negatives)"
                .into(),
            Self::LightBraking => format!(
                "normal car-following events with a braking onset (peak deceleration <= {} g), scored over the \
                 alarm_window_s before the onset less min_lead_s",
                band_g.0
            ),
            Self::ModerateBraking => format!(
                "ambiguous car-following events with a braking onset and peak deceleration in ({}, {}) g, scored \
                 over the alarm_window_s before the onset less min_lead_s",
                band_g.0, band_g.1
            ),
            Self::AllNonDangerous => "the union of calm_following, light_braking and moderate_braking".into(),
        }
    }
}

/// Where one detector's curve ends in a stratum, with what may be read over its support.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StratumCurve {
    /// Detector.
    pub detector: String,
    /// Where the curve ends.
    pub support: Support,
    /// Mean TPR over [0, fpr_max]; `None` when the support is narrower than `compare::MIN_SUPPORT_FPR`.
    pub support_mean_tpr: Option<f64>,
    /// Full-range AUC, only when the curve reaches FPR 1 (no chord); else `None`.
    pub auc: Option<f64>,
}

/// The ROC against one stratum of negatives (`strata.strata` in `roc_summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StratumSummary {
    /// The stratum.
    pub stratum: Stratum,
    /// What it holds.
    pub definition: String,
    /// Negatives scored (full alarm window).
    pub negatives: usize,
    /// Negatives of the stratum left out for a short exposure.
    pub negatives_short_exposure: usize,
    /// Dangerous cases (the main ROC's positives).
    pub dangerous: usize,
    /// Clusters holding a case.
    pub clusters: usize,
    /// `in sample`, `out of sample` or `external calibration`.
    pub evidence: String,
    /// Each detector's support (no chord is read).
    pub curves: Vec<StratumCurve>,
    /// The primary comparison in this stratum; `None` without negatives.
    pub primary: Option<PrimaryComparison>,
    /// The claim "the risk algorithm beats TTC" against this stratum, in words.
    pub verdict: String,
}

/// The strata (`roc_summary.json` key `strata`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StrataSummary {
    /// How the strata are formed and scored.
    pub definition: String,
    /// Seed of the calm-following offsets (`[roc] fold_seed`, `roc --seed`).
    pub offset_seed: u64,
    /// Peak-deceleration band of `moderate_braking`, g.
    pub moderate_band_g: [f64; 2],
    /// One entry per stratum: calm_following, light_braking, moderate_braking, all_non_dangerous.
    pub strata: Vec<StratumSummary>,
    /// Where the claim holds and where it does not, stratum by stratum.
    pub verdict: String,
}

/// The scores and cluster ids of one stratum's negatives.
pub(crate) struct StratumInput<'a> {
    /// The stratum.
    pub stratum: Stratum,
    /// Scores of its negatives.
    pub scores: &'a [CaseScore],
    /// Their cluster ids (the same numbering as the dangerous cases').
    pub clusters: &'a [usize],
    /// Its negatives left out for short exposure.
    pub short: usize,
}

/// The curves' supports as a stratum reports them (module docs).
pub(crate) fn stratum_curves(detectors: &[super::DetectorSummary]) -> Vec<StratumCurve> {
    detectors
        .iter()
        .map(|d| StratumCurve {
            detector: d.detector.clone(),
            support: d.support,
            support_mean_tpr: d.support_mean_tpr.filter(|_| d.support.fpr_max >= MIN_SUPPORT_FPR),
            auc: (d.support.fpr_max >= 1.0 - 1e-12).then_some(d.auc),
        })
        .collect()
}

/// The summary of stratum `s` from an analysis already made of its cases (the main ROC's for calm following).
pub(crate) fn from_analysis(
    s: &StratumInput,
    a: &compare::Analysis,
    (dangerous, evidence): (usize, &str),
    primary: PrimaryComparison,
) -> StratumSummary {
    StratumSummary {
        stratum: s.stratum,
        definition: String::new(),
        negatives: s.scores.len(),
        negatives_short_exposure: s.short,
        dangerous,
        clusters: a.clusters,
        evidence: evidence.to_string(),
        curves: stratum_curves(&a.detectors),
        primary: Some(primary),
        verdict: format!("{} ({} negatives): {}", s.stratum.name(), s.scores.len(), a.claim),
    }
}

/// The analysis of the dangerous cases (`sd`, clusters `cd`) against stratum `s`; `None` without negatives.
pub(crate) fn analyse_stratum(
    s: &StratumInput,
    (sd, cd): (&[CaseScore], &[usize]),
    sweeps: &Sweeps,
    settings: &RocSettings,
) -> Option<compare::Analysis> {
    if s.scores.is_empty() || sd.is_empty() {
        return None;
    }
    let c = curves::curves(sd, s.scores, sweeps);
    Some(compare::analyse(&c, sd, s.scores, cd, s.clusters, settings))
}

/// The summary of a stratum without negatives.
pub(crate) fn empty(s: &StratumInput, dangerous: usize, evidence: &str) -> StratumSummary {
    StratumSummary {
        stratum: s.stratum,
        definition: String::new(),
        negatives: 0,
        negatives_short_exposure: s.short,
        dangerous,
        clusters: 0,
        evidence: evidence.to_string(),
        curves: Vec::new(),
        primary: None,
        verdict: format!("{}: not evaluable: no negatives with the full alarm window", s.stratum.name()),
    }
}

/// The claim's word in a stratum's verdict (`compare::claim`): supported, partly supported, mixed,
/// contradicted, not supported, not testable, or not evaluable.
pub fn claim_word(verdict: &str) -> &'static str {
    let claim = verdict.split_once("): ").map_or(verdict, |(_, c)| c);
    let claim = verdict.split_once(": not evaluable").map_or(claim, |_| "not evaluable");
    ["partly supported", "not supported", "not testable", "not evaluable", "supported", "mixed", "contradicted"]
        .into_iter()
        .find(|w| claim.starts_with(w))
        .unwrap_or("not evaluable")
}

/// The overall verdict: the strata where the claim holds (supported, partly supported), where it does not
/// (mixed, contradicted, not supported) and where it cannot be judged (not testable, not evaluable).
pub fn overall_verdict(strata: &[StratumSummary]) -> String {
    let group = |words: &[&str]| -> Vec<String> {
        strata
            .iter()
            .filter_map(|s| {
                let w = claim_word(&s.verdict);
                words.contains(&w).then(|| format!("{} ({w})", s.stratum.name()))
            })
            .collect()
    };
    let part = |what: &str, v: Vec<String>| (!v.is_empty()).then(|| format!("{what} {}", v.join(", ")));
    let parts: Vec<String> = [
        part("the claim holds against", group(&["supported", "partly supported"])),
        part("it does not hold against", group(&["mixed", "contradicted", "not supported"])),
        part("it cannot be judged against", group(&["not testable", "not evaluable"])),
    ]
    .into_iter()
    .flatten()
    .collect();
    format!("by negative stratum: {}", parts.join("; "))
}

/// What the strata are computed from: the main ROC's cases, scores and headline analysis.
pub(crate) struct StrataInput<'a, 'b> {
    /// The event tables (the out-of-sample folds refit on them).
    pub tables: &'b EventTables,
    /// The cases.
    pub cases: &'a Cases<'b>,
    /// In-sample scores of the dangerous and the calm-following cases (the main ROC's).
    pub scores: (&'a [CaseScore], &'a [CaseScore]),
    /// The sweeps of the calibration and its kinematics (eq. 3).
    pub sweeps: &'a Sweeps,
    /// Kinematics of TM.
    pub kinematics: &'a takeover::calibration::Kinematics,
    /// The headline analysis (out of sample when folds ran) and what its numbers are: the calm-following stratum.
    pub main: (&'a compare::Analysis, &'a str),
    /// Peak-deceleration band of the moderate brakings, g.
    pub band_g: (f64, f64),
}

/// Every stratum's summary and the overall verdict (module docs). With `settings.folds` > 0 the other strata
/// are scored out of sample like the main ROC: the folds deal the clusters of the dangerous cases and all
/// negatives (the main ROC's clusters wherever every cluster holds calm following), each case scored by the
/// calibration fitted without its fold. `primary` fills the detectors' lead times into a primary comparison.
pub(crate) fn strata(
    x: &StrataInput,
    settings: &RocSettings,
    calibrate: &CalibrateSettings,
    primary: &dyn Fn(PrimaryComparison) -> PrimaryComparison,
) -> Result<StrataSummary, RocError> {
    let c = x.cases;
    let d: Vec<&Prepared> = c.dangerous.iter().collect();
    let union: Vec<&Prepared> = c.normal.iter().chain(&c.light).chain(&c.moderate).collect();
    let (cd, cn, names) = folds::clusters_of(&d, &union, settings.cluster_by)?;
    let (sd, sn, evidence): (Vec<CaseScore>, Vec<CaseScore>, &str) = if settings.folds > 0 {
        let (od, on, _) =
            folds::out_of_sample(x.tables, &d, &union, (&cd, &cn), &names, settings, calibrate, settings.cluster_by)?;
        (od, on, "out of sample")
    } else {
        let more: Vec<&Prepared> = c.light.iter().chain(&c.moderate).collect();
        let mut sn = x.scores.1.to_vec();
        sn.extend(curves::score_cases(&more, x.sweeps, x.kinematics));
        (x.scores.0.to_vec(), sn, x.main.1)
    };
    let (a, b) = (c.normal.len(), c.normal.len() + c.light.len());
    let short = [c.short_normal.len(), c.short_light.len(), c.short_moderate.len()];
    let input = |stratum: Stratum, r: std::ops::Range<usize>, short: usize| StratumInput {
        stratum,
        scores: &sn[r.clone()],
        clusters: &cn[r],
        short,
    };
    let inputs = [
        input(Stratum::CalmFollowing, 0..a, short[0]),
        input(Stratum::LightBraking, a..b, short[1]),
        input(Stratum::ModerateBraking, b..sn.len(), short[2]),
        input(Stratum::AllNonDangerous, 0..sn.len(), short.iter().sum()),
    ];
    let nd = d.len();
    let strata: Vec<StratumSummary> = inputs
        .iter()
        .map(|s| {
            let mut out = if s.stratum == Stratum::CalmFollowing {
                from_analysis(s, x.main.0, (nd, x.main.1), primary(x.main.0.primary.clone()))
            } else {
                match analyse_stratum(s, (&sd, &cd), x.sweeps, settings) {
                    Some(an) => from_analysis(s, &an, (nd, evidence), primary(an.primary.clone())),
                    None => empty(s, nd, evidence),
                }
            };
            out.definition = s.stratum.definition(x.band_g);
            out
        })
        .collect();
    Ok(StrataSummary {
        definition: format!(
            "the same dangerous cases against each stratum of negatives (docs/statistics.md \"Negatives in \
             strata\"); calm_following is the main ROC; calm-following windows are scored over one alarm_window_s \
             stretch at offset u*(exposure - alarm_window_s), u from a hash of (trip, event_id) and seed {}; the \
             other strata over the alarm_window_s before their onset less min_lead_s; negatives short of the \
             window are counted, not scored",
            settings.fold_seed
        ),
        offset_seed: settings.fold_seed,
        moderate_band_g: [x.band_g.0, x.band_g.1],
        verdict: overall_verdict(&strata),
        strata,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn summary(stratum: Stratum, verdict: &str) -> StratumSummary {
        StratumSummary {
            stratum,
            definition: String::new(),
            negatives: 1,
            negatives_short_exposure: 0,
            dangerous: 1,
            clusters: 1,
            evidence: "in sample".into(),
            curves: Vec::new(),
            primary: None,
            verdict: verdict.into(),
        }
    }

    #[test]
    fn claim_words_and_the_overall_verdict_name_every_stratum() {
        assert_eq!(claim_word("calm_following (9 negatives): supported over the support (x)"), "supported");
        assert_eq!(claim_word("light_braking (3 negatives): partly supported over the support"), "partly supported");
        assert_eq!(claim_word("x (3 negatives): not supported over the support (a): b"), "not supported");
        assert_eq!(claim_word("x (3 negatives): not testable: 2 clusters"), "not testable");
        assert_eq!(
            claim_word("moderate_braking: not evaluable: no negatives with the full alarm window"),
            "not evaluable"
        );
        let v = overall_verdict(&[
            summary(Stratum::CalmFollowing, "calm_following (9 negatives): supported over the support"),
            summary(Stratum::LightBraking, "light_braking (4 negatives): contradicted over the support"),
            summary(Stratum::ModerateBraking, "moderate_braking: not evaluable: no negatives"),
            summary(Stratum::AllNonDangerous, "all_non_dangerous (13 negatives): mixed over the support"),
        ]);
        assert_eq!(
            v,
            "by negative stratum: the claim holds against calm_following (supported); it does not hold against \
             light_braking (contradicted), all_non_dangerous (mixed); it cannot be judged against moderate_braking \
             (not evaluable)"
        );
    }

    #[test]
    fn a_curve_reports_an_auc_only_without_a_chord() {
        let d = |fpr_max: f64| super::super::DetectorSummary {
            detector: "x".into(),
            description: String::new(),
            thresholds: 1,
            support: Support { fpr_max, tpr_at_fpr_max: 0.9 },
            tpr_at_fpr: Vec::new(),
            support_mean_tpr: (fpr_max >= MIN_SUPPORT_FPR).then_some(0.5),
            auc: 0.8,
            auc_ci: None,
            auc_chord: 0.0,
            partial_auc: 0.1,
            partial_auc_ci: None,
        };
        let c = stratum_curves(&[d(1.0), d(0.1), d(0.0)]);
        assert_eq!(c.iter().map(|c| c.auc).collect::<Vec<_>>(), vec![Some(0.8), None, None]);
        assert_eq!(c.iter().map(|c| c.support_mean_tpr).collect::<Vec<_>>(), vec![Some(0.5), Some(0.5), None]);
    }
}
