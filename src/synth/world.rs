//! The noise-free world on a fine time grid: the ego's longitudinal motion and driver (brake pedal, ADAS), and
//! every other vehicle's trace, built segment by segment (free transitions, car following, lead braking,
//! dangerous late braking solved from the onset scene, cut-ins, ADAS stretches).
//!
//! Motion is integrated exactly for an acceleration held constant over each step of `dt`:
//! x ← x + v·dt + a·dt²/2, v ← v + a·dt (speeds clamped at 0). The ego driver is IDM-like (desired gap
//! s0 + v·T + v·Δv/2√(ab)) acting on what they perceived a reaction time ago; the realised acceleration follows
//! the command through a first-order lag. The brake pedal (the logged `brake` switch) is on while the command
//! asks for more than `brake_on` deceleration (hysteresis down to `brake_off`); without pedal the car only coasts.

use super::labels::{brake_phases, label_window};
use super::scene::{OnsetScene, Quintic, SceneDomain, Tilt, population, quintic_crossing};
use super::settings::{DriverSettings, SynthSettings};
use crate::events::{EventKind, Label};
use crate::ingest::TargetClass;
use rand::Rng;

/// Intended outcome of an episode (the label itself is computed from the motion, see `truth`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Design {
    /// Late braking ≥ 0.4 g.
    Dangerous,
    /// No braking beyond 0.25 g.
    Normal,
    /// Lead brakes moderately, driver brakes between the two thresholds.
    Moderate,
    /// A long car-following episode with several brakings of different strengths (each braking is its own
    /// event, labelled by its own peak).
    Mixed,
}

/// What a vehicle other than the ego is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Lead of a car-following episode.
    Lead,
    /// Lead under ACC (not an event).
    AdasLead,
    /// Car cutting in.
    CutIn,
    /// Car in an adjacent lane.
    Adjacent,
}

/// State samples of one vehicle from step `k0` on (x = rear bumper for targets, front bumper for the ego).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// First step.
    pub k0: usize,
    /// Position, m.
    pub x: Vec<f64>,
    /// Speed, m/s.
    pub v: Vec<f64>,
    /// Acceleration held over the step, m/s².
    pub a: Vec<f64>,
    /// Lateral position of the centre in the lane frame (ego lane centre = 0, left positive), m.
    pub y: Vec<f64>,
}

impl Trace {
    fn start(k0: usize, x: f64, v: f64, y: f64) -> Self {
        Self { k0, x: vec![x], v: vec![v], a: vec![], y: vec![y] }
    }
    /// Append one step with acceleration `a` (held) and the lateral position at the new step.
    fn advance(&mut self, a: f64, y_next: f64, dt: f64) {
        let (x, v) = (self.x[self.x.len() - 1], self.v[self.v.len() - 1]);
        let a = if v + a * dt < 0.0 { -v / dt } else { a };
        self.a.push(a);
        self.x.push(x + v * dt + 0.5 * a * dt * dt);
        self.v.push((v + a * dt).max(0.0));
        self.y.push(y_next);
    }
    /// Last step index (global).
    pub fn k_end(&self) -> usize {
        self.k0 + self.x.len() - 1
    }
    /// Index into the arrays for global step `k`, if covered.
    pub fn idx(&self, k: usize) -> Option<usize> {
        if k >= self.k0 && k <= self.k_end() { Some(k - self.k0) } else { None }
    }
    fn finish(&mut self) {
        while self.a.len() < self.x.len() {
            self.a.push(0.0);
        }
    }
}

/// A vehicle other than the ego.
#[derive(Debug, Clone, PartialEq)]
pub struct Actor {
    /// Role.
    pub role: Role,
    /// Class.
    pub class: TargetClass,
    /// Width, m.
    pub width: f64,
    /// Length, m.
    pub length: f64,
    /// Motion.
    pub trace: Trace,
    /// Time windows (s) without dropouts or track-id switches (around onsets and crossings).
    pub protect: Vec<(f64, f64)>,
    /// Earliest time a track-id switch may happen (s).
    pub no_switch_before: f64,
}

/// A ground-truth event before labels and ids are attached.
#[derive(Debug, Clone, PartialEq)]
pub struct EventDraft {
    /// Kind.
    pub kind: EventKind,
    /// Intended outcome.
    pub design: Design,
    /// Index of the lead / cutting actor.
    pub actor: usize,
    /// Start: lead appears in lane (car following) or the cutting car starts moving over (cut-in), s.
    pub t_start: f64,
    /// End: the lead's centre leaves the ego lane, s.
    pub t_end: f64,
    /// Cut-in crossing time (near edge at the lane line), s.
    pub crossing_t: Option<f64>,
    /// Cut-in entry time (the cutting car's centre enters the ego lane), s; set with `hard_cases` only.
    pub entry_t: Option<f64>,
    /// A slow cut-in of `hard_cases` (pauses with the near edge over the line before it enters).
    pub slow: bool,
    /// Designed onset scene of dangerous car following.
    pub scene: Option<OnsetScene>,
    /// Designed onset step.
    pub onset_k: Option<usize>,
}

/// The ego's noise-free signals, per step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Ego {
    /// Front-bumper position, speed, acceleration.
    pub trace: Trace,
    /// Brake pedal (switch).
    pub pedal: Vec<bool>,
    /// ADAS in control.
    pub adas: Vec<bool>,
}

/// The whole trip's noise-free world.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct World {
    /// Step, s.
    pub dt: f64,
    /// Lane width, m.
    pub lane_width: f64,
    /// Ego.
    pub ego: Ego,
    /// Other vehicles.
    pub actors: Vec<Actor>,
    /// Events.
    pub events: Vec<EventDraft>,
    /// ADAS stretches (s).
    pub adas_windows: Vec<(f64, f64)>,
    /// Draws of the onset scene that were rejected (diagnostics).
    pub rejected_draws: usize,
    /// Episodes redrawn because a braking that is an ROC case had less than `history_s` of following before it
    /// (diagnostics; a dangerous scene's own history retries are not counted).
    pub history_redraws: usize,
    /// The ego's lane changes: (start, end, +1 left / −1 right), s.
    pub ego_lane_changes: Vec<(f64, f64, i8)>,
    /// Centre of the ego's lane at the end of the world built so far (lane frame), m.
    pub lane_y: f64,
}

/// A segment under construction (local steps from 0, ego starts at x = 0).
#[derive(Debug, Clone)]
struct Seg {
    ego: Trace,
    pedal: Vec<bool>,
    adas: Vec<bool>,
    actors: Vec<Actor>,
    events: Vec<EventDraft>,
    adas_windows: Vec<(f64, f64)>,
    ego_lane_changes: Vec<(f64, f64, i8)>,
}

impl Seg {
    fn new(v0: f64) -> Self {
        Self {
            ego: Trace::start(0, 0.0, v0, 0.0),
            pedal: vec![],
            adas: vec![],
            actors: vec![],
            events: vec![],
            adas_windows: vec![],
            ego_lane_changes: vec![],
        }
    }
    fn k(&self) -> usize {
        self.ego.x.len() - 1
    }
    fn push_ego(&mut self, a: f64, pedal: bool, adas: bool, dt: f64) {
        let y = self.ego.y.last().copied().unwrap_or(0.0);
        self.ego.advance(a, y, dt);
        self.pedal.push(pedal);
        self.adas.push(adas);
    }
}

/// Why a segment draw was thrown away.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reject {
    Scene,
    Collision,
    Label,
    /// A braking that is an ROC case has less than `history_s` of following before it.
    History,
}

