//! `ndrisk simulate`: the paper's section 5 closed-loop scenarios with the `takeover` controller.
//!
//! For each scenario (lane-change-1, lane-change-2, cut-in-1, cut-in-2) two runs: κ scripted at the paper's
//! times and κ from the risk assessed online (calibration from `--calibration`, default the paper's). Writes
//! `DIR/<scenario>/trace.csv` (scripted run), `trace_online.csv`, `metrics.json` (both runs), `kappa.{svg,png}`
//! (Fig. 18/21 style), `results.{svg,png}` (Fig. 19/22 style), and `DIR/summary.json` over all scenarios run.
//! Controller settings come from the `[simulate]` table of `--config` (defaults: the paper's values and the
//! design of docs/controller.md). The folder is published whole ([`crate::output_set::OutputSet`]).

use crate::atomic::write_file as write_atomic;
use crate::commands::Ctx;
use crate::error::{Outcome, UsageError};
use crate::progress::tell;
use crate::report::sim_plots::write_scenario_figures;
use anyhow::Context;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use takeover::Calibration;
use takeover::sim::scenarios::SCENARIO_NAMES;
use takeover::sim::{KappaMode, Metrics, Scenario, SimSettings, Trace, run as run_scenario};

/// Arguments of `ndrisk simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario: lane-change-1, lane-change-2, cut-in-1, cut-in-2 or all.
    #[arg(long, default_value = "all")]
    pub scenario: String,
    /// Calibration TOML (default: the paper's values).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Output folder.
    /// Replaced as a whole only when it holds an earlier output of this command (its `.ndrisk-set` marker
    /// says so); an existing non-empty folder that does not is refused unless --replace.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace --out even when it is not an earlier output of this command: everything in it is deleted.
    #[arg(long)]
    pub replace: bool,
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

/// Runs the selected scenarios and writes every output under `out`.
pub fn simulate(
    names: &[&str],
    cal: &Calibration,
    cal_name: &str,
    settings: &SimSettings,
    out: &Path,
) -> anyhow::Result<Summary> {
    let mut reports = Vec::new();
    for name in names {
        let sc = Scenario::paper(name).ok_or_else(|| UsageError(format!("unknown scenario {name}")))?;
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
        write_scenario_figures(&dir, name, lateral, &scripted, &online)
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

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let names: Vec<&str> = if args.scenario == "all" {
        SCENARIO_NAMES.to_vec()
    } else if let Some(n) = SCENARIO_NAMES.iter().find(|n| **n == args.scenario) {
        vec![*n]
    } else {
        return Err(
            UsageError(format!("--scenario {} is not one of {}|all", args.scenario, SCENARIO_NAMES.join("|"))).into()
        );
    };
    let set = super::begin_out(
        &args.out,
        &args.calibration.as_deref().into_iter().collect::<Vec<_>>(),
        "simulate",
        args.replace,
    )?;
    let (cal, cal_name) = match &args.calibration {
        Some(p) => {
            super::settle_calibration(p)?;
            (
                Calibration::load(p).with_context(|| format!("cannot use calibration {}", p.display()))?,
                p.display().to_string(),
            )
        }
        None => (Calibration::paper(), "paper".to_string()),
    };
    let summary = simulate(&names, &cal, &cal_name, &ctx.config.simulate, set.staging())?;
    let what = format!("{} scenario(s) with calibration {cal_name}", summary.scenarios.len());
    set.publish(&what).with_context(|| format!("cannot publish the simulation as {}", args.out.display()))?;
    if ctx.verbose > 0 {
        for r in &summary.scenarios {
            let gap = match r.scripted.other_passed_t {
                Some(t) => format!("rear car passed at t = {t:.2} s"),
                None => format!("min gap {:.2} m", r.scripted.min_gap),
            };
            tell!(
                "{}: final dy {:.4} m, max |delta| {:.4} rad, {gap}, peak decel {:.2} m/s²",
                r.scenario,
                r.scripted.final_dy,
                r.scripted.max_abs_delta,
                r.scripted.peak_decel + 0.0 // no "-0.00"
            );
        }
        if let Some(s) = &summary.cut_in_braking {
            tell!("{s}");
        }
    }
    Ok(Outcome::Success)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_every_output_for_one_scenario() {
        let dir = tempfile::tempdir().unwrap();
        let s = simulate(&["cut-in-1"], &Calibration::paper(), "paper", &SimSettings::default(), dir.path()).unwrap();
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
            simulate(&["lane-change-1"], &Calibration::paper(), "paper", &SimSettings::default(), d.path()).unwrap();
        }
        for f in ["trace.csv", "metrics.json", "results.svg"] {
            let x = std::fs::read(a.path().join("lane-change-1").join(f)).unwrap();
            let y = std::fs::read(b.path().join("lane-change-1").join(f)).unwrap();
            assert_eq!(x, y, "{f}");
        }
    }
}
