//! Recorded event → replayable scene: the ego's initial state and the lead's motion as recorded.
//!
//! The lead's position is anchored on the recorded gap: in a frame where the ego's front bumper is at 0 at t₀,
//! the recorded ego position is integrated from its speed (trapezoidal rule) and the lead's rear is the recorded
//! gap ahead of it,
//!
//! x_h,rec(tᵢ) = Σ ½(v_h,j + v_h,j+1)·Δt_j,   x_t(tᵢ) = x_h,rec(tᵢ) + D(tᵢ).
//!
//! The lead's absolute speed v_t (the extraction reconstructs it as v_h + vx_rel) is the measured disturbance the
//! controller sees. Integrating v_t instead would let a speed bias of a few cm/s drift the lead by metres over a
//! five-minute car-following episode (measured on the OpenACC sample: up to 8.4 m over 300 s); anchoring on the gap
//! keeps the lead where the sensor saw it, so an as-recorded replay reproduces the recorded gap up to the ego's own
//! tracking error.
//!
//! The two sensors must still tell the same story: the consistency error e(tᵢ) = x_t(tᵢ) − x_t(t₀) − ∫v_t,
//! averaged over `lead_recon_smooth_s` (centered; range noise of a few dm would otherwise dominate), is
//! compared over every stretch of `lead_recon_window_s`, and an event whose lead moves by more than
//! its tolerance differently from what its speed says within one such window (a target id switch, a range
//! glitch, a relative speed of the wrong vehicle) is refused. The tolerance grows with range, as a range sensor's
//! noise does: max(`lead_recon_tolerance_m`, `lead_recon_tolerance_per_m` × the largest recorded gap in the
//! window) (docs/replay.md): the replayed lead would not be the lead the
//! driver saw. Short lead dropouts (shorter than `max_lead_dropout_s`, missing samples × the nominal step) are bridged linearly, as the extraction bridges them;
//! a longer dropout means the lead was lost and the event is refused.
//!
//! Cut-ins start at the crossing (paper section 3.3: risk assessment of a cut-in starts when the target reaches
//! the lane line); before it the target is in the adjacent lane and is no longitudinal constraint.

use super::ReplaySettings;
use crate::events::model::{Event, EventKind, EventSeries, Label};

/// Why an event is not replayed.
#[derive(Debug, Clone, PartialEq)]
pub enum SkipReason {
    /// The event has no series in `series.parquet`.
    NoSeries,
    /// Series columns differ in length.
    RaggedSeries {
        /// Length of `t`.
        t: usize,
        /// Name of the column that differs.
        column: &'static str,
        /// Its length.
        len: usize,
    },
    /// The replayable window is shorter than `min_event_s`.
    TooShort {
        /// Window length, s.
        duration_s: f64,
        /// Required, s.
        min_s: f64,
    },
    /// No lead data at the window start (or none at all).
    NoLeadAtStart {
        /// Window start, s.
        t: f64,
    },
    /// The lead is missing for longer than `max_lead_dropout_s`.
    LeadLost {
        /// First missing sample, s.
        t: f64,
        /// How long there is no lead data: from the last sample with data before the loss to the first one after
        /// it (the span a linear bridge would have to cover; to the window end when it never comes back), s.
        duration_s: f64,
        /// `max_lead_dropout_s`, s.
        max_s: f64,
    },
    /// Host speed or time is missing or not finite.
    BadHost {
        /// Sample time (or index as f64 when time itself is bad).
        t: f64,
        /// Column.
        column: &'static str,
        /// Value found.
        value: f64,
    },
    /// Time is not strictly increasing or has a hole.
    BadTime {
        /// Sample time.
        t: f64,
        /// Step to the next sample, s.
        step_s: f64,
    },
    /// The recorded gap is not positive at the window start (sensor fault or a recorded collision).
    NonPositiveGap {
        /// Window start, s.
        t: f64,
        /// Gap, m.
        gap: f64,
    },
    /// A finite but physically absurd value (speed above [`MAX_REPLAY_SPEED_MPS`], gap above
    /// [`MAX_REPLAY_GAP_M`]).
    Implausible {
        /// Sample time, s.
        t: f64,
        /// Column.
        column: &'static str,
        /// Value found.
        value: f64,
        /// Largest value replayed.
        max: f64,
    },
    /// The controller or the plant failed on this event (e.g. a non-finite state); the other events go on.
    Failed {
        /// Trip time, s.
        t: f64,
        /// The controller's message.
        message: String,
    },
    /// Within one `lead_recon_window_s` the lead's position from the gap moves differently from its speed.
    ReconstructionDrift {
        /// End of the window where the disagreement is largest, s.
        t: f64,
        /// The disagreement, m.
        err_m: f64,
        /// Tolerance of that window, m: max(`lead_recon_tolerance_m`, `lead_recon_tolerance_per_m` × its largest
        /// recorded gap).
        tol_m: f64,
        /// Window, s.
        window_s: f64,
    },
}

