//! `ndrisk run [LOGS] --out DIR`: the whole pipeline and one self-contained HTML report.
//!
//! Stages, each the same code as its own command (so `DIR/calibration.toml` and `DIR/roc.csv` are exactly what
//! `ndrisk calibrate` / `ndrisk roc` write on the same events). Each stage returns its typed result (the stage
//! function of its command) and writes it with the command's writer; the report and `summary.json` are composed
//! from those values, nothing is read back from disk but the event tables (extraction streams them there):
//! 1. `extract LOGS --out DIR/events` (required: without events there is nothing to report);
//! 2. `calibrate DIR/events --out DIR/calibration.toml` (+ `calibration.report.json`);
//! 3. `roc DIR/events --calibration DIR/calibration.toml --out DIR` (`roc.csv`, `roc_summary.json`);
//! 4. `simulate --scenario all --calibration … --out DIR/simulate`;
//! 5. `replay DIR/events --calibration … --out DIR/replay`.
//!
//! A failing stage after extraction is recorded and the later stages go on; the run folder is published with
//! the report marking the stage failed, and the run exits 1 with the failed stages named last on stderr: ROC, simulation and replay fall back to the paper's calibration when calibration failed. Then
//! the figures go to `DIR/figures/` (SVG + PNG), the page to `DIR/report.html` and a machine-readable
//! `DIR/summary.json`. With no LOGS the bundled fixture dataset is used ([`default_logs`]).
//!
//! DIR is one output set ([`crate::output_set::OutputSet`]): the stages write into a staging folder beside it and
//! one rename publishes the whole run, so DIR holds the complete previous run or the complete new one (never new
//! events with an old calibration); a second `run` of the same DIR is refused. Files and messages name DIR, not
//! the staging folder. Anything else that was in DIR is replaced with it. The previous run's event set is linked
//! into the staging folder first, so an extraction that is up to date is not redone.
//!
//! Nothing written depends on the clock except the calibration's `created` (fixed by `SOURCE_DATE_EPOCH`) or on
//! `--jobs` (every stage merges deterministically).

use crate::atomic::write_file as write_atomic;
use crate::commands;
use crate::commands::Ctx;
use crate::error::{Outcome, UsageError};
use crate::events::{EventKind, EventSeries, EventTables, Label};
use crate::progress::say;
use crate::report::html::{self, StageStatus};
pub use crate::run_summary::{RunCalibration, RunOperatingPoint, RunRoc, RunSummaryFile, StageRecord};
use anyhow::Context;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use takeover::Calibration;
use takeover::sim::scenarios::SCENARIO_NAMES;

mod driver_section;
mod figures;
mod sections;

/// Environment variable that overrides the bundled fixture folder used when LOGS is omitted.
pub const FIXTURES_ENV: &str = "NDRISK_FIXTURES";

/// Folders under `fixtures/` that hold the bundled dataset, in the order tried (fixtures/README.md: the CSV and
/// the MCAP copy of the same trips; pointing at `fixtures/synth` itself would find every trip twice).
pub const FIXTURE_CANDIDATES: [&str; 2] = ["synth/csv", "synth/mcap"];

/// Arguments of `ndrisk run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Logs folder searched recursively for trips (default: the bundled fixture dataset, or $NDRISK_FIXTURES).
    pub logs: Option<PathBuf>,
    /// Output folder (report.html, summary.json, and every stage's outputs).
    /// Replaced as a whole only when it holds an earlier output of this command (its `.ndrisk-set` marker
    /// says so); an existing non-empty folder that does not is refused unless --replace.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace --out even when it is not an earlier output of this command: everything in it is deleted.
    #[arg(long)]
    pub replace: bool,
    /// Manual labels `trip,event_id,label` (passed to extract).
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Mapping TOML for foreign column/topic names and units, or `preset:NAME` (passed to extract).
    #[arg(long)]
    pub mapping: Option<PathBuf>,
    /// Drivers file `trip,driver` (passed to extract; docs/ingest.md "Drivers").
    #[arg(long, value_name = "FILE")]
    pub drivers: Option<PathBuf>,
    /// `driver`: calibrate per driver and compare the drivers' thresholds with the population's in the ROC
    /// (sets `[calibrate] by` and `[roc] by`; the report gains a Drivers section).
    #[arg(long, value_enum)]
    pub by: Option<crate::calibrate::CalibrateBy>,
    /// Skip the closed-loop simulation of the paper's scenarios.
    #[arg(long)]
    pub no_simulate: bool,
    /// Skip the replay of recorded events.
    #[arg(long)]
    pub no_replay: bool,
}

