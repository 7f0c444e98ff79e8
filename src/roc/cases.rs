//! The ROC's cases: car-following events with a series, each scored over its **alarm window** of
//! `alarm_window_s` (15 s) less the minimum warning lead `min_lead_s`, the same length for every case
//! (docs/statistics.md "Equal alarm exposure").
//!
//! - A case with an onset (a dangerous braking, a light braking labelled normal, or a moderate braking of the
//!   0.25–0.4 g band labelled ambiguous) is scored over the `alarm_window_s` before its onset less the minimum
//!   warning lead `min_lead_s`, [onset − w, onset − lead]: a warning at or after the driver's braking is
//!   worthless, and one that leaves the driver less than a brake reaction time is too late to help
//!   (docs/statistics.md "ROC (Fig. 13)", its warning lead).
//! - A normal window without onset (20 s of calm following) is scored over an `alarm_window_s` stretch at a
//!   **random offset** inside it, [start + o, start + o + w − lead] with o uniform in [0, exposure − w], drawn
//!   per case from a stable hash of (trip, event id) and the seed (`[roc] fold_seed`, `roc --seed`)
//!   ([`offset_fraction`]): the same for any `--jobs` and any case order. Its end may adjoin the approach of the
//!   next braking (docs/statistics.md "Negatives in strata": the first 15 s were the easiest part).
//!
//! The negatives come in strata ([`Stratum`], docs/statistics.md "Negatives in strata"): calm following (the
//! main ROC's negatives, the paper's), light braking, moderate braking, and all of them.
//!
//! The exposure available to a case ([`available_exposure_s`], the one definition) is measured from its first
//! sample: onset − max(t_start, first series time) with an onset, min(t_end, last series time) − max(t_start,
//! first series time) without. Event windows start at the first sample at or after onset − 15 s, so a case whose
//! exposure falls short of `alarm_window_s` by less than one sample interval has the full window; the slack is
//! [`FULL_WINDOW_SLACK_INTERVALS`] × the series' median interval, since a jittered log's intervals vary around
//! their median (synth's by up to ±40 %). A case with less (a braking window clipped by the previous braking or the episode start — dense
//! traffic, so dropping it is not neutral) is left out of the main ROC, counted and listed, and scored over what
//! it has in the all-cases ROC reported beside it.
//!
//! The lead state of a sample follows the controller's overlap rule ([`effective_leads`]): a gap closed to ≤ 0
//! counts as an overlap (RL3, TTC = 0) only once the overlap readings have lasted `overlap_confirm_s`, the
//! controller's setting (`[replay.controller] overlap_confirm_s`, default
//! `takeover::longitudinal::DEFAULT_OVERLAP_CONFIRM_S`); until then the last gap reading is held.

use super::strata::Stratum;
use crate::events::{Event, EventKind, EventSeries, EventSettings, EventTables, Label};
use std::collections::HashMap;
use takeover::risk::Lead;

/// A case short of `alarm_window_s` by less than this many median sample intervals has the full window: its
/// window starts at the first sample at or after onset − `alarm_window_s`, so it falls short by less than the
/// interval before that sample, and a jittered log's intervals reach 1.4 × the median (synth's ego clock: ±20 %
/// per sample). A case clipped by a previous braking or the episode start falls short by seconds.
pub const FULL_WINDOW_SLACK_INTERVALS: f64 = 1.5;
/// Slack of the alarm-window comparisons, s (sample times are decimal fractions of a second).
pub const EXPOSURE_TOL_S: f64 = 1e-6;
/// Largest |speed| of a series sample the ROC uses, m/s (as replay's `MAX_REPLAY_SPEED_MPS`).
pub const MAX_ROC_SPEED_MPS: f64 = 1000.0;
/// Largest |gap| of a series sample the ROC uses, m (as replay's `MAX_REPLAY_GAP_M`).
pub const MAX_ROC_GAP_M: f64 = 10_000.0;

/// The exposure available to case `e` before the end of its alarm window, s (module docs). The one place that
/// defines it: an event table column with the same meaning would replace this body.
pub fn available_exposure_s(e: &Event, s: &EventSeries) -> f64 {
    let (Some(&first), Some(&last)) = (s.t.first(), s.t.last()) else { return 0.0 };
    let start = e.t_start.max(first);
    match e.onset_t {
        Some(onset) => onset - start,
        None => e.t_end.min(last) - start,
    }
}