/// Largest host or target speed replayed, m/s (3600 km/h): a finite but absurd speed (1e200 from a broken
/// sensor) would make every outcome meaningless, so such an event is skipped.
pub const MAX_REPLAY_SPEED_MPS: f64 = 1000.0;
/// Largest recorded gap replayed, m.
pub const MAX_REPLAY_GAP_M: f64 = 10_000.0;

impl std::fmt::Display for SkipReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoSeries => write!(f, "no series in the event tables"),
            Self::RaggedSeries { t, column, len } => {
                write!(f, "series column {column} has {len} samples but t has {t}")
            }
            Self::TooShort { duration_s, min_s } => {
                write!(f, "too short to replay: {duration_s:.2} s < min_event_s = {min_s} s")
            }
            Self::NoLeadAtStart { t } => write!(f, "missing lead data (gap or target speed) at the start t = {t:.2} s"),
            Self::LeadLost { t, duration_s, max_s } => write!(
                f,
                "lead lost mid-event at t = {t:.2} s: no lead data for {duration_s:.3} s (max_lead_dropout_s = {max_s} s)"
            ),
            Self::BadHost { t, column, value } => {
                write!(f, "host column {column} = {} at t = {t:.2} s", crate::format::Num(*value))
            }
            Self::Implausible { t, column, value, max } => write!(
                f,
                "{column} = {} at t = {t:.2} s is not plausible (largest replayed: {max})",
                crate::format::Num(*value)
            ),
            Self::Failed { t, message } => write!(f, "replay failed at t = {t:.2} s: {message}"),
            Self::BadTime { t, step_s } => {
                write!(f, "time not strictly increasing or with a hole at t = {t:.2} s (step {step_s:.3} s)")
            }
            Self::NonPositiveGap { t, gap } => write!(f, "recorded gap {gap:.2} m <= 0 at the start t = {t:.2} s"),
            Self::ReconstructionDrift { t, err_m, tol_m, window_s } => write!(
                f,
                "lead position from the recorded gap and lead speed disagree by {err_m:.2} m within \
                 {window_s} s up to t = {t:.2} s (tolerance {tol_m:.2} m: lead_recon_tolerance_m, or \
                 lead_recon_tolerance_per_m times the range)"
            ),
        }
    }
}

/// A recorded event ready for closed-loop replay. All vectors share the time base `t` (trip time, s).
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Trip id.
    pub trip: String,
    /// Event id.
    pub event_id: u32,
    /// Kind.
    pub kind: EventKind,
    /// Label.
    pub label: Label,
    /// Recorded braking onset (trip time), if inside the window.
    pub onset_t: Option<f64>,
    /// Sample times, s, strictly increasing.
    pub t: Vec<f64>,
    /// Recorded host speed, m/s.
    pub v_host: Vec<f64>,
    /// Recorded host acceleration, m/s² (NaN where not recorded).
    pub a_host: Vec<f64>,
    /// Lead absolute speed (dropouts bridged), m/s.
    pub v_target: Vec<f64>,
    /// Recorded gap (dropouts bridged), m.
    pub gap: Vec<f64>,
    /// Lead rear position, m, ego front at 0 at t₀.
    pub x_target: Vec<f64>,
    /// Recorded host front position, m (0 at t₀).
    pub x_host: Vec<f64>,
    /// Largest disagreement between the lead's gap-anchored position and its integrated speed within one
    /// `lead_recon_window_s`, m.
    pub recon_max_err_m: f64,
}