/// The bundled fixture dataset: `$NDRISK_FIXTURES` when set, else the first of [`FIXTURE_CANDIDATES`] that exists
/// under `<crate>/fixtures/`.
pub fn default_logs() -> Result<PathBuf, UsageError> {
    if let Some(p) = std::env::var_os(FIXTURES_ENV) {
        return Ok(PathBuf::from(p));
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    FIXTURE_CANDIDATES.iter().map(|c| root.join(c)).find(|p| p.is_dir()).ok_or_else(|| {
        UsageError(format!(
            "no LOGS given and no bundled fixture dataset found under {} (tried {}); pass LOGS or set {FIXTURES_ENV}",
            root.display(),
            FIXTURE_CANDIDATES.join(", ")
        ))
    })
}

/// A path as the report and `summary.json` show it: relative to the working directory when inside it (the
/// bundled fixture is found by an absolute path; a report should not carry the machine's folder layout).
fn shown_path(p: &Path) -> String {
    std::env::current_dir()
        .ok()
        .and_then(|cwd| p.strip_prefix(&cwd).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| p.to_path_buf())
        .display()
        .to_string()
}

/// Runs one stage; an error becomes a `Failed` status and a warning (or `Skipped` for a placeholder command).
/// The stage returns its typed result and its warnings.
fn stage<T>(
    name: &str,
    stages: &mut Vec<(String, StageStatus)>,
    warnings: &mut Vec<String>,
    done: &str,
    f: impl FnOnce() -> anyhow::Result<(T, Vec<String>)>,
) -> Option<T> {
    match f() {
        Ok((value, w)) => {
            let n = w.len();
            warnings.extend(w.into_iter().map(|x| format!("{name}: {x}")));
            let detail = if n == 0 { done.to_string() } else { format!("{done}; {n} warning(s)") };
            stages.push((name.into(), StageStatus::Done(detail)));
            Some(value)
        }
        Err(e) => {
            let msg = crate::error::chain(&e);
            if msg.contains("not implemented yet") {
                stages.push((name.into(), StageStatus::Skipped("not available in this build".into())));
            } else {
                warnings.push(format!("{name} failed: {msg}"));
                stages.push((name.into(), StageStatus::Failed(msg)));
            }
            None
        }
    }
}

/// The warnings of an outcome.
fn outcome_warnings(o: Outcome) -> Vec<String> {
    match o {
        Outcome::Success => Vec::new(),
        Outcome::Warnings(w) => w,
    }
}

/// Run the command (`--by` set in a copy of the settings).
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    match args.by {
        Some(by) => {
            let mut c = ctx.clone();
            (c.config.calibrate.by, c.config.roc.by) = (by, by);
            run_with(&c, args)
        }
        None => run_with(ctx, args),
    }
}

