//! Ground truth of a synthetic trip: braking phases and labels by the rule of docs/events.md §6 on the noise-free
//! motion, the
//! onset scene, crossings and lead ids; and the CSV rendering of the truth files.
//!
//! Events follow the event model of docs/events.md §4: in a car-following episode every braking phase (a run
//! of steps with the brake pedal on; its peak the largest noise-free deceleration in it) whose rising edge lies
//! in the episode is one **braking event**, labelled by that phase alone, with `onset_t` its rising edge and the
//! bounded window of the `[events]` defaults (15 s before, 5 s after). A car-following episode without any
//! braking is one row without onset (the extractor cuts it into normal windows). A cut-in is one event labelled
//! by the phases overlapping its window, `onset_t` the rising edge of the first (the driver's first reaction).
//!
//! Label rule (docs/events.md §6): `dangerous` when the phase(s) peak at ≥ `dangerous_decel_g`·g (0.4 g), `normal`
//! when none exceeds `normal_max_decel_g`·g (0.25 g) and `adas` is off throughout, else `ambiguous`.

pub use super::labels::{BrakePhase, brake_phases, label_window};
use super::settings::SynthSettings;
use super::world::World;
use crate::events::{EventKind, Label};
use serde::Serialize;
use std::fmt::Write as _;

/// One row of `truth.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct TruthRow {
    /// Trip id.
    pub trip: String,
    /// Event number within the trip, from 1 in time order.
    pub event_id: u32,
    /// Kind.
    pub kind: EventKind,
    /// Label by the rule of docs/events.md §6 on the noise-free motion.
    pub label: Label,
    /// Rising edge of the brake pedal of the strongest braking phase, s.
    pub onset_t: Option<f64>,
    /// Track id of the lead (cut-in: the cutting car) when the event starts.
    pub lead_id: i64,
    /// Cut-in: time the near edge (|dy| − width/2) reaches the lane line at lane half-width, s.
    pub crossing_t: Option<f64>,
}

/// Extra ground truth of an event (`truth_events.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct TruthEvent {
    /// The `truth.csv` row.
    pub row: TruthRow,
    /// Start, s (lead appears in lane; cut-in: the cutting car starts its lateral move).
    pub t_start: f64,
    /// End, s (the lead's centre leaves the ego lane).
    pub t_end: f64,
    /// Peak deceleration of the strongest braking phase, m/s² (0 without braking).
    pub peak_decel: f64,
    /// Noise-free values at onset: ego speed, lead speed, gap, 1/TTC, TM (NaN without onset).
    pub v_host: f64,
    /// Lead speed at onset.
    pub v_target: f64,
    /// Gap at onset.
    pub gap: f64,
    /// 1/TTC at onset.
    pub ittc: f64,
    /// TM at onset (eq. 3, a = 7).
    pub tm: f64,
    /// Every track id the lead had during the event, in order.
    pub lead_ids: Vec<i64>,
    /// Start of the episode holding the event (car following: the lead appears in lane; cut-in: = `t_start`), s.
    pub episode_start: f64,
    /// End of that episode, s.
    pub episode_end: f64,
    /// Cut-in with `hard_cases`: the time the cutting car's centre enters the ego lane (noise-free), s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub entry_t: Option<f64>,
    /// Cut-in with `hard_cases`: `slow_cut_in` when it pauses with its near edge over the line (crossing →
    /// entry ≥ 4.5 s), else empty.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hard_case: Option<&'static str>,
}

/// Every brake rising edge of a trip (`truth_onsets.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct TruthOnset {
    /// Trip id.
    pub trip: String,
    /// Rising edge, s.
    pub t: f64,
    /// Peak deceleration of the phase, m/s².
    pub peak_decel: f64,
    /// Event the phase overlaps, if any.
    pub event_id: Option<u32>,
}

/// Things in a trip that must not become events (`truth_nonevents.csv`): ADAS stretches and ghost targets.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct TruthNonEvent {
    /// Trip id.
    pub trip: String,
    /// `adas`, `ego_lane_change`, `ego_lane_change_line_dropout` (`hard_cases`: the lane lines are missing
    /// over the middle of an ego lane change; `id` its direction) or `ghost`.
    pub what: &'static str,
    /// Track id (ghost), the direction of an ego lane change (+1 left, −1 right), or −1.
    pub id: i64,
    /// Start, s.
    pub t_start: f64,
    /// End, s.
    pub t_end: f64,
}