impl Scene {
    /// Window start, s.
    pub fn t0(&self) -> f64 {
        self.t.first().copied().unwrap_or(0.0)
    }
    /// Window end, s.
    pub fn t_end(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }
    /// Window length, s.
    pub fn duration(&self) -> f64 {
        self.t_end() - self.t0()
    }
    /// Index i with t[i] ≤ tq < t[i+1] (clamped), and the interpolation weight.
    fn locate(&self, tq: f64) -> (usize, f64) {
        let n = self.t.len();
        if n < 2 || tq <= self.t[0] {
            return (0, 0.0);
        }
        if tq >= self.t[n - 1] {
            return (n - 2, 1.0);
        }
        let i = self.t.partition_point(|&x| x <= tq).saturating_sub(1).min(n - 2);
        let w = (tq - self.t[i]) / (self.t[i + 1] - self.t[i]);
        (i, w)
    }
    fn interp(&self, col: &[f64], tq: f64) -> f64 {
        if col.len() < 2 {
            return col.first().copied().unwrap_or(f64::NAN);
        }
        let (i, w) = self.locate(tq);
        col[i] + w * (col[i + 1] - col[i])
    }
    /// The lead and the recording on the simulation grid tₖ = t₀ + k·dt, k = 0…n: the same values as
    /// [`Scene::lead_at`], [`Scene::gap_at`] and [`Scene::v_host_at`] at each tₖ (same segment, same weight), found
    /// with one forward sweep instead of a search per query.
    pub fn on_grid(&self, dt: f64, n: usize) -> Grid {
        let mut g = Grid {
            x_target: Vec::with_capacity(n + 1),
            v_target: Vec::with_capacity(n + 1),
            gap: Vec::with_capacity(n + 1),
            v_host: Vec::with_capacity(n + 1),
        };
        let len = self.t.len();
        let t0 = self.t0();
        let mut cur = 0;
        for k in 0..=n {
            let tq = t0 + k as f64 * dt;
            let (i, w) = if len < 2 || tq <= self.t[0] {
                (0, 0.0)
            } else if tq >= self.t[len - 1] {
                (len - 2, 1.0)
            } else {
                while cur + 1 < len && self.t[cur + 1] <= tq {
                    cur += 1;
                }
                let i = cur.min(len - 2);
                (i, (tq - self.t[i]) / (self.t[i + 1] - self.t[i]))
            };
            let at = |col: &[f64]| match col.len() {
                0 => f64::NAN,
                1 => col[0],
                _ => col[i] + w * (col[i + 1] - col[i]),
            };
            g.x_target.push(at(&self.x_target));
            g.v_target.push(at(&self.v_target));
            g.gap.push(at(&self.gap));
            g.v_host.push(at(&self.v_host));
        }
        g
    }
    /// Lead position and speed at time `tq` (linear between samples; clamped to the window).
    pub fn lead_at(&self, tq: f64) -> (f64, f64) {
        (self.interp(&self.x_target, tq), self.interp(&self.v_target, tq))
    }
    /// Recorded host speed at `tq`.
    pub fn v_host_at(&self, tq: f64) -> f64 {
        self.interp(&self.v_host, tq)
    }
    /// Recorded gap at `tq`.
    pub fn gap_at(&self, tq: f64) -> f64 {
        self.interp(&self.gap, tq)
    }
    /// Recorded host position at `tq`.
    pub fn x_host_at(&self, tq: f64) -> f64 {
        self.interp(&self.x_host, tq)
    }
}

/// A scene sampled on the simulation grid ([`Scene::on_grid`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Lead rear position, m.
    pub x_target: Vec<f64>,
    /// Lead speed, m/s.
    pub v_target: Vec<f64>,
    /// Recorded gap, m.
    pub gap: Vec<f64>,
    /// Recorded host speed, m/s.
    pub v_host: Vec<f64>,
}

