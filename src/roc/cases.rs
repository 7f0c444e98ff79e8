//! The ROC's cases: car-following events with a series, each scored over its **alarm window** of
//! `alarm_window_s` (15 s), the same length for every case of the main ROC (docs/statistics.md "Equal alarm
//! exposure").
//!
//! - A case with an onset (a dangerous braking, or a light braking labelled normal) is scored over the
//!   `alarm_window_s` before its onset less the minimum warning lead `min_lead_s`, [onset − w, onset − lead]: a
//!   warning at or after the driver's braking is worthless, and one that leaves the driver less than a brake
//!   reaction time is too late to help (docs/statistics.md "ROC (Fig. 13)", its warning lead).
//! - A normal window without onset (20 s of calm following) is scored over its **first** `alarm_window_s` less
//!   the same lead, [start, start + w − lead], so every case is scored over w − lead seconds: a normal window may
//!   end where a braking event's window begins, so its last seconds can belong to the approach of the next
//!   braking; the first 15 s stay `normal_window_s − alarm_window_s` = 5 s away from it.
//!
//! The exposure available to a case ([`available_exposure_s`], the one definition) is measured from its first
//! sample: onset − max(t_start, first series time) with an onset, min(t_end, last series time) − max(t_start,
//! first series time) without. Event windows start at the first sample at or after onset − 15 s, so a case whose
//! exposure falls short of `alarm_window_s` by less than one sample interval has the full window; the slack is
//! [`FULL_WINDOW_SLACK_INTERVALS`] × the series' median interval, since a jittered log's intervals vary around
//! their median (synth's by up to ±40 %). A case with less (a braking window clipped by the previous braking or the episode start — dense
//! traffic, so dropping it is not neutral) is left out of the main ROC, counted and listed, and scored over what
//! it has in the all-cases ROC reported beside it.

use crate::events::{Event, EventKind, EventSeries, EventTables, Label};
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

/// The alarm window of case `e` for a window length `window_s` and a minimum warning lead `min_lead_s` (module
/// docs): [onset − w, onset − lead] with an onset, [start, start + w − lead] without, so every full case is scored
/// over the same w − lead seconds; a short case gets the exposure it has, less the lead.
pub fn alarm_window(e: &Event, s: &EventSeries, window_s: f64, min_lead_s: f64) -> AlarmWindow {
    let exposure_s = available_exposure_s(e, s);
    // Event windows start at the first sample at or after onset − pre_onset_s, so an unclipped one has up to one
    // sample interval less than the nominal length: that much is full exposure.
    let full = exposure_s >= window_s - FULL_WINDOW_SLACK_INTERVALS * median_interval_s(s) - EXPOSURE_TOL_S;
    let len = if full { window_s } else { exposure_s.max(0.0) };
    let lead = min_lead_s.clamp(0.0, len);
    match e.onset_t {
        Some(onset) => AlarmWindow { start: onset - len, end: onset - lead, exposure_s, full },
        None => {
            let start = e.t_start.max(s.t.first().copied().unwrap_or(e.t_start));
            AlarmWindow { start, end: start + len - lead, exposure_s, full }
        }
    }
}

/// The lead state of series sample `i`: a NaN gap is no lead, a gap > 0 a lead, a finite gap ≤ 0 an overlap
/// (extract keeps a lead whose gap closes to ≤ 0 only while it overlaps the ego, docs/events.md), scored as
/// TTC = THW = 0, TM = −∞ and RL3 by `takeover::risk`.
pub(crate) fn lead_at(s: &EventSeries, i: usize) -> Lead {
    Lead::from_gap(s.gap[i])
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
}

impl Prepared<'_> {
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

/// The cases of the event tables, in (trip, event_id) order.
pub(crate) struct Cases<'a> {
    /// Dangerous cases with the full alarm window (positives of the main ROC).
    pub dangerous: Vec<Prepared<'a>>,
    /// Normal cases with the full alarm window (negatives of the main ROC).
    pub normal: Vec<Prepared<'a>>,
    /// Dangerous cases with less exposure (all-cases ROC only).
    pub short_dangerous: Vec<Prepared<'a>>,
    /// Normal cases with less exposure.
    pub short_normal: Vec<Prepared<'a>>,
    /// Ambiguous car-following events (excluded).
    pub ambiguous: usize,
    /// Dangerous events without onset (excluded).
    pub dangerous_without_onset: usize,
    /// Car-following events without a series (excluded).
    pub without_series: usize,
    /// Left out for an implausible value: (trip, event, why).
    pub skipped: Vec<(String, u32, String)>,
}

/// Splits the car-following events with a series into dangerous and normal cases, each with its alarm window of
/// `window_s` (module docs), full-length ones apart from short ones; ambiguous events, dangerous ones without
/// onset and events without a series are counted and left out, events with an implausible value are returned
/// with the reason.
pub(crate) fn prepare(tables: &EventTables, window_s: f64, min_lead_s: f64) -> Cases<'_> {
    let series: HashMap<(&str, u32), &EventSeries> =
        tables.series.iter().map(|s| ((s.trip.as_str(), s.event_id), s)).collect();
    let mut c = Cases {
        dangerous: Vec::new(),
        normal: Vec::new(),
        short_dangerous: Vec::new(),
        short_normal: Vec::new(),
        ambiguous: 0,
        dangerous_without_onset: 0,
        without_series: 0,
        skipped: Vec::new(),
    };
    let mut events: Vec<&Event> = tables.events.iter().filter(|e| e.kind == EventKind::CarFollowing).collect();
    events.sort_by(|a, b| a.trip.cmp(&b.trip).then(a.event_id.cmp(&b.event_id)));
    for e in events {
        if e.label == Label::Ambiguous {
            c.ambiguous += 1;
            continue;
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
        let window = alarm_window(e, s, window_s, min_lead_s);
        let lo = s.t[..n].partition_point(|&t| t < window.start - EXPOSURE_TOL_S);
        let hi = s.t[..n].partition_point(|&t| t <= window.end + EXPOSURE_TOL_S).max(lo);
        if let Some(why) = implausible(e, s, lo, hi) {
            c.skipped.push((e.trip.clone(), e.event_id, why));
            continue;
        }
        let p = Prepared { event: e, series: s, lo, hi, window };
        match (e.label == Label::Dangerous, window.full) {
            (true, true) => c.dangerous.push(p),
            (false, true) => c.normal.push(p),
            (true, false) => c.short_dangerous.push(p),
            (false, false) => c.short_normal.push(p),
        }
    }
    c
}
