//! Sensor model: turns the noise-free [`World`] into a logged [`Trip`].
//!
//! - ego CAN at a per-trip rate in `ego_rate_hz` (20–50 Hz), jittered timestamps (strictly increasing);
//!   speed, accel (white noise), brake switch (exact), brake pressure (∝ brake deceleration + noise), yaw rate and
//!   front-wheel angle from a slowly curving road plus lane-keeping wander, adas;
//! - targets from a camera/radar at ~`target_rate_hz` (15 Hz) with its own jittered clock (not aligned with the
//!   ego); dx, dy, vx_rel with range-dependent AR(1) noise σ = base + per_m·dx; short dropouts; track-id switches;
//!   a field of view and at most `max_targets` nearest targets per frame; short-lived ghost targets;
//! - lane lines at the camera's frames with AR(1) noise, a quality value and short lane dropouts.
//!
//! Dropouts and id switches of a lead are kept out of `protect_s` around its onset and crossing, and ghosts and
//! lane dropouts out of `2·protect_s`, so the truth values stay measurable.

pub use super::settings::SensorSettings;
use super::settings::SynthSettings;
use super::world::{Role, World};
use crate::ingest::{EgoChannel, LaneChannel, TargetChannel, TargetClass, Trip, TripMeta};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

fn q(x: f64, decimals: i32) -> f64 {
    let m = 10f64.powi(decimals);
    let r = (x * m).round() / m;
    if r == 0.0 { 0.0 } else { r } // no "-0"
}

fn nrm<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    StandardNormal.sample(rng)
}

fn uni<R: Rng + ?Sized>(rng: &mut R, r: [f64; 2]) -> f64 {
    if r[1] > r[0] { rng.random_range(r[0]..r[1]) } else { r[0] }
}

/// Jittered, strictly increasing clock of `period` over [0, dur).
fn clock<R: Rng + ?Sized>(rng: &mut R, period: f64, jitter_frac: f64, dur: f64) -> Vec<f64> {
    let t0 = uni(rng, [0.0, period]);
    let n = ((dur - t0) / period).floor().max(0.0) as usize;
    let lim = 0.2 * period;
    (0..n)
        .map(|k| q(t0 + k as f64 * period + (jitter_frac * period * nrm(rng)).clamp(-lim, lim), 4))
        .filter(|t| *t < dur)
        .collect()
}

/// State of a trace at time `t` (exact for the held acceleration); None outside the trace.
fn state_at(tr: &super::world::Trace, t: f64, dt: f64) -> Option<(f64, f64, f64, f64)> {
    let kf = t / dt;
    let k = kf.floor() as usize;
    let i = tr.idx(k)?;
    if i + 1 >= tr.x.len() {
        return None;
    }
    let tau = t - k as f64 * dt;
    let a = tr.a[i];
    let y = tr.y[i] + (tr.y[i + 1] - tr.y[i]) * tau / dt;
    Some((tr.x[i] + tr.v[i] * tau + 0.5 * a * tau * tau, tr.v[i] + a * tau, a, y))
}

/// Second derivative of a trace's lateral position at `t` (central difference over 0.05 s; 0 near its ends).
fn lane_y_dd(tr: &super::world::Trace, t: f64, dt: f64) -> f64 {
    let h = 0.05;
    match (state_at(tr, t - h, dt), state_at(tr, t, dt), state_at(tr, t + h, dt)) {
        (Some(a), Some(b), Some(c)) => (a.3 - 2.0 * b.3 + c.3) / (h * h),
        _ => 0.0,
    }
}

fn in_any(t: f64, w: &[(f64, f64)]) -> bool {
    w.iter().any(|(a, b)| t >= *a && t <= *b)
}

/// Ego lateral wander and road curvature: sums of slow sinusoids.
struct Lateral {
    wander: [(f64, f64, f64); 2],
    curve: [(f64, f64, f64); 2],
}

