//! Literal reading of section 5.2: how much does the κ handover matter? (docs/controller.md)
#![allow(clippy::unwrap_used)]
use takeover::sim::{KappaMode, Metrics, Scenario, SimSettings, run};
use takeover::{Calibration, LateralPlanner, ReferenceMode};
fn main() {
    let cal = Calibration::paper();
    let mut s = SimSettings::default();
    s.lateral.reference = ReferenceMode::Literal;
    s.lateral.planner = LateralPlanner::LaneKeeping;
    for name in ["lane-change-1", "lane-change-2"] {
        for never in [false, true] {
            let mut sc = Scenario::paper(name).unwrap();
            if let (true, Scenario::LaneChange(lc)) = (never, &mut sc) {
                lc.takeover_t = 1e9;
            }
            let m = Metrics::of(&run(&sc, KappaMode::Scripted, &cal, &s).unwrap(), 0.1);
            println!(
                "{name} literal, handover {}: max|dy| {:.3} final dy {:.3} max|delta| {:.4}",
                if never { "never" } else { "scripted" },
                m.max_abs_dy,
                m.final_dy,
                m.max_abs_delta
            );
        }
    }
}