/// One driver of `synth --drivers N` (`truth_drivers.csv`): its true offsets of eq. 4's intercept and of TM.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct TruthDriver {
    /// Driver id (`d01`…), as in the trips' `driver`.
    pub driver: String,
    /// E[c | driver] − E[c] of the 1/TTC intercept c (eq. 4), s⁻¹.
    pub ittc_offset: f64,
    /// E[TM | driver] − E[TM] at onset, s.
    pub tm_offset: f64,
}

impl From<&super::drivers::Driver> for TruthDriver {
    fn from(d: &super::drivers::Driver) -> Self {
        Self { driver: d.id.clone(), ittc_offset: d.ittc_offset, tm_offset: d.tm_offset }
    }
}

/// All truth of one trip.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TripTruth {
    /// Events.
    pub events: Vec<TruthEvent>,
    /// Brake rising edges.
    pub onsets: Vec<TruthOnset>,
    /// ADAS stretches and ghosts.
    pub nonevents: Vec<TruthNonEvent>,
}

impl TripTruth {
    /// The `truth.csv` rows.
    pub fn rows(&self) -> Vec<TruthRow> {
        self.events.iter().map(|e| e.row.clone()).collect()
    }
}

/// Truth of a built world; `ids[a]` is actor a's id schedule `(t_from, id)` and `ghosts` the ghost tracks.
pub fn compute_truth(
    trip: &str,
    world: &World,
    ids: &[Vec<(f64, i64)>],
    ghosts: &[(i64, f64, f64)],
    s: &SynthSettings,
) -> TripTruth {
    let dt = world.dt;
    let e = &world.ego;
    let phases = brake_phases(&e.trace.a, &e.pedal);
    let kin = takeover::calibration::Kinematics { a_host: s.onset.a_tm_mps2, a_target: s.onset.a_tm_mps2 };
    let ev_defaults = crate::events::EventSettings::default();
    // Truth events before numbering: (world event, step window, the phase that labels it / gives the onset).
    struct Cand {
        i: usize,
        k_s: usize,
        k_e: usize,
        t_s: f64,
        t_e: f64,
        label: Label,
        phase: Option<BrakePhase>,
    }
    let mut cands: Vec<Cand> = vec![];
    for (i, ev) in world.events.iter().enumerate() {
        let k_s = (ev.t_start / dt).floor() as usize;
        let k_e = ((ev.t_end / dt).ceil() as usize).min(e.pedal.len().saturating_sub(1));
        let inside: Vec<(usize, &BrakePhase)> =
            phases.iter().enumerate().filter(|(_, p)| p.k_start >= k_s && p.k_start <= k_e).collect();
        if ev.kind == EventKind::CutIn || inside.is_empty() {
            // A cut-in (labelled by its overlapping phases; its onset the first of them, the driver's first
            // reaction, as docs/events.md §5 defines it), or car following without any braking.
            let (label, strongest) = label_window(&phases, &e.adas, k_s, k_e, s);
            let first = phases.iter().find(|p| p.k_start <= k_e && p.k_end >= k_s).copied();
            let phase = if ev.kind == EventKind::CutIn { first } else { strongest };
            cands.push(Cand { i, k_s, k_e, t_s: ev.t_start, t_e: ev.t_end, label, phase });
            continue;
        }
        // Car following: one braking event per phase with its onset in the episode, labelled by that phase,
        // in the bounded window of docs/events.md §4 (15 s before, 5 s after, the defaults of `[events]`).
        for (j, p) in inside {
            let t_on = p.k_start as f64 * dt;
            let mut t_s = (t_on - ev_defaults.pre_onset_s).max(ev.t_start);
            if let Some(prev) = j.checked_sub(1).map(|q| phases[q]) {
                t_s = t_s.max((prev.k_end + 1) as f64 * dt);
            }
            let mut t_e = (t_on + ev_defaults.post_onset_s).min(ev.t_end);
            if let Some(next) = phases.get(j + 1) {
                t_e = t_e.min(next.k_start as f64 * dt);
            }
            let (label, _) = label_window(&phases, &e.adas, p.k_start, p.k_end, s);
            cands.push(Cand { i, k_s: p.k_start, k_e: p.k_end, t_s, t_e, label, phase: Some(*p) });
        }
    }
    cands.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let mut events = vec![];
    let mut windows = vec![];
    for (n, c) in cands.iter().enumerate() {
        let ev = &world.events[c.i];
        let (label, strongest) = (c.label, c.phase);
        let sched = &ids[ev.actor];
        let id_at = |t: f64| sched.iter().rev().find(|(t0, _)| *t0 <= t).or(sched.first()).map_or(-1, |x| x.1);
        let lead_ids: Vec<i64> = {
            let mut v = vec![id_at(c.t_s)];
            v.extend(sched.iter().filter(|(t0, _)| *t0 > c.t_s && *t0 <= c.t_e).map(|x| x.1));
            v
        };
        let actor = &world.actors[ev.actor];
        let (mut vh, mut vt, mut gap, mut ittc, mut tm) = (f64::NAN, f64::NAN, f64::NAN, f64::NAN, f64::NAN);
        if let Some(p) = strongest {
            let k = p.k_start;
            if let Some(j) = actor.trace.idx(k) {
                vh = e.trace.v[k];
                vt = actor.trace.v[j];
                gap = actor.trace.x[j] - e.trace.x[k];
                ittc = takeover::risk::inverse_ttc(gap, vh, vt);
                tm = takeover::risk::time_margin(gap, vh, vt, &kin);
            }
        }
        let event_id = (n + 1) as u32;
        windows.push((c.k_s, c.k_e, event_id));
        events.push(TruthEvent {
            row: TruthRow {
                trip: trip.to_string(),
                event_id,
                kind: ev.kind,
                label,
                onset_t: strongest.map(|p| p.k_start as f64 * dt),
                lead_id: lead_ids[0],
                crossing_t: ev.crossing_t,
            },
            t_start: c.t_s,
            t_end: c.t_e,
            peak_decel: strongest.map_or(0.0, |p| p.peak_decel),
            v_host: vh,
            v_target: vt,
            gap,
            ittc,
            tm,
            lead_ids,
            episode_start: ev.t_start,
            episode_end: ev.t_end,
            entry_t: ev.entry_t,
            hard_case: ev.slow.then_some("slow_cut_in"),
        });
    }
    let onsets = phases
        .iter()
        .map(|p| TruthOnset {
            trip: trip.to_string(),
            t: p.k_start as f64 * dt,
            peak_decel: p.peak_decel,
            event_id: windows.iter().find(|(a, b, _)| p.k_start <= *b && p.k_end >= *a).map(|w| w.2),
        })
        .collect();
    let nonevents = nonevents(trip, world, ghosts, s);
    TripTruth { events, onsets, nonevents }
}