/// Median sample interval of a series, s (0 with fewer than 2 samples; NaN times ignored).
pub fn median_interval_s(s: &EventSeries) -> f64 {
    let mut d: Vec<f64> = s.t.windows(2).map(|w| w[1] - w[0]).filter(|x| x.is_finite() && *x > 0.0).collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// The alarm window of a case: [start, end] in trip time and whether it has the full length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlarmWindow {
    /// First time scored, s.
    pub start: f64,
    /// Last time scored, s (`min_lead_s` before the onset for a case with an onset).
    pub end: f64,
    /// The exposure available, s ([`available_exposure_s`]).
    pub exposure_s: f64,
    /// Whether `exposure_s` ≥ `alarm_window_s` up to [`FULL_WINDOW_SLACK_INTERVALS`] sample intervals (the case
    /// enters the main ROC).
    pub full: bool,
}

/// The offset fraction u ∈ [0, 1) of a calm-following case's scored stretch (module docs): SplitMix64 of the
/// FNV-1a hash of the trip id, the event id and `seed`, so it depends on nothing but the case and the seed (not on
/// the order of the cases or the threads).
pub fn offset_fraction(trip: &str, event_id: u32, seed: u64) -> f64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in trip.bytes().chain([0xff]).chain(event_id.to_le_bytes()).chain(seed.to_le_bytes()) {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    // SplitMix64 finaliser: spreads the FNV state over all bits.
    let mut z = h.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// The alarm window of case `e` for a window length `window_s` and a minimum warning lead `min_lead_s` (module
/// docs): [onset − w, onset − lead] with an onset; without one, the w-second stretch at offset
/// o = u·(exposure − w) into the window (u = [`offset_fraction`] of the case and `seed`), less the lead, so every
/// full case is scored over the same w − lead seconds; a short case gets the exposure it has, less the lead.
pub fn alarm_window(e: &Event, s: &EventSeries, window_s: f64, min_lead_s: f64, seed: u64) -> AlarmWindow {
    let exposure_s = available_exposure_s(e, s);
    // Event windows start at the first sample at or after onset − pre_onset_s, so an unclipped one has up to one
    // sample interval less than the nominal length: that much is full exposure.
    let full = exposure_s >= window_s - FULL_WINDOW_SLACK_INTERVALS * median_interval_s(s) - EXPOSURE_TOL_S;
    let len = if full { window_s } else { exposure_s.max(0.0) };
    let lead = min_lead_s.clamp(0.0, len);
    match e.onset_t {
        Some(onset) => AlarmWindow { start: onset - len, end: onset - lead, exposure_s, full },
        None => {
            let first = e.t_start.max(s.t.first().copied().unwrap_or(e.t_start));
            let room = (exposure_s - len).max(0.0);
            let start = first + offset_fraction(&e.trip, e.event_id, seed) * room;
            AlarmWindow { start, end: start + len - lead, exposure_s, full }
        }
    }
}

/// The lead state and lead speed acted on at each sample `0..hi` of `s` under the controller's overlap rule
/// (`takeover::LongitudinalController`, module docs): a NaN gap (or a target behind the ego) is no lead, a
/// positive gap a lead; a finite gap ≤ 0 ([`Lead::from_gap`]) is an overlap — TTC = THW = 0, TM = −∞, RL3 — only once
/// the overlap readings on consecutive samples span `overlap_confirm_s`; before that the last gap reading and its
/// lead speed are held (no lead if there was none), so an overlap shorter than `overlap_confirm_s` never fires.
pub(crate) fn effective_leads(s: &EventSeries, hi: usize, overlap_confirm_s: f64) -> Vec<(Lead, f64)> {
    let (mut since, mut last): (Option<f64>, Option<(f64, f64)>) = (None, None);
    (0..hi)
        .map(|i| match Lead::from_gap(s.gap[i]) {
            Lead::None => {
                since = None;
                (Lead::None, s.v_host[i])
            }
            Lead::Gap(d) => {
                since = None;
                last = Some((d, s.v_target[i]));
                (Lead::Gap(d), s.v_target[i])
            }
            Lead::Overlap => {
                let t0 = *since.get_or_insert(s.t[i]);
                // As the controller's overlap_span: rounded to 1e-9 s.
                if ((s.t[i] - t0) * 1e9).round() / 1e9 >= overlap_confirm_s {
                    (Lead::Overlap, s.v_target[i])
                } else {
                    last.map_or((Lead::None, s.v_host[i]), |(d, v)| (Lead::Gap(d), v))
                }
            }
        })
        .collect()
}

/// One case prepared for the detectors: its alarm window of samples.
pub(crate) struct Prepared<'a> {
    pub event: &'a Event,
    pub series: &'a EventSeries,
    /// Samples [lo, hi) inside the alarm window.
    pub lo: usize,
    pub hi: usize,
    /// The window.
    pub window: AlarmWindow,
    /// Lead state and lead speed acted on at samples `lo..hi` ([`effective_leads`]).
    leads: Vec<(Lead, f64)>,
}

