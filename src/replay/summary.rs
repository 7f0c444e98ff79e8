//! Safety benefit per driver variant, and the `replay.csv` text.
//!
//! For each variant, events are paired (system off, system on):
//! - collisions without / with the system, collisions avoided (off hit, on did not) and new ones (off clear, on
//!   hit);
//! - impact-speed reduction over events where the driver alone collides: Δv = v_imp,off − v_imp,on with
//!   v_imp,on = 0 when the system avoided the hit (mean, and the relative reduction 1 − Σv_on/Σv_off);
//! - interventions beyond RL1 on normal events: the system-on run reaches RL ≥ 2 (a takeover faster than the
//!   gentle 3 s RL1 ramp — on a normal event that is a false intervention), and how often the system braked at all;
//! - the system's timing relative to the driver's recorded onset (median over events with an onset).

use super::{ReplayRow, System, ThresholdsSource, Variant};
use crate::events::model::Label;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Counts over one group of paired runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default, schemars::JsonSchema)]
pub struct GroupSummary {
    /// Events in the group.
    pub events: usize,
    /// Driver alone collides.
    pub collisions_off: usize,
    /// With the system.
    pub collisions_on: usize,
    /// Off collides, on does not.
    pub avoided: usize,
    /// Off does not collide, on does.
    pub new_collisions: usize,
    /// avoided / collisions_off (null when no collision without the system).
    pub avoided_rate: Option<f64>,
    /// Mean impact speed of the driver alone over its collisions, m/s.
    pub impact_speed_off_mean: Option<f64>,
    /// Mean impact speed with the system over the same events (0 when avoided), m/s.
    pub impact_speed_on_mean: Option<f64>,
    /// Mean of v_imp,off − v_imp,on over the same events, m/s.
    pub impact_speed_reduction_mean: Option<f64>,
    /// 1 − Σ v_imp,on / Σ v_imp,off.
    pub impact_speed_reduction_rel: Option<f64>,
    /// System-on runs that reached RL ≥ 2.
    pub beyond_rl1: usize,
    /// beyond_rl1 / events.
    pub beyond_rl1_rate: Option<f64>,
    /// System-on runs in which the system intervened: braked (u_A ≤ −intervention threshold) while holding
    /// privilege (κ₂ > 0).
    pub system_braked: usize,
    /// system_braked / events.
    pub system_braked_rate: Option<f64>,
    /// Median of (first RL ≥ 1 − recorded onset), s, over system-on runs with both.
    pub rl1_rel_onset_median_s: Option<f64>,
    /// Median of (first system braking − recorded onset), s.
    pub brake_rel_onset_median_s: Option<f64>,
    /// Mean peak deceleration without / with the system, m/s².
    pub peak_decel_off_mean: Option<f64>,
    /// Mean peak deceleration with the system, m/s².
    pub peak_decel_on_mean: Option<f64>,
}

/// The summary of one driver variant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct VariantSummary {
    /// Variant.
    pub variant: Variant,
    /// All replayed events.
    pub all: GroupSummary,
    /// Dangerous events.
    pub dangerous: GroupSummary,
    /// Normal events.
    pub normal: GroupSummary,
    /// Ambiguous events.
    pub ambiguous: GroupSummary,
}

/// `replay_summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ReplaySummary {
    /// Events replayed.
    pub events_replayed: usize,
    /// Events skipped (reasons in `skipped`).
    pub events_skipped: usize,
    /// Per variant.
    pub variants: Vec<VariantSummary>,
    /// "trip event_id: reason" for every skipped event.
    pub skipped: Vec<String>,
    /// Per-event impact-speed reductions (variant → list of (trip, event_id, Δv)), for the histogram.
    #[serde(skip)]
    pub reductions: BTreeMap<Variant, Vec<(String, u32, f64)>>,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) })
}

fn mean(v: &[f64]) -> Option<f64> {
    if v.is_empty() { None } else { Some(v.iter().sum::<f64>() / v.len() as f64) }
}

fn ratio(a: usize, b: usize) -> Option<f64> {
    if b == 0 { None } else { Some(a as f64 / b as f64) }
}