/// IDM acceleration for speed `v`, gap `gap` (None: free road) and lead speed `v_lead`.
pub fn idm(v: f64, gap: Option<f64>, v_lead: f64, v0: f64, t_hw: f64, d: &DriverSettings) -> f64 {
    let free = 1.0 - (v / v0.max(1.0)).powi(4);
    let inter = match gap {
        Some(s) => {
            let s_star =
                d.idm_s0_m + (v * t_hw + v * (v - v_lead) / (2.0 * (d.idm_a_mps2 * d.idm_b_mps2).sqrt())).max(0.0);
            (s_star / s.max(0.1)).powi(2)
        }
        None => 0.0,
    };
    d.idm_a_mps2 * (free - inter)
}

/// Pedal state and the realisable command: without pedal the car only coasts.
fn pedal_logic(a_cmd: f64, pedal_prev: bool, d: &DriverSettings) -> (bool, f64) {
    let on = if pedal_prev { a_cmd < -d.brake_off_mps2 } else { a_cmd < -d.brake_on_mps2 };
    (on, if on { a_cmd } else { a_cmd.max(-d.coast_decel_mps2) })
}

/// Lateral position of a lane change between `y0` and `y1` that starts at `t0` and lasts `dur`.
fn lane_change(y0: f64, y1: f64, t0: f64, dur: f64) -> impl Fn(f64) -> f64 {
    let q = Quintic::new(y0, 0.0, 0.0, y1, 0.0, 0.0, dur);
    move |t: f64| if t <= t0 { y0 } else { q.eval(t - t0).0 }
}

fn uni<R: Rng + ?Sized>(rng: &mut R, r: [f64; 2]) -> f64 {
    if r[1] > r[0] { rng.random_range(r[0]..r[1]) } else { r[0] }
}

fn pick_class<R: Rng + ?Sized>(rng: &mut R, s: &SynthSettings) -> (TargetClass, f64, f64) {
    if rng.random_bool(s.traffic.truck_share.clamp(0.0, 1.0)) {
        (TargetClass::Truck, uni(rng, [2.4, 2.55]), uni(rng, [8.0, 12.0]))
    } else {
        (TargetClass::Car, uni(rng, [1.7, 1.95]), uni(rng, [4.1, 4.9]))
    }
}

/// Gentle random acceleration plan of a lead: sin² pulses; returns a(t).
fn lead_plan<R: Rng + ?Sized>(rng: &mut R, t_total: f64, v_start: f64, s: &SynthSettings) -> Vec<(f64, f64, f64)> {
    // (t0, duration, amplitude)
    let mut pulses = vec![];
    let mut t = uni(rng, [2.0, 5.0]);
    let mut v = v_start;
    while t < t_total {
        let dur = uni(rng, [3.0, 7.0]);
        let amax = s.traffic.lead_gentle_accel_mps2;
        let mut dv = uni(rng, [-0.5 * amax * dur, 0.5 * amax * dur]);
        if v + dv < s.traffic.lead_speed_range_mps[0] || v + dv > s.traffic.lead_speed_range_mps[1] {
            dv = -dv;
        }
        if v + dv >= 0.0 {
            pulses.push((t, dur, 2.0 * dv / dur));
            v += dv;
        }
        t += dur + uni(rng, [1.0, 6.0]);
    }
    pulses
}

fn plan_accel(pulses: &[(f64, f64, f64)], t: f64) -> f64 {
    pulses
        .iter()
        .filter(|(t0, d, _)| t >= *t0 && t < t0 + d)
        .map(|(t0, d, a)| a * (std::f64::consts::PI * (t - t0) / d).sin().powi(2))
        .sum()
}

/// Ego lag factor for one step with time constant `tau`.
fn lag(dt: f64, tau: f64) -> f64 {
    1.0 - (-dt / tau.max(dt)).exp()
}

/// Follow `lead` (an actor of `seg`, index `li`) with the IDM driver for `n` steps while the lead moves by
/// `lead_accel(t_local)` and `lead_y(t_local)`; `brake_hard` = Some((a_peak, hold_until_step, release_dv)) starts
/// with a hard braking. Returns false on a collision (gap below `min_gap`).
#[allow(clippy::too_many_arguments)]
fn follow(
    seg: &mut Seg,
    li: usize,
    n: usize,
    lead_accel: &dyn Fn(f64) -> f64,
    lead_y: &dyn Fn(f64) -> f64,
    drv: &DriverParams,
    mut brake_hard: Option<(f64, usize, f64)>,
    s: &SynthSettings,
) -> bool {
    let dt = s.dt_s;
    let d = &s.driver;
    let w = s.lane_width_m;
    let react = (drv.reaction_s / dt).round() as usize;
    let mut a_act = seg.ego.a.last().copied().unwrap_or(0.0);
    for _ in 0..n {
        let k = seg.k();
        let t = k as f64 * dt;
        let lead = &seg.actors[li];
        let width = lead.width;
        let Some(li_k) = lead.trace.idx(k) else { return false };
        let gap_now = lead.trace.x[li_k] - seg.ego.x[k];
        let overlap = lead.trace.y[li_k].abs() < (width + s.traffic.ego_width_m) / 2.0;
        if overlap && gap_now < s.min_gap_after_onset_m {
            return false;
        }
        // Perceived state a reaction time ago (or the earliest known).
        let kp = k.saturating_sub(react).max(lead.trace.k0);
        let lp = kp - lead.trace.k0;
        let in_lane = lead.trace.y[lp].abs() - width / 2.0 < w / 2.0;
        let gap_p = lead.trace.x[lp] - seg.ego.x[kp];
        let v_lp = lead.trace.v[lp];
        let v = seg.ego.v[k];
        let pedal_prev = seg.pedal.last().copied().unwrap_or(false);
        let (pedal, a_cmd, tau) = match brake_hard {
            Some((a_peak, hold_until, release_dv)) => {
                let v_l = lead.trace.v[li_k];
                if k >= hold_until && (v <= v_l + release_dv || v < 0.3) {
                    brake_hard = None;
                    let c = idm(v, in_lane.then_some(gap_p), v_lp, drv.v0, drv.t_hw, d).max(-drv.b_clamp);
                    let (p, c) = if drv.acc { (false, c) } else { pedal_logic(c, pedal_prev, d) };
                    (p, c, drv.tau_accel_s)
                } else {
                    (true, -a_peak, d.brake_lag_s)
                }
            }
            None => {
                let c = idm(v, in_lane.then_some(gap_p), v_lp, drv.v0, drv.t_hw, d).max(-drv.b_clamp);
                let (p, c) = if drv.acc { (false, c) } else { pedal_logic(c, pedal_prev, d) };
                (p, c, drv.tau_accel_s)
            }
        };
        a_act += (a_cmd - a_act) * lag(dt, tau);
        let a_lead = lead_accel(t);
        let y_next = lead_y(t + dt);
        seg.actors[li].trace.advance(a_lead, y_next, dt);
        seg.push_ego(a_act, pedal, drv.acc, dt);
    }
    true
}

/// Parameters of the driver (or ACC) in one episode.
#[derive(Debug, Clone, Copy)]
struct DriverParams {
    reaction_s: f64,
    t_hw: f64,
    v0: f64,
    b_clamp: f64,
    tau_accel_s: f64,
    acc: bool,
}

fn draw_driver<R: Rng + ?Sized>(rng: &mut R, s: &SynthSettings, v_ref: f64, b_clamp: f64) -> DriverParams {
    DriverParams {
        reaction_s: uni(rng, s.driver.reaction_s),
        t_hw: uni(rng, s.driver.time_headway_s),
        v0: v_ref + uni(rng, [3.0, 6.0]),
        b_clamp,
        tau_accel_s: s.driver.accel_lag_s,
        acc: false,
    }
}

