//! The whole pipeline (`ndrisk run [LOGS] --out DIR`) and one self-contained HTML report.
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
//! `DIR/summary.json` ([`RunSummaryFile`]). Nothing is printed: [`RunReport`] carries the notes, the extraction's
//! report, the closing lines and the failed stages for the command to print.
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
use crate::config::PipelineConfig;
use crate::event_set::ExtractReport;
use crate::events::{EventSeries, EventTables};
use crate::report::html::{self, StageStatus};
use crate::warnings::Outcome;
use anyhow::Context;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use takeover::Calibration;
use takeover::sim::scenarios::SCENARIO_NAMES;

mod driver_section;
mod everyday;
mod figures;
mod sections;
mod summary_file;

pub use summary_file::{RunCalibration, RunOperatingPoint, RunRoc, RunSummaryFile, StageRecord};
use summary_file::{html_summary, summary_file};

/// What to run: the plain form of `ndrisk run`'s arguments.
#[derive(Debug, Clone)]
pub struct RunRequest {
    /// Logs folder searched recursively for trips.
    pub logs: PathBuf,
    /// Output folder (report.html, summary.json, and every stage's outputs).
    pub out: PathBuf,
    /// Replace `out` even when it is not an earlier output of `run`.
    pub replace: bool,
    /// Manual labels (passed to extraction).
    pub labels: Option<PathBuf>,
    /// Mapping TOML or `preset:NAME` (passed to extraction).
    pub mapping: Option<PathBuf>,
    /// Drivers file (passed to extraction).
    pub drivers: Option<PathBuf>,
    /// Skip the closed-loop simulation of the paper's scenarios.
    pub no_simulate: bool,
    /// Skip the replay of recorded events.
    pub no_replay: bool,
    /// Skip the count of alarms over the logs' car following.
    pub no_alarms: bool,
}

/// What a run did, for the command to print.
#[derive(Debug)]
pub struct RunReport {
    /// Notes in the order they arose (cleanups, settings adjusted, replaced DIR), one line each, for stderr.
    pub notes: Vec<String>,
    /// The extraction's report.
    pub extract: ExtractReport,
    /// The event folder as the user sees it (`DIR/events`).
    pub shown_events: PathBuf,
    /// The closing lines: the stage table, the thresholds, the AUCs and verdict, the report path.
    pub lines: Vec<String>,
    /// Every warning, prefixed by its stage.
    pub warnings: Vec<String>,
    /// When stages failed: the message naming them (the run exits 1).
    pub failed: Option<String>,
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

/// The warnings of an outcome, as text (the run prefixes each with its stage and parses it again for
/// `warnings.csv`, as the stage's own text was: the file keeps its columns).
fn outcome_warnings(o: Outcome) -> Vec<String> {
    o.into_warnings().iter().map(|w| w.text().to_string()).collect()
}

/// A [`RunRequest`] that cannot be carried out as asked: how the command was called, not the data (the CLI exits
/// 2, `crate::cli::exit`).
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// LOGS does not exist.
    #[error("LOGS {0} does not exist")]
    NoLogs(String),
}