fn run_with(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let logs = match args.logs.clone() {
        Some(l) => l,
        None => default_logs()?,
    };
    if !logs.exists() {
        return Err(UsageError(format!("LOGS {} does not exist", logs.display())).into());
    }
    // The whole run folder is one output set (crate::output_set::OutputSet): every stage writes into the staging
    // folder `out`, files name the final folder `shown`, and one rename publishes the lot. The previous run's event
    // set is linked in first so an up-to-date extraction is not redone.
    let shown = args.out.clone();
    let mut inputs: Vec<&Path> = vec![&logs];
    inputs.extend(args.labels.iter().chain(&args.mapping).chain(&args.drivers).map(PathBuf::as_path));
    let set = commands::begin_out(&shown, &inputs, "run", args.replace)?;
    let out = set.staging().to_path_buf();
    link_previous_events(&shown.join("events"), &out.join("events"));
    let mut stages: Vec<(String, StageStatus)> = Vec::new();
    let mut warnings: Vec<String> = Vec::new();

    // 1. Extraction (required). The series are streamed to disk, so the tables are read back from the folder.
    let events_dir = out.join("events");
    let ex_args = commands::extract::Args {
        logs: logs.clone(),
        out: events_dir.clone(),
        labels: args.labels.clone(),
        mapping: args.mapping.clone(),
        drivers: args.drivers.clone(),
        shard: None,
        force: false,
        replace: false,
    };
    let ex = commands::extract::extract(ctx, &ex_args).with_context(|| format!("extract {} failed", logs.display()))?;
    let shown_events = shown.join("events");
    commands::extract::print_report(ctx, &ex, &shown_events);
    let ex_summary = ex.summary;
    warnings
        .extend(outcome_warnings(commands::extract::outcome(&ex_summary)).into_iter().map(|x| format!("extract: {x}")));
    let tables = crate::events::tables::read_tables(&events_dir)
        .with_context(|| format!("cannot read the event tables in {}", shown_events.display()))?;
    stages.push((
        "extract".into(),
        StageStatus::Done(format!("{} events, {} onsets", tables.events.len(), tables.onsets.len())),
    ));
    let input = shown_events.display().to_string();

    // 2. Calibration (later stages use the calibrated values, or the paper's when calibration failed).
    let CalibrationStage { calibrated, stage_calibration, file: cal_file } =
        calibration_stage(ctx, (&out, &shown), &tables, &input, &mut stages, &mut warnings)?;
    let cal_report = calibrated.as_ref().map(|c| &c.report);
    let cal_name = cal_file.display().to_string();

    // 3. ROC.
    let roc_report = stage("roc", &mut stages, &mut warnings, "roc.csv, roc_summary.json", || {
        let (settings, note) = crate::roc::run_settings(&tables, &ctx.config.roc);
        if let Some(n) = note {
            crate::progress::tell!("note: {n}");
        }
        let (r, w) = commands::roc::roc(ctx, &tables, &input, &stage_calibration, &cal_name, &settings)?;
        commands::roc::write(&r, &out)?;
        Ok((r, w))
    });
    let roc_summary = roc_report.as_ref().map(|r| &r.summary);
    let roc_rows = roc_report.as_ref().map_or(&[][..], |r| &r.rows[..]);

    // 4–5. The paper's scenarios and the replay of the recorded events.
    let closed = ClosedLoop { ctx, args: &args, out: &out, tables: &tables, input: &input };
    let (sim, replayed) = closed.stages(&stage_calibration, &cal_name, &mut stages, &mut warnings);

    // Figures and report.
    let cal = calibrated.as_ref().map_or_else(|| stage_calibration.clone(), |c| c.report.calibration.clone());
    let figs = figures::draw_all(&out.join("figures"), &tables, &cal, cal_report, roc_summary, roc_rows)?;
    // A stage's error may name a file in the staging folder: the report and summary.json name the final one.
    let staged = out.display().to_string();
    let unstage = |s: &mut String| *s = s.replace(&staged, &shown.display().to_string());
    warnings.iter_mut().for_each(unstage);
    for (_, st) in &mut stages {
        match st {
            StageStatus::Done(d) | StageStatus::Skipped(d) | StageStatus::Failed(d) => unstage(d),
        }
    }
    let summary = html_summary(&logs, &tables, &ex_summary, stages.clone(), ctx.config.non_default());
    let report = html::Report {
        title: "ndrisk — naturalistic-driving risk calibration report".into(),
        summary,
        calibration: calibrated.as_ref().map(|c| sections::calibration(&c.report, &c.toml, &figs)),
        roc: roc_summary.map(|s| sections::roc(s, &figs)),
        cut_in: roc_summary.and_then(|s| sections::cut_in(s, &figs)),
        drivers: cal_report.and_then(|c| driver_section::drivers(c, roc_summary, &figs)),
        examples: figs.examples.clone(),
        simulation: sim.as_ref().map(|s| sections::simulation(s, &out.join("simulate"))),
        replay: replayed.as_ref().map(|r| sections::replay(&r.file, &out.join("replay"))),
    };
    let page = html::render(&report);
    let report_path = out.join("report.html");
    write_atomic(&report_path, page.as_bytes()).with_context(|| format!("cannot write {}", report_path.display()))?;

    let file = summary_file(
        &out,
        &logs,
        &stages,
        &tables,
        &ex_summary,
        cal_report,
        roc_summary,
        &figs,
        (&warnings, &ctx.config.non_default()),
    );
    let mut json = serde_json::to_string_pretty(&file).context("cannot serialise summary.json")?;
    json.push('\n');
    let sp = out.join("summary.json");
    write_atomic(&sp, json.as_bytes()).with_context(|| format!("cannot write {}", sp.display()))?;
    let what = format!("run of {} ({} trips read)", shown_path(&logs), ex_summary.trips_read);
    set.publish(&what).with_context(|| format!("cannot publish the run folder {}", shown.display()))?;
    let blocks =
        FinalBlock { logs: &logs, out: &shown, stages: &stages, calibrated: calibrated.as_ref(), roc: roc_summary };
    for line in blocks.lines(&input) {
        say!("{line}");
    }
    let failed: Vec<String> = stages
        .iter()
        .filter_map(|(n, st)| match st {
            StageStatus::Failed(why) => Some(format!("  {n}: {why}")),
            _ => None,
        })
        .collect();
    if !failed.is_empty() {
        let message = format!(
            "{} stage(s) failed ({} marks them failed):\n{}",
            failed.len(),
            shown.join("report.html").display(),
            failed.join("\n")
        );
        return Err(crate::error::Failure { message, warnings }.into());
    }
    Ok(Outcome::from_warnings(warnings))
}

