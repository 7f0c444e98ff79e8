//! `ndrisk simulate`: the paper's section 5 closed-loop scenarios with the `takeover` controller
//! ([`crate::replay::simulate`]).
//!
//! For each scenario (lane-change-1, lane-change-2, cut-in-1, cut-in-2) two runs: κ scripted at the paper's
//! times and κ from the risk assessed online (calibration from `--calibration`, default the paper's). Writes
//! `DIR/<scenario>/trace.csv` (scripted run), `trace_online.csv`, `metrics.json` (both runs), `kappa.{svg,png}`
//! (Fig. 18/21 style), `results.{svg,png}` (Fig. 19/22 style), and `DIR/summary.json` over all scenarios run.
//! Controller settings come from the `[simulate]` table of `--config` (defaults: the paper's values and the
//! design of docs/controller.md). The folder is published whole ([`crate::output_set::OutputSet`]).

use super::UsageError;
use crate::commands::Ctx;
use crate::progress::{say, tell};
use crate::replay::simulate::simulate;
use crate::report::sim_plots::draw_scenario;
use crate::warnings::Outcome;
use anyhow::Context;
use std::path::PathBuf;
use takeover::Calibration;
use takeover::sim::scenarios::SCENARIO_NAMES;

/// Arguments of `ndrisk simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario: lane-change-1, lane-change-2, cut-in-1, cut-in-2 or all.
    #[arg(long, default_value = "all")]
    pub scenario: String,
    /// Calibration TOML (default: the paper's values).
    #[arg(long, value_parser = super::args::existing)]
    pub calibration: Option<PathBuf>,
    /// `--out DIR` and `--replace`.
    #[command(flatten)]
    pub out: super::args::FolderOut,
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
        &args.out.out,
        &args.calibration.as_deref().into_iter().collect::<Vec<_>>(),
        "simulate",
        args.out.replace,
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
    let summary = simulate(&names, &cal, &cal_name, &ctx.config.simulate, set.staging(), &draw_scenario)?;
    let what = format!("{} scenario(s) with calibration {cal_name}", summary.scenarios.len());
    let replaced =
        set.publish(&what).with_context(|| format!("cannot publish the simulation as {}", args.out.out.display()))?;
    super::print_notes(&Vec::from_iter(replaced));
    say!(
        "simulated {} with calibration {cal_name}, κ scripted and assessed online:",
        crate::format::plural(summary.scenarios.len(), "scenario")
    );
    for r in &summary.scenarios {
        let gap = |m: &takeover::sim::Metrics| match m.other_passed_t {
            Some(t) => format!("rear car passed at t = {t:.2} s"),
            None => format!("min gap {:.2} m", m.min_gap),
        };
        let collided = |m: &takeover::sim::Metrics| m.other_passed_t.is_none() && m.min_gap <= 0.0;
        let collisions = [&r.scripted, &r.online].iter().filter(|m| collided(m)).count();
        say!(
            "  {}: {} scripted, {} online; {}",
            r.scenario,
            gap(&r.scripted),
            gap(&r.online),
            match collisions {
                0 => "no collision".to_string(),
                n => format!("COLLISION in {n} of 2 runs"),
            }
        );
    }
    let names: Vec<&str> = summary.scenarios.iter().map(|r| r.scenario.as_str()).collect();
    say!("wrote {}/{{{}}}/ and summary.json", args.out.out.display(), names.join(","));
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