/// Runs the whole pipeline on `args.logs` into `args.out` (published whole) and composes the report; see the
/// module's documentation. A failed stage after extraction is in [`RunReport::failed`], not an error.
pub fn run_pipeline(args: &RunRequest, config: &PipelineConfig, strict: bool) -> anyhow::Result<RunReport> {
    let logs = args.logs.clone();
    if !logs.exists() {
        return Err(RequestError::NoLogs(logs.display().to_string()).into());
    }
    // The whole run folder is one output set (crate::output_set::OutputSet): every stage writes into the staging
    // folder `out`, files name the final folder `shown`, and one rename publishes the lot. The previous run's event
    // set is linked in first so an up-to-date extraction is not redone.
    let shown = args.out.clone();
    let mut inputs: Vec<&Path> = vec![&logs];
    inputs.extend(args.labels.iter().chain(&args.mapping).chain(&args.drivers).map(PathBuf::as_path));
    let mut notes = Vec::new();
    let set = crate::output_set::begin_out(&shown, &inputs, "run", args.replace, &mut notes)?;
    let out = set.staging().to_path_buf();
    crate::output_set::link_previous_set(&shown.join("events"), &out.join("events"));
    let mut stages: Vec<(String, StageStatus)> = Vec::new();
    let mut warnings: Vec<String> = Vec::new();

    // 1. Extraction (required). The series are streamed to disk, so the tables are read back from the folder.
    let events_dir = out.join("events");
    let ex_args = crate::event_set::ExtractRequest {
        logs: logs.clone(),
        out: events_dir.clone(),
        labels: args.labels.clone(),
        mapping: args.mapping.clone(),
        drivers: args.drivers.clone(),
        shard: crate::event_set::ShardSpec::WHOLE,
        force: false,
        replace: false,
    };
    let ex = crate::event_set::extract(&ex_args, config, strict)
        .with_context(|| format!("extract {} failed", logs.display()))?;
    let shown_events = shown.join("events");
    notes.extend(ex.notes.iter().cloned());
    let ex_summary = ex.summary.clone();
    warnings
        .extend(outcome_warnings(crate::event_set::outcome(&ex_summary)).into_iter().map(|x| format!("extract: {x}")));
    let tables = crate::event_set::tables::read_tables(&events_dir)
        .with_context(|| format!("cannot read the event tables in {}", shown_events.display()))?;
    stages.push((
        "extract".into(),
        StageStatus::Done(format!("{} events, {} onsets", tables.events.len(), tables.onsets.len())),
    ));
    let input = shown_events.display().to_string();

    // 2. Calibration (later stages use the calibrated values, or the paper's when calibration failed).
    let CalibrationStage { calibrated, stage_calibration, file: cal_file } =
        calibration_stage(config, (&out, &shown), &tables, &input, &mut stages, &mut warnings)?;
    let cal_report = calibrated.as_ref().map(|c| &c.report);
    let cal_name = cal_file.display().to_string();

    // 3. ROC.
    let roc_report = stage("roc", &mut stages, &mut warnings, "roc.csv, roc_summary.json", || {
        let (settings, note) = crate::roc::run_settings(&tables, &config.roc);
        if let Some(n) = note {
            notes.push(format!("note: {n}"));
        }
        let rules = crate::roc::CaseRules::new(&config.events, &config.replay.controller);
        let (r, w) = crate::roc::stage::roc_stage(
            &config.calibrate,
            &tables,
            &input,
            &stage_calibration,
            &cal_name,
            &settings,
            &rules,
        )?;
        crate::roc::stage::write(&r, &out)?;
        Ok((r, w))
    });
    let roc_summary = roc_report.as_ref().map(|r| &r.summary);
    let roc_rows = roc_report.as_ref().map_or(&[][..], |r| &r.rows[..]);

    // 4–5. The paper's scenarios and the replay of the recorded events.
    let closed = ClosedLoop { config, strict, args, out: &out, tables: &tables, input: &input };
    let (sim, replayed) = closed.stages(&stage_calibration, &cal_name, &mut stages, &mut warnings);
    let alarms = closed.alarms((&stage_calibration, calibrated.is_some()), &mut stages, &mut warnings);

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
    let summary = html_summary(&logs, &tables, &ex_summary, stages.clone(), config.non_default());
    let report = html::Report {
        title: "ndrisk — naturalistic-driving risk calibration report".into(),
        summary,
        calibration: calibrated.as_ref().map(|c| sections::calibration(&c.report, &c.toml, &figs)),
        roc: roc_summary.map(|s| sections::roc(s, &figs)),
        cut_in: sections::cut_in(&crate::roc::cut_in::cut_in_stats(&tables.events), &figs),
        drivers: cal_report.and_then(|c| driver_section::drivers(c, roc_summary, &figs)),
        examples: figs.examples.clone(),
        simulation: sim.as_ref().map(|s| sections::simulation(s, &out.join("simulate"))),
        replay: replayed.as_ref().map(|r| sections::replay(&r.file, &out.join("replay"))),
        everyday: everyday::everyday(alarms.as_ref().map(|a| &a.summary), &ex_summary, &out.join("alarms")),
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
        (&warnings, &config.non_default()),
    );
    let mut json = serde_json::to_string_pretty(&file).context("cannot serialise summary.json")?;
    json.push('\n');
    let sp = out.join("summary.json");
    write_atomic(&sp, json.as_bytes()).with_context(|| format!("cannot write {}", sp.display()))?;
    let what = format!("run of {} ({} trips read)", shown_path(&logs), ex_summary.trips_read);
    let replaced = set.publish(&what).with_context(|| format!("cannot publish the run folder {}", shown.display()))?;
    notes.extend(replaced);
    let blocks = FinalBlock {
        logs: &logs,
        out: &shown,
        stages: &stages,
        calibrated: calibrated.as_ref(),
        roc: roc_summary,
        alarms: alarms.as_ref().map(|a| &a.summary),
    };
    let lines = blocks.lines(&input);
    let failed = failed_stages(&stages, &shown);
    Ok(RunReport { notes, extract: ex, shown_events, lines, warnings, failed })
}

