//! Load-time validation of [`PipelineConfig`](super::PipelineConfig): every numeric setting of every section is
//! checked for finiteness, range and relations (ordered `[lo, hi]` ranges, `min_accel < 0 < max_accel`, …), and
//! sizes derived from settings are capped so that a typo cannot ask for an absurd allocation. Errors name the
//! config file and the dotted key: `config.toml: [synth] dt_s = 0: must be in [0.0001, 1]`.
//!
//! Two passes: (1) a generic walk over the serialised settings rejects every NaN or ±inf anywhere (so a key
//! added later is covered too); (2) per-key rules below. The rules read the public fields of each stage's
//! settings struct; they live here so that the stages' own files stay untouched. See docs/reliability.md.

use super::PipelineConfig;
use std::fmt;

mod synth;

/// Largest bootstrap replicate count B accepted (`[calibrate.bootstrap]`, `[roc.bootstrap]`); default 2000.
pub const MAX_BOOTSTRAP_REPLICATES: usize = 100_000;
/// Largest MPC prediction horizon N_p accepted (`*.mpc.np`); the paper uses 10. The gain matrices are
/// (N_p·p) × (N_u·l), so N_p = 10⁵ would ask for gigabytes.
pub const MAX_MPC_HORIZON: usize = 1_000;
/// Largest gain-cache size accepted (`*.mpc.gain_cache_entries`).
pub const MAX_GAIN_CACHE_ENTRIES: usize = 1_000_000;
/// Smallest synthetic time step accepted, s (`[synth] dt_s`): 10 kHz. Smaller steps make absurd grids.
pub const MIN_SYNTH_DT_S: f64 = 1e-4;
/// Longest duration accepted for any synthetic episode phase, s (one hour).
pub const MAX_SYNTH_DURATION_S: f64 = 3600.0;
/// Largest number of episodes of one kind per synthetic trip (`[synth.default_mix]`, `[synth.paper_mix]`).
pub const MAX_SYNTH_EPISODES: usize = 10_000;
/// Largest number of folds of the out-of-sample ROC (`[roc] folds`).
pub const MAX_ROC_FOLDS: usize = 1000;
/// Largest number of thresholds of one ROC sweep (`[roc.*_sweep] count`).
pub const MAX_SWEEP_COUNT: usize = 100_000;
/// Largest retry count accepted for synthetic redraws (`max_redraws`, `history_tries`).
pub const MAX_TRIES: usize = 1_000_000;

/// One invalid setting.
#[derive(Debug, Clone, PartialEq)]
pub struct SettingError {
    /// Dotted key, e.g. `synth.dt_s` or `simulate.lateral.limits.min_accel`.
    pub key: String,
    /// The value, as shown (bounded: `{:e}` for very large or small numbers).
    pub value: String,
    /// What is required.
    pub why: String,
}

impl fmt::Display for SettingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.key.rsplit_once('.') {
            Some((table, leaf)) => write!(f, "[{table}] {leaf} = {}: {}", self.value, self.why),
            None => write!(f, "{} = {}: {}", self.key, self.value, self.why),
        }
    }
}

/// All invalid settings of one config file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct ConfigInvalid {
    /// The config file.
    pub file: String,
    /// Every problem found (at least one).
    pub errors: Vec<SettingError>,
}

impl fmt::Display for ConfigInvalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.errors.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{}: {e}", self.file)?;
        }
        Ok(())
    }
}

/// A number for a message: plain when it is of ordinary size, `{:e}` otherwise (never 309 digits).
pub fn show(v: f64) -> String {
    crate::format::Num(v).to_string()
}

/// Collects problems.
struct Check {
    errors: Vec<SettingError>,
}