/// What `run` prints last on stdout: the stage table, the thresholds, the AUCs and verdict, the report path.
struct FinalBlock<'a> {
    logs: &'a Path,
    out: &'a Path,
    stages: &'a [(String, StageStatus)],
    calibrated: Option<&'a commands::calibrate::Calibrated>,
    roc: Option<&'a crate::roc::RocSummary>,
}

impl FinalBlock<'_> {
    fn lines(&self, input: &str) -> Vec<String> {
        let mut lines = vec![format!("run of {}:", shown_path(self.logs))];
        for (name, st) in self.stages {
            let (status, detail) = match st {
                StageStatus::Done(d) => ("done", d),
                StageStatus::Skipped(d) => ("skipped", d),
                StageStatus::Failed(d) => ("FAILED", d),
            };
            let detail = detail.lines().next().unwrap_or_default();
            lines.push(format!("  {name:<10} {status:<8} {detail}"));
        }
        let indent = |l: String| format!("  {l}");
        if let Some(c) = self.calibrated {
            lines.extend(commands::calibrate::final_block(c, input, &[]).into_iter().map(indent));
        }
        if let Some(r) = self.roc {
            lines.extend(commands::roc::final_block(r, input, &[]).into_iter().map(indent));
        }
        lines.push(format!("report: {} (summary.json beside it)", self.out.join("report.html").display()));
        lines
    }
}

/// Hard-links (or copies, where links are not possible) the files of the previous run's event set `old` into
/// `new`, so `extract` finds it up to date and does not redo it; nothing is linked when `old` is missing, and a
/// file that cannot be linked only means the extraction is redone. Safe: no writer changes a published file in
/// place (each is replaced by a rename), so the old run folder stays as it was.
fn link_previous_events(old: &Path, new: &Path) {
    let Ok(entries) = std::fs::read_dir(old) else { return };
    if std::fs::create_dir(new).is_err() {
        return;
    }
    for e in entries.flatten() {
        let name = e.file_name();
        // Hidden files are a writer's locks and temporaries, except the set's marker (the events are extract's).
        let hidden = name.to_string_lossy().starts_with('.') && name != crate::output_set::MARKER;
        if hidden || !e.file_type().is_ok_and(|t| t.is_file()) {
            continue;
        }
        let to = new.join(&name);
        if std::fs::hard_link(e.path(), &to).is_err() {
            let _ = std::fs::copy(e.path(), &to);
        }
    }
}