/// When stages failed: the message naming each, and the report that marks them.
fn failed_stages(stages: &[(String, StageStatus)], shown: &Path) -> Option<String> {
    let failed: Vec<String> = stages
        .iter()
        .filter_map(|(n, st)| match st {
            StageStatus::Failed(why) => Some(format!("  {n}: {why}")),
            _ => None,
        })
        .collect();
    (!failed.is_empty()).then(|| {
        format!(
            "{} stage(s) failed ({} marks them failed):\n{}",
            failed.len(),
            shown.join("report.html").display(),
            failed.join("\n")
        )
    })
}

/// What `run` prints last on stdout: the stage table, the thresholds, the AUCs and verdict, the report path.
struct FinalBlock<'a> {
    logs: &'a Path,
    out: &'a Path,
    stages: &'a [(String, StageStatus)],
    calibrated: Option<&'a crate::calibrate::stage::Calibrated>,
    roc: Option<&'a crate::roc::RocSummary>,
    alarms: Option<&'a crate::alarms::AlarmsSummary>,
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
            lines.extend(crate::calibrate::stage::final_block(c, input, &[]).into_iter().map(indent));
        }
        if let Some(r) = self.roc {
            lines.extend(crate::roc::stage::final_block(r, input, &[]).into_iter().map(indent));
        }
        if let Some(a) = self.alarms {
            for c in &a.calibrations {
                let l = &c.levels[0];
                let rate = l.per_hour.map_or_else(|| "n/a".to_string(), |r| format!("{r:.2}"));
                lines.push(format!(
                    "  alarms of {} over {:.2} h of car following: RL ≥ 1 {} ({rate} per hour){}",
                    c.calibration,
                    c.exposure_h,
                    l.alarms,
                    if a.interval_note.is_some() { "; no interval (too few clusters)" } else { "" }
                ));
            }
        }
        lines.push(format!("report: {} (summary.json beside it)", self.out.join("report.html").display()));
        lines
    }
}

/// What the calibration stage leaves for the later ones.
struct CalibrationStage {
    /// The calibration and its report, when calibration succeeded.
    calibrated: Option<crate::calibrate::stage::Calibrated>,
    /// The calibration ROC, simulation and replay use: as the written TOML gives it (so their outputs are what
    /// the standalone commands write with `--calibration` that file), or the paper's.
    stage_calibration: Calibration,
    /// The file holding it.
    file: PathBuf,
}

