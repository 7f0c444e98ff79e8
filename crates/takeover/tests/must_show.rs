//! Issue 5 "Must show", closed loop: the section 5 scenarios with the default (documented) design.
//! Thresholds are the issue's; scenario parameters are the paper's section 5 (see `sim::scenarios`).
#![allow(clippy::unwrap_used)]

use takeover::sim::{KappaMode, Metrics, Scenario, SimSettings, run};
use takeover::{Calibration, LateralPlanner, ReferenceMode};

fn metrics(name: &str, mode: KappaMode, s: &SimSettings) -> Metrics {
    let cal = Calibration::paper();
    let sc = Scenario::paper(name).unwrap();
    Metrics::of(&run(&sc, mode, &cal, s).unwrap(), cal.handover.total_privilege)
}

#[test]
fn lane_change_returns_to_initial_lane_smoothly() {
    for (name, t0) in [("lane-change-1", 3.2), ("lane-change-2", 4.9)] {
        let m = metrics(name, KappaMode::Scripted, &SimSettings::default());
        // The driver's manoeuvre started (well over a metre towards the target lane) …
        assert!(m.max_abs_dy > 1.0, "{name}: {m:?}");
        // … and the vehicle ends in the initial lane with a small front-wheel angle and no oscillation.
        assert!(m.final_dy.abs() < 0.05, "{name}: final dy {}", m.final_dy);
        assert!(m.max_abs_delta < 0.05, "{name}: max |delta| {}", m.max_abs_delta);
        assert_eq!(m.dy_extrema, 1, "{name}: out and back once, no oscillation");
        assert!(m.dy_overshoot < 0.01, "{name}: overshoot {}", m.dy_overshoot);
        // κ₂ becomes positive on the first step after the scripted start.
        assert!(m.t_handover_start.is_some_and(|t| t > t0 && t < t0 + 0.011), "{name}: {m:?}");
        assert!(m.t_handover_end.is_some_and(|t| (t - (t0 + 1.0)).abs() < 0.011), "{name}: {m:?}");
        // The faster rear car passes (its gap turns negative): reported as a pass, not as a negative gap.
        assert_eq!(m.other_passed_t.is_some(), m.min_gap < 0.0, "{name}: {m:?}");
        if name == "lane-change-1" {
            assert!(m.other_passed_t.is_some_and(|t| t > t0), "{name}: the rear car passes: {m:?}");
        }
    }
    // In the cut-ins the lead is never passed.
    for name in ["cut-in-1", "cut-in-2"] {
        assert_eq!(metrics(name, KappaMode::Scripted, &SimSettings::default()).other_passed_t, None);
    }
}

#[test]
fn cut_in_is_safe_converges_and_builds_up() {
    let mut peak = Vec::new();
    for name in ["cut-in-1", "cut-in-2"] {
        let m = metrics(name, KappaMode::Scripted, &SimSettings::default());
        assert!(m.min_gap >= 2.0, "{name}: min gap {}", m.min_gap);
        assert!(m.speed_error_at_8s <= 0.3 && m.max_speed_error_after_8s <= 0.3, "{name}: {m:?}");
        assert!(m.max_accel_step <= 0.1, "{name}: accel step {}", m.max_accel_step);
        assert!(m.peak_decel > 0.5, "{name}: it brakes");
        peak.push(m.peak_decel);
    }
    // The paper's claim: gentler braking at RL1 (case 1, 3 s ramp) than at RL2 (case 2, 1 s ramp).
    assert!(peak[0] < peak[1], "peak decels {peak:?}");
}

#[test]
fn online_risk_cut_in_is_early_safe_and_converges() {
    // Online RL from the paper's calibration rises before the paper's scripted 0.5 s / 0.6 s; both runs stay
    // collision free and reach the target's speed.
    for name in ["cut-in-1", "cut-in-2"] {
        let m = metrics(name, KappaMode::Online, &SimSettings::default());
        assert!(m.t_first_risk.is_some_and(|t| t < 0.7), "{name}: {m:?}");
        assert!(m.min_gap >= 2.0, "{name}: {m:?}");
        assert!(m.max_speed_error_after_8s <= 0.3, "{name}: {m:?}");
    }
}

#[test]
fn literal_targets_do_not_hand_over_authority() {
    // The finding: with T₂ = t_A literally, both players track their own speed with λ = 100 and the κ ramp
    // (0.1 on the gap) cannot move the equilibrium: the speed stays between 8 and 5 m/s and the car hits the lead.
    let mut s = SimSettings::default();
    s.longitudinal.reference = ReferenceMode::Literal;
    let m = metrics("cut-in-1", KappaMode::Scripted, &s);
    assert!(m.min_gap < 2.0 || m.speed_error_at_8s > 0.3, "{m:?}");
    // Lateral, literal lane keeping: the system's λ yaw term (yaw = 0) fights the driver from t = 0 — κ₂ = 0 does
    // not silence it — so the vehicle falls behind the driver's path before any handover.
    s.lateral.reference = ReferenceMode::Literal;
    s.lateral.planner = LateralPlanner::LaneKeeping;
    let lit = metrics("lane-change-1", KappaMode::Scripted, &s);
    let ours = metrics("lane-change-1", KappaMode::Scripted, &SimSettings::default());
    assert!(lit.max_abs_dy < ours.max_abs_dy, "{lit:?} vs {ours:?}");
}
