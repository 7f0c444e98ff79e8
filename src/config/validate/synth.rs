//! Rules for `[synth]` (docs/synth.md): time step and durations capped so a trip's grid stays bounded, rates and
//! deviations non-negative, shares in [0, 1], every `[lo, hi]` draw range ordered.

use super::{Check, MAX_SYNTH_EPISODES, MAX_TRIES, MIN_SYNTH_DT_S};
use crate::config::PipelineConfig;

/// Highest sensor rate accepted, Hz.
const MAX_RATE_HZ: f64 = 10_000.0;
/// Highest Poisson event rate accepted, 1/s.
const MAX_PER_S: f64 = 100.0;
/// Largest number of targets per synthetic frame.
const MAX_TARGETS: usize = 1_000;

pub(super) fn synth(cfg: &PipelineConfig, c: &mut Check) {
    synth_scenes(cfg, c);
    synth_cut_in_and_driver(cfg, c);
    synth_traffic_and_episodes(cfg, c);
    synth_sensor_and_mix(cfg, c);
}

/// Time step, labels, the onset scene and dangerous following.
fn synth_scenes(cfg: &PipelineConfig, c: &mut Check) {
    let s = &cfg.synth;
    c.within("synth.dt_s", s.dt_s, MIN_SYNTH_DT_S, 1.0);
    c.pos("synth.lane_width_m", s.lane_width_m);
    c.within("synth.g_mps2", s.g_mps2, 1.0, 100.0);
    c.within("synth.dangerous_decel_g", s.dangerous_decel_g, f64::MIN_POSITIVE, 3.0);
    c.within("synth.normal_max_decel_g", s.normal_max_decel_g, f64::MIN_POSITIVE, 3.0);
    c.order("synth.normal_max_decel_g", s.normal_max_decel_g, "synth.dangerous_decel_g", s.dangerous_decel_g);
    c.nonneg("synth.label_margin_mps2", s.label_margin_mps2);
    c.nonneg("synth.min_gap_after_onset_m", s.min_gap_after_onset_m);

    let o = &s.onset;
    c.pos("synth.onset.v_min_mps", o.v_min_mps);
    c.pos("synth.onset.v_max_mps", o.v_max_mps);
    c.order("synth.onset.v_min_mps", o.v_min_mps, "synth.onset.v_max_mps", o.v_max_mps);
    c.order("synth.onset.ittc_c_p5", o.ittc_c_p5, "synth.onset.ittc_c_p50", o.ittc_c_p50);
    c.order("synth.onset.ittc_c_p50", o.ittc_c_p50, "synth.onset.ittc_c_p95", o.ittc_c_p95);
    // TM percentiles in the paper's sense: p5 is the largest.
    c.order("synth.onset.tm_paper_p95", o.tm_paper_p95, "synth.onset.tm_paper_p50", o.tm_paper_p50);
    c.order("synth.onset.tm_paper_p50", o.tm_paper_p50, "synth.onset.tm_paper_p5", o.tm_paper_p5);
    c.pos("synth.onset.a_tm_mps2", o.a_tm_mps2);
    c.nonneg("synth.onset.min_gap_m", o.min_gap_m);
    c.pos("synth.onset.max_gap_m", o.max_gap_m);
    c.order("synth.onset.min_gap_m", o.min_gap_m, "synth.onset.max_gap_m", o.max_gap_m);
    c.pos("synth.onset.opening_accel_mps2", o.opening_accel_mps2);

    let d = &s.dangerous;
    for (k, r) in [
        ("steady_s", d.steady_s),
        ("manoeuvre_s", d.manoeuvre_s),
        ("opening_manoeuvre_s", d.opening_manoeuvre_s),
        ("steady_thw_s", d.steady_thw_s),
        ("post_s", d.post_s),
    ] {
        c.range(&format!("synth.dangerous.{k}"), r, Check::dur);
    }
    c.range("synth.dangerous.lead_decel_mps2", d.lead_decel_mps2, Check::pos);
    c.range("synth.dangerous.driver_peak_decel_mps2", d.driver_peak_decel_mps2, Check::pos);
    c.frac("synth.dangerous.min_history_gap_frac", d.min_history_gap_frac);
    c.frac("synth.dangerous.lead_brake_share", d.lead_brake_share);
    c.pos("synth.dangerous.lead_decel_limit_mps2", d.lead_decel_limit_mps2);
    c.pos("synth.dangerous.lead_accel_limit_mps2", d.lead_accel_limit_mps2);
    c.pos("synth.dangerous.driver_peak_decel_limit_mps2", d.driver_peak_decel_limit_mps2);
    c.nonneg("synth.dangerous.min_history_gap_m", d.min_history_gap_m);
    c.count("synth.dangerous.history_tries", d.history_tries, 1, MAX_TRIES);
}

