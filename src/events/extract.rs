//! [`extract_trip`]: one trip in, its events, onsets and series out (pure); [`merge`]: many trips into the event
//! tables, sorted by (trip, event_id) so the result does not depend on the order trips finished in.

use super::align::{self, TimeProblem};
use super::car_following::{episodes, phases_within, windows};
use super::lead::LeadSegment;
use super::measures::{SeriesInput, minima, sample_at, series};
use super::model::{Event, EventKind, EventSeries, EventTables, Label, Onset};
use super::onset::{BrakingPhase, derive_accel, phases_from_accel, phases_from_brake, smooth};
use super::{EventSettings, cut_in, ego_lane, label, lead};
use crate::ingest::{IngestSettings, Trip};

/// Why a trip could not be processed. Messages name trip, channel, column and row.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EventError {
    /// The ego channel has no rows.
    #[error("trip `{trip}`: channel ego is empty; nothing to extract")]
    EmptyEgo {
        /// Trip id.
        trip: String,
    },
    /// A column's length differs from its channel's time column.
    #[error("trip `{trip}`: channel {channel}, column `{column}` has {len} rows but `t` has {expected}")]
    ColumnLength {
        /// Trip id.
        trip: String,
        /// Channel.
        channel: &'static str,
        /// Column.
        column: &'static str,
        /// Its length.
        len: usize,
        /// Length of `t`.
        expected: usize,
    },
    /// Time is not finite or goes backwards (ego and lanes must strictly increase; targets must not decrease).
    #[error("trip `{trip}`: channel {channel}, row {row}: time {t} after {t_prev} ({what}); the trip is skipped")]
    Time {
        /// Trip id.
        trip: String,
        /// Channel.
        channel: &'static str,
        /// 1-based data row (as `validate` counts).
        row: usize,
        /// Previous time.
        t_prev: f64,
        /// This time.
        t: f64,
        /// Description.
        what: &'static str,
    },
}

/// What one trip produced.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TripEvents {
    /// Trip id.
    pub trip: String,
    /// Events, by event_id.
    pub events: Vec<Event>,
    /// Onsets of events, by event_id.
    pub onsets: Vec<Onset>,
    /// Series of events, by event_id.
    pub series: Vec<EventSeries>,
    /// Problems that did not stop the trip (each names trip and channel).
    pub warnings: Vec<String>,
    /// Samples over all channels.
    pub samples: usize,
    /// Whether the default lane was used throughout (no lane samples).
    pub default_lane: bool,
    /// The ego's own lane changes (never cut-ins), in time order.
    pub ego_lane_changes: Vec<ego_lane::EgoLaneChange>,
}

