//! `ndrisk run [LOGS] --out DIR`: the whole pipeline and one self-contained HTML report
//! ([`crate::report::run`]). With no LOGS the bundled fixture dataset is used ([`default_logs`]).

use super::UsageError;
use crate::commands::Ctx;
use crate::progress::{say, tell};
use crate::report::run::{RunRequest, run_pipeline};
use crate::warnings::Outcome;
use std::path::{Path, PathBuf};

/// Environment variable that overrides the bundled fixture folder used when LOGS is omitted.
pub const FIXTURES_ENV: &str = "NDRISK_FIXTURES";

/// Folders under `fixtures/` that hold the bundled dataset, in the order tried (fixtures/README.md: the CSV and
/// the MCAP copy of the same trips; pointing at `fixtures/synth` itself would find every trip twice).
pub const FIXTURE_CANDIDATES: [&str; 2] = ["synth/csv", "synth/mcap"];

/// Arguments of `ndrisk run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Logs folder searched recursively for trips (default: the bundled fixture dataset, or $NDRISK_FIXTURES).
    #[arg(value_parser = super::args::existing)]
    pub logs: Option<PathBuf>,
    /// `--out DIR` and `--replace`.
    #[command(flatten)]
    pub out: super::args::FolderOut,
    /// `--labels`, `--mapping`, `--drivers` (passed to extract).
    #[command(flatten)]
    pub inputs: super::args::ExtractInputs,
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
    /// Skip the count of alarms over the logs' car following (`ndrisk alarms`).
    #[arg(long)]
    pub no_alarms: bool,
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

/// Run the command (`--by` set in a copy of the settings).
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let logs = match args.logs.clone() {
        Some(l) => l,
        None => default_logs()?,
    };
    let mut config = ctx.config.clone();
    if let Some(by) = args.by {
        (config.calibrate.by, config.roc.by) = (by, by);
    }
    let req = RunRequest {
        logs,
        out: args.out.out,
        replace: args.out.replace,
        labels: args.inputs.labels,
        mapping: args.inputs.mapping,
        drivers: args.inputs.drivers,
        no_simulate: args.no_simulate,
        no_replay: args.no_replay,
        no_alarms: args.no_alarms,
    };
    let r = run_pipeline(&req, &config, ctx.strict)?;
    for n in &r.notes {
        tell!("{n}");
    }
    super::extract::print_results(ctx, &r.extract, &r.shown_events);
    for line in &r.lines {
        say!("{line}");
    }
    match r.failed {
        Some(message) => {
            let warnings = r.warnings.into_iter().map(crate::warnings::Warning::from).collect();
            Err(crate::warnings::Failure { message, warnings }.into())
        }
        None => Ok(Outcome::from_warnings(r.warnings)),
    }
}