/// Cut-ins and the driver model.
fn synth_cut_in_and_driver(cfg: &PipelineConfig, c: &mut Check) {
    let s = &cfg.synth;
    let ci = &s.cut_in;
    c.range("synth.cut_in.ego_speed_mps", ci.ego_speed_mps, Check::pos);
    c.range("synth.cut_in.dangerous_gap_m", ci.dangerous_gap_m, Check::pos);
    c.range("synth.cut_in.normal_gap_m", ci.normal_gap_m, Check::pos);
    c.range("synth.cut_in.dangerous_closing_mps", ci.dangerous_closing_mps, Check::nonneg);
    c.range("synth.cut_in.normal_closing_mps", ci.normal_closing_mps, Check::nonneg);
    c.range("synth.cut_in.lateral_duration_s", ci.lateral_duration_s, Check::dur);
    c.range("synth.cut_in.dangerous_peak_decel_mps2", ci.dangerous_peak_decel_mps2, Check::pos);
    c.range("synth.cut_in.normal_peak_decel_mps2", ci.normal_peak_decel_mps2, Check::pos);
    c.nonneg("synth.cut_in.dangerous_onset_pen_sd", ci.dangerous_onset_pen_sd);
    c.nonneg("synth.cut_in.normal_onset_pen_sd", ci.normal_onset_pen_sd);

    let dr = &s.driver;
    c.range("synth.driver.reaction_s", dr.reaction_s, Check::dur);
    c.range("synth.driver.time_headway_s", dr.time_headway_s, Check::pos);
    for (k, v) in [
        ("idm_s0_m", dr.idm_s0_m),
        ("idm_a_mps2", dr.idm_a_mps2),
        ("idm_b_mps2", dr.idm_b_mps2),
        ("normal_decel_max_mps2", dr.normal_decel_max_mps2),
        ("moderate_decel_max_mps2", dr.moderate_decel_max_mps2),
        ("acc_decel_max_mps2", dr.acc_decel_max_mps2),
        ("acc_time_headway_s", dr.acc_time_headway_s),
    ] {
        c.pos(&format!("synth.driver.{k}"), v);
    }
    for (k, v) in [
        ("brake_on_mps2", dr.brake_on_mps2),
        ("brake_off_mps2", dr.brake_off_mps2),
        ("coast_decel_mps2", dr.coast_decel_mps2),
        ("accel_lag_s", dr.accel_lag_s),
        ("brake_lag_s", dr.brake_lag_s),
        ("acc_reaction_s", dr.acc_reaction_s),
    ] {
        c.nonneg(&format!("synth.driver.{k}"), v);
    }
}

/// Traffic, episode timing and long following.
fn synth_traffic_and_episodes(cfg: &PipelineConfig, c: &mut Check) {
    let s = &cfg.synth;
    let t = &s.traffic;
    c.frac("synth.traffic.truck_share", t.truck_share);
    c.nonneg("synth.traffic.lead_gentle_accel_mps2", t.lead_gentle_accel_mps2);
    c.range("synth.traffic.lead_speed_range_mps", t.lead_speed_range_mps, Check::nonneg);
    c.range("synth.traffic.moderate_lead_decel_mps2", t.moderate_lead_decel_mps2, Check::pos);
    c.within("synth.traffic.adjacent_per_s", t.adjacent_per_s, 0.0, MAX_PER_S);
    c.pos("synth.traffic.ego_width_m", t.ego_width_m);

    let e = &s.episodes;
    c.range("synth.episodes.follow_s", e.follow_s, Check::dur);
    c.range("synth.episodes.adas_follow_s", e.adas_follow_s, Check::dur);
    c.dur("synth.episodes.after_exit_s", e.after_exit_s);
    c.range("synth.episodes.gap_s", e.gap_s, Check::dur);
    c.pos("synth.episodes.transition_accel_mps2", e.transition_accel_mps2);
    c.range("synth.episodes.cruise_speed_mps", e.cruise_speed_mps, Check::pos);
    c.count("synth.episodes.max_redraws", e.max_redraws, 1, MAX_TRIES);
    c.nonneg("synth.episodes.start_speed_step_mps", e.start_speed_step_mps);

    let l = &s.long_following;
    for (k, r) in [("duration_s", l.duration_s), ("first_braking_s", l.first_braking_s), ("spacing_s", l.spacing_s)] {
        c.range(&format!("synth.long_following.{k}"), r, Check::dur);
    }
    // The brakings are placed by adding a spacing drawn from this range: 0 would never end.
    c.pos("synth.long_following.spacing_s[0]", l.spacing_s[0]);
    c.dur("synth.long_following.after_last_braking_s", l.after_last_braking_s);
    c.frac("synth.long_following.hard_share", l.hard_share);
    c.frac("synth.long_following.moderate_share", l.moderate_share);
    c.frac("synth.long_following.hard_share + moderate_share", l.hard_share + l.moderate_share);
    for (k, r) in [
        ("light_lead_decel_mps2", l.light_lead_decel_mps2),
        ("hard_lead_decel_mps2", l.hard_lead_decel_mps2),
        ("hard_driver_decel_mps2", l.hard_driver_decel_mps2),
    ] {
        c.range(&format!("synth.long_following.{k}"), r, Check::pos);
    }
}