/// Nominal sample period: median step of the first (up to) 1000 steps; 0.1 s with fewer than 2 samples.
pub fn nominal_dt(t: &[f64]) -> f64 {
    let mut d: Vec<f64> = t.windows(2).take(1000).map(|w| w[1] - w[0]).filter(|x| x.is_finite() && *x > 0.0).collect();
    if d.is_empty() {
        return 0.1;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

fn check_len<T>(
    trip: &str,
    channel: &'static str,
    column: &'static str,
    col: Option<&[T]>,
    n: usize,
) -> Result<(), EventError> {
    match col {
        Some(c) if c.len() != n => {
            Err(EventError::ColumnLength { trip: trip.to_string(), channel, column, len: c.len(), expected: n })
        }
        _ => Ok(()),
    }
}

fn time_err<'a>(trip: &'a str, channel: &'static str, strict: bool) -> impl Fn(TimeProblem) -> EventError + 'a {
    move |p| EventError::Time {
        trip: trip.to_string(),
        channel,
        row: p.row + 1,
        t_prev: p.t_prev,
        t: p.t,
        what: if !p.t.is_finite() {
            "not a finite number"
        } else if p.t < p.t_prev {
            "time goes backwards"
        } else if strict {
            "repeated time stamp"
        } else {
            "time goes backwards"
        },
    }
}

fn validate(trip: &Trip) -> Result<(), EventError> {
    let id = trip.meta.id.as_str();
    let e = &trip.ego;
    let n = e.t.len();
    if n == 0 {
        return Err(EventError::EmptyEgo { trip: id.to_string() });
    }
    check_len(id, "ego", "speed", Some(e.speed.as_slice()), n)?;
    check_len(id, "ego", "accel", e.accel.as_deref(), n)?;
    check_len(id, "ego", "brake", e.brake.as_deref(), n)?;
    check_len(id, "ego", "adas", e.adas.as_deref(), n)?;
    align::check_time(&e.t, true).map_err(time_err(id, "ego", true))?;
    let g = &trip.targets;
    let m = g.t.len();
    check_len(id, "targets", "id", Some(g.id.as_slice()), m)?;
    check_len(id, "targets", "dx", Some(g.dx.as_slice()), m)?;
    check_len(id, "targets", "dy", Some(g.dy.as_slice()), m)?;
    check_len(id, "targets", "vx_rel", Some(g.vx_rel.as_slice()), m)?;
    check_len(id, "targets", "width", g.width.as_deref(), m)?;
    align::check_time(&g.t, false).map_err(time_err(id, "targets", false))?;
    if let Some(l) = &trip.lanes {
        let k = l.t.len();
        check_len(id, "lanes", "left", Some(l.left.as_slice()), k)?;
        check_len(id, "lanes", "right", Some(l.right.as_slice()), k)?;
        align::check_time(&l.t, true).map_err(time_err(id, "lanes", true))?;
    }
    Ok(())
}

struct Draft {
    kind: EventKind,
    first: usize,
    last: usize,
    lead_id: i64,
    rows: Vec<Option<usize>>,
    crossing_t: Option<f64>,
    entry_t: Option<f64>,
    truncated: Option<&'static str>,
    /// The braking phases that label the event (a braking event: its own; a cut-in: all in its window).
    phases: Vec<BrakingPhase>,
    /// The onset reported for the event.
    chosen: Option<BrakingPhase>,
}

/// The cut-in `c` ends at most `cut_in_post_s` after its crossing; the rest of its rows (the cutting car
/// followed as the lead) goes back to car following.
fn bound_cut_in(t: &[f64], c: &mut cut_in::CutIn, s: &EventSettings) -> Option<LeadSegment> {
    let limit = c.crossing_t + s.cut_in_post_s;
    let keep = t[c.first..=c.last].partition_point(|&x| x <= limit + align::TIME_EPS);
    if keep == 0 || keep > c.last - c.first {
        return None;
    }
    let rest = c.rows.split_off(keep);
    let first = c.first + keep;
    let (last, first_id) = (c.last, c.id);
    c.last = first - 1;
    if rest.iter().any(Option::is_some) {
        Some(LeadSegment { first, last, first_id, rows: rest, id_switches: 0 })
    } else {
        None
    }
}

/// What every per-trip analysis starts from, after the trip is checked ([`validate`]): the nominal ego step, the
/// smoothed ego acceleration (the `accel` column, or derived from speed) and the per-sample ADAS flag.
pub(super) struct EgoBasics {
    /// Nominal sample period, s ([`nominal_dt`]).
    pub dt: f64,
    /// Smoothed ego acceleration, m/s².
    pub a_s: Vec<f64>,
    /// ADAS active per ego sample (all false without the column).
    pub adas: Vec<bool>,
}

/// Checks `trip` and computes its [`EgoBasics`] (shared by [`extract_trip`] and
/// [`super::following::following_series`]).
pub(super) fn ego_basics(trip: &Trip, s: &EventSettings) -> Result<EgoBasics, EventError> {
    validate(trip)?;
    let ego = &trip.ego;
    let t = ego.t.as_slice();
    let accel = match &ego.accel {
        Some(a) => a.clone(),
        None => derive_accel(t, &ego.speed),
    };
    let a_s = smooth(t, &accel, s.accel_smoothing_s);
    let adas = ego.adas.clone().unwrap_or_else(|| vec![false; t.len()]);
    Ok(EgoBasics { dt: nominal_dt(t), a_s, adas })
}

/// Extract the events of one trip (pure; see the module docs of [`crate::events`]).
pub fn extract_trip(trip: &Trip, settings: &EventSettings, ingest: &IngestSettings) -> Result<TripEvents, EventError> {
    let EgoBasics { dt, a_s, adas } = ego_basics(trip, settings)?;
    let s = settings;
    let id = trip.meta.id.clone();
    let ego = &trip.ego;
    let t = ego.t.as_slice();
    let mut warnings = Vec::new();
    let phases = match &ego.brake {
        Some(b) => phases_from_brake(t, b, &a_s, s),
        None => phases_from_accel(t, &a_s, s),
    };
    if trip.targets.is_empty() {
        warnings.push(format!("trip `{id}`: channel targets is empty; no events can be found"));
    }
    let lanes = trip.lanes.as_ref().map(|l| (l.t.as_slice(), l.left.as_slice(), l.right.as_slice()));
    if trip.lanes.as_ref().is_some_and(|l| l.t.is_empty()) {
        warnings.push(format!("trip `{id}`: channel lanes is empty; the default lane is used"));
    }
    let al = align::align(t, &trip.targets.t, lanes, ingest.align_tolerance_s, ingest.default_lane_width_m);

    let segs = lead::segments(t, dt, &al, &trip.targets, &adas, s);
    let motion = ego_lane::EgoMotion::new(ego, &al, &trip.targets, s);
    let ego_changes = ego_lane::detect(t, &al, &trip.targets, &motion, s);
    let ego_side = cut_in::Ego { changes: &ego_changes, motion: &motion };
    let (mut cuts, refused) = cut_in::detect(t, dt, &al, &trip.targets, &adas, ego_side, s);
    warnings.extend(refused.iter().map(|r| format!("trip `{id}`: {}", r.message())));
    let following = hand_leads_to_cut_ins(segs, &mut cuts, &trip.targets.id);
    let drafts = draft_events(t, &a_s, &phases, following, cuts, &trip.targets.id, s);

    let k = s.kinematics();
    let inp = SeriesInput { t, v: &ego.speed, a: &a_s, targets: &trip.targets, kinematics: &k };
    let mut out = TripEvents {
        trip: id.clone(),
        samples: trip.samples(),
        default_lane: al.measured_lane_samples == 0,
        ego_lane_changes: ego_changes,
        ..Default::default()
    };
    let ctx = EmitContext { trip: id.as_str(), inp: &inp, a_s: &a_s, adas: &adas, al: &al, targets: &trip.targets, s };
    for (num, d) in drafts.into_iter().enumerate() {
        let event_id = u32::try_from(num + 1).unwrap_or(u32::MAX);
        ctx.emit(d, event_id, &mut out, &mut warnings);
    }
    out.warnings = warnings;
    if let Some(d) = &trip.meta.driver {
        out.events.iter_mut().for_each(|e| e.driver = Some(d.clone()));
        out.onsets.iter_mut().for_each(|o| o.driver = Some(d.clone()));
    }
    Ok(out)
}

/// Lead segments that are a cutting-in target's following belong to the cut-in (they extend it); the part of
/// such a segment before the cut-in window, and every other segment, stay car-following candidates.
fn hand_leads_to_cut_ins(segs: Vec<LeadSegment>, cuts: &mut [cut_in::CutIn], target_id: &[i64]) -> Vec<LeadSegment> {
    let mut following = Vec::new();
    for mut g in segs {
        let owner = cuts.iter_mut().find(|c| {
            g.first <= c.last
                && g.last >= c.first
                && (c.first.max(g.first)..=c.last.min(g.last))
                    .any(|i| g.rows[i - g.first].is_some_and(|r| target_id[r] == c.id))
        });
        let Some(c) = owner else {
            following.push(g);
            continue;
        };
        if g.last > c.last {
            c.rows.extend_from_slice(&g.rows[c.last + 1 - g.first..]);
            c.last = g.last;
        }
        if g.first < c.first {
            g.rows.truncate(c.first - g.first);
            g.last = c.first - 1;
            following.push(g);
        }
    }
    following
}

/// The events of a trip before numbering: cut-ins (bounded by `cut_in_post_s`, the rest of their following
/// back to car following), then the braking events and normal windows of every episode (docs/events.md §4),
/// in order of start (then kind, then lead id).
fn draft_events(
    t: &[f64],
    a_s: &[f64],
    phases: &[BrakingPhase],
    mut following: Vec<LeadSegment>,
    mut cuts: Vec<cut_in::CutIn>,
    target_id: &[i64],
    s: &EventSettings,
) -> Vec<Draft> {
    let mut drafts = Vec::new();
    cuts.retain(|c| {
        !c.provisional || c.truncated.is_some() || t[c.last] - c.entry_t >= s.cut_in_min_in_lane_s - align::TIME_EPS
    });
    // Sample ranges [crossing − cut_in_pre_s, end] of the cut-ins: the brakings with their onset in one belong
    // to that cut-in only (never to a car-following event against the old lead).
    let mut busy = Vec::new();
    let first_cut = drafts.len();
    for mut c in cuts {
        following.extend(bound_cut_in(t, &mut c, s));
        let from = c.crossing_t - s.cut_in_pre_s;
        let phases_in = phases_within(phases, from, t[c.last]);
        busy.push((t.partition_point(|&x| x < from - align::TIME_EPS).min(c.first), c.last, !phases_in.is_empty()));
        drafts.push(Draft {
            kind: EventKind::CutIn,
            first: c.first,
            last: c.last,
            lead_id: c.id,
            // The driver's reaction is the first braking from cut_in_pre_s before the crossing on (Fig. 16).
            chosen: phases_in.first().copied(),
            phases: phases_in,
            rows: c.rows,
            crossing_t: Some(c.crossing_t),
            entry_t: Some(c.entry_t),
            truncated: c.truncated,
        });
    }
    one_onset_per_braking(&mut drafts[first_cut..]);
    for g in episodes(t, following, s) {
        for w in windows(t, a_s, (g.first, g.last), phases, &busy, s) {
            let rows = g.rows[w.first - g.first..=w.last - g.first].to_vec();
            // The track seen first in the window (the lead may have switched ids since the episode began).
            let lead_id = rows.iter().flatten().next().map_or(g.first_id, |&r| target_id[r]);
            drafts.push(Draft {
                kind: EventKind::CarFollowing,
                first: w.first,
                last: w.last,
                lead_id,
                rows,
                crossing_t: None,
                entry_t: None,
                truncated: None,
                phases: w.phase.into_iter().collect(),
                chosen: w.phase,
            });
        }
    }
    drafts.sort_by(|a, b| t[a.first].total_cmp(&t[b.first]).then(a.kind.cmp(&b.kind)).then(a.lead_id.cmp(&b.lead_id)));
    drafts
}

/// One braking is the onset of at most one cut-in: when the first braking of several cut-ins is the same, the
/// cut-in with the earliest crossing keeps it as its onset and the others have none; nor does that braking label
/// them (it was the reaction to the other car).
fn one_onset_per_braking(cuts: &mut [Draft]) {
    let mut order: Vec<usize> = (0..cuts.len()).collect();
    order.sort_by(|&a, &b| {
        let x = |k: usize| cuts[k].crossing_t.unwrap_or(f64::INFINITY);
        x(a).total_cmp(&x(b)).then(a.cmp(&b))
    });
    let mut taken: Vec<f64> = Vec::new();
    for k in order {
        let d = &mut cuts[k];
        if let Some(p) = d.chosen {
            if taken.contains(&p.onset_t) {
                d.chosen = None;
            } else {
                taken.push(p.onset_t);
            }
        }
    }
    for d in cuts.iter_mut() {
        let own = d.chosen.map(|p| p.onset_t);
        d.phases.retain(|p| Some(p.onset_t) == own || !taken.contains(&p.onset_t));
    }
}

/// What turning a draft into table rows needs.
struct EmitContext<'a> {
    trip: &'a str,
    inp: &'a SeriesInput<'a>,
    a_s: &'a [f64],
    adas: &'a [bool],
    al: &'a align::Alignment,
    targets: &'a crate::ingest::TargetChannel,
    s: &'a EventSettings,
}

impl EmitContext<'_> {
    /// The event, onset and series rows of one draft (measures, minima, label, lane section at onset).
    fn emit(&self, d: Draft, event_id: u32, out: &mut TripEvents, warnings: &mut Vec<String>) {
        let (s, id, t) = (self.s, self.trip, self.inp.t);
        let (t0, t1) = (t[d.first], t[d.last]);
        let chosen = d.chosen;
        let ser = series(self.inp, id, event_id, d.first, &d.rows);
        let (min_ttc, min_tm, min_thw) = minima(&ser, d.crossing_t.unwrap_or(t0));
        let peak_decel = self.a_s[d.first..=d.last].iter().filter(|x| x.is_finite()).fold(0.0_f64, |m, &x| m.max(-x));
        let adas_any = self.adas[d.first..=d.last].iter().any(|&x| x);
        let mut lab = label::label(&d.phases, peak_decel, adas_any, s);
        // The paper's case selection (off by default): a dangerous braking needs a small TTC as well.
        if lab == Label::Dangerous && s.dangerous_min_ttc_s.is_some_and(|x| min_ttc.is_nan() || min_ttc > x) {
            lab = Label::Ambiguous;
        }
        let (alarm_start_t, exposure_s) = exposure(t, d.first, d.last, chosen.map(|p| p.onset_t), s.alarm_window_s);
        let at_onset = chosen.and_then(|p| sample_at(&ser, p.onset_t, s.bridge_s));
        let section_at_onset = match (d.kind, at_onset) {
            // A cut-in cut by the record's edge is not used for Fig. 16's onset position.
            (EventKind::CutIn, _) if d.truncated.is_some() => None,
            (EventKind::CutIn, Some(j)) => {
                d.rows[j].map(|r| cut_in::section_at(self.al, self.targets, d.first + j, r, s).to_string())
            }
            _ => None,
        };
        if let (Some(p), Some(j)) = (chosen, at_onset) {
            out.onsets.push(Onset {
                trip: id.to_string(),
                event_id,
                label: lab,
                onset_t: p.onset_t,
                v_host: ser.v_host[j],
                v_target: ser.v_target[j],
                gap: ser.gap[j],
                ittc: ser.ittc[j],
                tm: ser.tm[j],
                thw: ser.thw[j],
                driver: None,
            });
        } else if let Some(p) = chosen {
            warnings.push(format!(
                "trip `{id}`: event {event_id}: the target was not seen within {} s of the onset at {:.3} s; no onsets row",
                s.bridge_s, p.onset_t
            ));
        }
        out.events.push(Event {
            trip: id.to_string(),
            event_id,
            kind: d.kind,
            label: lab,
            t_start: t0,
            t_end: t1,
            lead_id: d.lead_id,
            onset_t: chosen.map(|p| p.onset_t),
            peak_decel,
            min_ttc,
            min_tm,
            min_thw,
            crossing_t: d.crossing_t,
            entry_t: d.entry_t,
            truncated: d.truncated.map(str::to_string),
            section_at_onset,
            alarm_start_t,
            exposure_s,
            driver: None,
        });
        out.series.push(ser);
    }
}

