//! `ndrisk replay EVENTS_DIR --calibration FILE --out DIR`: closed-loop replay of recorded events with the driver
//! variants, system off and on ([`crate::replay`]). Writes, atomically:
//!
//! - `DIR/replay.csv`: one row per event × variant × system (columns in [`crate::replay::summary::CSV_HEADER`]);
//! - `DIR/replay_summary.json`: per variant, collisions without/with the system, impact-speed reduction,
//!   interventions beyond RL1 on normal events, the system's timing; the settings used; skipped events;
//! - `DIR/controller.toml`: the controller settings replayed, as `takeover::LongitudinalSettings::load` reads them;
//! - figures `DIR/replay_event_<n>.svg|png` (the worst events by impact speed of the driver alone, for the
//!   most demanding variant asked for) and `DIR/replay_impact_reduction.svg|png`.
//!
//! Skipped events (too short, no lead data, lead lost, gap and lead speed disagreeing) are warnings naming trip and
//! event (exit code 3); with `--strict` the first one is an error.
//!
//! The files are published together as the set DIR ([`crate::output_set::OutputSet`]): a second writer of DIR is
//! refused, a killed run leaves the old set.

use crate::commands::Ctx;
use crate::progress::say;
use crate::replay::stage::{ReplayInput, checked_settings, parse_variants, replay_stage, write};
use crate::warnings::Outcome;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Arguments of `ndrisk replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// EVENTS_DIR: one event set, or the N shard folders of one.
    #[command(flatten)]
    pub events: super::args::EventDirs,
    /// Calibration TOML (from `ndrisk calibrate`, or fixtures/calibration/paper.toml).
    #[arg(long, value_parser = super::args::existing)]
    pub calibration: PathBuf,
    /// `--out DIR` and `--replace`.
    #[command(flatten)]
    pub out: super::args::FolderOut,
    /// Driver variants, comma separated: as-recorded, late, distracted (default: all three).
    #[arg(long, value_delimiter = ',')]
    pub variants: Vec<String>,
    /// Reaction delay of the `late` driver, s (overrides `[replay] late_delay_s`).
    #[arg(long)]
    pub late_delay: Option<f64>,
    /// Do not draw figures.
    #[arg(long)]
    pub no_plots: bool,
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    // Settings and variants are checked before anything is read (usage errors first).
    checked_settings(&ctx.config.replay, args.late_delay)?;
    parse_variants(&args.variants)?;
    super::event_set::check_event_dirs(&args.events.events_dir, "replay")?;
    let mut inputs: Vec<&Path> = args.events.events_dir.iter().map(PathBuf::as_path).collect();
    inputs.push(&args.calibration);
    let set = super::begin_out(&args.out.out, &inputs, "replay", args.out.replace)?;
    super::settle_calibration(&args.calibration)?;
    let cal = takeover::Calibration::load(&args.calibration)?;
    let (tables, input, skipped_rows) = super::event_set::read_event_dirs(&args.events.events_dir)?;
    super::event_set::strict_rows(ctx, &skipped_rows)?;
    let what = ReplayInput {
        calibration: &cal,
        calibration_name: args.calibration.display().to_string(),
        variants: &args.variants,
        late_delay: args.late_delay,
    };
    let r = replay_stage(&ctx.config.replay, ctx.config.outcome.max_skipped_share, ctx.strict, &tables, &input, &what)?;
    write(&r, set.staging())?;
    if !args.no_plots {
        crate::report::replay_plots::draw_replay_figures(&r, set.staging(), &tables, &cal)?;
    }
    let what = format!("replay of {} events of {input} with {}", tables.events.len(), args.calibration.display());
    let replaced =
        set.publish(&what).with_context(|| format!("cannot publish the replay as {}", args.out.out.display()))?;
    super::print_notes(&Vec::from_iter(replaced));
    let s = &r.file.summary;
    say!(
        "replayed {} of {} ({} skipped) with calibration {}, system off and on:",
        s.events_replayed,
        crate::format::plural(s.events_replayed + s.events_skipped, "event"),
        s.events_skipped,
        args.calibration.display()
    );
    for v in &s.variants {
        let (d, n) = (&v.dangerous, &v.normal);
        say!(
            "  {}: collisions off → on {} → {} of {}; {} of {} beyond RL1",
            v.variant,
            d.collisions_off,
            d.collisions_on,
            crate::format::plural(d.events, "dangerous event"),
            n.beyond_rl1,
            crate::format::plural(n.events, "normal event"),
        );
    }
    say!(
        "wrote {}/{{replay.csv,replay_summary.json{}}}",
        args.out.out.display(),
        if args.no_plots { "" } else { ",figures" }
    );
    Ok(Outcome::from_warnings(skipped_rows).merge(Outcome::from_warnings(r.warnings)))
}