/// Lane change out of the lead at local time `t_lc`: returns the time its centre leaves the lane.
fn exit_time(t_lc: f64, dur: f64, side: f64, w: f64) -> f64 {
    let q = Quintic::new(0.0, 0.0, 0.0, side * w, 0.0, 0.0, dur);
    t_lc + quintic_crossing(&q, side * w / 2.0).unwrap_or(dur / 2.0)
}

fn side<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    if rng.random_bool(0.5) { 1.0 } else { -1.0 }
}

/// Car following with a gentle (Normal) or moderately braking (Moderate) lead, or under ACC (`acc`).
fn build_following<R: Rng + ?Sized>(
    rng: &mut R,
    s: &SynthSettings,
    v_start: f64,
    design: Design,
    acc: bool,
) -> Result<Seg, Reject> {
    let dt = s.dt_s;
    let w = s.lane_width_m;
    let mut seg = Seg::new(v_start);
    let b_clamp = match (acc, design) {
        (true, _) => s.driver.acc_decel_max_mps2,
        (false, Design::Moderate) => s.driver.moderate_decel_max_mps2,
        _ => s.driver.normal_decel_max_mps2,
    };
    let mut drv = draw_driver(rng, s, v_start, b_clamp);
    if acc {
        // The ACC drives (no pedal logic) and the log's `adas` flag is on for the whole stretch.
        drv.acc = true;
        drv.reaction_s = s.driver.acc_reaction_s;
        drv.t_hw = s.driver.acc_time_headway_s;
    }
    let pre = if acc { 2.0 } else { 0.0 };
    // ADAS engages before the lead is acquired.
    for _ in 0..((pre / dt).round() as usize) {
        seg.push_ego(0.0, false, acc, dt);
    }
    let k0 = seg.k();
    let gap0 = s.driver.idm_s0_m + v_start * drv.t_hw * uni(rng, [1.0, 1.3]);
    let (class, width, length) = pick_class(rng, s);
    let y_wander = uni(rng, [-0.15, 0.15]);
    let v_lead0 = (v_start + uni(rng, [-0.5, 0.5])).max(0.0);
    seg.actors.push(Actor {
        role: if acc { Role::AdasLead } else { Role::Lead },
        class,
        width,
        length,
        trace: Trace::start(k0, seg.ego.x[k0] + gap0, v_lead0, y_wander),
        protect: vec![],
        no_switch_before: (k0 as f64) * dt + 1.0,
    });
    let t_follow = uni(rng, if acc { s.episodes.adas_follow_s } else { s.episodes.follow_s });
    let mut pulses = lead_plan(rng, t_follow, v_lead0, s);
    // A following episode starts with `history_s` of steady following (the lead at its start speed) before its
    // first speed change, so that a braking it causes has the full alarm window before it; the rest of the
    // episode is the one drawn, shifted (ACC stretches are no cases and keep their timing).
    let quiet = if acc { 0.0 } else { s.episodes.history_s };
    pulses.iter_mut().for_each(|p| p.0 += quiet);
    let t_follow = t_follow + quiet;
    if design == Design::Moderate {
        let t0 = quiet + uni(rng, [5.0, 10.0]);
        let a = uni(rng, s.traffic.moderate_lead_decel_mps2);
        let dur = uni(rng, [1.5, 3.0]).min(2.0 * (v_lead0 - 1.0).max(0.5) / a);
        pulses.retain(|(tp, dp, _)| tp + dp < t0 || *tp > t0 + dur + 2.0);
        pulses.push((t0, dur, -a));
    }
    let side_out = side(rng);
    let lc_dur = uni(rng, [3.0, 4.5]);
    let t_lc = t_follow; // local to lead start
    let t_out = exit_time(t_lc, lc_dur, side_out, w);
    let yf = lane_change(y_wander, side_out * w, t_lc, lc_dur);
    let t0 = k0 as f64 * dt;
    let n = ((t_out + s.episodes.after_exit_s) / dt).round() as usize;
    let acc_f = move |t: f64| plan_accel(&pulses, t - t0);
    let y_f = move |t: f64| yf(t - t0);
    if !follow(&mut seg, 0, n, &acc_f, &y_f, &drv, None, s) {
        return Err(Reject::Collision);
    }
    seg.actors[0].trace.finish();
    let (t_s, t_e) = (t0, t0 + t_out);
    if acc {
        seg.adas_windows.push((0.0, seg.k() as f64 * dt));
    } else {
        seg.events.push(EventDraft {
            kind: EventKind::CarFollowing,
            design,
            actor: 0,
            t_start: t_s,
            t_end: t_e,
            crossing_t: None,
            entry_t: None,
            slow: false,
            scene: None,
            onset_k: None,
        });
    }
    Ok(seg)
}

/// Strength of one braking of a long car-following episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Braking {
    /// The lead slows gently; the driver brakes lightly (IDM, capped below 0.25 g).
    Light,
    /// The lead brakes moderately; the driver brakes between 0.25 g and 0.4 g.
    Moderate,
    /// The lead brakes hard; the driver brakes hard (≥ 0.4 g) after a reaction time.
    Hard,
}

/// The lead brakings of a long episode: (start, strength, lead deceleration, duration), spaced by
/// `spacing_s`, strengths drawn with the configured shares.
fn long_brakings<R: Rng + ?Sized>(rng: &mut R, s: &SynthSettings, t_follow: f64) -> Vec<(f64, Braking, f64, f64)> {
    let l = &s.long_following;
    let mut brakings = vec![];
    let mut t = uni(rng, l.first_braking_s);
    while t < t_follow - l.after_last_braking_s {
        let u: f64 = rng.random();
        let kind = if u < l.hard_share {
            Braking::Hard
        } else if u < l.hard_share + l.moderate_share {
            Braking::Moderate
        } else {
            Braking::Light
        };
        let (a, dur) = match kind {
            Braking::Light => (uni(rng, l.light_lead_decel_mps2), uni(rng, [2.0, 4.0])),
            Braking::Moderate => (uni(rng, s.traffic.moderate_lead_decel_mps2), uni(rng, [1.5, 3.0])),
            Braking::Hard => (uni(rng, l.hard_lead_decel_mps2), uni(rng, [1.5, 2.5])),
        };
        brakings.push((t, kind, a, dur));
        t += uni(rng, l.spacing_s);
    }
    brakings
}

/// The lead's acceleration pulses of a long episode: gentle changes away from the brakings, each braking a sin²
/// pulse (scaled so the lead stays at ≥ 2 m/s), then a recovery to the speed before within 6–10 s.
fn long_lead_plan<R: Rng + ?Sized>(
    rng: &mut R,
    s: &SynthSettings,
    t_follow: f64,
    v_lead0: f64,
    brakings: &[(f64, Braking, f64, f64)],
) -> Vec<(f64, f64, f64)> {
    let mut pulses = lead_plan(rng, t_follow, v_lead0, s);
    for &(t0, _, _, dur) in brakings {
        // Steady following over the `history_s` before each lead braking (nothing for the driver to brake for).
        pulses.retain(|(tp, dp, _)| tp + dp < t0 - s.episodes.history_s || *tp > t0 + dur + 8.0);
    }
    let mut events: Vec<(f64, f64, f64, bool)> = pulses.iter().map(|&(a, b, c)| (a, b, c, false)).collect();
    events.extend(brakings.iter().map(|&(t0, _, a, dur)| (t0, dur, -a, true)));
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut v_plan = v_lead0;
    let mut all = vec![];
    for (t0, dur, amp, is_brake) in events {
        let mut amp = amp;
        if v_plan + amp * dur / 2.0 < 2.0 {
            amp = (2.0 - v_plan).min(0.0) * 2.0 / dur;
        }
        let dv = amp * dur / 2.0;
        all.push((t0, dur, amp));
        v_plan += dv;
        if is_brake && dv < 0.0 {
            let rec = uni(rng, [6.0, 10.0]);
            let t1 = t0 + dur + uni(rng, [1.0, 3.0]);
            all.push((t1, rec, -2.0 * dv / rec));
            v_plan -= dv;
        }
    }
    all
}

