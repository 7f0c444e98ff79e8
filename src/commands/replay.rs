//! `ndrisk replay EVENTS_DIR --calibration FILE --out DIR`: closed-loop replay of recorded events with the driver
//! variants, system off and on ([`crate::replay`]). Writes, atomically:
//!
//! - `DIR/replay.csv`: one row per event × variant × system (columns in [`crate::replay::summary::CSV_HEADER`]);
//! - `DIR/replay_summary.json`: per variant, collisions without/with the system, impact-speed reduction,
//!   interventions beyond RL1 on normal events, the system's timing; the settings used; skipped events;
//! - figures `DIR/replay_event_<n>.svg|png` (the worst events by impact speed of the driver alone, for the
//!   most demanding variant asked for) and `DIR/replay_impact_reduction.svg|png`.
//!
//! Skipped events (too short, no lead data, lead lost, gap and lead speed disagreeing) are warnings naming trip and
//! event (exit code 3); with `--strict` the first one is an error.

use super::write_atomic;
use crate::cli::Ctx;
use crate::error::{Outcome, UsageError};
use crate::replay::{self, ReplaySettings, System, Variant, summary};
use crate::report::plots::render;
use crate::report::replay_plots::{EventReplayFigure, ReductionHistogram};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Arguments of `ndrisk replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder written by `ndrisk extract` (events.parquet, series.parquet, …), or the N folders of
    /// `extract --shard I/N`.
    #[arg(required = true, num_args = 1..)]
    pub events_dir: Vec<PathBuf>,
    /// Calibration TOML (from `ndrisk calibrate`, or fixtures/calibration/paper.toml).
    #[arg(long)]
    pub calibration: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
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

/// `replay_summary.json`.
#[derive(Debug, serde::Serialize)]
struct SummaryFile<'a> {
    tool: String,
    events_dir: String,
    calibration: String,
    settings: &'a ReplaySettings,
    #[serde(flatten)]
    summary: &'a summary::ReplaySummary,
}

fn parse_variants(v: &[String]) -> anyhow::Result<Vec<Variant>> {
    if v.is_empty() {
        return Ok(Variant::ALL.to_vec());
    }
    let mut out = Vec::new();
    for s in v {
        let Some(x) = Variant::parse(s.trim()) else {
            return Err(UsageError(format!("--variants: unknown variant {s:?} (as-recorded, late, distracted)")).into());
        };
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out.sort();
    Ok(out)
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let mut settings = ctx.config.replay.clone();
    if let Some(d) = args.late_delay {
        settings.late_delay_s = d;
    }
    settings.check().map_err(|e| UsageError(e.to_string()))?;
    let variants = parse_variants(&args.variants)?;
    let cal = takeover::Calibration::load(&args.calibration)?;
    let (tables, input) = super::merge::read_event_dirs(&args.events_dir)?;
    let factory = replay::system::factory(&cal, &settings)
        .with_context(|| format!("cannot build the takeover controller from {}", args.calibration.display()))?;

    let bar = crate::progress::bar(tables.events.len() as u64, "replay");
    let result = replay::replay_tables_with_progress(&tables, &cal, &settings, &variants, &factory, &|| bar.inc(1))?;
    bar.finish_and_clear();
    if ctx.strict
        && let Some((trip, ev, why)) = result.skipped.first()
    {
        anyhow::bail!("{input}: trip {trip} event {ev}: {why}");
    }
    let summ = replay::summarise(&result.rows, &result.skipped, &variants);

    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    write_atomic(&args.out.join("replay.csv"), summary::to_csv(&result.rows).as_bytes())?;
    let file = SummaryFile {
        tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
        events_dir: input.clone(),
        calibration: args.calibration.display().to_string(),
        settings: &settings,
        summary: &summ,
    };
    let mut json = serde_json::to_string_pretty(&file).context("cannot serialise the replay summary")?;
    json.push('\n');
    write_atomic(&args.out.join("replay_summary.json"), json.as_bytes())?;

    if !args.no_plots {
        draw_figures(&args.out, &tables, &result, &summ, &variants, &cal, &settings, &factory)?;
    }
    if ctx.verbose > 0 {
        for v in &summ.variants {
            let d = &v.dangerous;
            let n = &v.normal;
            eprintln!(
                "replay {}: dangerous {} events, collisions off/on {}/{}; normal {} events, beyond RL1 {}",
                v.variant, d.events, d.collisions_off, d.collisions_on, n.events, n.beyond_rl1
            );
        }
    }
    Ok(Outcome::from_warnings(
        result
            .skipped
            .iter()
            .map(|(trip, ev, why)| format!("{input}: trip {trip} event {ev} skipped: {why}"))
            .collect(),
    ))
}

#[allow(clippy::too_many_arguments)]
fn draw_figures(
    out: &Path,
    tables: &crate::events::EventTables,
    result: &replay::ReplayResult,
    summ: &summary::ReplaySummary,
    variants: &[Variant],
    cal: &takeover::Calibration,
    settings: &ReplaySettings,
    factory: &replay::SystemFactory<'_>,
) -> anyhow::Result<()> {
    // Worst events: the most demanding variant asked for (distracted > late > as-recorded), by impact speed of
    // the driver alone, then by smallest gap; ties by (trip, event).
    let Some(&variant) = variants.iter().max() else { return Ok(()) };
    let mut offs: Vec<&replay::ReplayRow> =
        result.rows.iter().filter(|r| r.variant == variant && r.system == System::Off).collect();
    offs.sort_by(|a, b| {
        let ia = a.outcome.impact_speed.unwrap_or(f64::NEG_INFINITY);
        let ib = b.outcome.impact_speed.unwrap_or(f64::NEG_INFINITY);
        ib.total_cmp(&ia)
            .then(a.outcome.min_gap.total_cmp(&b.outcome.min_gap))
            .then((a.trip.as_str(), a.event_id).cmp(&(b.trip.as_str(), b.event_id)))
    });
    for (i, r) in offs.iter().take(settings.plot_worst_events).enumerate() {
        let Some((scene, off, on)) = replay::trace_event(tables, &r.trip, r.event_id, variant, cal, settings, factory)?
        else {
            continue;
        };
        let fig = EventReplayFigure {
            title: format!("{} · event {} · {} · {}", r.trip, r.event_id, r.label.as_str(), variant),
            t0: scene.t0(),
            onset_t: scene.onset_t,
            off,
            on,
        };
        render(&fig, &out.join(format!("replay_event_{}", i + 1)), (1000, 900))?;
    }
    let groups = variants
        .iter()
        .map(|v| (v.to_string(), summ.reductions.get(v).map(|x| x.iter().map(|r| r.2).collect()).unwrap_or_default()))
        .collect();
    render(&ReductionHistogram { groups, bin_mps: 1.0 }, &out.join("replay_impact_reduction"), (1000, 600))?;
    Ok(())
}