impl Check {
    fn bad(&mut self, key: &str, value: String, why: impl Into<String>) {
        self.errors.push(SettingError { key: key.to_string(), value, why: why.into() });
    }
    /// `lo <= v <= hi` (finite).
    fn within(&mut self, key: &str, v: f64, lo: f64, hi: f64) {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            // The smallest positive f64 as a lower bound means "> 0": printed as an open interval.
            let from = if lo == f64::MIN_POSITIVE { "(0".to_string() } else { format!("[{}", show(lo)) };
            self.bad(key, show(v), format!("must be in {from}, {}]", show(hi)));
        }
    }
    /// `v > 0` (finite).
    fn pos(&mut self, key: &str, v: f64) {
        if !(v.is_finite() && v > 0.0) {
            self.bad(key, show(v), "must be a finite number > 0");
        }
    }
    /// `v >= 0` (finite).
    fn nonneg(&mut self, key: &str, v: f64) {
        if !(v.is_finite() && v >= 0.0) {
            self.bad(key, show(v), "must be a finite number >= 0");
        }
    }
    /// `v < 0` (finite).
    fn neg(&mut self, key: &str, v: f64) {
        if !(v.is_finite() && v < 0.0) {
            self.bad(key, show(v), "must be a finite number < 0");
        }
    }
    /// A duration of a synthetic phase: `0 <= v <= MAX_SYNTH_DURATION_S`.
    fn dur(&mut self, key: &str, v: f64) {
        self.within(key, v, 0.0, MAX_SYNTH_DURATION_S);
    }
    /// A probability or share in `[0, 1]`.
    fn frac(&mut self, key: &str, v: f64) {
        self.within(key, v, 0.0, 1.0);
    }
    /// `lo <= v <= hi` for counts.
    fn count(&mut self, key: &str, v: usize, lo: usize, hi: usize) {
        if !(lo..=hi).contains(&v) {
            self.bad(key, v.to_string(), format!("must be in [{lo}, {hi}]"));
        }
    }
    /// An ordered range `[lo, hi]`, each end checked by `each`.
    fn range(&mut self, key: &str, r: [f64; 2], each: fn(&mut Self, &str, f64)) {
        each(self, &format!("{key}[0]"), r[0]);
        each(self, &format!("{key}[1]"), r[1]);
        if r[0].is_finite() && r[1].is_finite() && r[0] > r[1] {
            self.bad(key, format!("[{}, {}]", show(r[0]), show(r[1])), "the lower bound exceeds the upper bound");
        }
    }
    /// `a <= b` for two settings.
    fn order(&mut self, key_a: &str, a: f64, key_b: &str, b: f64) {
        if a.is_finite() && b.is_finite() && a > b {
            self.bad(key_a, show(a), format!("must not exceed {key_b} = {}", show(b)));
        }
    }
}

/// Every NaN or ±inf anywhere in the settings (generic pass).
fn non_finite(v: &toml::Value, key: &str, c: &mut Check) {
    match v {
        toml::Value::Float(x) if !x.is_finite() => c.bad(key, show(*x), "must be a finite number"),
        toml::Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| non_finite(x, &format!("{key}[{i}]"), c)),
        toml::Value::Table(t) => t.iter().for_each(|(k, x)| {
            non_finite(x, &if key.is_empty() { k.clone() } else { format!("{key}.{k}") }, c);
        }),
        _ => {}
    }
}

/// Checks every setting; `file` names the config file in the messages.
pub fn validate(cfg: &PipelineConfig, file: &str) -> Result<(), ConfigInvalid> {
    let mut c = Check { errors: Vec::new() };
    match toml::Value::try_from(cfg) {
        Ok(v) => non_finite(&v, "", &mut c),
        Err(e) => c.bad("<all>", String::new(), format!("settings cannot be serialised for checking: {e}")),
    }
    // Per-key rules report non-finite values too; keep one message per key.
    let generic: Vec<String> = c.errors.iter().map(|e| e.key.clone()).collect();
    ingest(cfg, &mut c);
    events(cfg, &mut c);
    c.pos("kinematics.a_host", cfg.kinematics.a_host);
    c.pos("kinematics.a_target", cfg.kinematics.a_target);
    calibrate(cfg, &mut c);
    roc(cfg, &mut c);
    import(cfg, &mut c);
    replay(cfg, &mut c);
    simulate(cfg, &mut c);
    synth::synth(cfg, &mut c);
    c.frac("outcome.max_skipped_share", cfg.outcome.max_skipped_share);
    let mut seen = std::collections::BTreeSet::new();
    let mut errors = Vec::new();
    for (i, e) in c.errors.into_iter().enumerate() {
        let dup = i >= generic.len() && generic.iter().any(|g| g == &e.key || g.starts_with(&format!("{}[", e.key)));
        if !dup && seen.insert((e.key.clone(), e.why.clone())) {
            errors.push(e);
        }
    }
    if errors.is_empty() { Ok(()) } else { Err(ConfigInvalid { file: file.to_string(), errors }) }
}