/// Bridges NaN runs in `col` that last less than `max_s` by linear interpolation; returns the first
/// unbridgeable run (start time, duration) otherwise. Leading/trailing NaNs count as unbridgeable (nothing to
/// interpolate to). A run's duration is measured as the extraction measures a lead dropout (docs/events.md §2):
/// its missing samples times the nominal sample step `step` — not the time between the samples around it, which
/// is one step longer (a lead the extraction bridged must not be "lost" here).
fn bridge(t: &[f64], col: &mut [f64], max_s: f64, step: f64) -> Result<(), (f64, f64)> {
    let n = col.len();
    let mut i = 0;
    while i < n {
        if col[i].is_finite() {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && !col[i].is_finite() {
            i += 1;
        }
        // Run [start, i) is missing.
        if start == 0 || i == n {
            let end_t = if i < n { t[i] } else { t[n - 1] };
            let from = if start > 0 { t[start - 1] } else { t[start] };
            return Err((t[start], end_t - from));
        }
        let (ta, tb) = (t[start - 1], t[i]);
        let missing = (i - start) as f64 * step;
        if missing >= max_s - 1e-9 {
            return Err((t[start], missing));
        }
        let (ya, yb) = (col[start - 1], col[i]);
        for j in start..i {
            col[j] = ya + (yb - ya) * (t[j] - ta) / (tb - ta);
        }
    }
    Ok(())
}

/// Centered moving average of `y` over the samples within ±`width_s`/2 of each sample (prefix sums, O(n));
/// `width_s` ≤ 0 returns `y` unchanged.
fn centered_mean(t: &[f64], y: &[f64], width_s: f64) -> Vec<f64> {
    if width_s.is_nan() || width_s <= 0.0 {
        return y.to_vec();
    }
    let half = 0.5 * width_s + 1e-9;
    let mut prefix = Vec::with_capacity(y.len() + 1);
    prefix.push(0.0);
    for v in y {
        prefix.push(prefix[prefix.len() - 1] + v);
    }
    let (mut lo, mut hi) = (0, 0);
    t.iter()
        .map(|&ti| {
            while t[lo] < ti - half {
                lo += 1;
            }
            while hi < t.len() && t[hi] <= ti + half {
                hi += 1;
            }
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

/// Largest max − min of `e` over the samples of any stretch of at most `window_s` (sliding window with two
/// monotone deques, O(n)); returns (time at the end of that stretch, spread).
/// The stretch of `window_s` (ending at sample i) whose spread of `e` most exceeds its tolerance
/// max(`tol_m`, `per_m` × the largest finite `gap` in the stretch): (t[i], spread, tolerance) of the largest
/// spread/tolerance ratio.
fn worst_against_tolerance(
    t: &[f64],
    e: &[f64],
    gap: &[f64],
    window_s: f64,
    tol_m: f64,
    per_m: f64,
) -> (f64, f64, f64) {
    use std::collections::VecDeque;
    let (mut hi, mut lo, mut far) = (VecDeque::new(), VecDeque::new(), VecDeque::new());
    let mut start = 0;
    let mut worst = (t.first().copied().unwrap_or(0.0), 0.0_f64, tol_m);
    let mut worst_ratio = 0.0_f64;
    for i in 0..e.len() {
        while t[i] - t[start] > window_s + 1e-9 {
            start += 1;
        }
        while hi.back().is_some_and(|&j: &usize| e[j] <= e[i]) {
            hi.pop_back();
        }
        while lo.back().is_some_and(|&j: &usize| e[j] >= e[i]) {
            lo.pop_back();
        }
        let g = |j: usize| if gap[j].is_finite() { gap[j] } else { 0.0 };
        while far.back().is_some_and(|&j: &usize| g(j) <= g(i)) {
            far.pop_back();
        }
        hi.push_back(i);
        lo.push_back(i);
        far.push_back(i);
        for q in [&mut hi, &mut lo, &mut far] {
            while q.front().is_some_and(|&j| j < start) {
                q.pop_front();
            }
        }
        if let (Some(&a), Some(&b), Some(&c)) = (hi.front(), lo.front(), far.front()) {
            let spread = e[a] - e[b];
            let tol = tol_m.max(per_m * g(c));
            if spread / tol > worst_ratio {
                worst_ratio = spread / tol;
                worst = (t[i], spread, tol);
            }
        }
    }
    worst
}

fn windowed_spread(t: &[f64], e: &[f64], window_s: f64) -> (f64, f64) {
    use std::collections::VecDeque;
    let (mut hi, mut lo) = (VecDeque::new(), VecDeque::new());
    let mut start = 0;
    let mut worst = (t.first().copied().unwrap_or(0.0), 0.0_f64);
    for i in 0..e.len() {
        while t[i] - t[start] > window_s + 1e-9 {
            start += 1;
        }
        while hi.back().is_some_and(|&j: &usize| e[j] <= e[i]) {
            hi.pop_back();
        }
        while lo.back().is_some_and(|&j: &usize| e[j] >= e[i]) {
            lo.pop_back();
        }
        hi.push_back(i);
        lo.push_back(i);
        while hi.front().is_some_and(|&j| j < start) {
            hi.pop_front();
        }
        while lo.front().is_some_and(|&j| j < start) {
            lo.pop_front();
        }
        if let (Some(&a), Some(&b)) = (hi.front(), lo.front()) {
            let spread = e[a] - e[b];
            if spread > worst.1 {
                worst = (t[i], spread);
            }
        }
    }
    worst
}

/// Builds the scene of one event, or says why it cannot be replayed.
pub fn build_scene(ev: &Event, s: &EventSeries, settings: &ReplaySettings) -> Result<Scene, SkipReason> {
    let n = s.t.len();
    let cols: [(&'static str, usize); 4] =
        [("v_host", s.v_host.len()), ("v_target", s.v_target.len()), ("gap", s.gap.len()), ("a_host", s.a_host.len())];
    for (column, len) in cols {
        if len != n {
            return Err(SkipReason::RaggedSeries { t: n, column, len });
        }
    }
    // Window: car-following from the event start, cut-ins from the crossing; clipped to the event's [t_start, t_end].
    let start_t = match (ev.kind, ev.crossing_t) {
        (EventKind::CutIn, Some(c)) if c.is_finite() => c.max(ev.t_start),
        _ => ev.t_start,
    };
    let end_t = ev.t_end;
    let idx: Vec<usize> = (0..n).filter(|&i| s.t[i] >= start_t - 1e-9 && s.t[i] <= end_t + 1e-9).collect();
    let (Some(&first), Some(&last)) = (idx.first(), idx.last()) else {
        return Err(SkipReason::TooShort { duration_s: 0.0, min_s: settings.min_event_s });
    };
    // The replay runs while the lead is seen: a window that begins or ends inside a (bridged) dropout of the lead
    // is trimmed to its first and last sample with the lead, so only a dropout *inside* it can lose the lead.
    let seen =
        |i: &usize| s.gap.get(*i).is_some_and(|g| g.is_finite()) && s.v_target.get(*i).is_some_and(|v| v.is_finite());
    let first = (first..=last).find(seen).unwrap_or(first);
    let last = (first..=last).rev().find(seen).unwrap_or(last);
    let range = first..last + 1;
    let t: Vec<f64> = s.t[range.clone()].to_vec();
    for (k, &ti) in t.iter().enumerate() {
        if !ti.is_finite() {
            return Err(SkipReason::BadHost { t: k as f64, column: "t", value: ti });
        }
    }
    for w in t.windows(2) {
        let step = w[1] - w[0];
        if !(step > 0.0 && step <= settings.max_sample_step_s) {
            return Err(SkipReason::BadTime { t: w[0], step_s: step });
        }
    }
    let duration_s = t.last().copied().unwrap_or(0.0) - t[0];
    if duration_s < settings.min_event_s {
        return Err(SkipReason::TooShort { duration_s, min_s: settings.min_event_s });
    }
    let v_host: Vec<f64> = s.v_host[range.clone()].to_vec();
    for (k, &v) in v_host.iter().enumerate() {
        if !(v.is_finite() && v >= 0.0) {
            return Err(SkipReason::BadHost { t: t[k], column: "v_host", value: v });
        }
    }
    let a_host: Vec<f64> = s.a_host[range.clone()].to_vec();
    let mut v_target: Vec<f64> = s.v_target[range.clone()].to_vec();
    let mut gap: Vec<f64> = s.gap[range].to_vec();
    for (column, col, max) in [
        ("v_host", &v_host, MAX_REPLAY_SPEED_MPS),
        ("v_target", &v_target, MAX_REPLAY_SPEED_MPS),
        ("gap", &gap, MAX_REPLAY_GAP_M),
    ] {
        // Non-finite lead values are dropouts (bridged or "lead lost" below); finite absurd ones are refused.
        if let Some(k) = col.iter().position(|x| x.is_finite() && x.abs() > max) {
            return Err(SkipReason::Implausible { t: t[k], column, value: col[k], max });
        }
    }
    if !(v_target[0].is_finite() && gap[0].is_finite()) {
        return Err(SkipReason::NoLeadAtStart { t: t[0] });
    }
    if gap[0] <= 0.0 {
        return Err(SkipReason::NonPositiveGap { t: t[0], gap: gap[0] });
    }
    // A lead "lost" in either column: report the earlier loss.
    let step = crate::events::extract::nominal_dt(&t);
    let lost_v = bridge(&t, &mut v_target, settings.max_lead_dropout_s, step).err();
    let lost_g = bridge(&t, &mut gap, settings.max_lead_dropout_s, step).err();
    let lost = match (lost_v, lost_g) {
        (Some(a), Some(b)) => Some(if a.0 <= b.0 { a } else { b }),
        (a, b) => a.or(b),
    };
    if let Some((lt, d)) = lost {
        return Err(SkipReason::LeadLost { t: lt, duration_s: d, max_s: settings.max_lead_dropout_s });
    }
    // Recorded ego position (trapezoidal), the lead anchored on the recorded gap, and the lead's own speed
    // integral for the consistency check.
    let mut x_host = Vec::with_capacity(t.len());
    let mut along = Vec::with_capacity(t.len());
    x_host.push(0.0);
    along.push(0.0);
    for i in 1..t.len() {
        let dt = t[i] - t[i - 1];
        x_host.push(x_host[i - 1] + 0.5 * (v_host[i - 1] + v_host[i]) * dt);
        along.push(along[i - 1] + 0.5 * (v_target[i - 1] + v_target[i]) * dt);
    }
    let x_target: Vec<f64> = x_host.iter().zip(&gap).map(|(xh, d)| xh + d).collect();
    let e: Vec<f64> = x_target.iter().zip(&along).map(|(xt, s)| xt - x_target[0] - s).collect();
    let smoothed = centered_mean(&t, &e, settings.lead_recon_smooth_s);
    let worst = windowed_spread(&t, &smoothed, settings.lead_recon_window_s);
    let (tw, err_m, tol_m) = worst_against_tolerance(
        &t,
        &smoothed,
        &gap,
        settings.lead_recon_window_s,
        settings.lead_recon_tolerance_m,
        settings.lead_recon_tolerance_per_m,
    );
    if err_m > tol_m {
        return Err(SkipReason::ReconstructionDrift { t: tw, err_m, tol_m, window_s: settings.lead_recon_window_s });
    }
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let onset_t = ev.onset_t.filter(|&o| o.is_finite() && o >= t0 && o <= t1);
    Ok(Scene {
        trip: ev.trip.clone(),
        event_id: ev.event_id,
        kind: ev.kind,
        label: ev.label,
        onset_t,
        t,
        v_host,
        a_host,
        v_target,
        gap,
        x_target,
        x_host,
        recon_max_err_m: worst.1,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A lead braking at `decel` from `t_brake`, host at constant speed; sampled at 10 Hz over `dur` s.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn braking_lead(
        trip: &str,
        id: u32,
        label: Label,
        v0: f64,
        gap0: f64,
        decel: f64,
        t_brake: f64,
        dur: f64,
    ) -> (Event, EventSeries) {
        let dt = 0.1;
        let n = (dur / dt).round() as usize + 1;
        let mut s = EventSeries { trip: trip.into(), event_id: id, ..Default::default() };
        let (mut xt, mut vt) = (gap0, v0);
        let mut xh = 0.0;
        for i in 0..n {
            let t = 100.0 + i as f64 * dt;
            s.t.push(t);
            s.v_host.push(v0);
            s.a_host.push(0.0);
            s.v_target.push(vt);
            s.gap.push(xt - xh);
            s.ittc.push(f64::NAN);
            s.tm.push(f64::NAN);
            s.thw.push(f64::NAN);
            s.dy.push(0.0);
            // exact kinematics for the next sample
            let a = if t >= 100.0 + t_brake - 1e-9 && vt > 0.0 { -decel } else { 0.0 };
            let vn = (vt + a * dt).max(0.0);
            xt += 0.5 * (vt + vn) * dt;
            vt = vn;
            xh += v0 * dt;
        }
        let ev = Event {
            trip: trip.into(),
            event_id: id,
            kind: EventKind::CarFollowing,
            label,
            t_start: 100.0,
            t_end: 100.0 + (n - 1) as f64 * dt,
            lead_id: 7,
            onset_t: None,
            peak_decel: 0.0,
            min_ttc: f64::INFINITY,
            min_tm: f64::INFINITY,
            min_thw: f64::INFINITY,
            crossing_t: None,
            section_at_onset: None,
            entry_t: None,
            truncated: None,
            alarm_start_t: 0.0,
            exposure_s: 15.0,
            driver: None,
        };
        (ev, s)
    }

    #[test]
    fn reconstruction_of_exact_kinematics_matches_recorded_gap() {
        let (ev, s) = braking_lead("a", 1, Label::Dangerous, 15.0, 30.0, 4.0, 2.0, 10.0);
        let sc = build_scene(&ev, &s, &ReplaySettings::default()).unwrap();
        // Trapezoidal integration of piecewise-linear speed is exact here (speed changes linearly in each step).
        assert!(sc.recon_max_err_m < 1e-9, "{}", sc.recon_max_err_m);
        assert_eq!(sc.x_target[0], 30.0);
        assert!((sc.lead_at(100.05).0 - 0.5 * (sc.x_target[0] + sc.x_target[1])).abs() < 1e-12);
    }

    #[test]
    fn grid_matches_point_queries_bit_for_bit() {
        let (ev, mut s) = braking_lead("a", 1, Label::Dangerous, 15.0, 30.0, 4.0, 2.0, 10.0);
        // Uneven sampling so segments and weights vary.
        for (i, t) in s.t.iter_mut().enumerate() {
            *t += if i % 3 == 1 { 0.03 } else { 0.0 };
        }
        let sc = build_scene(&ev, &s, &ReplaySettings::default()).unwrap();
        let (dt, n) = (0.01, 1005);
        let g = sc.on_grid(dt, n);
        for k in 0..=n {
            let t = sc.t0() + k as f64 * dt;
            let (x, v) = sc.lead_at(t);
            assert_eq!(
                (g.x_target[k].to_bits(), g.v_target[k].to_bits(), g.gap[k].to_bits(), g.v_host[k].to_bits()),
                (x.to_bits(), v.to_bits(), sc.gap_at(t).to_bits(), sc.v_host_at(t).to_bits()),
                "k = {k}"
            );
        }
    }

    #[test]
    fn skips_short_missing_lost_and_drifting() {
        let set = ReplaySettings::default();
        let (mut ev, s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        ev.t_end = 101.0;
        assert!(matches!(build_scene(&ev, &s, &set), Err(SkipReason::TooShort { .. })));

        // A window beginning or ending inside a dropout is trimmed to the samples with the lead (the fixture's
        // demo once skipped events for a 0.3 s dropout at the window's end, "0.300 s (max 0.3 s)").
        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        s.gap[0] = f64::NAN;
        let n = s.gap.len();
        for i in n - 3..n {
            s.gap[i] = f64::NAN;
        }
        let sc = build_scene(&ev, &s, &set).unwrap();
        assert_eq!((sc.t[0], sc.t[sc.t.len() - 1]), (s.t[1], s.t[n - 4]));
        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        s.gap.iter_mut().for_each(|g| *g = f64::NAN);
        assert!(matches!(build_scene(&ev, &s, &set), Err(SkipReason::NoLeadAtStart { .. })));

        // A dropout is measured as the extraction measures it: missing samples × the nominal step. Two missing
        // samples of a 0.1 s series are 0.2 s (bridged) even when jitter puts their neighbours 0.32 s apart (what
        // the synth's camera does to a 0.25 s lead dropout); three are 0.3 s, not shorter than 0.3 s: lost.
        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        s.t[22] += 0.02;
        for i in [20, 21] {
            s.gap[i] = f64::NAN;
        }
        assert!(build_scene(&ev, &s, &set).is_ok());
        s.gap[22] = f64::NAN;
        assert!(matches!(build_scene(&ev, &s, &set), Err(SkipReason::LeadLost { .. })));

        // A 0.2 s dropout is bridged, a 1 s dropout is a lost lead.
        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        s.gap[20] = f64::NAN;
        s.v_target[20] = f64::NAN;
        let sc = build_scene(&ev, &s, &set).unwrap();
        assert!((sc.gap[20] - 30.0).abs() < 1e-9);
        for i in 40..50 {
            s.v_target[i] = f64::NAN;
        }
        let r = build_scene(&ev, &s, &set).unwrap_err();
        assert!(matches!(r, SkipReason::LeadLost { .. }), "{r}");
        assert!(r.to_string().contains("lead lost mid-event at t = 104.00"), "{r}");

        // Lead speed biased by 0.5 m/s: drifts 5 m over 10 s.
        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        for v in &mut s.v_target {
            *v += 0.5;
        }
        let r = build_scene(&ev, &s, &set).unwrap_err();
        assert!(matches!(r, SkipReason::ReconstructionDrift { .. }), "{r}");

        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        s.gap[0] = -0.2;
        assert!(matches!(build_scene(&ev, &s, &set), Err(SkipReason::NonPositiveGap { .. })));
        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        s.t[30] = s.t[29];
        assert!(matches!(build_scene(&ev, &s, &set), Err(SkipReason::BadTime { .. })));
        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        s.v_host.pop();
        assert!(matches!(build_scene(&ev, &s, &set), Err(SkipReason::RaggedSeries { .. })));
    }

    #[test]
    fn lead_is_anchored_on_the_gap_and_slow_speed_bias_is_accepted() {
        // 0.02 m/s lead-speed bias over 100 s: 2 m of integrated drift in total, 0.1 m within any 5 s window
        // (the OpenACC sample drifts 2–8 m over 300 s episodes in this way).
        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 100.0);
        for v in &mut s.v_target {
            *v += 0.02;
        }
        let sc = build_scene(&ev, &s, &ReplaySettings::default()).unwrap();
        assert!((sc.recon_max_err_m - 0.1).abs() < 1e-6, "{}", sc.recon_max_err_m);
        for i in 0..sc.t.len() {
            assert_eq!(sc.x_target[i], sc.x_host[i] + sc.gap[i]);
        }
    }

    #[test]
    fn gap_jump_is_refused_and_spread_is_windowed() {
        // A 3 m step in the gap with unchanged speed (a target id switch) at t = 105 s.
        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        for i in 50..s.gap.len() {
            s.gap[i] += 3.0;
        }
        let r = build_scene(&ev, &s, &ReplaySettings::default()).unwrap_err();
        match r {
            SkipReason::ReconstructionDrift { t, err_m, .. } => {
                // The 1 s mean turns the step into a ramp over [104.5, 105.5]; any 5 s window holding all of it
                // sees 3 m (up to rounding of the sums).
                assert!((105.5 - 1e-9..=110.0).contains(&t) && (err_m - 3.0).abs() < 1e-9, "{t} {err_m}")
            }
            other => panic!("{other}"),
        }
        // Range noise of ±1.2 m from sample to sample: refused on the raw disagreement, accepted once averaged.
        let (ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        for (i, g) in s.gap.iter_mut().enumerate() {
            *g += if i % 2 == 0 { 1.2 } else { -1.2 };
        }
        let raw = ReplaySettings { lead_recon_smooth_s: 0.0, ..ReplaySettings::default() };
        assert!(matches!(build_scene(&ev, &s, &raw), Err(SkipReason::ReconstructionDrift { .. })));
        let sc = build_scene(&ev, &s, &ReplaySettings::default()).unwrap();
        assert!(sc.recon_max_err_m < 0.5, "{}", sc.recon_max_err_m);
        assert_eq!(centered_mean(&[0.0, 1.0, 2.0], &[3.0, 6.0, 9.0], 2.0), vec![4.5, 6.0, 7.5]);
        // The spread only looks within the window: a ramp of 1 per second seen through 2 s windows is 2.
        let t: Vec<f64> = (0..101).map(|i| i as f64 * 0.1).collect();
        assert!((windowed_spread(&t, &t, 2.0).1 - 2.0).abs() < 1e-9);
        let vee: Vec<f64> = t.iter().map(|x| (x - 5.0).abs()).collect();
        assert!((windowed_spread(&t, &vee, 4.0).1 - 4.0).abs() < 1e-9);
    }

    #[test]
    fn cut_in_window_starts_at_crossing() {
        let (mut ev, mut s) = braking_lead("a", 1, Label::Normal, 15.0, 30.0, 0.0, 0.0, 10.0);
        ev.kind = EventKind::CutIn;
        ev.crossing_t = Some(103.0);
        // Before the crossing the target is not the lead: no data there must not matter.
        for i in 0..30 {
            s.gap[i] = f64::NAN;
            s.v_target[i] = f64::NAN;
        }
        let sc = build_scene(&ev, &s, &ReplaySettings::default()).unwrap();
        assert!((sc.t0() - 103.0).abs() < 1e-9);
    }
}