/// Long car following (the shape of real drives, `docs/synth.md`): one lead for minutes, gentle speed changes,
/// and every `spacing_s` a lead braking of a drawn strength (light, moderate or hard) that makes
/// the driver brake accordingly; the lead finally changes lane out.
fn build_long_following<R: Rng + ?Sized>(rng: &mut R, s: &SynthSettings, v_start: f64) -> Result<Seg, Reject> {
    let dt = s.dt_s;
    let w = s.lane_width_m;
    let l = &s.long_following;
    let mut seg = Seg::new(v_start);
    let mut drv = draw_driver(rng, s, v_start, s.driver.normal_decel_max_mps2);
    let gap0 = s.driver.idm_s0_m + v_start * drv.t_hw * uni(rng, [1.0, 1.3]);
    let (class, width, length) = pick_class(rng, s);
    let y_wander = uni(rng, [-0.15, 0.15]);
    let v_lead0 = (v_start + uni(rng, [-0.5, 0.5])).max(0.0);
    seg.actors.push(Actor {
        role: Role::Lead,
        class,
        width,
        length,
        trace: Trace::start(0, gap0, v_lead0, y_wander),
        protect: vec![],
        no_switch_before: 1.0,
    });
    let t_follow = uni(rng, l.duration_s);
    let brakings = long_brakings(rng, s, t_follow);
    let all = long_lead_plan(rng, s, t_follow, v_lead0, &brakings);
    let side_out = side(rng);
    let lc_dur = uni(rng, [3.0, 4.5]);
    let t_out = exit_time(t_follow, lc_dur, side_out, w);
    let yf = lane_change(y_wander, side_out * w, t_follow, lc_dur);
    let acc_f = move |t: f64| plan_accel(&all, t);
    let y_f = move |t: f64| yf(t);
    let n_total = ((t_out + s.episodes.after_exit_s) / dt).round() as usize;
    // Drive: IDM with the cap of the braking in progress; a hard braking switches to the hard-braking driver
    // a reaction time after the lead starts braking.
    let cap_normal = s.driver.normal_decel_max_mps2;
    let mut k_done = 0usize;
    for &(t0, kind, _, dur) in &brakings {
        // Protect the onset region from dropouts and id switches (as for the other episodes).
        seg.actors[0].protect.push((t0 - 1.0, t0 + dur + 3.0));
        let k_react = ((t0 + drv.reaction_s) / dt).round() as usize;
        let k_until = ((t0 + dur + 6.0) / dt).round() as usize;
        match kind {
            Braking::Light => continue,
            Braking::Moderate => {
                let k0 = ((t0 - 0.5) / dt).round() as usize;
                drv.b_clamp = cap_normal;
                if !follow(&mut seg, 0, k0.saturating_sub(k_done), &acc_f, &y_f, &drv, None, s) {
                    return Err(Reject::Collision);
                }
                drv.b_clamp = s.driver.moderate_decel_max_mps2;
                if !follow(&mut seg, 0, k_until.saturating_sub(k0.max(k_done)), &acc_f, &y_f, &drv, None, s) {
                    return Err(Reject::Collision);
                }
            }
            Braking::Hard => {
                drv.b_clamp = cap_normal;
                if !follow(&mut seg, 0, k_react.saturating_sub(k_done), &acc_f, &y_f, &drv, None, s) {
                    return Err(Reject::Collision);
                }
                let a_peak = uni(rng, l.hard_driver_decel_mps2);
                let hold = k_react.max(k_done) + (uni(rng, [0.8, 1.5]) / dt).round() as usize;
                drv.b_clamp = s.driver.moderate_decel_max_mps2;
                let brake = Some((a_peak, hold, 0.0));
                if !follow(&mut seg, 0, k_until.saturating_sub(k_react.max(k_done)), &acc_f, &y_f, &drv, brake, s) {
                    return Err(Reject::Collision);
                }
            }
        }
        k_done = seg.k();
    }
    drv.b_clamp = cap_normal;
    let rest = n_total.saturating_sub(seg.k());
    if !follow(&mut seg, 0, rest, &acc_f, &y_f, &drv, None, s) {
        return Err(Reject::Collision);
    }
    seg.actors[0].trace.finish();
    seg.events.push(EventDraft {
        kind: EventKind::CarFollowing,
        design: Design::Mixed,
        actor: 0,
        t_start: 0.0,
        t_end: t_out,
        crossing_t: None,
        entry_t: None,
        slow: false,
        scene: None,
        onset_k: None,
    });
    Ok(seg)
}

/// The scene domain of dangerous car following: the gaps at onset for which [`build_dangerous_cf`] can build a
/// history (an opening scene needs room for the lead to have pulled away from the history's minimum gap).
pub(super) fn scene_domain(s: &SynthSettings) -> SceneDomain {
    SceneDomain {
        a: s.onset.a_tm_mps2,
        min_gap: s.onset.min_gap_m,
        max_gap: s.onset.max_gap_m,
        opening_accel: s.onset.opening_accel_mps2,
        opening_gap: s.dangerous.min_history_gap_m.max(s.onset.min_gap_m),
    }
}