/// Calibrate the tables into `out/calibration.toml`; when that fails, the paper's calibration is written to
/// `out/paper-calibration.toml` and used by ROC, simulation and replay.
fn calibration_stage(
    config: &PipelineConfig,
    (out, shown): (&Path, &Path),
    tables: &EventTables,
    input: &str,
    stages: &mut Vec<(String, StageStatus)>,
    warnings: &mut Vec<String>,
) -> anyhow::Result<CalibrationStage> {
    let cal_path = out.join("calibration.toml");
    let cal_file = shown.join("calibration.toml");
    let calibrated = stage("calibrate", stages, warnings, "calibration.toml", || {
        let c = crate::calibrate::stage::calibrate(config, tables, input)?;
        crate::calibrate::stage::write(&c, &cal_path, &crate::calibrate::stage::report_path(&cal_path))?;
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
    config: &'a PipelineConfig,
    strict: bool,
    args: &'a RunRequest,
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
    ) -> (Option<crate::replay::simulate::Summary>, Option<crate::replay::stage::Replayed>) {
        let sim = if self.args.no_simulate {
            stages.push(("simulate".into(), StageStatus::Skipped("--no-simulate".into())));
            None
        } else {
            stage("simulate", stages, warnings, "4 scenarios", || {
                let dir = self.out.join("simulate");
                let s = {
                    let draw = &crate::report::sim_plots::draw_scenario;
                    crate::replay::simulate::simulate(
                        &SCENARIO_NAMES,
                        cal,
                        cal_name,
                        &self.config.simulate,
                        &dir,
                        draw,
                    )?
                };
                Ok((s, Vec::new()))
            })
        };
        let replayed = if self.args.no_replay {
            stages.push(("replay".into(), StageStatus::Skipped("--no-replay".into())));
            None
        } else {
            stage("replay", stages, warnings, "replay.csv, replay_summary.json", || {
                let what = crate::replay::stage::ReplayInput {
                    calibration: cal,
                    calibration_name: cal_name.to_string(),
                    variants: &[],
                    late_delay: None,
                };
                let c = &self.config.replay;
                let share = self.config.outcome.max_skipped_share;
                let r = crate::replay::stage::replay_stage(c, share, self.strict, self.tables, self.input, &what)?;
                let dir = self.out.join("replay");
                crate::replay::stage::write(&r, &dir)?;
                crate::report::replay_plots::draw_replay_figures(&r, &dir, self.tables, cal)?;
                let w = r.warnings.clone();
                Ok((r, w))
            })
        };
        (sim, replayed)
    }

    /// The alarms of `cal` (and of the paper's calibration, when `cal` was fitted here) over the car following of
    /// the logs (`out/alarms`; docs/statistics.md "False alarms per hour of driving"), unless switched off.
    fn alarms(
        &self,
        (cal, fitted): (&Calibration, bool),
        stages: &mut Vec<(String, StageStatus)>,
        warnings: &mut Vec<String>,
    ) -> Option<crate::alarms::AlarmsReport> {
        if self.args.no_alarms {
            stages.push(("alarms".into(), StageStatus::Skipped("--no-alarms".into())));
            return None;
        }
        stage("alarms", stages, warnings, "alarms.csv, alarms_summary.json", || {
            // Named as the run folder holds them (not by the folder's path, so the outputs do not depend on it).
            let mut calibrations = vec![(if fitted { "calibration.toml" } else { "paper" }.to_string(), cal.clone())];
            if fitted {
                calibrations.push(("paper".into(), Calibration::paper()));
            }
            let req = crate::alarms::AlarmsRequest {
                logs: self.args.logs.clone(),
                mapping: self.args.mapping.clone(),
                drivers: self.args.drivers.clone(),
                calibrations,
            };
            let r = crate::alarms::alarms(&req, self.config, self.strict)?;
            let dir = self.out.join("alarms");
            crate::alarms::write(&r, &dir)?;
            crate::report::alarm_plots::draw_alarm_figure(&r.summary, &dir)?;
            // The trips' problems are extract's warnings already; the alarm stage adds none of its own.
            Ok((r, Vec::new()))
        })
    }
}

/// Series of the events, keyed for the example picker.
pub(crate) fn series_index(t: &EventTables) -> BTreeMap<(&str, u32), &EventSeries> {
    t.series.iter().map(|s| ((s.trip.as_str(), s.event_id), s)).collect()
}