/// What the calibration stage leaves for the later ones.
struct CalibrationStage {
    /// The calibration and its report, when calibration succeeded.
    calibrated: Option<commands::calibrate::Calibrated>,
    /// The calibration ROC, simulation and replay use: as the written TOML gives it (so their outputs are what
    /// the standalone commands write with `--calibration` that file), or the paper's.
    stage_calibration: Calibration,
    /// The file holding it.
    file: PathBuf,
}

/// Calibrate the tables into `out/calibration.toml`; when that fails, the paper's calibration is written to
/// `out/paper-calibration.toml` and used by ROC, simulation and replay.
fn calibration_stage(
    ctx: &Ctx,
    (out, shown): (&Path, &Path),
    tables: &EventTables,
    input: &str,
    stages: &mut Vec<(String, StageStatus)>,
    warnings: &mut Vec<String>,
) -> anyhow::Result<CalibrationStage> {
    let cal_path = out.join("calibration.toml");
    let cal_file = shown.join("calibration.toml");
    let calibrated = stage("calibrate", stages, warnings, "calibration.toml", || {
        let c = commands::calibrate::calibrate(ctx, tables, input)?;
        commands::calibrate::write(&c, &cal_path, &commands::calibrate::report_path(&cal_path))?;
        let stage_cal = Calibration::from_toml_str(&c.toml, &cal_file.display().to_string())?;
        let w = c.warnings.clone();
        Ok(((c, stage_cal), w))
    });
    Ok(match calibrated {
        Some((c, stage_calibration)) => CalibrationStage { calibrated: Some(c), stage_calibration, file: cal_file },
        None => {
            let p = out.join("paper-calibration.toml");
            let text = Calibration::paper().to_toml_string().context("cannot serialise the paper's calibration")?;
            write_atomic(&p, text.as_bytes()).with_context(|| format!("cannot write {}", p.display()))?;
            warnings.push("calibration unavailable: ROC, simulation and replay use the paper's values".into());
            CalibrationStage {
                calibrated: None,
                stage_calibration: Calibration::paper(),
                file: shown.join("paper-calibration.toml"),
            }
        }
    })
}

/// The closed-loop stages' common inputs.
struct ClosedLoop<'a> {
    ctx: &'a Ctx,
    args: &'a Args,
    out: &'a Path,
    tables: &'a EventTables,
    input: &'a str,
}

impl ClosedLoop<'_> {
    /// The paper's section 5 scenarios (`out/simulate`) and the replay of the recorded events (`out/replay`),
    /// each unless switched off or failed; `cal` is the calibration of the file `cal_name`.
    fn stages(
        &self,
        cal: &Calibration,
        cal_name: &str,
        stages: &mut Vec<(String, StageStatus)>,
        warnings: &mut Vec<String>,
    ) -> (Option<commands::simulate::Summary>, Option<commands::replay::Replayed>) {
        let sim = if self.args.no_simulate {
            stages.push(("simulate".into(), StageStatus::Skipped("--no-simulate".into())));
            None
        } else {
            stage("simulate", stages, warnings, "4 scenarios", || {
                let dir = self.out.join("simulate");
                let s = commands::simulate::simulate(&SCENARIO_NAMES, cal, cal_name, &self.ctx.config.simulate, &dir)?;
                Ok((s, Vec::new()))
            })
        };
        let replayed = if self.args.no_replay {
            stages.push(("replay".into(), StageStatus::Skipped("--no-replay".into())));
            None
        } else {
            stage("replay", stages, warnings, "replay.csv, replay_summary.json", || {
                let what = commands::replay::ReplayInput {
                    calibration: cal,
                    calibration_name: cal_name.to_string(),
                    variants: &[],
                    late_delay: None,
                };
                let r = commands::replay::replay(self.ctx, self.tables, self.input, &what)?;
                commands::replay::write(&r, &self.out.join("replay"), self.tables, cal, false)?;
                let w = r.warnings.clone();
                Ok((r, w))
            })
        };
        (sim, replayed)
    }
}