impl Lateral {
    fn new<R: Rng + ?Sized>(rng: &mut R) -> Self {
        let mut w = || {
            (
                uni(rng, [0.02, 0.06]),
                std::f64::consts::TAU / uni(rng, [6.0, 20.0]),
                uni(rng, [0.0, std::f64::consts::TAU]),
            )
        };
        let wander = [w(), w()];
        let mut c = || {
            (
                uni(rng, [0.0, 1.0 / 1500.0]),
                std::f64::consts::TAU / uni(rng, [60.0, 240.0]),
                uni(rng, [0.0, std::f64::consts::TAU]),
            )
        };
        let curve = [c(), c()];
        Self { wander, curve }
    }
    fn y(&self, t: f64) -> f64 {
        self.wander.iter().map(|(a, w, p)| a * (w * t + p).sin()).sum()
    }
    fn y_dd(&self, t: f64) -> f64 {
        self.wander.iter().map(|(a, w, p)| -a * w * w * (w * t + p).sin()).sum()
    }
    fn kappa(&self, t: f64) -> f64 {
        self.curve.iter().map(|(a, w, p)| a * (w * t + p).sin()).sum()
    }
}

/// One target row of a frame: true dx (sort key), id, class, dx, dy, vx_rel, ax_rel, width, length.
type Row = (f64, i64, TargetClass, f64, f64, f64, f64, f64, f64);

/// Output of the sensor model besides the trip: per actor its id schedule, and the ghosts (id, t0, t1).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SensorTruth {
    /// `ids[actor]` = [(t_from, id)].
    pub ids: Vec<Vec<(f64, i64)>>,
    /// Ghost tracks.
    pub ghosts: Vec<(i64, f64, f64)>,
    /// Ego rate, Hz.
    pub ego_rate_hz: f64,
}

/// Log the world.
pub fn observe<R: Rng + ?Sized>(rng: &mut R, world: &World, s: &SynthSettings, meta: TripMeta) -> (Trip, SensorTruth) {
    let ss = &s.sensor;
    let dt = world.dt;
    let dur = world.duration() - 2.0 * dt;
    let lat = Lateral::new(rng);
    // Critical times (onsets, crossings) keep ghosts and lane dropouts away.
    let mut critical: Vec<(f64, f64)> = vec![];
    for ev in &world.events {
        // (`hard_cases`: also a cut-in's entry, which a slow cut-in has seconds after its crossing.)
        for t in ev.onset_k.map(|k| k as f64 * dt).into_iter().chain(ev.crossing_t).chain(ev.entry_t) {
            critical.push((t - 2.0 * ss.protect_s, t + 2.0 * ss.protect_s));
        }
    }
    // The draws happen in this order (ego, camera clock, tracks, ghosts, lane dropouts, frames), so a trip
    // depends only on its seed and settings.
    let (ego, period) = log_ego(rng, world, s, &lat, dur);
    let cam_period = 1.0 / (ss.target_rate_hz * (1.0 + uni(rng, [-0.01, 0.01])));
    let tc = clock(rng, cam_period, ss.jitter_frac, dur);
    let mut next_id: i64 = rng.random_range(1..40);
    let (ids, drops) = track_schedules(rng, world, ss, &mut next_id);
    let ghosts = draw_ghosts(rng, ss, dur, cam_period, &critical, &mut next_id);
    let lane_drops = lane_dropouts(rng, ss, dur, &critical);
    // `hard_cases`: the lines also drop out over the middle of every ego lane change (no draws: the values of
    // those frames are still drawn and then left out, so every other draw stays the same).
    let hard_drops: Vec<(f64, f64)> =
        if s.hard_cases { world.ego_lane_change_dropouts().iter().map(|d| (d.0, d.1)).collect() } else { vec![] };
    let tracks = Tracks { ids: &ids, drops: &drops, ghosts: &ghosts, lane_drops: &lane_drops, hard_drops: &hard_drops };
    let (targets, lanes) = log_frames(rng, world, ss, &lat, &tc, &tracks);
    let trip = Trip { meta, ego, targets, lanes: ss.lane_lines.then_some(lanes) };
    let truth = SensorTruth {
        ids,
        ghosts: ghosts.iter().map(|g| (g.0, q(g.1, 4), q(g.2, 4))).collect(),
        ego_rate_hz: 1.0 / period,
    };
    (trip, truth)
}