fn ingest(cfg: &PipelineConfig, c: &mut Check) {
    let s = &cfg.ingest;
    c.pos("ingest.align_tolerance_s", s.align_tolerance_s);
    c.pos("ingest.default_lane_width_m", s.default_lane_width_m);
    let v = &s.validate;
    c.count("ingest.validate.max_listed_rows", v.max_listed_rows, 0, 1_000_000);
    c.pos("ingest.validate.max_speed_mps", v.max_speed_mps);
    c.nonneg("ingest.validate.max_speed_sustained_s", v.max_speed_sustained_s);
    c.within("ingest.validate.min_speed_mps", v.min_speed_mps, -1e3, 1e3);
    c.order("ingest.validate.min_speed_mps", v.min_speed_mps, "ingest.validate.max_speed_mps", v.max_speed_mps);
    c.pos("ingest.validate.accel_check_lag_s", v.accel_check_lag_s);
    c.count("ingest.validate.accel_check_min_samples", v.accel_check_min_samples, 1, 1_000_000_000);
    c.nonneg("ingest.validate.accel_check_min_abs", v.accel_check_min_abs);
    c.range("ingest.validate.kmh_ratio_range", v.kmh_ratio_range, Check::pos);
    c.pos("ingest.validate.max_abs_yaw_rate", v.max_abs_yaw_rate);
    c.pos("ingest.validate.max_abs_steer", v.max_abs_steer);
    c.within("ingest.validate.min_gap_m", v.min_gap_m, -1e3, 1e3);
    s.limits.check(&mut |key, value, why| c.bad(key, value, why));
}

fn events(cfg: &PipelineConfig, c: &mut Check) {
    let e = &cfg.events;
    for (k, v) in [
        ("min_episode_s", e.min_episode_s),
        ("bridge_s", e.bridge_s),
        ("ghost_max_s", e.ghost_max_s),
        ("phase_min_s", e.phase_min_s),
        ("accel_smoothing_s", e.accel_smoothing_s),
        ("onset_backtrack_max_s", e.onset_backtrack_max_s),
        ("brake_debounce_s", e.brake_debounce_s),
        ("brake_peak_tail_s", e.brake_peak_tail_s),
        ("cut_in_lookback_s", e.cut_in_lookback_s),
        ("cut_in_enter_within_s", e.cut_in_enter_within_s),
        ("cut_in_min_in_lane_s", e.cut_in_min_in_lane_s),
        ("cut_in_pre_s", e.cut_in_pre_s),
        ("dy_smoothing_s", e.dy_smoothing_s),
        ("pre_onset_s", e.pre_onset_s),
        ("post_onset_s", e.post_onset_s),
        ("normal_window_s", e.normal_window_s),
        ("normal_guard_s", e.normal_guard_s),
    ] {
        c.nonneg(&format!("events.{k}"), v);
    }
    for (k, v) in [
        ("max_lateral_speed_mps", e.max_lateral_speed_mps),
        ("ego_lane_jump_frac", e.ego_lane_jump_frac),
        ("ego_drift_min_s", e.ego_drift_min_s),
        ("ego_drift_min_frac", e.ego_drift_min_frac),
        ("alarm_window_s", e.alarm_window_s),
        ("ego_length_m", e.ego_length_m),
        ("default_target_length_m", e.default_target_length_m),
    ] {
        c.pos(&format!("events.{k}"), v);
    }
    c.order("events.ego_drift_min_s", e.ego_drift_min_s, "events.ego_drift_max_s", e.ego_drift_max_s);
    c.count("events.ego_drift_min_targets", e.ego_drift_min_targets, 1, 1_000_000);
    if let Some(x) = e.dangerous_min_ttc_s {
        c.pos("events.dangerous_min_ttc_s", x);
    }
    // A normal window must hold a whole alarm window.
    if e.normal_window_s < e.alarm_window_s && e.normal_window_s.is_finite() && e.alarm_window_s.is_finite() {
        c.bad(
            "events.normal_window_s",
            show(e.normal_window_s),
            format!("must be at least events.alarm_window_s = {}", show(e.alarm_window_s)),
        );
    }
    // A cut-in window must reach past its crossing.
    c.pos("events.cut_in_post_s", e.cut_in_post_s);
    for (k, v) in [
        ("id_switch_max_gap_jump_m", e.id_switch_max_gap_jump_m),
        ("id_switch_max_speed_jump_mps", e.id_switch_max_speed_jump_mps),
        ("id_switch_max_lateral_jump_m", e.id_switch_max_lateral_jump_m),
        ("cut_in_max_dx_m", e.cut_in_max_dx_m),
        ("default_target_width_m", e.default_target_width_m),
    ] {
        c.pos(&format!("events.{k}"), v);
    }
    c.neg("events.phase_accel_mps2", e.phase_accel_mps2);
    c.neg("events.phase_peak_mps2", e.phase_peak_mps2);
    c.order("events.phase_peak_mps2", e.phase_peak_mps2, "events.phase_accel_mps2", e.phase_accel_mps2);
    c.within("events.onset_start_accel_mps2", e.onset_start_accel_mps2, -100.0, 0.0);
    c.within("events.dangerous_decel_g", e.dangerous_decel_g, f64::MIN_POSITIVE, 3.0);
    c.within("events.normal_max_decel_g", e.normal_max_decel_g, f64::MIN_POSITIVE, 3.0);
    c.order("events.normal_max_decel_g", e.normal_max_decel_g, "events.dangerous_decel_g", e.dangerous_decel_g);
}