/// The alarm window of an event (docs/events.md §4, "Alarm windows"): `(alarm_start_t, exposure_s)`.
///
/// With an onset it is the `alarm` seconds before the onset; when the event does not reach back to the first
/// sample at or after `onset − alarm` (clipped by the previous braking, the episode start, or a cut-in's
/// window) it starts at the event start and the exposure is shorter. Without an onset (a normal window) it is
/// the window's first `alarm` seconds.
fn exposure(t: &[f64], first: usize, last: usize, onset: Option<f64>, alarm: f64) -> (f64, f64) {
    let t0 = t[first];
    match onset {
        Some(on) => {
            let a0 = on - alarm;
            // Full when the event starts at the first sample at or after a0 (or earlier).
            if t0 <= a0 + align::TIME_EPS || (first > 0 && t[first - 1] < a0 - align::TIME_EPS) {
                (a0, alarm)
            } else {
                (t0.min(on), (on - t0).max(0.0))
            }
        }
        None => (t0, alarm.min(t[last] - t0)),
    }
}

/// Merge per-trip results into the event tables, sorted by (trip, event_id).
pub fn merge(trips: Vec<TripEvents>) -> EventTables {
    let mut tables = EventTables::default();
    for tr in trips {
        tables.events.extend(tr.events);
        tables.onsets.extend(tr.onsets);
        tables.series.extend(tr.series);
    }
    tables.events.sort_by(|a, b| (a.trip.as_str(), a.event_id).cmp(&(b.trip.as_str(), b.event_id)));
    tables.onsets.sort_by(|a, b| (a.trip.as_str(), a.event_id).cmp(&(b.trip.as_str(), b.event_id)));
    tables.series.sort_by(|a, b| (a.trip.as_str(), a.event_id).cmp(&(b.trip.as_str(), b.event_id)));
    tables
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::{EgoChannel, LaneChannel, TargetChannel, TargetClass, TripMeta};

    /// 20 s at 20 Hz: ego at 15 m/s behind a lead 25 m ahead (same speed) in lane; from 12.0 s the driver brakes
    /// at `decel` m/s² for 1.5 s (brake switch on). Targets at 10 Hz, lanes at 10 Hz (±1.8 m).
    fn trip(decel: f64, adas: bool) -> Trip {
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.05).collect();
        let braking = |x: f64| (12.0..13.5).contains(&x);
        let accel: Vec<f64> = t.iter().map(|&x| if braking(x) { -decel } else { 0.0 }).collect();
        let ego = EgoChannel {
            speed: vec![15.0; t.len()],
            accel: Some(accel),
            brake: Some(t.iter().map(|&x| braking(x)).collect()),
            adas: Some(vec![adas; t.len()]),
            t: t.clone(),
            ..Default::default()
        };
        let tt: Vec<f64> = (0..200).map(|i| i as f64 * 0.1).collect();
        let n = tt.len();
        let targets = TargetChannel {
            id: vec![5; n],
            class: vec![TargetClass::Car; n],
            dx: vec![25.0; n],
            dy: vec![0.2; n],
            vx_rel: vec![-1.0; n],
            t: tt.clone(),
            ..Default::default()
        };
        let lanes = LaneChannel { left: vec![1.8; n], right: vec![-1.8; n], quality: None, t: tt };
        Trip { meta: TripMeta { id: "hand".into(), ..Default::default() }, ego, targets, lanes: Some(lanes) }
    }

    fn run(t: &Trip) -> Result<TripEvents, EventError> {
        extract_trip(t, &EventSettings::default(), &IngestSettings::default())
    }

    #[test]
    fn dangerous_following_with_onset_and_measures() {
        let tr = trip(5.0, false);
        let r = run(&tr).unwrap_or_default();
        assert_eq!(r.events.len(), 1, "{:?}", r.events);
        let edge = tr.ego.t.iter().zip(tr.ego.brake.as_deref().unwrap_or(&[])).find(|(_, b)| **b).map(|(t, _)| *t);
        let e = &r.events[0];
        assert_eq!((e.kind, e.label, e.lead_id, e.event_id), (EventKind::CarFollowing, Label::Dangerous, 5, 1));
        // Rising edge of the brake switch at the first sample ≥ 12.0 s.
        assert!(edge.is_some_and(|x| (x - 12.0).abs() < 0.051));
        assert_eq!(e.onset_t, edge);
        // Peak of the 0.3 s moving average of a constant −5 m/s² plateau is 5.
        assert!((e.peak_decel - 5.0).abs() < 1e-9);
        // Onset row by hand: D = 25, v_h = 15, v_t = 14: 1/TTC = 0.04, THW = 25/15, TM = (25 + 196/14 − 225/14)/15.
        let o = &r.onsets[0];
        assert_eq!((o.v_host, o.v_target, o.gap), (15.0, 14.0, 25.0));
        assert!((o.ittc - 0.04).abs() < 1e-12 && (o.thw - 25.0 / 15.0).abs() < 1e-12);
        assert!((o.tm - (25.0 + 196.0 / 14.0 - 225.0 / 14.0) / 15.0).abs() < 1e-12);
        // The braking event's window: from the episode start (less than pre_onset_s = 15 s before the onset at
        // 12.0 s) to post_onset_s = 5 s after it: samples 0..=340.
        assert_eq!(r.series[0].t.len(), 341);
        assert_eq!((e.t_start, e.t_end), (0.0, 17.0));
        assert!(!r.default_lane);
        // The episode starts 12 s before the onset: a short-exposure case (12 s of the 15 s alarm window).
        assert_eq!((e.alarm_start_t, e.exposure_s), (0.0, 12.0));
        // The paper's case selection: min TTC here is 25 s, so with dangerous_min_ttc_s = 2 s it is not dangerous.
        let s = EventSettings { dangerous_min_ttc_s: Some(2.0), ..EventSettings::default() };
        let r2 = extract_trip(&tr, &s, &IngestSettings::default()).unwrap_or_default();
        assert_eq!(r2.events.iter().map(|e| e.label).collect::<Vec<_>>(), vec![Label::Ambiguous]);
        let s = EventSettings { dangerous_min_ttc_s: Some(30.0), ..EventSettings::default() };
        let r3 = extract_trip(&tr, &s, &IngestSettings::default()).unwrap_or_default();
        assert_eq!(r3.events.iter().map(|e| e.label).collect::<Vec<_>>(), vec![Label::Dangerous]);
    }

    #[test]
    fn alarm_windows_of_full_and_clipped_cases() {
        let t: Vec<f64> = (0..=400).map(|i| i as f64 * 0.1).collect();
        // Onset at 20 s, the event reaching back to 5.0 s (the first sample at or after 20 − 15): full.
        assert_eq!(exposure(&t, 50, 250, Some(20.0), 15.0), (5.0, 15.0));
        // Clipped at 8.0 s by a previous braking: 12 s.
        let (a, x) = exposure(&t, 80, 250, Some(20.0), 15.0);
        assert!((a - 8.0).abs() < 1e-9 && (x - 12.0).abs() < 1e-9);
        // A normal window 10–30 s: its first 15 s.
        assert_eq!(exposure(&t, 100, 300, None, 15.0), (10.0, 15.0));
    }

    #[test]
    fn labels_normal_and_adas_excluded() {
        let r = run(&trip(1.5, false)).unwrap_or_default();
        assert_eq!(r.events.iter().map(|e| e.label).collect::<Vec<_>>(), vec![Label::Normal]);
        // ADAS active throughout: no event at all.
        let r = run(&trip(5.0, true)).unwrap_or_default();
        assert!(r.events.is_empty());
    }

    #[test]
    fn bad_input_reported() {
        let mut t = trip(5.0, false);
        t.targets = TargetChannel::default();
        let r = run(&t).unwrap_or_default();
        assert!(r.events.is_empty() && r.warnings.iter().any(|w| w.contains("targets is empty")));
        // Without lanes: the default lane; the lead at dy 0.2 is still followed.
        let mut t = trip(5.0, false);
        t.lanes = None;
        let r = run(&t).unwrap_or_default();
        assert_eq!(r.events.len(), 1);
        assert!(r.default_lane && r.warnings.is_empty());
        // Time going backwards mid-file in ego.
        let mut t = trip(5.0, false);
        t.ego.t.swap(200, 201);
        let e = run(&t);
        assert!(matches!(e, Err(EventError::Time { channel: "ego", row: 202, .. })), "{e:?}");
        assert!(e.is_err_and(|e| e.to_string().contains("row 202")));
        // Empty ego channel.
        let mut t = trip(5.0, false);
        t.ego = EgoChannel::default();
        assert!(matches!(run(&t), Err(EventError::EmptyEgo { .. })));
        // Column length mismatch.
        let mut t = trip(5.0, false);
        t.targets.dy.pop();
        assert!(matches!(run(&t), Err(EventError::ColumnLength { column: "dy", .. })));
    }

    /// A hand-made cut-in trip at 10 Hz (ego 20 m/s, straight): `cars` = (id, dx, dy(t)); lines from `lanes(t)`
    /// (None = no lane sample then; `lanes` None = no lane channel); `yaw(t)` the logged yaw rate (None = no
    /// `yaw_rate` column); the brake switch on over `brake` at 5 m/s².
    /// A car of a hand-made trip: id, dx, dy(t).
    type Car<'a> = (i64, f64, &'a dyn Fn(f64) -> f64);

    struct CutTrip<'a> {
        dur: f64,
        cars: Vec<Car<'a>>,
        lanes: Option<&'a dyn Fn(f64) -> Option<(f64, f64)>>,
        yaw: Option<&'a dyn Fn(f64) -> f64>,
        brake: Option<(f64, f64)>,
    }

    impl CutTrip<'_> {
        fn trip(&self) -> Trip {
            let t: Vec<f64> = (0..=(self.dur * 10.0).round() as usize).map(|i| i as f64 / 10.0).collect();
            let braking = |x: f64| self.brake.is_some_and(|(a, b)| x >= a - 1e-9 && x < b - 1e-9);
            let ego = EgoChannel {
                speed: vec![20.0; t.len()],
                accel: Some(t.iter().map(|&x| if braking(x) { -5.0 } else { 0.0 }).collect()),
                brake: Some(t.iter().map(|&x| braking(x)).collect()),
                yaw_rate: self.yaw.map(|f| t.iter().map(|&x| f(x)).collect()),
                t: t.clone(),
                ..Default::default()
            };
            let rows: Vec<_> =
                t.iter().flat_map(|&x| self.cars.iter().map(move |(id, dx, dy)| (x, *id, *dx, dy(x), 0.0))).collect();
            let targets = crate::events::lead::tests::targets(&rows);
            let lanes = self.lanes.map(|f| {
                let mut l = LaneChannel { left: vec![], right: vec![], quality: None, t: vec![] };
                for &x in &t {
                    if let Some((a, b)) = f(x) {
                        l.t.push(x);
                        l.left.push(a);
                        l.right.push(b);
                    }
                }
                l
            });
            Trip { meta: TripMeta { id: "cut".into(), ..Default::default() }, ego, targets, lanes }
        }
        fn cut_ins(&self, s: &EventSettings) -> (Vec<Event>, TripEvents) {
            let r = extract_trip(&self.trip(), s, &IngestSettings::default()).unwrap_or_default();
            (r.events.iter().filter(|e| e.kind == EventKind::CutIn).cloned().collect(), r)
        }
    }

    const LANE: &dyn Fn(f64) -> Option<(f64, f64)> = &|_| Some((1.75, -1.75));

    /// The ego's own 6 s lane change to the left (2–8 s, cosine profile, 3.5 m): its lateral position and yaw
    /// rate at 20 m/s.
    fn ego_y(x: f64) -> f64 {
        let u = ((x - 2.0) / 6.0).clamp(0.0, 1.0);
        3.5 * (1.0 - (std::f64::consts::PI * u).cos()) / 2.0
    }
    fn ego_yaw(x: f64) -> f64 {
        if !(2.0..8.0).contains(&x) {
            return 0.0;
        }
        let pi = std::f64::consts::PI;
        3.5 * pi * pi / 72.0 * (pi * (x - 2.0) / 6.0).cos() / 20.0
    }

    #[test]
    fn a_line_dropout_during_the_egos_own_lane_change_is_no_cut_in() {
        // The camera loses the lines over 3.5–6.5 s, the middle half of the ego's lane change (lateral 0.51 →
        // 2.99 m); before it the lines of lane A, after it those of lane B. A car keeps the centre of lane B
        // 30 m ahead: relative to the ego it moves from 3.5 m to 0 — in the default lane of the dropout it crosses
        // the line at 3.97 s and enters at 5.0 s. Across the dropout the lines move by only 0.97 m (< half a lane).
        let lines = |x: f64| -> Option<(f64, f64)> {
            let y = ego_y(x);
            if x < 3.45 {
                Some((1.75 - y, -1.75 - y))
            } else if x < 6.45 {
                None
            } else {
                Some((5.25 - y, 1.75 - y))
            }
        };
        let in_b = |x: f64| 3.5 - ego_y(x);
        let ahead_in_a = |x: f64| -ego_y(x);
        let s = EventSettings::default();
        // With the yaw rate logged: no cut-in; the ego's lane change is found across the dropout.
        let trip =
            CutTrip { dur: 12.0, cars: vec![(7, 30.0, &in_b)], lanes: Some(&lines), yaw: Some(&ego_yaw), brake: None };
        let (cuts, r) = trip.cut_ins(&s);
        assert!(cuts.is_empty(), "{cuts:?}");
        assert_eq!(r.ego_lane_changes.len(), 1, "{:?}", r.ego_lane_changes);
        let c = r.ego_lane_changes[0];
        assert_eq!((c.direction, c.source), (1, ego_lane::LaneChangeSource::LinesAcrossDropout));
        // From the last ego sample with a lane sample (3.5 s takes the one of 3.4 s, within the 0.15 s tolerance)
        // to the first after the dropout (6.4 s takes 6.5 s).
        assert!((c.t_start - 3.5).abs() < 1e-9 && (c.t_end - 6.4).abs() < 1e-9, "{c:?}");
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        // Without yaw rate but with a second car (in lane A, 50 m ahead): the two drift together, no cut-in.
        let trip = CutTrip {
            dur: 12.0,
            cars: vec![(7, 30.0, &in_b), (8, 50.0, &ahead_in_a)],
            lanes: Some(&lines),
            yaw: None,
            brake: None,
        };
        let (cuts, r) = trip.cut_ins(&s);
        assert!(cuts.is_empty(), "{cuts:?}");
        assert_eq!(r.ego_lane_changes.len(), 1, "{:?}", r.ego_lane_changes);
        // Neither: nothing tells the car's move from the ego's; refused with a warning naming trip and target.
        let trip = CutTrip { dur: 12.0, cars: vec![(7, 30.0, &in_b)], lanes: Some(&lines), yaw: None, brake: None };
        let (cuts, r) = trip.cut_ins(&s);
        assert!(cuts.is_empty(), "{cuts:?}");
        assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
        assert!(
            r.warnings[0].starts_with("trip `cut`: target 7: possible cut-in (crossing 3.97 s"),
            "{}",
            r.warnings[0]
        );
    }

    /// A car 25 m ahead moving from the left lane (dy 3.5 m) to the centre at `v` m/s from `t0`.
    fn from_left(t0: f64, v: f64) -> impl Fn(f64) -> f64 {
        move |x: f64| (3.5 - v * (x - t0).max(0.0)).max(0.0)
    }

    #[test]
    fn no_lines_and_one_target_is_no_cut_in_and_says_why() {
        let car = from_left(4.0, 1.0);
        let trip = CutTrip { dur: 15.0, cars: vec![(4, 25.0, &car)], lanes: None, yaw: None, brake: None };
        let (cuts, r) = trip.cut_ins(&EventSettings::default());
        assert!(cuts.is_empty(), "{cuts:?}");
        assert_eq!(
            r.warnings,
            vec![
                "trip `cut`: target 4: possible cut-in (crossing 4.85 s, entry 5.80 s) not counted: no lane lines then, \
                 no ego yaw_rate or steer, and no other target tracked, so its sideways motion cannot be told from the \
                 ego's"
                    .to_string()
            ]
        );
        // The same with the ego's yaw rate logged (driving straight): one cut-in, no warning.
        let zero = |_: f64| 0.0;
        let trip = CutTrip { dur: 15.0, cars: vec![(4, 25.0, &car)], lanes: None, yaw: Some(&zero), brake: None };
        let (cuts, r) = trip.cut_ins(&EventSettings::default());
        assert_eq!(cuts.len(), 1, "{cuts:?}");
        assert!((cuts[0].crossing_t.unwrap_or(0.0) - 4.85).abs() < 1e-6 && r.warnings.is_empty());
        assert_eq!(cuts[0].entry_t, Some(5.8));
    }

    #[test]
    fn two_cut_ins_around_one_braking_share_no_onset() {
        // From the left at 4.0 s (crossing 4.85 s) and from the right at 5.0 s (crossing 5.85 s); one braking
        // from 6.0 s inside both windows.
        let left = from_left(4.0, 1.0);
        let right = |x: f64| -(3.5 - (x - 5.0).max(0.0)).max(0.0);
        let trip = CutTrip {
            dur: 15.0,
            cars: vec![(4, 25.0, &left), (5, 35.0, &right)],
            lanes: Some(LANE),
            yaw: None,
            brake: Some((6.0, 7.5)),
        };
        let (cuts, r) = trip.cut_ins(&EventSettings::default());
        let got: Vec<(i64, Option<f64>, Label)> = cuts.iter().map(|e| (e.lead_id, e.onset_t, e.label)).collect();
        assert_eq!(got, vec![(4, Some(6.0), Label::Dangerous), (5, None, Label::Ambiguous)], "{cuts:?}");
        assert!((cuts[0].crossing_t.unwrap_or(0.0) - 4.85).abs() < 1e-6);
        assert!((cuts[1].crossing_t.unwrap_or(0.0) - 5.85).abs() < 1e-6);
        // One onsets row for the braking.
        assert_eq!(r.onsets.iter().filter(|o| o.onset_t == 6.0).count(), 1, "{:?}", r.onsets);
    }

    #[test]
    fn a_slow_lane_change_is_a_cut_in_and_a_re_entry_is_not_a_second() {
        // 0.2 m/s sideways from 2.0 s: the near edge reaches the line at 6.25 s, the centre enters at 10.75 s,
        // 4.5 s later.
        let slow = from_left(2.0, 0.2);
        let trip = CutTrip { dur: 25.0, cars: vec![(4, 25.0, &slow)], lanes: Some(LANE), yaw: None, brake: None };
        let (cuts, _) = trip.cut_ins(&EventSettings::default());
        assert_eq!(cuts.len(), 1, "{cuts:?}");
        assert!((cuts[0].crossing_t.unwrap_or(0.0) - 6.25).abs() < 1e-6, "{cuts:?}");
        assert_eq!(cuts[0].entry_t, Some(10.8));
        // With the former 3 s window it was missed.
        let s3 = EventSettings { cut_in_enter_within_s: 3.0, ..EventSettings::default() };
        assert!(trip.cut_ins(&s3).0.is_empty());
        // Enters (5.8 s), drifts back until its centre is outside (near edge still over the line) and enters
        // again 4 s later: one cut-in, of the crossing at 4.85 s.
        let back = |x: f64| {
            let d = from_left(4.0, 1.0)(x);
            if (8.0..10.0).contains(&x) {
                2.0
            } else if x >= 10.0 {
                0.5
            } else {
                d.max(1.0)
            }
        };
        let trip = CutTrip { dur: 20.0, cars: vec![(4, 25.0, &back)], lanes: Some(LANE), yaw: None, brake: None };
        let (cuts, _) = trip.cut_ins(&EventSettings::default());
        let got: Vec<(Option<f64>, Option<f64>)> = cuts.iter().map(|e| (e.crossing_t, e.entry_t)).collect();
        assert_eq!(cuts.len(), 1, "{got:?}");
        assert!((cuts[0].crossing_t.unwrap_or(0.0) - 4.85).abs() < 1e-6 && cuts[0].entry_t == Some(5.8), "{got:?}");
    }

    #[test]
    fn cut_ins_at_the_records_edges_are_kept_flagged_without_a_section() {
        // Near edge over the line from the first sample (dy 2.3 m: 0.35 m past the line), centre in at 1.2 s.
        let early = |x: f64| (2.3 - 0.5 * x).max(0.0);
        let trip =
            CutTrip { dur: 15.0, cars: vec![(4, 25.0, &early)], lanes: Some(LANE), yaw: None, brake: Some((2.0, 3.0)) };
        let (cuts, _) = trip.cut_ins(&EventSettings::default());
        assert_eq!(cuts.len(), 1, "{cuts:?}");
        let e = &cuts[0];
        assert_eq!(
            (e.crossing_t, e.entry_t, e.truncated.as_deref()),
            (Some(0.0), Some(1.2), Some("crossing_before_record"))
        );
        assert_eq!((e.onset_t, e.section_at_onset.as_deref()), (Some(2.0), None));
        // The record ends 0.3 s after the entry (crossing 8.85 s, entry 9.8 s, end 10.1 s).
        let late = from_left(8.0, 1.0);
        let trip = CutTrip { dur: 10.1, cars: vec![(4, 25.0, &late)], lanes: Some(LANE), yaw: None, brake: None };
        let (cuts, _) = trip.cut_ins(&EventSettings::default());
        assert_eq!(cuts.len(), 1, "{cuts:?}");
        assert_eq!((cuts[0].entry_t, cuts[0].truncated.as_deref()), (Some(9.8), Some("entry_near_record_end")));
        // A cut-in well inside the record is not flagged.
        let mid = from_left(4.0, 1.0);
        let trip = CutTrip { dur: 15.0, cars: vec![(4, 25.0, &mid)], lanes: Some(LANE), yaw: None, brake: None };
        assert_eq!(
            trip.cut_ins(&EventSettings::default()).0.iter().map(|e| e.truncated.clone()).collect::<Vec<_>>(),
            vec![None]
        );
    }

    #[test]
    fn merge_sorts_by_trip_and_event() {
        let mut a = run(&trip(5.0, false)).unwrap_or_default();
        let mut b = a.clone();
        b.trip = "a".into();
        for e in &mut b.events {
            e.trip = "a".into();
        }
        a.events.push(Event { event_id: 0, ..a.events[0].clone() });
        let m = merge(vec![a, b]);
        let keys: Vec<(&str, u32)> = m.events.iter().map(|e| (e.trip.as_str(), e.event_id)).collect();
        assert_eq!(keys, vec![("a", 1), ("hand", 0), ("hand", 1)]);
    }
}