/// A ghost track: id, t0, t1, dx, dy, vx.
type Ghost = (i64, f64, f64, f64, f64, f64);

/// What the camera frames are drawn from besides the world.
struct Tracks<'a> {
    ids: &'a [Vec<(f64, i64)>],
    drops: &'a [Vec<(f64, f64)>],
    ghosts: &'a [Ghost],
    lane_drops: &'a [(f64, f64)],
    /// Lane dropouts of `hard_cases` (over ego lane changes).
    hard_drops: &'a [(f64, f64)],
}

/// The ego CAN channel on its own jittered clock, and its period.
fn log_ego<R: Rng + ?Sized>(
    rng: &mut R,
    world: &World,
    s: &SynthSettings,
    lat: &Lateral,
    dur: f64,
) -> (EgoChannel, f64) {
    let ss = &s.sensor;
    let (dt, ego) = (world.dt, &world.ego);
    let rate = uni(rng, ss.ego_rate_hz);
    let period = q(1.0 / rate, 4);
    let te = clock(rng, period, ss.jitter_frac, dur);
    let mut ch = EgoChannel { t: Vec::with_capacity(te.len()), ..EgoChannel::default() };
    let (mut acc, mut brk, mut prs, mut yaw, mut ste, mut ads) = (vec![], vec![], vec![], vec![], vec![], vec![]);
    for &t in &te {
        let Some((_, v, a, _)) = state_at(&ego.trace, t, dt) else { continue };
        let k = (t / dt).floor() as usize;
        let pedal = ego.pedal.get(k).copied().unwrap_or(false);
        ch.t.push(t);
        ch.speed.push(if v < 0.05 { 0.0 } else { q((v + ss.speed_sigma_mps * nrm(rng)).max(0.0), 2) });
        acc.push(q(a + ss.accel_sigma_mps2 * nrm(rng), 3));
        brk.push(pedal);
        let p = if pedal {
            (1.0 + ss.pressure_bar_per_mps2 * (-a - s.driver.coast_decel_mps2).max(0.0)
                + ss.pressure_sigma_bar * nrm(rng))
            .max(0.0)
        } else {
            0.0
        };
        prs.push(q(p, 1));
        let vv = v.max(2.0);
        // `hard_cases`: the ego's own lane changes turn it too (their lateral acceleration over v).
        let lc_dd = if s.hard_cases { lane_y_dd(&ego.trace, t, dt) } else { 0.0 };
        let yr = v * lat.kappa(t) + (lat.y_dd(t) + lc_dd) / vv;
        yaw.push(q(yr + ss.yaw_sigma_rps * nrm(rng), 5));
        ste.push(q(ss.wheelbase_m * yr / vv + ss.steer_sigma_rad * nrm(rng), 5));
        ads.push(ego.adas.get(k).copied().unwrap_or(false));
    }
    ch.accel = Some(acc);
    ch.brake = Some(brk);
    ch.brake_pressure = Some(prs);
    ch.yaw_rate = Some(yaw);
    ch.steer = Some(ste);
    ch.adas = Some(ads);
    (ch, period)
}