/// Dangerous car following: the scene at onset is drawn from the fitted population (see `scene`), the history
/// before onset is a steady following phase then a manoeuvre (quintic in the gap) ending exactly in that scene,
/// and after onset the driver brakes hard. The scene is drawn once: histories and the braking after onset are
/// retried (up to `history_tries`) for the same scene, so the retries do not reshape the drawn population; the
/// scene is given up only when all of them fail (`build_world` counts that in `rejected_draws`).
// The history before onset and the braking after it are one retry loop over the same scene (docs/synth.md):
// its steps share the scene, the lead curve and the driver, so it stays one function.
#[allow(clippy::too_many_lines)]
fn build_dangerous_cf<R: Rng + ?Sized>(
    rng: &mut R,
    s: &SynthSettings,
    tilt: Option<&Tilt>,
    _rejected: &mut usize,
) -> Result<Seg, Reject> {
    let dt = s.dt_s;
    let w = s.lane_width_m;
    let pop = population(&s.onset, &scene_domain(s)).ok_or(Reject::Scene)?;
    // A driver's onsets: the population re-weighted by its tilt (`synth::drivers`); without one the population.
    let sc = pop.sample_for(rng, tilt).ok_or(Reject::Scene)?;
    let dg = &s.dangerous;
    // Opening scenes (negative 1/TTC): the lead pulls away from a closer steady gap; closing: it slows down.
    let dv = sc.v_t - sc.v;
    let opening = dv > 0.0;
    let g_min = dg.min_history_gap_m.min(dg.min_history_gap_frac * sc.gap);
    for attempt in 0..dg.history_tries {
        let n_s = (uni(rng, dg.steady_s) / dt).round() as usize;
        let (t_m, d_s) = if opening {
            // Relative speed 0 → dv with a smooth profile covers about dv·T/2 of gap (peak relative
            // acceleration ≈ 1.5·dv/T): T between that and the room the gap leaves.
            let lo = dg.opening_manoeuvre_s[0].max(0.6 * dv);
            let hi = dg.opening_manoeuvre_s[1].max(lo).max((2.0 * (sc.gap - g_min) / dv.max(1e-9)).min(8.0));
            let t = uni(rng, [lo, hi]);
            (t, (sc.gap - uni(rng, [0.4, 0.5]) * dv * t).max(g_min))
        } else if attempt < dg.history_tries / 2 {
            // Steady following at a time headway, then the manoeuvre.
            let t = uni(rng, dg.manoeuvre_s);
            (t, uni(rng, dg.steady_thw_s) * (sc.v + s.driver.coast_decel_mps2 * t) + 1.0)
        } else {
            // A steady gap consistent with closing at about half the final relative speed on average.
            let t = uni(rng, [dg.manoeuvre_s[0].max(-dv / 4.0), dg.manoeuvre_s[1].max(-dv / 2.0)]);
            (t, sc.gap - uni(rng, [0.4, 0.6]) * dv * t)
        };
        let n_m = ((t_m / dt).round() as usize).max(1);
        let t_m = n_m as f64 * dt;
        // Long enough a history for the full alarm window before the onset (`history_s`): the steady phase grows.
        let n_s = n_s.max(((s.episodes.history_s / dt).ceil() as usize).saturating_sub(n_m));
        let a_ec = -uni(rng, [0.0, s.driver.coast_decel_mps2]);
        let lead_brakes = rng.random_bool(dg.lead_brake_share.clamp(0.0, 1.0));
        let a_l0 = if lead_brakes { -uni(rng, dg.lead_decel_mps2) } else { uni(rng, [-0.3, 0.3]) };
        let v_s = sc.v - a_ec * t_m;
        let q = Quintic::new(d_s, 0.0, 0.0, sc.gap, dv, a_l0 - a_ec, t_m);
        // Validate the manoeuvre.
        let mut ok = v_s <= s.traffic.lead_speed_range_mps[1] + 5.0;
        let mut i = 0;
        while ok && i <= n_m {
            let tl = i as f64 * dt;
            let (g, gd, gdd) = q.eval(tl);
            let ve = v_s + a_ec * tl;
            let (vl, al) = (ve + gd, a_ec + gdd);
            ok = g >= g_min - 1e-9
                && g <= 150.0
                && vl >= 0.0
                && al >= -dg.lead_decel_limit_mps2
                && al <= dg.lead_accel_limit_mps2;
            i += 1;
        }
        if !ok {
            continue;
        }
        // Build: steady + manoeuvre (ego accels prescribed), lead from the gap curve.
        let mut seg = Seg::new(v_s);
        let (class, width, length) = pick_class(rng, s);
        let y_l = uni(rng, [-0.15, 0.15]);
        let mut tr = Trace::start(0, d_s, v_s, y_l);
        for _ in 0..n_s {
            seg.push_ego(0.0, false, false, dt);
            tr.advance(0.0, y_l, dt);
        }
        for i in 0..n_m {
            seg.push_ego(a_ec, false, false, dt);
            let (g, gd, _) = q.eval((i + 1) as f64 * dt);
            let (_, _, gdd0) = q.eval(i as f64 * dt);
            let ke = seg.k();
            tr.a.push(a_ec + gdd0);
            tr.x.push(seg.ego.x[ke] + g);
            tr.v.push(seg.ego.v[ke] + gd);
            tr.y.push(y_l);
        }
        let k_on = seg.k();
        let t_on = k_on as f64 * dt;
        // Pin the onset state exactly to the scene (removes rounding of the manoeuvre integration).
        tr.x[k_on] = seg.ego.x[k_on] + sc.gap;
        tr.v[k_on] = sc.v_t;
        seg.actors.push(Actor {
            role: Role::Lead,
            class,
            width,
            length,
            trace: tr,
            protect: vec![(t_on - s.sensor.protect_s, t_on + s.sensor.protect_s)],
            no_switch_before: 1.0,
        });
        // After onset.
        let t_lb2 = if lead_brakes { uni(rng, [0.5, 2.5]) } else { 0.0 };
        let t_hold_l = uni(rng, [2.0, 4.0]);
        let a_up = uni(rng, [0.5, 1.2]);
        let t_up = uni(rng, [3.0, 6.0]);
        let t_post = uni(rng, dg.post_s);
        let side_out = side(rng);
        let lc_dur = uni(rng, [3.0, 4.5]);
        let t_out_rel = exit_time(t_post, lc_dur, side_out, w);
        let yf = lane_change(y_l, side_out * w, t_post, lc_dur);
        let lead_acc = move |t: f64| {
            let r = t - t_on;
            if r < t_lb2 {
                a_l0
            } else if r < t_lb2 + t_hold_l || r >= t_lb2 + t_hold_l + t_up {
                0.0
            } else {
                a_up
            }
        };
        let mut a_peak = uni(rng, dg.driver_peak_decel_mps2);
        let drv = draw_driver(rng, s, sc.v.max(5.0), s.driver.moderate_decel_max_mps2);
        let hold = ((uni(rng, [0.8, 1.5]) / dt).round() as usize) + k_on;
        let n = ((t_out_rel + s.episodes.after_exit_s) / dt).round() as usize;
        loop {
            let mut trial = seg.clone();
            let y_c = |t: f64| yf(t - t_on);
            if follow(&mut trial, 0, n, &lead_acc, &y_c, &drv, Some((a_peak, hold, 0.3)), s) {
                trial.actors[0].trace.finish();
                trial.events.push(EventDraft {
                    kind: EventKind::CarFollowing,
                    design: Design::Dangerous,
                    actor: 0,
                    t_start: 0.0,
                    t_end: t_on + t_out_rel,
                    crossing_t: None,
                    entry_t: None,
                    slow: false,
                    scene: Some(sc),
                    onset_k: Some(k_on),
                });
                // A label check failing here would redraw the scene in `build_world`: try another history.
                let view = sg_view(&trial, s);
                if segment_labels_ok(&view, s) && segment_histories_ok(&view, s) {
                    return Ok(trial);
                }
                break;
            }
            a_peak += 1.0;
            if a_peak > dg.driver_peak_decel_limit_mps2 {
                break;
            }
        }
    }
    Err(Reject::Scene)
}

/// Length of the lane-line dropout over the middle of an ego lane change (`hard_cases`), s.
pub const HARD_LANE_DROPOUT_S: f64 = 3.0;
/// Pause of a slow cut-in (`hard_cases`) with its near edge [`SLOW_CUT_IN_PEN_M`] over the line, s.
pub const SLOW_CUT_IN_PAUSE_S: f64 = 5.0;
/// Penetration of a slow cut-in's near edge into the ego lane during its pause, m.
pub const SLOW_CUT_IN_PEN_M: f64 = 0.3;

/// Lateral path of a cutting car from its lane centre (`sd`·w) to the ego lane's (0), from its start: one
/// quintic over `dur`, or (slow) a quintic over 0.5·`dur` to the near edge [`SLOW_CUT_IN_PEN_M`] over the line,
/// a pause of [`SLOW_CUT_IN_PAUSE_S`] and a quintic over 0.6·`dur` to the centre.
#[derive(Debug, Clone, Copy)]
struct CutInPath {
    a: Quintic,
    b: Quintic,
    pause: f64,
    slow: bool,
}