impl Prepared<'_> {
    /// The lead state and lead speed acted on at sample `i` (in `lo..hi`; [`effective_leads`]).
    pub fn lead(&self, i: usize) -> (Lead, f64) {
        self.leads[i - self.lo]
    }
    pub fn samples(&self) -> impl Iterator<Item = usize> + '_ {
        self.lo..self.hi
    }
    /// Minimum of a per-sample measure over the window (NaN ignored; +∞ when none).
    pub fn min_of(&self, f: impl Fn(usize) -> f64) -> f64 {
        self.samples().map(f).filter(|x| !x.is_nan()).fold(f64::INFINITY, f64::min)
    }
    /// First time in the window at which `alarm` holds.
    pub fn first_alarm(&self, alarm: impl Fn(usize) -> bool) -> Option<f64> {
        self.samples().find(|&i| alarm(i)).map(|i| self.series.t[i])
    }
    /// Time spanned by the samples scored, s (last − first; 0 with fewer than 2).
    pub fn sample_span_s(&self) -> f64 {
        if self.hi > self.lo + 1 { self.series.t[self.hi - 1] - self.series.t[self.lo] } else { 0.0 }
    }
}

/// Why event `e` cannot enter the ROC: a non-finite start or onset time, or a sample of its alarm window
/// (`lo..hi` of `s`) with a non-finite time, an infinite gap or speed, or one beyond the limits above — values a
/// hand-edited or foreign event set may hold, which would make the event's scores meaningless; `None` for a
/// usable event. A NaN gap or speed is a sample without a measurement (extract writes them where the lead is not
/// seen); the detectors pass over it, so it is kept.
fn implausible(e: &Event, s: &EventSeries, lo: usize, hi: usize) -> Option<String> {
    use crate::format::Num;
    if !e.t_start.is_finite() || e.onset_t.is_some_and(|t| !t.is_finite()) {
        return Some(format!("t_start = {}, onset_t = {:?} in events.parquet: not finite", e.t_start, e.onset_t));
    }
    for i in lo..hi {
        let checks = [
            ("t", if s.t[i].is_nan() { f64::INFINITY } else { s.t[i] }, f64::MAX, "s"),
            ("gap", s.gap[i], MAX_ROC_GAP_M, "m"),
            ("v_host", s.v_host[i], MAX_ROC_SPEED_MPS, "m/s"),
            ("v_target", s.v_target[i], MAX_ROC_SPEED_MPS, "m/s"),
        ];
        let bad = |x: f64, max: f64| !x.is_nan() && (x.is_infinite() || x.abs() > max);
        if let Some((name, x, max, unit)) = checks.iter().find(|(_, x, max, _)| bad(*x, *max)) {
            let why = if x.is_finite() {
                format!("is not plausible (|{name}| <= {} {unit})", Num(*max))
            } else {
                "is not finite".to_string()
            };
            return Some(format!("series.parquet sample {i}: {name} = {} {unit} {why}", Num(*x)));
        }
    }
    None
}

/// What decides a case beyond the `[roc]` settings: the moderate-braking band and the overlap rule, each read
/// from the setting it belongs to ([`CaseRules::new`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseRules {
    /// Peak deceleration band (m/s², positive) of the moderate-braking stratum: above `[events]
    /// normal_max_decel_g`, below `[events] dangerous_decel_g` (0.25–0.4 g by default).
    pub moderate_band_mps2: (f64, f64),
    /// How long an overlap must last before it counts, s: the controller's `overlap_confirm_s`.
    pub overlap_confirm_s: f64,
}

impl CaseRules {
    /// The rules of the event settings (the label thresholds) and the controller settings (`[replay.controller]`).
    pub fn new(events: &EventSettings, controller: &takeover::LongitudinalSettings) -> Self {
        Self {
            moderate_band_mps2: (events.normal_max_decel_mps2(), events.dangerous_decel_mps2()),
            overlap_confirm_s: controller.overlap_confirm_s,
        }
    }
}

impl Default for CaseRules {
    /// The default event and controller settings (overlap: `takeover::longitudinal::DEFAULT_OVERLAP_CONFIRM_S`).
    fn default() -> Self {
        Self::new(&EventSettings::default(), &takeover::LongitudinalSettings::default())
    }
}