/// Per actor its track-id schedule [(t_from, id)] (at most one switch, never in a protected window) and its
/// dropouts.
#[allow(clippy::type_complexity)]
fn track_schedules<R: Rng + ?Sized>(
    rng: &mut R,
    world: &World,
    ss: &SensorSettings,
    next_id: &mut i64,
) -> (Vec<Vec<(f64, i64)>>, Vec<Vec<(f64, f64)>>) {
    let dt = world.dt;
    let mut ids: Vec<Vec<(f64, i64)>> = vec![];
    let mut drops: Vec<Vec<(f64, f64)>> = vec![];
    for a in &world.actors {
        let t0 = a.trace.k0 as f64 * dt;
        let t1 = a.trace.k_end() as f64 * dt;
        let lead_like = matches!(a.role, Role::Lead | Role::CutIn);
        let mut sched = vec![(t0, *next_id)];
        *next_id += 1;
        let p_sw = if lead_like { ss.id_switch_lead_p } else { ss.id_switch_other_p };
        let lo = a.no_switch_before.max(t0 + 1.0);
        if rng.random_bool(p_sw.clamp(0.0, 1.0)) && t1 - 1.0 > lo {
            let ts = uni(rng, [lo, t1 - 1.0]);
            if !in_any(ts, &a.protect) {
                sched.push((ts, *next_id));
                *next_id += 1;
            }
        }
        let mut dr = vec![];
        let rate_d = ss.dropout_per_s.max(1e-9);
        let mut t = t0 - (1.0 - rng.random::<f64>()).ln() / rate_d;
        while t < t1 {
            let d = uni(rng, if lead_like { ss.dropout_lead_s } else { ss.dropout_other_s });
            let w = (t, t + d);
            if !a.protect.iter().any(|p| w.0 <= p.1 && w.1 >= p.0) {
                dr.push(w);
            }
            t += d - (1.0 - rng.random::<f64>()).ln() / rate_d;
        }
        ids.push(sched);
        drops.push(dr);
    }
    (ids, drops)
}

/// Ghost tracks (Poisson, a few frames each), never near a critical time.
fn draw_ghosts<R: Rng + ?Sized>(
    rng: &mut R,
    ss: &SensorSettings,
    dur: f64,
    cam_period: f64,
    critical: &[(f64, f64)],
    next_id: &mut i64,
) -> Vec<Ghost> {
    let mut ghosts: Vec<Ghost> = vec![];
    let mut t = -(1.0 - rng.random::<f64>()).ln() / ss.ghost_per_s.max(1e-9);
    while t < dur - 1.0 {
        let frames = rng.random_range(ss.ghost_frames[0]..=ss.ghost_frames[1].max(ss.ghost_frames[0]));
        let t1 = t + frames as f64 * cam_period;
        if !critical.iter().any(|c| t <= c.1 && t1 >= c.0) {
            ghosts.push((*next_id, t, t1, uni(rng, [8.0, 80.0]), uni(rng, [-2.5, 2.5]), uni(rng, [-5.0, 2.0])));
            *next_id += 1;
        }
        t = t1 - (1.0 - rng.random::<f64>()).ln() / ss.ghost_per_s.max(1e-9);
    }
    ghosts
}

/// Lane-line dropouts (Poisson), never near a critical time.
fn lane_dropouts<R: Rng + ?Sized>(
    rng: &mut R,
    ss: &SensorSettings,
    dur: f64,
    critical: &[(f64, f64)],
) -> Vec<(f64, f64)> {
    let mut lane_drops = vec![];
    let mut t = -(1.0 - rng.random::<f64>()).ln() / ss.lane_dropout_per_s.max(1e-9);
    while t < dur {
        let d = uni(rng, ss.lane_dropout_s);
        if !critical.iter().any(|c| t <= c.1 && t + d >= c.0) {
            lane_drops.push((t, t + d));
        }
        t += d - (1.0 - rng.random::<f64>()).ln() / ss.lane_dropout_per_s.max(1e-9);
    }
    lane_drops
}