impl CutInPath {
    fn new(sd: f64, w: f64, edge_y: f64, dur: f64, slow: bool) -> Self {
        if !slow {
            let q = Quintic::new(sd * w, 0.0, 0.0, 0.0, 0.0, 0.0, dur);
            return Self { a: q, b: q, pause: 0.0, slow };
        }
        let y1 = sd * (edge_y - SLOW_CUT_IN_PEN_M);
        Self {
            a: Quintic::new(sd * w, 0.0, 0.0, y1, 0.0, 0.0, 0.5 * dur),
            b: Quintic::new(y1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.6 * dur),
            pause: SLOW_CUT_IN_PAUSE_S,
            slow,
        }
    }
    /// How much longer than one quintic over `dur` the path takes, s.
    fn extra_s(&self) -> f64 {
        if self.slow { self.a.t_end + self.pause + self.b.t_end - self.a.t_end / 0.5 } else { 0.0 }
    }
    fn eval(&self, t: f64) -> f64 {
        if !self.slow || t <= self.a.t_end {
            return self.a.eval(t).0;
        }
        self.b.eval(t - self.a.t_end - self.pause).0
    }
    /// First time the path reaches `y` (it is monotone).
    fn crossing(&self, y: f64) -> Option<f64> {
        if !self.slow {
            return quintic_crossing(&self.a, y);
        }
        quintic_crossing(&self.a, y).or_else(|| quintic_crossing(&self.b, y).map(|t| t + self.a.t_end + self.pause))
    }
}

/// A cut-in from the left or right adjacent lane.
fn build_cut_in<R: Rng + ?Sized>(
    rng: &mut R,
    s: &SynthSettings,
    v: f64,
    design: Design,
    with_lead: bool,
) -> Result<Seg, Reject> {
    let dt = s.dt_s;
    let w = s.lane_width_m;
    let ci = &s.cut_in;
    let dangerous = design == Design::Dangerous;
    let sd = side(rng);
    let (class, width, length) = (TargetClass::Car, uni(rng, [1.7, 1.95]), uni(rng, [4.1, 4.9]));
    let gap_x = uni(rng, if dangerous { ci.dangerous_gap_m } else { ci.normal_gap_m });
    let dv = uni(rng, if dangerous { ci.dangerous_closing_mps } else { ci.normal_closing_mps });
    let v_c = (v - dv).max(1.0);
    // With a lead, the ego follows it for a while before the car cuts in between (a car-following episode).
    let t_ls = uni(rng, if with_lead { [9.0, 12.0] } else { [1.5, 3.0] });
    let lc_dur = uni(rng, ci.lateral_duration_s);
    let edge_y = (w + width) / 2.0; // |y| at which the near edge is on the line
    // `hard_cases`: a normal cut-in without a lead pauses with its near edge over the line (no extra draws).
    let path = CutInPath::new(sd, w, edge_y, lc_dur, s.hard_cases && !dangerous && !with_lead);
    let t_x = t_ls + path.crossing(sd * edge_y).ok_or(Reject::Scene)?;
    // Lateral penetration of the near edge at onset (fraction of lane width, + inside).
    let (mu, sig) = if dangerous {
        (ci.dangerous_onset_pen_mean, ci.dangerous_onset_pen_sd)
    } else {
        (ci.normal_onset_pen_mean, ci.normal_onset_pen_sd)
    };
    let z: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng);
    let pen = ((mu + sig * z) * w).clamp(-(w - width) / 2.0 * 0.8, (w + width) / 2.0 * 0.9);
    let t_on = t_ls + path.crossing(sd * (edge_y - pen)).ok_or(Reject::Scene)?;
    let t_entry = t_ls + path.crossing(sd * w / 2.0).ok_or(Reject::Scene)?;
    let k_on = (t_on / dt).round() as usize;
    // A slow cut-in closes in slowly (a fifth of the drawn closing speed), so it is still ahead at its entry.
    let v_c = if path.slow { (v - 0.2 * dv).max(1.0) } else { v_c };
    let gap_at = |t: f64| gap_x + (v_c - v) * (t - t_x);
    if gap_at(0.0) > 150.0 || gap_at(k_on as f64 * dt) < 1.5 || (path.slow && gap_at(t_entry) < 3.0) {
        return Err(Reject::Scene);
    }
    let mut seg = Seg::new(v);
    let t_accel = t_x + path.extra_s() + uni(rng, [5.0, 8.0]);
    let a_up = uni(rng, [0.6, 1.2]);
    let t_exit_lc = t_accel + uni(rng, [3.0, 5.0]);
    let side_out = side(rng);
    let lc2 = uni(rng, [3.0, 4.5]);
    let t_out = exit_time(t_exit_lc, lc2, side_out, w);
    let y_in = move |t: f64| if t <= t_ls { sd * w } else { path.eval(t - t_ls) };
    let y_out = lane_change(0.0, side_out * w, t_exit_lc, lc2);
    let y_f = move |t: f64| if t < t_exit_lc { y_in(t) } else { y_out(t) };
    let a_f = move |t: f64| if t >= t_accel && t < t_accel + 4.0 { a_up } else { 0.0 };
    let mut tr = Trace::start(0, gap_at(0.0), v_c, sd * w);
    // Before onset: ego cruises, car keeps its speed.
    for k in 0..k_on {
        seg.push_ego(0.0, false, false, dt);
        tr.advance(0.0, y_f((k + 1) as f64 * dt), dt);
    }
    let p = s.sensor.protect_s;
    seg.actors.push(Actor {
        role: Role::CutIn,
        class,
        width,
        length,
        trace: tr,
        protect: if path.slow {
            vec![(t_on - p, t_on + p), (t_x - p, t_x + p), (t_entry - p, t_entry + p)]
        } else {
            vec![(t_on - p, t_on + p), (t_x - p, t_x + p)]
        },
        // A slow cut-in keeps its track id until it has been in the lane for a while (extraction wants 1 s).
        no_switch_before: if path.slow { t_x.max(t_on).max(t_entry + 1.5) + p } else { t_x.max(t_on) + p },
    });
    if with_lead {
        // The old lead, at the ego's speed well ahead of the cutting car (which is slower and falls back).
        let gap_lead = gap_at(0.0).max(gap_x) + uni(rng, [15.0, 30.0]);
        let n_all = ((t_out + s.episodes.after_exit_s) / dt).round() as usize;
        let mut tl = Trace::start(0, gap_lead, v, 0.0);
        for _ in 0..n_all {
            tl.advance(0.0, 0.0, dt);
        }
        tl.finish();
        let (lw, ll) = (uni(rng, [1.7, 1.95]), uni(rng, [4.1, 4.9]));
        let no_switch = tl.x.len() as f64 * dt;
        seg.actors.push(Actor {
            role: Role::Lead,
            class: TargetClass::Car,
            width: lw,
            length: ll,
            trace: tl,
            protect: vec![(t_on - p, t_on + p), (t_x - p, t_x + p)],
            no_switch_before: no_switch,
        });
    }
    let mut a_peak = uni(rng, if dangerous { ci.dangerous_peak_decel_mps2 } else { ci.normal_peak_decel_mps2 });
    let drv = draw_driver(rng, s, v, s.driver.normal_decel_max_mps2.min(if dangerous { 9.0 } else { 2.0 }));
    let hold = k_on + ((uni(rng, [0.6, 1.2]) / dt).round() as usize);
    let n = (((t_out + s.episodes.after_exit_s) / dt).round() as usize).saturating_sub(k_on);
    for _ in 0..4 {
        let mut trial = seg.clone();
        if follow(&mut trial, 0, n, &a_f, &y_f, &drv, Some((a_peak, hold, if dangerous { -0.5 } else { 0.3 })), s) {
            trial.actors[0].trace.finish();
            trial.events.push(EventDraft {
                kind: EventKind::CutIn,
                design,
                actor: 0,
                t_start: t_ls,
                t_end: t_out,
                crossing_t: Some(t_x),
                entry_t: s.hard_cases.then_some(t_entry),
                slow: path.slow,
                scene: None,
                onset_k: Some(k_on),
            });
            return Ok(trial);
        }
        if !dangerous {
            break;
        }
        a_peak += 1.0;
    }
    Err(Reject::Collision)
}