/// The machine-readable `out/summary.json` of the run.
#[allow(clippy::too_many_arguments)]
fn summary_file(
    out: &Path,
    logs: &Path,
    stages: &[(String, StageStatus)],
    tables: &EventTables,
    ex_summary: &commands::extract::Summary,
    cal_report: Option<&crate::calibrate::CalibrationReport>,
    roc_summary: Option<&crate::roc::RocSummary>,
    figs: &figures::Figures,
    (warnings, settings): (&[String], &[String]),
) -> RunSummaryFile {
    RunSummaryFile {
        tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
        input: shown_path(logs),
        stages: stages
            .iter()
            .map(|(n, s)| {
                let (status, detail) = match s {
                    StageStatus::Done(d) => ("done", d.clone()),
                    StageStatus::Skipped(d) => ("skipped", d.clone()),
                    StageStatus::Failed(d) => ("failed", d.clone()),
                };
                StageRecord { stage: n.clone(), status: status.into(), detail }
            })
            .collect(),
        trips_read: ex_summary.trips_read,
        trips_skipped: ex_summary.skipped.clone(),
        events_by_kind: events_by_kind(tables),
        onsets: tables.onsets.len(),
        calibration: cal_report.map(|r| RunCalibration {
            obvious_risk: r.calibration.obvious_risk,
            potential_risk: r.calibration.potential_risk,
            fit: r.calibration.fit,
            onsets_used: r.counts.used,
        }),
        roc: roc_summary.map(|s| RunRoc {
            counts: s.counts,
            auc: s.detectors.iter().map(|d| (d.detector.clone(), d.auc)).collect(),
            operating_points: s
                .operating_points
                .iter()
                .map(|o| RunOperatingPoint {
                    name: o.name.clone(),
                    tpr: o.tpr,
                    fpr: o.fpr,
                    lead_time_median_s: o.lead_time.median,
                })
                .collect(),
        }),
        figures: figs.files.iter().map(|p| rel(out, p)).collect(),
        warnings: warnings.to_vec(),
        settings: settings.to_vec(),
    }
}

/// `path` relative to `root` with `/` separators (for stable listings).
fn rel(root: &Path, path: &Path) -> String {
    let p = path.strip_prefix(root).unwrap_or(path);
    p.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect::<Vec<_>>().join("/")
}

fn events_by_kind(t: &EventTables) -> BTreeMap<String, BTreeMap<String, usize>> {
    let mut m: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    for e in &t.events {
        *m.entry(e.kind.as_str().into()).or_default().entry(e.label.as_str().into()).or_default() += 1;
    }
    m
}

fn html_summary(
    logs: &Path,
    t: &EventTables,
    ex: &commands::extract::Summary,
    stages: Vec<(String, StageStatus)>,
    settings: Vec<String>,
) -> html::RunSummary {
    let mut events = Vec::new();
    for kind in [EventKind::CarFollowing, EventKind::CutIn] {
        for label in [Label::Dangerous, Label::Normal, Label::Ambiguous] {
            let n = t.events.iter().filter(|e| e.kind == kind && e.label == label).count();
            events.push(html::EventCount { kind: kind.as_str().into(), label: label.as_str().into(), n });
        }
    }
    let skipped = ex.skipped.iter().map(|s| (s.source.clone(), s.reason.clone())).collect();
    html::RunSummary {
        input: shown_path(logs),
        tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
        trips_ok: ex.trips_read,
        skipped,
        events,
        onsets: t.onsets.len(),
        stages,
        settings,
    }
}

/// Series of the events, keyed for the example picker.
pub(crate) fn series_index(t: &EventTables) -> BTreeMap<(&str, u32), &EventSeries> {
    t.series.iter().map(|s| ((s.trip.as_str(), s.event_id), s)).collect()
}
