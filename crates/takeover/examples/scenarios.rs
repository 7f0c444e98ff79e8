//! Prints the metrics of every section 5 scenario (scripted and online κ) for each reference mode.
//! `cargo run -p takeover --example scenarios`
#![allow(clippy::unwrap_used)]
use takeover::sim::{KappaMode, Metrics, Scenario, SimSettings, run};
use takeover::{Calibration, LateralPlanner, ReferenceMode};

fn main() {
    let cal = Calibration::paper();
    for (label, mode, planner) in [
        ("literal+lane-keeping", ReferenceMode::Literal, LateralPlanner::LaneKeeping),
        ("gated", ReferenceMode::Gated, LateralPlanner::default()),
        ("return80", ReferenceMode::AuthorityConsistent, LateralPlanner::Return { distance_m: 80.0 }),
        ("default", ReferenceMode::AuthorityConsistent, LateralPlanner::default()),
    ] {
        let mut s = SimSettings::default();
        s.lateral.reference = mode;
        s.lateral.planner = planner;
        s.longitudinal.reference = mode;
        for sc in
            Scenario::all().into_iter().filter(|s| std::env::args().nth(1).is_none_or(|f| s.name().starts_with(&f)))
        {
            for km in [KappaMode::Scripted, KappaMode::Online] {
                match run(&sc, km, &cal, &s) {
                    Ok(tr) => {
                        let m = Metrics::of(&tr, cal.handover.total_privilege);
                        println!(
                            "{label:22} {:14} {:8} risk@{:?} ho {:?}-{:?} dy_end {:+.4} max|dy| {:.3} over {:.3} ext {} max|δ| {:.4} gap_min {:.2} decel {:.3} jerkstep {:.4} verr8 {:.3} verr>8 {:.3} vend {:.3} cond {:.2}",
                            sc.name(),
                            km.name(),
                            m.t_first_risk,
                            m.t_handover_start,
                            m.t_handover_end,
                            m.final_dy,
                            m.max_abs_dy,
                            m.dy_overshoot,
                            m.dy_extrema,
                            m.max_abs_delta,
                            m.min_gap,
                            m.peak_decel,
                            m.max_accel_step,
                            m.speed_error_at_8s,
                            m.max_speed_error_after_8s,
                            m.final_speed,
                            m.max_condition
                        );
                    }
                    Err(e) => println!("{label} {} {}: error {e}", sc.name(), km.name()),
                }
            }
        }
    }
}