fn group(pairs: &[(&ReplayRow, &ReplayRow)]) -> (GroupSummary, Vec<(String, u32, f64)>) {
    let mut g = GroupSummary { events: pairs.len(), ..Default::default() };
    let (mut imp_off, mut imp_on, mut red) = (Vec::new(), Vec::new(), Vec::new());
    let (mut rl1_rel, mut brake_rel, mut pd_off, mut pd_on) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut reductions = Vec::new();
    for (off, on) in pairs {
        let (a, b) = (&off.outcome, &on.outcome);
        g.collisions_off += usize::from(a.collision);
        g.collisions_on += usize::from(b.collision);
        g.avoided += usize::from(a.collision && !b.collision);
        g.new_collisions += usize::from(!a.collision && b.collision);
        if a.collision {
            let vo = a.impact_speed.unwrap_or(0.0).max(0.0);
            let vn = if b.collision { b.impact_speed.unwrap_or(0.0).max(0.0) } else { 0.0 };
            imp_off.push(vo);
            imp_on.push(vn);
            red.push(vo - vn);
            reductions.push((off.trip.clone(), off.event_id, vo - vn));
        }
        g.beyond_rl1 += usize::from(b.max_rl >= 2);
        g.system_braked += usize::from(b.first_brake_t.is_some());
        if let Some(x) = b.rl1_rel_onset_s {
            rl1_rel.push(x);
        }
        if let Some(x) = b.brake_rel_onset_s {
            brake_rel.push(x);
        }
        pd_off.push(a.peak_decel);
        pd_on.push(b.peak_decel);
    }
    g.avoided_rate = ratio(g.avoided, g.collisions_off);
    g.impact_speed_off_mean = mean(&imp_off);
    g.impact_speed_on_mean = mean(&imp_on);
    g.impact_speed_reduction_mean = mean(&red);
    let s_off: f64 = imp_off.iter().sum();
    g.impact_speed_reduction_rel = if s_off > 0.0 { Some(1.0 - imp_on.iter().sum::<f64>() / s_off) } else { None };
    g.beyond_rl1_rate = ratio(g.beyond_rl1, g.events);
    g.system_braked_rate = ratio(g.system_braked, g.events);
    g.rl1_rel_onset_median_s = median(rl1_rel);
    g.brake_rel_onset_median_s = median(brake_rel);
    g.peak_decel_off_mean = mean(&pd_off);
    g.peak_decel_on_mean = mean(&pd_on);
    (g, reductions)
}

/// Builds the summary from rows sorted by (trip, event, variant, system) and the skip list.
pub fn summarise(
    rows: &[ReplayRow],
    skipped: &[(String, u32, super::SkipReason)],
    variants: &[Variant],
) -> ReplaySummary {
    let mut by_variant: BTreeMap<Variant, Vec<(&ReplayRow, &ReplayRow)>> = BTreeMap::new();
    let mut events = std::collections::BTreeSet::new();
    for w in rows.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if a.trip == b.trip
            && a.event_id == b.event_id
            && a.variant == b.variant
            && a.system == System::Off
            && b.system == System::On
        {
            by_variant.entry(a.variant).or_default().push((a, b));
            events.insert((a.trip.as_str(), a.event_id));
        }
    }
    let mut out = ReplaySummary {
        events_replayed: events.len(),
        events_skipped: skipped.len(),
        variants: Vec::new(),
        skipped: skipped.iter().map(|(t, e, r)| format!("trip {t} event {e}: {r}")).collect(),
        reductions: BTreeMap::new(),
    };
    for &v in variants {
        let pairs = by_variant.remove(&v).unwrap_or_default();
        let pick = |l: Label| pairs.iter().filter(|(a, _)| a.label == l).copied().collect::<Vec<_>>();
        let (all, red) = group(&pairs);
        out.reductions.insert(v, red);
        out.variants.push(VariantSummary {
            variant: v,
            all,
            dangerous: group(&pick(Label::Dangerous)).0,
            normal: group(&pick(Label::Normal)).0,
            ambiguous: group(&pick(Label::Ambiguous)).0,
        });
    }
    out
}

/// Column names of `replay.csv`.
pub const CSV_HEADER: &str = "trip,event_id,kind,label,variant,system,t0,onset_t,lead_recon_err_m,sim_s,collision,\
collision_t,impact_speed,min_gap,min_ttc,min_tm,peak_decel,peak_jerk,max_rl,time_rl0,time_rl1,time_rl2,time_rl3,\
first_rl1_t,first_brake_t,rl1_rel_onset_s,brake_rel_onset_s,max_kappa2,gap_err_max_m,v_end,driver,thresholds";

fn f(x: f64) -> String {
    if x.is_finite() {
        let s = format!("{x:.4}");
        if s == "-0.0000" { "0.0000".into() } else { s }
    } else if x > 0.0 {
        "inf".into()
    } else if x < 0.0 {
        "-inf".into()
    } else {
        String::new()
    }
}

fn fo(x: Option<f64>) -> String {
    x.map(f).unwrap_or_default()
}

fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// `replay.csv` as text (rows in the given order; fixed 4-decimal numbers, so the bytes are reproducible).
pub fn to_csv(rows: &[ReplayRow]) -> String {
    let mut s = String::with_capacity(64 + rows.len() * 220);
    s.push_str(CSV_HEADER);
    s.push('\n');
    for r in rows {
        let o = &r.outcome;
        let fields = [
            quote(&r.trip),
            r.event_id.to_string(),
            r.kind.as_str().to_string(),
            r.label.as_str().to_string(),
            r.variant.as_str().to_string(),
            r.system.as_str().to_string(),
            f(r.t0),
            fo(r.onset_t),
            f(r.lead_recon_err_m),
            f(o.sim_s),
            u8::from(o.collision).to_string(),
            fo(o.collision_t),
            fo(o.impact_speed),
            f(o.min_gap),
            f(o.min_ttc),
            f(o.min_tm),
            f(o.peak_decel),
            f(o.peak_jerk),
            o.max_rl.to_string(),
            f(o.time_at_rl[0]),
            f(o.time_at_rl[1]),
            f(o.time_at_rl[2]),
            f(o.time_at_rl[3]),
            fo(o.first_rl1_t),
            fo(o.first_brake_t),
            fo(o.rl1_rel_onset_s),
            fo(o.brake_rel_onset_s),
            f(o.max_kappa2),
            f(o.gap_err_max_m),
            f(o.v_end),
            quote(r.driver.as_deref().unwrap_or("")),
            match r.thresholds {
                ThresholdsSource::Driver => "driver",
                ThresholdsSource::Population => "population",
            }
            .to_string(),
        ];
        s.push_str(&fields.join(","));
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::model::EventKind;
    use crate::replay::sim::RunOutcome;

    fn row(trip: &str, id: u32, label: Label, sys: System, hit: Option<f64>, max_rl: u8) -> ReplayRow {
        ReplayRow {
            trip: trip.into(),
            event_id: id,
            kind: EventKind::CarFollowing,
            label,
            variant: Variant::Distracted,
            system: sys,
            t0: 0.0,
            onset_t: None,
            lead_recon_err_m: 0.0,
            driver: None,
            thresholds: ThresholdsSource::Population,
            outcome: RunOutcome {
                sim_s: 1.0,
                collision: hit.is_some(),
                collision_t: hit.map(|_| 1.0),
                impact_speed: hit,
                min_gap: 0.0,
                min_ttc: f64::INFINITY,
                min_tm: 1.0,
                peak_decel: 1.0,
                peak_jerk: 0.0,
                max_rl,
                time_at_rl: [1.0, 0.0, 0.0, 0.0],
                first_rl1_t: None,
                first_brake_t: None,
                rl1_rel_onset_s: None,
                brake_rel_onset_s: None,
                max_kappa2: 0.0,
                gap_err_max_m: 0.0,
                v_end: 1.0,
            },
        }
    }

    #[test]
    fn counts_avoided_new_and_reduction() {
        use Label::*;
        let rows = vec![
            row("a", 1, Dangerous, System::Off, Some(10.0), 3),
            row("a", 1, Dangerous, System::On, None, 3),
            row("a", 2, Dangerous, System::Off, Some(6.0), 3),
            row("a", 2, Dangerous, System::On, Some(2.0), 3),
            row("a", 3, Normal, System::Off, None, 1),
            row("a", 3, Normal, System::On, None, 2),
            row("b", 1, Normal, System::Off, None, 0),
            row("b", 1, Normal, System::On, Some(1.0), 0),
        ];
        let s = summarise(&rows, &[], &[Variant::Distracted]);
        assert_eq!(s.events_replayed, 4);
        let d = &s.variants[0].dangerous;
        assert_eq!((d.collisions_off, d.collisions_on, d.avoided), (2, 1, 1));
        assert_eq!(d.avoided_rate, Some(0.5));
        // Δv = 10 and 4 ⇒ mean 7; relative 1 − 2/16.
        assert_eq!(d.impact_speed_reduction_mean, Some(7.0));
        assert_eq!(d.impact_speed_reduction_rel, Some(1.0 - 2.0 / 16.0));
        let n = &s.variants[0].normal;
        assert_eq!((n.events, n.beyond_rl1, n.new_collisions), (2, 1, 1));
        assert_eq!(n.beyond_rl1_rate, Some(0.5));
        let csv = to_csv(&rows);
        assert_eq!(csv.lines().count(), 9);
        assert_eq!(csv.lines().next().map(|l| l.split(',').count()), Some(CSV_HEADER.split(',').count()));
        assert!(csv.lines().nth(1).is_some_and(|l| l.starts_with("a,1,car_following,dangerous,distracted,off,")));
    }
}
