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
//!
//! The files are published together as the set DIR ([`crate::output_set::OutputSet`]): a second writer of DIR is
//! refused, a killed run leaves the old set.

use super::write_atomic;
use crate::commands::Ctx;
use crate::error::{Outcome, UsageError};
use crate::events::EventTables;
use crate::progress::tell;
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
    /// Replaced as a whole only when it holds an earlier output of this command (its `.ndrisk-set` marker
    /// says so); an existing non-empty folder that does not is refused unless --replace.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace --out even when it is not an earlier output of this command: everything in it is deleted.
    #[arg(long)]
    pub replace: bool,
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

/// `replay_summary.json`: the typed result of the stage (with [`replay::ReplayResult`] for the rows).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct SummaryFile {
    /// `ndrisk <version>`.
    pub tool: String,
    /// The event folder(s) replayed.
    pub events_dir: String,
    /// The calibration file used.
    pub calibration: String,
    /// The settings used (`[replay]` of the config, `--late-delay` applied).
    pub settings: ReplaySettings,
    /// Counts and outcomes per variant.
    #[serde(flatten)]
    pub summary: summary::ReplaySummary,
}

/// What the replay stage computed: the summary file's content, the rows of `replay.csv` and the stage's
/// warnings (one per skipped event).
#[derive(Debug, Clone)]
pub struct Replayed {
    /// `replay_summary.json`.
    pub file: SummaryFile,
    /// Rows of `replay.csv` and the skipped events.
    pub result: replay::ReplayResult,
    /// The variants replayed.
    pub variants: Vec<Variant>,
    /// One per skipped event, naming trip and event.
    pub warnings: Vec<String>,
}

/// What to replay with: the calibration (and the name of its file), the variants and the late delay.
#[derive(Debug, Clone)]
pub struct ReplayInput<'a> {
    /// The calibration.
    pub calibration: &'a takeover::Calibration,
    /// Its file, as recorded in the summary.
    pub calibration_name: String,
    /// `--variants` (empty: all three).
    pub variants: &'a [String],
    /// `--late-delay`.
    pub late_delay: Option<f64>,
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

/// Replays the event tables read from `input` (named in errors and warnings).
pub fn replay(ctx: &Ctx, tables: &EventTables, input: &str, what: &ReplayInput<'_>) -> anyhow::Result<Replayed> {
    let settings = settings(ctx, what.late_delay)?;
    let variants = parse_variants(what.variants)?;
    let cal = what.calibration;
    let factory = replay::system::factory(cal, &settings)
        .with_context(|| format!("cannot build the takeover controller from {}", what.calibration_name))?;
    let bar = crate::progress::bar(tables.events.len() as u64, "replay");
    let result = replay::replay_tables_with_progress(tables, cal, &settings, &variants, &factory, &|| bar.inc(1))?;
    bar.finish_and_clear();
    if ctx.strict
        && let Some((trip, ev, why)) = result.skipped.first()
    {
        anyhow::bail!("{input}: trip {trip} event {ev}: {why}");
    }
    drop(factory);
    let summary = replay::summarise(&result.rows, &result.skipped, &variants);
    let warnings = result
        .skipped
        .iter()
        .map(|(trip, ev, why)| format!("{input}: trip {trip} event {ev} skipped: {why}"))
        .collect();
    let file = SummaryFile {
        tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
        events_dir: input.to_string(),
        calibration: what.calibration_name.clone(),
        settings,
        summary,
    };
    Ok(Replayed { file, result, variants, warnings })
}

/// `[replay]` of the config with `--late-delay` applied, checked.
fn settings(ctx: &Ctx, late_delay: Option<f64>) -> anyhow::Result<ReplaySettings> {
    let mut settings = ctx.config.replay.clone();
    if let Some(d) = late_delay {
        settings.late_delay_s = d;
    }
    settings.check().map_err(|e| UsageError(e.to_string()))?;
    Ok(settings)
}

/// Writes `out/replay.csv`, `out/replay_summary.json` and, unless `no_plots`, the figures (which replay the worst
/// events again to trace them; `tables` and `cal` must be the ones replayed).
pub fn write(
    r: &Replayed,
    out: &Path,
    tables: &EventTables,
    cal: &takeover::Calibration,
    no_plots: bool,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    write_atomic(&out.join("replay.csv"), summary::to_csv(&r.result.rows).as_bytes())?;
    let mut json = serde_json::to_string_pretty(&r.file).context("cannot serialise the replay summary")?;
    json.push('\n');
    write_atomic(&out.join("replay_summary.json"), json.as_bytes())?;
    if !no_plots {
        let settings = &r.file.settings;
        let factory = replay::system::factory(cal, settings)
            .with_context(|| format!("cannot build the takeover controller from {}", r.file.calibration))?;
        draw_figures(out, tables, &r.result, &r.file.summary, &r.variants, cal, settings, &factory)?;
    }
    Ok(())
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    // Settings and variants are checked before anything is read (usage errors first).
    settings(ctx, args.late_delay)?;
    parse_variants(&args.variants)?;
    let mut inputs: Vec<&Path> = args.events_dir.iter().map(PathBuf::as_path).collect();
    inputs.push(&args.calibration);
    let set = super::begin_out(&args.out, &inputs, "replay", args.replace)?;
    super::settle_calibration(&args.calibration)?;
    let cal = takeover::Calibration::load(&args.calibration)?;
    let (tables, input, skipped_rows) = super::event_set::read_event_dirs(&args.events_dir)?;
    super::event_set::strict_rows(ctx, &skipped_rows)?;
    let what = ReplayInput {
        calibration: &cal,
        calibration_name: args.calibration.display().to_string(),
        variants: &args.variants,
        late_delay: args.late_delay,
    };
    let r = replay(ctx, &tables, &input, &what)?;
    write(&r, set.staging(), &tables, &cal, args.no_plots)?;
    let what = format!("replay of {} events of {input} with {}", tables.events.len(), args.calibration.display());
    set.publish(&what).with_context(|| format!("cannot publish the replay as {}", args.out.display()))?;
    if ctx.verbose > 0 {
        for v in &r.file.summary.variants {
            let d = &v.dangerous;
            let n = &v.normal;
            tell!(
                "replay {}: dangerous {} events, collisions off/on {}/{}; normal {} events, beyond RL1 {}",
                v.variant,
                d.events,
                d.collisions_off,
                d.collisions_on,
                n.events,
                n.beyond_rl1
            );
        }
    }
    Ok(Outcome::from_warnings(skipped_rows).merge(Outcome::from_warnings(r.warnings)))
}

#[allow(clippy::too_many_arguments)]
fn draw_figures(
    out: &Path,
    tables: &EventTables,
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