fn bootstrap(key: &str, b: &crate::stats::bootstrap::BootstrapSettings, c: &mut Check) {
    c.count(&format!("{key}.replicates"), b.replicates, 0, MAX_BOOTSTRAP_REPLICATES);
    if !(b.level.is_finite() && b.level > 0.0 && b.level < 1.0) {
        c.bad(&format!("{key}.level"), show(b.level), "must be in (0, 1)");
    }
}

fn calibrate(cfg: &PipelineConfig, c: &mut Check) {
    let s = &cfg.calibrate;
    if !(s.alpha.is_finite() && s.alpha > 0.0 && s.alpha < 1.0) {
        c.bad("calibrate.alpha", show(s.alpha), "must be in (0, 1)");
    }
    c.count("calibrate.min_onsets", s.min_onsets, 3, 1_000_000_000);
    for (i, p) in s.percentiles.iter().enumerate() {
        c.within(&format!("calibrate.percentiles[{i}]"), *p, 0.0, 100.0);
    }
    let p = s.percentiles;
    if !(p[0] <= p[1] && p[1] <= p[2]) && p.iter().all(|x| x.is_finite()) {
        c.bad("calibrate.percentiles", format!("{p:?}"), "must be ordered low <= mid <= high");
    }
    let f = s.floors;
    if !(f[0] <= f[1] && f[1] <= f[2]) && f.iter().all(|x| x.is_finite()) {
        c.bad("calibrate.floors", format!("{f:?}"), "must be ordered or1 <= or2 <= or3");
    }
    let h = &s.handover;
    for (k, v) in [
        ("rl1_s", h.rl1_s),
        ("rl2_s", h.rl2_s),
        ("rl3_s", h.rl3_s),
        ("return_intent_s", h.return_intent_s),
        ("return_no_intent_s", h.return_no_intent_s),
        ("total_privilege", h.total_privilege),
    ] {
        c.pos(&format!("calibrate.handover.{k}"), v);
    }
    bootstrap("calibrate.bootstrap", &s.bootstrap, c);
    c.count("calibrate.driver_replicates", s.driver_replicates, 0, MAX_BOOTSTRAP_REPLICATES);
}

fn roc(cfg: &PipelineConfig, c: &mut Check) {
    let s = &cfg.roc;
    for (k, w) in [("roc.thr1_sweep", s.thr1_sweep), ("roc.pr1_sweep", s.pr1_sweep)] {
        c.within(&format!("{k}.from"), w.from, -1e6, 1e6);
        c.pos(&format!("{k}.step"), w.step);
        c.count(&format!("{k}.count"), w.count, 1, MAX_SWEEP_COUNT);
    }
    c.within("roc.thr1_fixed", s.thr1_fixed, -1e6, 1e6);
    if let Some(p) = s.pr1_fixed {
        c.within("roc.pr1_fixed", p, -1e6, 1e6);
    }
    bootstrap("roc.bootstrap", &s.bootstrap, c);
    c.within("roc.alarm_window_s", s.alarm_window_s, 0.1, 3600.0);
    c.within("roc.min_lead_s", s.min_lead_s, 0.0, (s.alarm_window_s - 0.1).max(0.0));
    if s.folds == 1 || s.folds > MAX_ROC_FOLDS {
        c.bad("roc.folds", s.folds.to_string(), format!("must be 0 (off) or in [2, {MAX_ROC_FOLDS}]"));
    }
    c.within("roc.partial_auc_max_fpr", s.partial_auc_max_fpr, 0.001, 1.0);
    c.within("roc.band_max_fpr", s.band_max_fpr, 0.001, 1.0);
    c.within("roc.band_step", s.band_step, 0.0001, s.band_max_fpr.clamp(0.0001, 1.0));
}