/// The ego changes into the adjacent lane on a random side (quintic over 3–5 s) at constant speed, with a car
/// ahead in that lane (in the ego's lane after the change, seen for 3 s: what a naive cut-in detector takes for
/// a cut-in) and one in the lane on the other side (so the change is visible without lane lines too).
fn build_ego_lane_change<R: Rng + ?Sized>(rng: &mut R, s: &SynthSettings, v: f64) -> Seg {
    let dt = s.dt_s;
    let w = s.lane_width_m;
    let sd = side(rng);
    let t_lc = uni(rng, [3.0, 5.0]);
    let dur = uni(rng, [3.0, 5.0]);
    let n = ((t_lc + dur + 3.0) / dt).round() as usize;
    let y_ego = lane_change(0.0, sd * w, t_lc, dur);
    let mut seg = Seg::new(v);
    let mut cars = Vec::new();
    for (y, gap) in [(sd * w, uni(rng, [20.0, 40.0])), (-sd * w, uni(rng, [25.0, 50.0]))] {
        let vc = v + uni(rng, [-0.5, 0.5]);
        let y = y + uni(rng, [-0.15, 0.15]);
        let mut tr = Trace::start(0, gap, vc, y);
        for _ in 0..n {
            tr.advance(0.0, y, dt);
        }
        tr.finish();
        let (class, width, length) = pick_class(rng, s);
        cars.push(Actor {
            role: Role::Adjacent,
            class,
            width,
            length,
            trace: tr,
            protect: vec![],
            no_switch_before: 1.0,
        });
    }
    for k in 0..n {
        seg.ego.advance(0.0, y_ego((k + 1) as f64 * dt), dt);
        seg.pedal.push(false);
        seg.adas.push(false);
    }
    seg.actors = cars;
    seg.ego_lane_changes.push((t_lc, t_lc + dur, if sd > 0.0 { 1 } else { -1 }));
    seg
}

/// Free driving from `v_a` to `v_b` (sin² acceleration pulse), no lead.
fn build_transition(s: &SynthSettings, v_a: f64, v_b: f64, hold_s: f64) -> Seg {
    let dt = s.dt_s;
    let d = &s.driver;
    let dv = v_b - v_a;
    let t_p = (2.0 * dv.abs() / s.episodes.transition_accel_mps2).max(1.0);
    let n_p = (t_p / dt).ceil() as usize;
    let n_h = (hold_s / dt).round() as usize;
    let w: Vec<f64> = (0..n_p).map(|i| (std::f64::consts::PI * (i as f64 + 0.5) / n_p as f64).sin().powi(2)).collect();
    let sw: f64 = w.iter().sum::<f64>() * dt;
    let mut seg = Seg::new(v_a);
    let mut pedal = false;
    for _ in 0..n_h {
        seg.push_ego(0.0, false, false, dt);
    }
    for wi in &w {
        let a = dv * wi / sw;
        pedal = if pedal { a < -d.brake_off_mps2 } else { a < -d.brake_on_mps2 };
        seg.push_ego(a, pedal, false, dt);
    }
    for _ in 0..n_h {
        seg.push_ego(0.0, false, false, dt);
    }
    seg
}

impl World {
    fn append(&mut self, seg: Seg) {
        let off_k = self.ego.trace.x.len() - 1;
        let off_x = self.ego.trace.x[off_k];
        let off_t = off_k as f64 * self.dt;
        // A segment is built in the lane frame of the ego's lane at its start.
        let off_y = self.lane_y;
        let e = &mut self.ego.trace;
        e.x.extend(seg.ego.x[1..].iter().map(|x| x + off_x));
        e.v.extend_from_slice(&seg.ego.v[1..]);
        e.y.extend(seg.ego.y[1..].iter().map(|y| y + off_y));
        if let Some(&y_end) = seg.ego.y.last() {
            self.lane_y = off_y + (y_end / self.lane_width).round() * self.lane_width;
        }
        self.ego_lane_changes.extend(seg.ego_lane_changes.iter().map(|&(a, b, d)| (a + off_t, b + off_t, d)));
        e.a.extend_from_slice(&seg.ego.a);
        self.ego.pedal.extend_from_slice(&seg.pedal);
        self.ego.adas.extend_from_slice(&seg.adas);
        let base = self.actors.len();
        for mut a in seg.actors {
            a.trace.k0 += off_k;
            a.trace.x.iter_mut().for_each(|x| *x += off_x);
            a.trace.y.iter_mut().for_each(|y| *y += off_y);
            a.protect.iter_mut().for_each(|p| *p = (p.0 + off_t, p.1 + off_t));
            a.no_switch_before += off_t;
            self.actors.push(a);
        }
        for mut ev in seg.events {
            ev.actor += base;
            ev.t_start += off_t;
            ev.t_end += off_t;
            ev.crossing_t = ev.crossing_t.map(|t| t + off_t);
            ev.entry_t = ev.entry_t.map(|t| t + off_t);
            ev.onset_k = ev.onset_k.map(|k| k + off_k);
            self.events.push(ev);
        }
        self.adas_windows.extend(seg.adas_windows.into_iter().map(|(a, b)| (a + off_t, b + off_t)));
    }
    fn v_now(&self) -> f64 {
        self.ego.trace.v[self.ego.trace.v.len() - 1]
    }
    /// The lane-line dropouts of `hard_cases`: [`HARD_LANE_DROPOUT_S`] over the middle of every ego lane
    /// change, with its direction (+1 left / −1 right).
    pub fn ego_lane_change_dropouts(&self) -> Vec<(f64, f64, i8)> {
        self.ego_lane_changes
            .iter()
            .map(|&(a, b, d)| {
                let m = 0.5 * (a + b);
                (m - 0.5 * HARD_LANE_DROPOUT_S, m + 0.5 * HARD_LANE_DROPOUT_S, d)
            })
            .collect()
    }
    /// Trip duration, s.
    pub fn duration(&self) -> f64 {
        (self.ego.trace.x.len() - 1) as f64 * self.dt
    }
}

/// One episode to place in a trip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Episode {
    /// Car following with the given design.
    Following(Design),
    /// Cut-in with the given design.
    CutIn(Design),
    /// ADAS (ACC) following stretch.
    Adas,
    /// Minutes behind the same lead with several brakings of different strengths.
    LongFollowing,
    /// A normal cut-in between the ego and its lead.
    CutInWithLead,
    /// The ego changes into an adjacent lane.
    EgoLaneChange,
}

/// Build the world of one trip from its episodes (in the given order).
pub fn build_world<R: Rng + ?Sized>(rng: &mut R, s: &SynthSettings, episodes: &[Episode]) -> World {
    build_world_for(rng, s, episodes, None)
}

