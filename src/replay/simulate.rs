//! The paper's section 5 closed-loop scenarios with the `takeover` controller, as `ndrisk simulate` and
//! `ndrisk run` use them. For each scenario (lane-change-1, lane-change-2, cut-in-1, cut-in-2) two runs: κ
//! scripted at the paper's times and κ from the risk assessed online. [`simulate`] writes
//! `<out>/<scenario>/trace.csv` (scripted run), `trace_online.csv`, `metrics.json` (both runs), the figures
//! (drawn by the caller's `draw`) and `<out>/summary.json` ([`Summary`]). Nothing is printed here.

use anyhow::Context;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use takeover::Calibration;
use takeover::sim::{KappaMode, Metrics, Scenario, SimSettings, Trace, run as run_scenario};

/// Writes `bytes` to `path` atomically.
fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    crate::atomic::write_file(path, bytes)
}

/// Columns of `trace.csv`, in order.
pub const TRACE_COLUMNS: [&str; 19] = [
    "t",
    "dy",
    "psi",
    "delta_d",
    "delta_a",
    "delta",
    "v",
    "accel",
    "accel_d",
    "accel_a",
    "gap",
    "v_other",
    "kappa1",
    "kappa2",
    "rl",
    "ittc",
    "tm",
    "driver_target",
    "condition",
];

/// Renders a trace as CSV (shortest round-trip floats, `inf` for an infinite TM).
pub fn trace_csv(tr: &Trace) -> String {
    let mut out = TRACE_COLUMNS.join(",");
    out.push('\n');
    for s in &tr.samples {
        let v = [
            s.t,
            s.dy,
            s.psi,
            s.delta_d,
            s.delta_a,
            s.delta,
            s.v,
            s.accel,
            s.accel_d,
            s.accel_a,
            s.gap,
            s.v_other,
            s.kappa1,
            s.kappa2,
            s.rl.index() as f64,
            s.ittc,
            s.tm,
            s.driver_target,
            s.condition,
        ];
        for (i, x) in v.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            let _ = write!(out, "{x}");
        }
        out.push('\n');
    }
    out
}

/// `metrics.json` of one scenario.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ScenarioReport {
    /// Scenario name.
    pub scenario: String,
    /// The scenario's parameters (paper section 5).
    pub parameters: Scenario,
    /// Run with the paper's scripted κ.
    pub scripted: Metrics,
    /// Run with κ from the online risk.
    pub online: Metrics,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Summary {
    /// Calibration used (file or `paper`).
    pub calibration: String,
    /// Controller settings used.
    pub settings: SimSettings,
    /// Per scenario.
    pub scenarios: Vec<ScenarioReport>,
    /// Peak decelerations of the two cut-in cases and what they say about the paper's claim (when both ran).
    pub cut_in_braking: Option<String>,
}

/// Draws a scenario's figures into its folder: `(dir, name, lateral, scripted, online)`
/// ([`crate::report::sim_plots::draw_scenario`] in the commands).
pub type DrawScenario<'a> = &'a dyn Fn(&Path, &str, bool, &Trace, &Trace) -> anyhow::Result<()>;

/// Runs the selected scenarios and writes every output under `out`, each scenario's figures by `draw`.
pub fn simulate(
    names: &[&str],
    cal: &Calibration,
    cal_name: &str,
    settings: &SimSettings,
    out: &Path,
    draw: DrawScenario<'_>,
) -> anyhow::Result<Summary> {
    let mut reports = Vec::new();
    for name in names {
        let sc = Scenario::paper(name).ok_or_else(|| super::RequestError::UnknownScenario(name.to_string()))?;
        let scripted = run_scenario(&sc, KappaMode::Scripted, cal, settings)
            .with_context(|| format!("scenario {name} (scripted κ) failed"))?;
        let online = run_scenario(&sc, KappaMode::Online, cal, settings)
            .with_context(|| format!("scenario {name} (online risk, calibration {cal_name}) failed"))?;
        let dir = out.join(name);
        let write = |file: &str, text: &str| {
            let p = dir.join(file);
            write_atomic(&p, text.as_bytes()).with_context(|| format!("cannot write {}", p.display()))
        };
        write("trace.csv", &trace_csv(&scripted))?;
        write("trace_online.csv", &trace_csv(&online))?;
        let total = cal.handover.total_privilege;
        let report = ScenarioReport {
            scenario: (*name).to_string(),
            parameters: sc.clone(),
            scripted: Metrics::of(&scripted, total),
            online: Metrics::of(&online, total),
        };
        write("metrics.json", &(serde_json::to_string_pretty(&report)? + "\n"))?;
        let lateral = matches!(sc, Scenario::LaneChange(_));
        draw(&dir, name, lateral, &scripted, &online)
            .with_context(|| format!("cannot draw the figures of {name} in {}", dir.display()))?;
        reports.push(report);
    }
    let peak = |n: &str| reports.iter().find(|r| r.scenario == n).map(|r| r.scripted.peak_decel);
    let cut_in_braking = match (peak("cut-in-1"), peak("cut-in-2")) {
        (Some(a), Some(b)) => Some(format!(
            "peak deceleration with the paper's scripted handover: cut-in-1 (RL1, 3 s ramp) {a:.2} m/s², cut-in-2 \
             (RL2, 1 s ramp) {b:.2} m/s²; {}",
            if a < b {
                "braking is gentler at RL1 than at RL2, as the paper claims"
            } else {
                "braking is NOT gentler at RL1 than at RL2, contrary to the paper's claim"
            }
        )),
        _ => None,
    };
    let summary = Summary { calibration: cal_name.into(), settings: *settings, scenarios: reports, cut_in_braking };
    let p = out.join("summary.json");
    write_atomic(&p, (serde_json::to_string_pretty(&summary)? + "\n").as_bytes())
        .with_context(|| format!("cannot write {}", p.display()))?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::sim_plots::draw_scenario as draw;

    #[test]
    fn writes_every_output_for_one_scenario() {
        let dir = tempfile::tempdir().unwrap();
        let s = simulate(&["cut-in-1"], &Calibration::paper(), "paper", &SimSettings::default(), dir.path(), &draw)
            .unwrap();
        for f in
            ["trace.csv", "trace_online.csv", "metrics.json", "kappa.svg", "kappa.png", "results.svg", "results.png"]
        {
            assert!(dir.path().join("cut-in-1").join(f).exists(), "{f}");
        }
        let csv = std::fs::read_to_string(dir.path().join("cut-in-1/trace.csv")).unwrap();
        assert!(csv.starts_with("t,dy,psi,delta_d,delta_a,delta,v,accel,"));
        assert_eq!(csv.lines().count(), 1 + 1201);
        assert!(s.scenarios[0].scripted.min_gap >= 2.0);
        assert!(s.cut_in_braking.is_none());
    }

    #[test]
    fn output_is_deterministic() {
        let a = tempfile::tempdir().unwrap();
        let b = tempfile::tempdir().unwrap();
        for d in [&a, &b] {
            simulate(&["lane-change-1"], &Calibration::paper(), "paper", &SimSettings::default(), d.path(), &draw)
                .unwrap();
        }
        for f in ["trace.csv", "metrics.json", "results.svg"] {
            let x = std::fs::read(a.path().join("lane-change-1").join(f)).unwrap();
            let y = std::fs::read(b.path().join("lane-change-1").join(f)).unwrap();
            assert_eq!(x, y, "{f}");
        }
    }
}