/// The cases of the event tables, in (trip, event_id) order.
pub(crate) struct Cases<'a> {
    /// Dangerous cases with the full alarm window (positives of the main ROC).
    pub dangerous: Vec<Prepared<'a>>,
    /// Calm-following cases (normal, no onset) with the full alarm window: the main ROC's negatives.
    pub normal: Vec<Prepared<'a>>,
    /// Dangerous cases with less exposure (all-cases ROC only).
    pub short_dangerous: Vec<Prepared<'a>>,
    /// Calm-following cases with less exposure (all-cases ROC only).
    pub short_normal: Vec<Prepared<'a>>,
    /// Light-braking approaches (normal with an onset) with the full alarm window (stratum `light_braking`).
    pub light: Vec<Prepared<'a>>,
    /// Light-braking approaches with less exposure (left out of the strata).
    pub short_light: Vec<Prepared<'a>>,
    /// Moderate brakings (ambiguous with an onset, peak deceleration inside `moderate_band_mps2`) with the full
    /// alarm window (stratum `moderate_braking`).
    pub moderate: Vec<Prepared<'a>>,
    /// Moderate brakings with less exposure (left out of the strata).
    pub short_moderate: Vec<Prepared<'a>>,
    /// Ambiguous car-following events (excluded from the main ROC; those of the band are a stratum).
    pub ambiguous: usize,
    /// Dangerous events without onset (excluded).
    pub dangerous_without_onset: usize,
    /// Car-following events without a series (excluded).
    pub without_series: usize,
    /// Left out for an implausible value: (trip, event, why).
    pub skipped: Vec<(String, u32, String)>,
}

/// The stratum of a car-following event that is not labelled dangerous, or `None` when it is in none (an
/// ambiguous event outside the moderate band or without onset: ADAS, a demoted braking, a deceleration outside a
/// braking phase).
fn stratum_of(e: &Event, rules: &CaseRules) -> Option<Stratum> {
    let (lo, hi) = rules.moderate_band_mps2;
    match (e.label, e.onset_t) {
        (Label::Normal, None) => Some(Stratum::CalmFollowing),
        (Label::Normal, Some(_)) => Some(Stratum::LightBraking),
        (Label::Ambiguous, Some(_)) if e.peak_decel > lo && e.peak_decel < hi => Some(Stratum::ModerateBraking),
        _ => None,
    }
}

/// Splits the car-following events with a series into dangerous cases and the negatives' strata, each with its
/// alarm window (module docs; `settings.alarm_window_s`, `min_lead_s`, the calm-following offsets seeded by
/// `fold_seed`), full-length ones apart from short ones, and each case's lead states under the overlap rule of
/// `rules`; other ambiguous events, dangerous ones without onset and events without a series are counted and
/// left out, events with an implausible value are returned with the reason.
pub(crate) fn prepare<'a>(tables: &'a EventTables, settings: &super::RocSettings, rules: &CaseRules) -> Cases<'a> {
    let series: HashMap<(&str, u32), &EventSeries> =
        tables.series.iter().map(|s| ((s.trip.as_str(), s.event_id), s)).collect();
    let mut c = Cases {
        dangerous: Vec::new(),
        normal: Vec::new(),
        short_dangerous: Vec::new(),
        short_normal: Vec::new(),
        light: Vec::new(),
        short_light: Vec::new(),
        moderate: Vec::new(),
        short_moderate: Vec::new(),
        ambiguous: 0,
        dangerous_without_onset: 0,
        without_series: 0,
        skipped: Vec::new(),
    };
    let mut events: Vec<&Event> = tables.events.iter().filter(|e| e.kind == EventKind::CarFollowing).collect();
    events.sort_by(|a, b| a.trip.cmp(&b.trip).then(a.event_id.cmp(&b.event_id)));
    for e in events {
        let stratum = stratum_of(e, rules);
        if e.label == Label::Ambiguous {
            c.ambiguous += 1;
            if stratum.is_none() {
                continue;
            }
        }
        let Some(s) = series.get(&(e.trip.as_str(), e.event_id)).copied() else {
            c.without_series += 1;
            continue;
        };
        if e.label == Label::Dangerous && e.onset_t.is_none() {
            c.dangerous_without_onset += 1;
            continue;
        }
        let n = s.t.len().min(s.gap.len()).min(s.v_host.len()).min(s.v_target.len());
        let window = alarm_window(e, s, settings.alarm_window_s, settings.min_lead_s, settings.fold_seed);
        let lo = s.t[..n].partition_point(|&t| t < window.start - EXPOSURE_TOL_S);
        let hi = s.t[..n].partition_point(|&t| t <= window.end + EXPOSURE_TOL_S).max(lo);
        if let Some(why) = implausible(e, s, lo, hi) {
            c.skipped.push((e.trip.clone(), e.event_id, why));
            continue;
        }
        let leads = effective_leads(s, hi, rules.overlap_confirm_s).split_off(lo);
        let p = Prepared { event: e, series: s, lo, hi, window, leads };
        let (full, short) = match stratum {
            None => (&mut c.dangerous, &mut c.short_dangerous),
            Some(Stratum::CalmFollowing) => (&mut c.normal, &mut c.short_normal),
            Some(Stratum::LightBraking) => (&mut c.light, &mut c.short_light),
            Some(_) => (&mut c.moderate, &mut c.short_moderate),
        };
        if window.full { full.push(p) } else { short.push(p) }
    }
    c
}