/// The trip's `truth_nonevents.csv` rows: ADAS stretches, ego lane changes, (`hard_cases`) the line dropouts
/// over them, ghosts.
fn nonevents(trip: &str, world: &World, ghosts: &[(i64, f64, f64)], s: &SynthSettings) -> Vec<TruthNonEvent> {
    let mut out: Vec<TruthNonEvent> = world
        .adas_windows
        .iter()
        .map(|&(a, b)| TruthNonEvent { trip: trip.to_string(), what: "adas", id: -1, t_start: a, t_end: b })
        .collect();
    out.extend(world.ego_lane_changes.iter().map(|&(a, b, d)| TruthNonEvent {
        trip: trip.to_string(),
        what: "ego_lane_change",
        id: i64::from(d),
        t_start: a,
        t_end: b,
    }));
    if s.hard_cases {
        out.extend(world.ego_lane_change_dropouts().into_iter().map(|(a, b, d)| TruthNonEvent {
            trip: trip.to_string(),
            what: "ego_lane_change_line_dropout",
            id: i64::from(d),
            t_start: a,
            t_end: b,
        }));
    }
    out.extend(ghosts.iter().map(|&(id, a, b)| TruthNonEvent {
        trip: trip.to_string(),
        what: "ghost",
        id,
        t_start: a,
        t_end: b,
    }));
    out
}

fn opt(x: Option<f64>) -> String {
    x.map_or_else(String::new, |v| format!("{v}"))
}

/// Round to 1e-6 s for the truth files (the truth grid is 0.01 s; crossings are continuous).
fn r6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// `truth.csv` text: `trip,event_id,kind,label,onset_t,lead_id,crossing_t`.
pub fn truth_csv(rows: &[TruthRow]) -> String {
    let mut s = String::from("trip,event_id,kind,label,onset_t,lead_id,crossing_t\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            r.trip,
            r.event_id,
            r.kind.as_str(),
            r.label.as_str(),
            opt(r.onset_t.map(r6)),
            r.lead_id,
            opt(r.crossing_t.map(r6))
        );
    }
    s
}