/// [`build_world`] for a driver whose dangerous car-following onsets are drawn with `tilt` (`synth::drivers`);
/// `None` is [`build_world`] (the same draws).
pub fn build_world_for<R: Rng + ?Sized>(
    rng: &mut R,
    s: &SynthSettings,
    episodes: &[Episode],
    tilt: Option<&Tilt>,
) -> World {
    let mut world = World { dt: s.dt_s, lane_width: s.lane_width_m, ..World::default() };
    let v0 = uni(rng, s.episodes.cruise_speed_mps);
    world.ego.trace = Trace::start(0, 0.0, v0, 0.0);
    world.append(build_transition(s, v0, v0, s.episodes.gap_s[0]));
    for ep in episodes {
        let mut rejected = 0;
        let mut seg = None;
        for _ in 0..s.episodes.max_redraws {
            // Start speed near the current one (short transitions), within the episode's range.
            let r = if matches!(ep, Episode::CutIn(_) | Episode::CutInWithLead) {
                s.cut_in.ego_speed_mps
            } else {
                s.episodes.cruise_speed_mps
            };
            let vn = world.v_now();
            let near = [r[0].max(vn - s.episodes.start_speed_step_mps), r[1].min(vn + s.episodes.start_speed_step_mps)];
            let v_des = uni(rng, if near[0] < near[1] { near } else { r });
            let r = match ep {
                Episode::Following(Design::Dangerous) => build_dangerous_cf(rng, s, tilt, &mut rejected),
                Episode::Following(d) => build_following(rng, s, v_des, *d, false),
                Episode::Adas => build_following(rng, s, v_des, Design::Normal, true),
                Episode::LongFollowing => build_long_following(rng, s, v_des),
                Episode::CutIn(d) => build_cut_in(rng, s, v_des, *d, false),
                Episode::CutInWithLead => build_cut_in(rng, s, v_des, Design::Normal, true),
                Episode::EgoLaneChange => Ok(build_ego_lane_change(rng, s, v_des)),
            };
            match r.and_then(|sg| {
                let view = sg_view(&sg, s);
                if !segment_labels_ok(&view, s) {
                    Err(Reject::Label)
                } else if !segment_histories_ok(&view, s) {
                    Err(Reject::History)
                } else {
                    Ok(sg)
                }
            }) {
                Ok(sg) => {
                    seg = Some(sg);
                    break;
                }
                Err(why) => {
                    rejected += usize::from(matches!(ep, Episode::Following(Design::Dangerous)));
                    world.history_redraws += usize::from(why == Reject::History);
                }
            }
        }
        world.rejected_draws += rejected;
        let Some(seg) = seg else { continue };
        let v_start = seg.ego.v[0];
        let gap = uni(rng, s.episodes.gap_s);
        world.append(build_transition(s, world.v_now(), v_start, gap / 2.0));
        world.append(seg);
    }
    let v_end = world.v_now();
    world.append(build_transition(s, v_end, v_end, s.episodes.gap_s[0]));
    world.ego.trace.finish();
    world.ego.pedal.push(false);
    world.ego.adas.push(false);
    add_adjacent_traffic(rng, s, &mut world);
    world
}

/// A view of a segment for label checks (ego accel, pedal, adas, events).
pub(super) struct SegView<'a> {
    pub a: &'a [f64],
    pub pedal: &'a [bool],
    pub adas: &'a [bool],
    pub events: &'a [EventDraft],
    pub dt: f64,
}

fn sg_view<'a>(sg: &'a Seg, s: &SynthSettings) -> SegView<'a> {
    SegView { a: &sg.ego.a, pedal: &sg.pedal, adas: &sg.adas, events: &sg.events, dt: s.dt_s }
}

/// Cars in the adjacent lanes at constant speed (Poisson arrivals), visible while ahead of the ego.
fn add_adjacent_traffic<R: Rng + ?Sized>(rng: &mut R, s: &SynthSettings, world: &mut World) {
    let dt = s.dt_s;
    let w = s.lane_width_m;
    let dur = world.duration();
    let rate = s.traffic.adjacent_per_s.max(1e-9);
    let mut t = -rate.recip() * (1.0 - rng.random::<f64>()).ln();
    while t < dur - 2.0 {
        let k0 = (t / dt) as usize;
        let ve = world.ego.trace.v[k0];
        let v = (ve + uni(rng, [-4.0, 4.0])).max(0.0);
        let dx0 = uni(rng, [15.0, 110.0]);
        let ego_lane = (world.ego.trace.y[k0] / w).round() * w;
        let lane = ego_lane + side(rng) * w;
        let wander = uni(rng, [-0.2, 0.2]);
        let (class, width, length) = pick_class(rng, s);
        let life = uni(rng, [8.0, 40.0]);
        let mut tr = Trace::start(k0, world.ego.trace.x[k0] + dx0, v, lane + wander);
        let n = ((life / dt) as usize).min(world.ego.trace.x.len() - 1 - k0);
        let ph = uni(rng, [0.0, std::f64::consts::TAU]);
        for i in 0..n {
            let k = k0 + i + 1;
            tr.advance(0.0, lane + wander + 0.1 * (0.3 * k as f64 * dt + ph).sin(), dt);
            let dx = tr.x[i + 1] - world.ego.trace.x[k];
            if !(-10.0..=170.0).contains(&dx) {
                break;
            }
        }
        tr.finish();
        world.actors.push(Actor {
            role: Role::Adjacent,
            class,
            width,
            length,
            trace: tr,
            protect: vec![],
            no_switch_before: t + 1.0,
        });
        t += -rate.recip() * (1.0 - rng.random::<f64>()).ln();
    }
}

/// The label an episode was designed for (`None`: a long episode whose brakings are labelled one by one).
fn intended(d: Design) -> Option<Label> {
    match d {
        Design::Dangerous => Some(Label::Dangerous),
        Design::Normal => Some(Label::Normal),
        Design::Moderate => Some(Label::Ambiguous),
        Design::Mixed => None,
    }
}

/// A segment's events got their intended labels, and no braking phase peaks within `label_margin_mps2` of a
/// threshold (so noise in the logged acceleration cannot flip a label).
fn segment_labels_ok(v: &SegView<'_>, s: &SynthSettings) -> bool {
    let phases = brake_phases(v.a, v.pedal);
    let thr = [s.dangerous_decel_g * s.g_mps2, s.normal_max_decel_g * s.g_mps2];
    if phases.iter().any(|p| thr.iter().any(|t| (p.peak_decel - t).abs() < s.label_margin_mps2)) {
        return false;
    }
    v.events.iter().all(|ev| {
        let k_s = (ev.t_start / v.dt).floor() as usize;
        let k_e = ((ev.t_end / v.dt).ceil() as usize).min(v.a.len().saturating_sub(1));
        let (label, strongest) = label_window(&phases, v.adas, k_s, k_e, s);
        let onset_ok = match (ev.design, ev.onset_k, strongest) {
            (Design::Dangerous, Some(k), Some(p)) => p.k_start == k,
            (Design::Dangerous, _, _) => false,
            _ => true,
        };
        intended(ev.design).is_none_or(|l| l == label) && onset_ok
    })
}

/// Whether every braking of a car-following event of the segment that is an ROC case (its phase peaks at
/// ≥ `dangerous_decel_g`·g, or at ≤ `normal_max_decel_g`·g without ADAS) has at least `[synth.episodes]
/// history_s` of following before its rising edge: from the event's start (the lead's appearance) and from the
/// end of the segment's previous braking phase of any strength (docs/synth.md "History before every braking").
fn segment_histories_ok(v: &SegView<'_>, s: &SynthSettings) -> bool {
    let phases = brake_phases(v.a, v.pedal);
    let need = s.episodes.history_s / v.dt - 1e-6;
    v.events.iter().filter(|ev| ev.kind == EventKind::CarFollowing).all(|ev| {
        let k_s = (ev.t_start / v.dt).floor() as usize;
        let k_e = ((ev.t_end / v.dt).ceil() as usize).min(v.a.len().saturating_sub(1));
        phases.iter().enumerate().filter(|(_, p)| p.k_start >= k_s && p.k_start <= k_e).all(|(i, p)| {
            let (label, _) = label_window(std::slice::from_ref(p), v.adas, p.k_start, p.k_end, s);
            if label == Label::Ambiguous {
                return true;
            }
            let from = i.checked_sub(1).map_or(k_s, |j| phases[j].k_end.max(k_s));
            (p.k_start - from) as f64 >= need
        })
    })
}