fn import(cfg: &PipelineConfig, c: &mut Check) {
    for (k, a) in
        [("import.openacc.accel", cfg.import.openacc.accel), ("import.comma2k19.accel", cfg.import.comma2k19.accel)]
    {
        c.within(&format!("{k}.half_window_s"), a.half_window_s, f64::MIN_POSITIVE, 60.0);
        c.count(&format!("{k}.min_points"), a.min_points, 2, 1_000_000);
    }
    c.within("import.openacc.min_gap_m", cfg.import.openacc.min_gap_m, -1e3, 1e3);
    for (k, t) in [("import.commonroad", &cfg.import.commonroad), ("import.highd", &cfg.import.highd)] {
        for (f, a) in [("accel", t.accel), ("yaw_rate", t.yaw_rate)] {
            c.within(&format!("{k}.{f}.half_window_s"), a.half_window_s, f64::MIN_POSITIVE, 60.0);
            c.count(&format!("{k}.{f}.min_points"), a.min_points, 2, 1_000_000);
        }
        c.within(&format!("{k}.min_duration_s"), t.min_duration_s, 0.0, 1e6);
        for (f, v) in
            [("max_ahead_m", t.max_ahead_m), ("max_behind_m", t.max_behind_m), ("max_lateral_m", t.max_lateral_m)]
        {
            c.within(&format!("{k}.{f}"), v, 0.0, 1e5);
        }
    }
}

fn replay(cfg: &PipelineConfig, c: &mut Check) {
    let s = &cfg.replay;
    for (k, v) in [
        ("lead_recon_window_s", s.lead_recon_window_s),
        ("jerk_window_s", s.jerk_window_s),
        ("min_event_s", s.min_event_s),
        ("lead_recon_tolerance_m", s.lead_recon_tolerance_m),
        ("max_sample_step_s", s.max_sample_step_s),
        ("driver_tau_s", s.driver_tau_s),
    ] {
        c.pos(&format!("replay.{k}"), v);
    }
    for (k, v) in [
        ("lead_recon_smooth_s", s.lead_recon_smooth_s),
        ("lead_recon_tolerance_per_m", s.lead_recon_tolerance_per_m),
        ("late_delay_s", s.late_delay_s),
        ("max_lead_dropout_s", s.max_lead_dropout_s),
        ("intervention_accel_mps2", s.intervention_accel_mps2),
    ] {
        c.nonneg(&format!("replay.{k}"), v);
    }
    c.count("replay.plot_worst_events", s.plot_worst_events, 0, 1_000);
    longitudinal("replay.controller", &s.controller, c);
}

fn mpc(key: &str, m: &takeover::MpcSettings, c: &mut Check) {
    c.count(&format!("{key}.np"), m.np, 1, MAX_MPC_HORIZON);
    c.count(&format!("{key}.nu"), m.nu, 1, MAX_MPC_HORIZON);
    if m.nu > m.np {
        c.bad(&format!("{key}.nu"), m.nu.to_string(), format!("must not exceed {key}.np = {} (Np >= Nu >= 1)", m.np));
    }
    c.within(&format!("{key}.dt"), m.dt, 1e-4, 1.0);
    c.pos(&format!("{key}.r1"), m.r1);
    c.pos(&format!("{key}.r2"), m.r2);
    c.within(&format!("{key}.max_condition"), m.max_condition, 1.0, f64::MAX);
    c.count(&format!("{key}.gain_cache_entries"), m.gain_cache_entries, 0, MAX_GAIN_CACHE_ENTRIES);
}

fn limits(key: &str, l: &takeover::ActuatorLimits, c: &mut Check) {
    c.within(&format!("{key}.max_front_wheel_angle"), l.max_front_wheel_angle, f64::MIN_POSITIVE, 1.6);
    c.neg(&format!("{key}.min_accel"), l.min_accel);
    c.pos(&format!("{key}.max_accel"), l.max_accel);
    if l.min_accel.is_finite() && l.max_accel.is_finite() && l.min_accel >= l.max_accel {
        c.bad(
            &format!("{key}.min_accel"),
            show(l.min_accel),
            format!("must be below {key}.max_accel = {} (limits swapped?)", show(l.max_accel)),
        );
    }
}