/// The camera/radar frames at times `tc`: targets (AR(1) noise per actor, ghosts, the nearest `max_targets`)
/// and the lane lines.
fn log_frames<R: Rng + ?Sized>(
    rng: &mut R,
    world: &World,
    ss: &SensorSettings,
    lat: &Lateral,
    tc: &[f64],
    tracks: &Tracks<'_>,
) -> (TargetChannel, LaneChannel) {
    let (dt, ego) = (world.dt, &world.ego);
    let mut noise: Vec<[f64; 3]> = vec![[0.0; 3]; world.actors.len()];
    let rho = ss.noise_rho.clamp(0.0, 0.999);
    let inn = (1.0 - rho * rho).sqrt();
    let mut tg =
        TargetChannel { ax_rel: Some(vec![]), width: Some(vec![]), length: Some(vec![]), ..TargetChannel::default() };
    let (mut axr, mut wid, mut len) = (vec![], vec![], vec![]);
    let mut lanes = LaneChannel { quality: Some(vec![]), ..LaneChannel::default() };
    let mut qual = vec![];
    let (mut nl, mut nr) = (0.0, 0.0);
    let w = world.lane_width;
    for &t in tc {
        let Some((xe, ve, ae, y_lane)) = state_at(&ego.trace, t, dt) else { continue };
        // The ego's lateral position: its lane changes plus lane-keeping wander; the camera reports the lines of
        // the lane holding its centre (both jump by a lane width when the centre crosses one).
        let ye = lat.y(t) + y_lane;
        let centre = (ye / w).round() * w;
        let mut rows: Vec<Row> = vec![];
        for (ai, a) in world.actors.iter().enumerate() {
            let Some((x, v, aa, y)) = state_at(&a.trace, t, dt) else { continue };
            let dx = x - xe;
            let dy = y - ye;
            if !(0.5..=ss.range_m).contains(&dx)
                || dy.abs() > ss.fov[0] + ss.fov[1] * dx
                || in_any(t, &tracks.drops[ai])
            {
                continue;
            }
            let n = &mut noise[ai];
            for c in n.iter_mut() {
                *c = rho * *c + inn * nrm(rng);
            }
            let ids = &tracks.ids[ai];
            let id = ids.iter().rev().find(|(t0, _)| *t0 <= t).map_or(ids[0].1, |x| x.1);
            rows.push((
                dx,
                id,
                a.class,
                q((dx + (ss.dx_sigma[0] + ss.dx_sigma[1] * dx) * n[0]).max(0.1), 2),
                q(dy + (ss.dy_sigma[0] + ss.dy_sigma[1] * dx) * n[1], 2),
                q(v - ve + (ss.vx_sigma[0] + ss.vx_sigma[1] * dx) * n[2], 2),
                q(aa - ae + ss.ax_sigma_mps2 * nrm(rng), 2),
                q(a.width + 0.05 * nrm(rng), 2),
                q(a.length + 0.3 * nrm(rng), 1),
            ));
        }
        for g in tracks.ghosts {
            if t >= g.1 && t < g.2 {
                let dxg = g.3 + g.5 * (t - g.1);
                rows.push((
                    dxg,
                    g.0,
                    TargetClass::Unknown,
                    q(dxg, 2),
                    q(g.4, 2),
                    q(g.5, 2),
                    0.0,
                    q(uni(rng, [0.5, 2.0]), 2),
                    0.0,
                ));
            }
        }
        rows.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        rows.truncate(ss.max_targets);
        for r in rows {
            tg.t.push(t);
            tg.id.push(r.1);
            tg.class.push(r.2);
            tg.dx.push(r.3);
            tg.dy.push(r.4);
            tg.vx_rel.push(r.5);
            axr.push(r.6);
            wid.push(r.7);
            len.push(r.8);
        }
        // Lane lines.
        nl = rho * nl + inn * nrm(rng);
        nr = rho * nr + inn * nrm(rng);
        if !in_any(t, tracks.lane_drops) {
            let quality = if rng.random_bool(0.9) { 3.0 } else { 2.0 };
            if !in_any(t, tracks.hard_drops) {
                lanes.t.push(t);
                lanes.left.push(q(centre + w / 2.0 - ye + ss.lane_sigma_m * nl, 2));
                lanes.right.push(q(centre - w / 2.0 - ye + ss.lane_sigma_m * nr, 2));
                qual.push(quality);
            }
        }
    }
    tg.ax_rel = Some(axr);
    tg.width = Some(wid);
    tg.length = Some(len);
    lanes.quality = Some(qual);
    (tg, lanes)
}