fn fnum(x: f64) -> String {
    if x.is_finite() { format!("{}", (x * 1e6).round() / 1e6) } else { String::new() }
}

/// `truth_events.csv` text (the truth row plus window, peak, onset scene and all lead ids). When an event has an
/// `entry_t` (cut-ins with `hard_cases`), two more columns follow: `entry_t,hard_case`.
pub fn truth_events_csv(events: &[TruthEvent]) -> String {
    let hard = events.iter().any(|e| e.entry_t.is_some());
    let mut s = String::from(
        "trip,event_id,kind,label,t_start,t_end,onset_t,lead_id,crossing_t,peak_decel,v_host,v_target,gap,ittc,tm,lead_ids,\
         episode_start,episode_end",
    );
    s.push_str(if hard { ",entry_t,hard_case\n" } else { "\n" });
    for e in events {
        let r = &e.row;
        let ids: Vec<String> = e.lead_ids.iter().map(|i| i.to_string()).collect();
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.trip,
            r.event_id,
            r.kind.as_str(),
            r.label.as_str(),
            fnum(e.t_start),
            fnum(e.t_end),
            opt(r.onset_t.map(r6)),
            r.lead_id,
            opt(r.crossing_t.map(r6)),
            fnum(e.peak_decel),
            fnum(e.v_host),
            fnum(e.v_target),
            fnum(e.gap),
            fnum(e.ittc),
            fnum(e.tm),
            ids.join(";"),
            fnum(e.episode_start),
            fnum(e.episode_end)
        );
        if hard {
            let _ = write!(s, ",{},{}", opt(e.entry_t.map(r6)), e.hard_case.unwrap_or(""));
        }
        s.push('\n');
    }
    s
}

/// `truth_onsets.csv` text.
pub fn truth_onsets_csv(onsets: &[TruthOnset]) -> String {
    let mut s = String::from("trip,t,peak_decel,event_id\n");
    for o in onsets {
        let _ = writeln!(
            s,
            "{},{},{},{}",
            o.trip,
            fnum(o.t),
            fnum(o.peak_decel),
            o.event_id.map_or(String::new(), |e| e.to_string())
        );
    }
    s
}

/// `truth_drivers.csv` text: `driver,ittc_offset,tm_offset`, one row per driver in id order.
pub fn truth_drivers_csv(rows: &[TruthDriver]) -> String {
    let mut s = String::from("driver,ittc_offset,tm_offset\n");
    for r in rows {
        let _ = writeln!(s, "{},{},{}", r.driver, fnum(r.ittc_offset), fnum(r.tm_offset));
    }
    s
}

/// `truth_nonevents.csv` text.
pub fn truth_nonevents_csv(rows: &[TruthNonEvent]) -> String {
    let mut s = String::from("trip,what,id,t_start,t_end\n");
    for r in rows {
        let _ = writeln!(s, "{},{},{},{},{}", r.trip, r.what, r.id, fnum(r.t_start), fnum(r.t_end));
    }
    s
}

#[cfg(test)]
#[allow(clippy::expect_used)] // tests may use expect (workspace lints warn on it elsewhere)
mod tests {
    use super::*;

    #[test]
    fn phases_and_labels() {
        let s = SynthSettings::default();
        let a = [0.0, -1.0, -4.5, -2.0, 0.0, -1.5, 0.0];
        let p = [false, true, true, true, false, true, false];
        let ph = brake_phases(&a, &p);
        assert_eq!(ph.len(), 2);
        assert_eq!((ph[0].k_start, ph[0].k_end, ph[0].peak_decel), (1, 3, 4.5));
        let adas = [false; 7];
        assert_eq!(label_window(&ph, &adas, 0, 6, &s).0, Label::Dangerous);
        assert_eq!(label_window(&ph, &adas, 5, 6, &s).0, Label::Normal);
        let adas_on = [false, false, false, false, false, true, false];
        assert_eq!(label_window(&ph, &adas_on, 5, 6, &s).0, Label::Ambiguous);
        assert_eq!(label_window(&[], &adas, 0, 6, &s), (Label::Normal, None));
    }
}