/// Sensor model and the episode mixes.
fn synth_sensor_and_mix(cfg: &PipelineConfig, c: &mut Check) {
    let s = &cfg.synth;
    let se = &s.sensor;
    let rate = |c: &mut Check, k: &str, v: f64| c.within(k, v, f64::MIN_POSITIVE, MAX_RATE_HZ);
    c.range("synth.sensor.ego_rate_hz", se.ego_rate_hz, rate);
    rate(c, "synth.sensor.target_rate_hz", se.target_rate_hz);
    if !(se.jitter_frac.is_finite() && (0.0..1.0).contains(&se.jitter_frac)) {
        c.bad("synth.sensor.jitter_frac", super::show(se.jitter_frac), "must be in [0, 1)");
    }
    if !(se.noise_rho.is_finite() && (0.0..1.0).contains(&se.noise_rho)) {
        c.bad("synth.sensor.noise_rho", super::show(se.noise_rho), "must be in [0, 1)");
    }
    for (k, v) in [
        ("speed_sigma_mps", se.speed_sigma_mps),
        ("accel_sigma_mps2", se.accel_sigma_mps2),
        ("pressure_bar_per_mps2", se.pressure_bar_per_mps2),
        ("pressure_sigma_bar", se.pressure_sigma_bar),
        ("yaw_sigma_rps", se.yaw_sigma_rps),
        ("steer_sigma_rad", se.steer_sigma_rad),
        ("ax_sigma_mps2", se.ax_sigma_mps2),
        ("lane_sigma_m", se.lane_sigma_m),
        ("protect_s", se.protect_s),
    ] {
        c.nonneg(&format!("synth.sensor.{k}"), v);
    }
    for (k, a) in [("dx_sigma", se.dx_sigma), ("dy_sigma", se.dy_sigma), ("vx_sigma", se.vx_sigma)] {
        // Coefficients (constant, per metre), not a range.
        c.nonneg(&format!("synth.sensor.{k}[0]"), a[0]);
        c.nonneg(&format!("synth.sensor.{k}[1]"), a[1]);
    }
    c.pos("synth.sensor.wheelbase_m", se.wheelbase_m);
    c.pos("synth.sensor.range_m", se.range_m);
    c.pos("synth.sensor.fov[0]", se.fov[0]);
    c.pos("synth.sensor.fov[1]", se.fov[1]);
    c.count("synth.sensor.max_targets", se.max_targets, 1, MAX_TARGETS);
    for (k, v) in [
        ("dropout_per_s", se.dropout_per_s),
        ("ghost_per_s", se.ghost_per_s),
        ("lane_dropout_per_s", se.lane_dropout_per_s),
    ] {
        c.within(&format!("synth.sensor.{k}"), v, 0.0, MAX_PER_S);
    }
    c.range("synth.sensor.dropout_lead_s", se.dropout_lead_s, Check::dur);
    c.range("synth.sensor.dropout_other_s", se.dropout_other_s, Check::dur);
    c.range("synth.sensor.lane_dropout_s", se.lane_dropout_s, Check::dur);
    c.frac("synth.sensor.id_switch_lead_p", se.id_switch_lead_p);
    c.frac("synth.sensor.id_switch_other_p", se.id_switch_other_p);
    let [g0, g1] = se.ghost_frames;
    c.count("synth.sensor.ghost_frames[0]", g0, 0, 100_000);
    c.count("synth.sensor.ghost_frames[1]", g1, 0, 100_000);
    if g0 > g1 {
        c.bad("synth.sensor.ghost_frames", format!("[{g0}, {g1}]"), "the lower bound exceeds the upper bound");
    }

    let d = &s.drivers;
    c.count("synth.drivers.count", d.count, 0, crate::synth::drivers::MAX_DRIVERS);
    let (pc, pt) = crate::synth::drivers::population_sds(&s.onset);
    for (k, v, pop) in [("synth.drivers.sd_ittc", d.sd_ittc, pc), ("synth.drivers.sd_tm", d.sd_tm, pt)] {
        if !(v.is_finite() && v >= 0.0 && v < pop) {
            let why = format!("must be >= 0 and below the population SD {pop:.4} (within-driver SD √(σ² − τ²))");
            c.bad(k, super::show(v), why);
        }
    }

    for (k, m) in [("synth.default_mix", s.default_mix), ("synth.paper_mix", s.paper_mix)] {
        for (f, n) in [
            ("dangerous_following", m.dangerous_following),
            ("normal_following", m.normal_following),
            ("moderate_following", m.moderate_following),
            ("dangerous_cut_in", m.dangerous_cut_in),
            ("normal_cut_in", m.normal_cut_in),
            ("adas", m.adas),
            ("long_following", m.long_following),
        ] {
            c.count(&format!("{k}.{f}"), n, 0, MAX_SYNTH_EPISODES);
        }
    }
}