fn lambda(key: &str, l: [f64; 2], c: &mut Check) {
    c.pos(&format!("{key}[0]"), l[0]);
    c.pos(&format!("{key}[1]"), l[1]);
}

fn longitudinal(key: &str, s: &takeover::LongitudinalSettings, c: &mut Check) {
    mpc(&format!("{key}.mpc"), &s.mpc, c);
    lambda(&format!("{key}.lambda"), s.lambda, c);
    limits(&format!("{key}.limits"), &s.limits, c);
    c.nonneg(&format!("{key}.min_gap_m"), s.min_gap_m);
    c.pos(&format!("{key}.gap_time_constant_s"), s.gap_time_constant_s);
    c.nonneg(&format!("{key}.return_hold_s"), s.return_hold_s);
    c.nonneg(&format!("{key}.share_smoothing_s"), s.share_smoothing_s);
    c.nonneg(&format!("{key}.overlap_confirm_s"), s.overlap_confirm_s);
}

fn simulate(cfg: &PipelineConfig, c: &mut Check) {
    let s = &cfg.simulate.lateral;
    let key = "simulate.lateral";
    mpc(&format!("{key}.mpc"), &s.mpc, c);
    lambda(&format!("{key}.lambda"), s.lambda, c);
    limits(&format!("{key}.limits"), &s.limits, c);
    let v = &s.vehicle;
    for (k, x) in
        [("a", v.a), ("b", v.b), ("m", v.m), ("iz", v.iz), ("cf", v.cf), ("cr", v.cr), ("min_speed", v.min_speed)]
    {
        c.pos(&format!("{key}.vehicle.{k}"), x);
    }
    match s.planner {
        takeover::LateralPlanner::LaneKeeping => {}
        takeover::LateralPlanner::Return { distance_m } => {
            c.pos(&format!("{key}.planner.return.distance_m"), distance_m)
        }
        takeover::LateralPlanner::Pursuit { lookahead_m, damping_s } => {
            c.pos(&format!("{key}.planner.pursuit.lookahead_m"), lookahead_m);
            c.nonneg(&format!("{key}.planner.pursuit.damping_s"), damping_s);
        }
    }
    c.nonneg(&format!("{key}.return_hold_s"), s.return_hold_s);
    c.nonneg(&format!("{key}.share_smoothing_s"), s.share_smoothing_s);
    longitudinal("simulate.longitudinal", &cfg.simulate.longitudinal, c);
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn errs(text: &str) -> Vec<String> {
        let cfg: PipelineConfig = toml::from_str(text).unwrap();
        match validate(&cfg, "c.toml") {
            Ok(()) => Vec::new(),
            Err(e) => e.to_string().lines().map(str::to_string).collect(),
        }
    }

    #[test]
    fn kinematics_is_one_table_used_by_extraction_and_calibration() {
        let cfg = PipelineConfig::from_toml_str("[kinematics]\na_host = 6.0\n", "c.toml").unwrap();
        assert_eq!((cfg.events.a_host_mps2, cfg.events.a_target_mps2), (6.0, 7.0));
        assert_eq!((cfg.calibrate.kinematics.a_host, cfg.calibrate.kinematics.a_target), (6.0, 7.0));
        assert!(errs("[kinematics]\na_target = -1.0\n").iter().any(|l| l.contains("[kinematics] a_target = -1")));
        // The old places are refused with a message naming the file, the key and where it moved.
        for (old, key) in [
            ("[events]\na_host_mps2 = 6.0\n", "[events] a_host_mps2"),
            ("[events]\na_target_mps2 = 6.0\n", "[events] a_target_mps2"),
            ("[calibrate.kinematics]\na_host = 6.0\na_target = 7.0\n", "[calibrate] kinematics"),
        ] {
            let e = PipelineConfig::from_toml_str(old, "old.toml").unwrap_err().to_string();
            assert!(e.starts_with("old.toml: ") && e.contains(key) && e.contains("[kinematics]"), "{e}");
        }
    }

    #[test]
    fn defaults_and_fixture_settings_are_valid() {
        assert_eq!(errs(""), Vec::<String>::new());
        let fixture = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/synth.toml")).unwrap();
        assert_eq!(errs(&fixture), Vec::<String>::new());
        let drivers =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/synth_drivers.toml")).unwrap();
        assert_eq!(errs(&drivers), Vec::<String>::new());
    }

    #[test]
    fn messages_name_file_table_and_key() {
        assert_eq!(errs("[synth]\ndt_s = 0.0\n"), vec!["c.toml: [synth] dt_s = 0: must be in [0.0001, 1]"]);
        let e = errs("[synth]\ndt_s = nan\n");
        assert_eq!(e, vec!["c.toml: [synth] dt_s = NaN: must be a finite number"]);
        let e = errs("[calibrate.bootstrap]\nreplicates = 1000000000000\n");
        assert!(e[0].starts_with("c.toml: [calibrate.bootstrap] replicates = 1000000000000: must be in [0, 100000]"));
        let e = errs("[simulate.lateral.mpc]\nnp = 100000\nnu = 10\n");
        assert!(e[0].contains("[simulate.lateral.mpc] np = 100000"), "{e:?}");
        let e = errs("[replay.controller.limits]\nmin_accel = 4.0\nmax_accel = -9.0\n");
        assert!(e.iter().any(|l| l.contains("limits swapped")), "{e:?}");
        let e = errs("[ingest]\nalign_tolerance_s = -1.0\n[events]\nbridge_s = nan\n");
        assert_eq!(e.len(), 2, "{e:?}");
        let e = errs("[synth.drivers]\ncount = 4\nsd_ittc = 0.4\n");
        assert!(
            e[0].starts_with("c.toml: [synth.drivers] sd_ittc = 0.4: must be >= 0 and below the population SD 0.3778")
        );
        let e = errs("[synth.driver]\nreaction_s = [2.0, 1.0]\n");
        assert!(e[0].contains("[synth.driver] reaction_s = [2, 1]: the lower bound exceeds"), "{e:?}");
        let e = errs("[ingest.validate]\nmin_gap_m = -1e308\n");
        assert!(e[0].contains("-1e308"), "{e:?}");
        // A bound of "> 0" reads as an open interval, not as the smallest f64.
        let e = errs("[events]\ndangerous_decel_g = 4.0\n");
        assert_eq!(e, vec!["c.toml: [events] dangerous_decel_g = 4: must be in (0, 3]"]);
    }

    #[test]
    fn a_mistyped_key_gets_the_nearest_key() {
        let e = PipelineConfig::from_toml_str("[events]\ndangerous_decel = 0.3\n", "c.toml").unwrap_err().to_string();
        assert_eq!(e, "c.toml: [events] dangerous_decel is not a setting; did you mean dangerous_decel_g?");
        let e = PipelineConfig::from_toml_str("[outcom]\nmax_skipped_share = 1\n", "c.toml").unwrap_err().to_string();
        assert_eq!(e, "c.toml: outcom is not a setting; did you mean outcome?");
        // Every unknown key in one message, without serde's list of fields and without the keys that moved.
        let text = "[events]\ndangerous_decel = 0.3\na_host = 1\n[roc]\nbar = 2\n[zzz]\nx = 1\n";
        let e = PipelineConfig::from_toml_str(text, "c.toml").unwrap_err().to_string();
        assert_eq!(
            e,
            "c.toml: 4 keys are not settings (data-schema/pipeline-config.schema.json lists the settings):\n\
             c.toml: [events] a_host is not a setting\n\
             c.toml: [events] dangerous_decel is not a setting; did you mean dangerous_decel_g?\n\
             c.toml: [roc] bar is not a setting\n\
             c.toml: zzz is not a setting"
        );
    }

    #[test]
    fn roc_settings_are_checked() {
        let e = errs("[roc]\nfolds = 1\nalarm_window_s = 0\nband_step = 0.9\n");
        let all = e.join("\n");
        for key in ["[roc] folds = 1", "[roc] alarm_window_s = 0", "[roc] band_step = 0.9"] {
            assert!(all.contains(key), "{key} not in {all}");
        }
        assert!(errs("[roc]\nfolds = 5\ncluster_by = \"trip\"\n").is_empty());
        assert!(errs("[calibrate]\ncluster_by = \"driver\"\n[roc]\ncluster_by = \"driver\"\n").is_empty());
    }

    #[test]
    fn numbers_are_shown_bounded() {
        assert_eq!(show(-1e308), "-1e308");
        assert_eq!(show(0.15), "0.15");
        assert_eq!(show(1e-7), "1e-7");
        assert_eq!(show(f64::NAN), "NaN");
    }
}
