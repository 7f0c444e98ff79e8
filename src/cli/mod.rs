//! Command-line interface: global options, one enum of subcommands, one `match` dispatching to
//! `commands::<name>::run`, and the exit codes ([`exit`]: the one table and the classification of errors).

pub mod exit;

use crate::commands::{self, Ctx};
use crate::config::PipelineConfig;
use crate::warnings::{Outcome, Warning};
use clap::{Parser, Subcommand};
use exit::{CliError, ExitKind};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// ndrisk — naturalistic-driving-data risk pipeline and gradual-takeover validation.
#[derive(Debug, Parser)]
#[command(name = "ndrisk", version, about, long_about = None)]
pub struct Cli {
    /// Worker threads, at least 1 (default: all cores; `--jobs 0` is refused).
    #[arg(long, global = true, value_parser = commands::args::jobs)]
    pub jobs: Option<usize>,
    /// More output (-v, -vv).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Print nothing but errors (the exit code still tells warnings, 3, from success, 0).
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Stop at the first problem instead of skipping the trip (exit 1).
    #[arg(long, global = true)]
    pub strict: bool,
    /// Pipeline settings TOML (keys, types and defaults: data-schema/pipeline-config.schema.json; checked at load,
    /// see docs/reliability.md).
    #[arg(long, global = true)]
    pub config: Option<PathBuf>,
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands (names are part of the contract, README.md "Commands").
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Write realistic synthetic FOT logs with a ground-truth file.
    Synth(commands::synth::Args),
    /// Convert a real public dataset into the canonical log format.
    Import(commands::import::Args),
    /// Check logs against the schema; list every problem with file, channel, row.
    Validate(commands::validate::Args),
    /// Extract car-following and cut-in events into event tables.
    Extract(commands::extract::Args),
    /// Combine the folders of `extract --shard I/N` into the event set of one unsharded extract.
    Merge(commands::merge::Args),
    /// Fit Table 1 and write the calibration TOML.
    Calibrate(commands::calibrate::Args),
    /// ROC of TTC, THW, TM and the risk algorithm (Fig. 13).
    Roc(commands::roc::Args),
    /// Closed-loop simulation of the paper's scenarios.
    Simulate(commands::simulate::Args),
    /// Closed-loop replay of recorded events.
    Replay(commands::replay::Args),
    /// How often a calibration's risk levels warn over the logs' car following (false alarms per hour, 100 km).
    Alarms(commands::alarms::Args),
    /// The whole pipeline and an HTML report.
    Run(commands::run::Args),
}

impl Command {
    /// Where the full list of warnings goes: `DIR/warnings.csv` for a folder `--out`, `FILE.warnings.csv` for a
    /// file `--out`, `validate --warnings FILE`.
    pub fn warnings_file(&self) -> Option<PathBuf> {
        let beside = |f: &Path| {
            let mut name = f.file_name().unwrap_or_default().to_os_string();
            name.push(".warnings.csv");
            f.with_file_name(name)
        };
        match self {
            Command::Validate(a) => a.warnings.clone(),
            Command::Calibrate(a) => Some(beside(&a.out)),
            Command::Synth(a) => Some(a.out.out.join(WARNINGS_CSV)),
            Command::Import(a) => Some(a.out.join(WARNINGS_CSV)),
            Command::Extract(a) => Some(a.out.out.join(WARNINGS_CSV)),
            Command::Merge(a) => Some(a.out.out.join(WARNINGS_CSV)),
            Command::Roc(a) => Some(a.out.join(WARNINGS_CSV)),
            Command::Simulate(a) => Some(a.out.out.join(WARNINGS_CSV)),
            Command::Replay(a) => Some(a.out.out.join(WARNINGS_CSV)),
            Command::Alarms(a) => Some(a.out.out.join(WARNINGS_CSV)),
            Command::Run(a) => Some(a.out.out.join(WARNINGS_CSV)),
        }
    }
}

impl Command {
    /// The warnings list of a command that does not replace a folder as a whole (`validate --warnings FILE`,
    /// `calibrate`'s `FILE.warnings.csv`, `roc`'s `DIR/warnings.csv`), and whether `--replace` was given: such a
    /// file is checked before the command runs ([`check_own_warnings_file`]) and rewritten after it finished
    /// (header-only after a clean run). The folder outputs' `DIR/warnings.csv` is inside the set they replace.
    pub fn own_warnings_file(&self) -> Option<(PathBuf, bool)> {
        match self {
            Command::Validate(a) => a.warnings.clone().map(|f| (f, a.replace)),
            Command::Calibrate(a) => self.warnings_file().map(|f| (f, a.replace)),
            Command::Roc(a) => self.warnings_file().map(|f| (f, a.replace)),
            _ => None,
        }
    }
}

/// Whether `bytes` are a warnings list ndrisk wrote ([`crate::warnings::warnings_csv`]: its header line).
pub fn is_warnings_list(bytes: &[u8]) -> bool {
    let header = b"file,channel,row,message";
    bytes.starts_with(header) && matches!(bytes.get(header.len()), Some(b'\n') | Some(b'\r'))
}

/// Refuses, before the command runs (exit 2), a warnings list it would overwrite and did not write: `validate
/// --warnings FILE` inside LOGS (it would be read as part of the logs, or replace one: a trip's `ego.csv`), and a
/// file that exists and is not an ndrisk warnings list (`notes.txt`), or — for `roc` — a `DIR/warnings.csv` of
/// another command's output set (extract's list when DIR is an events folder), unless `--replace`.
pub fn check_own_warnings_file(cmd: &Command) -> anyhow::Result<()> {
    let Some((file, replace)) = cmd.own_warnings_file() else { return Ok(()) };
    if let Command::Validate(a) = cmd
        && inside(&file, &a.logs)
    {
        return Err(commands::UsageError(format!(
            "--warnings {} is inside LOGS {}: it would overwrite or be read as part of the logs; choose a file \
             outside LOGS",
            file.display(),
            a.logs.display()
        ))
        .into());
    }
    let meta = match std::fs::symlink_metadata(&file) {
        Ok(m) => m,
        Err(_) => return Ok(()),
    };
    if meta.is_dir() {
        return Err(commands::UsageError(format!("{} is a folder, not a warnings list", file.display())).into());
    }
    let bytes = std::fs::read(&file).unwrap_or_default();
    let why = if !is_warnings_list(&bytes) {
        Some("is not an ndrisk warnings list (its first line is not `file,channel,row,message`)".to_string())
    } else if let Command::Roc(a) = cmd
        && let Some(m) = crate::output_set::Marker::read(&a.out)
    {
        Some(format!("belongs to the output of `ndrisk {}` in {} ({})", m.command, a.out.display(), m.what))
    } else {
        None
    };
    match why {
        None => Ok(()),
        Some(why) if replace => {
            crate::progress::tell!("--replace: {} will be overwritten (it {why})", file.display());
            Ok(())
        }
        Some(why) => Err(commands::UsageError(format!(
            "{} exists and {why}; it is not overwritten: choose another path, or pass --replace",
            file.display()
        ))
        .into()),
    }
}

/// Whether `file` (which may not exist yet) is `dir` or inside it, comparing canonical paths.
fn inside(file: &Path, dir: &Path) -> bool {
    let Ok(d) = std::fs::canonicalize(dir) else { return false };
    crate::output_set::canonical_lenient(file).is_some_and(|f| f.starts_with(&d))
}

/// File name of the full warning list beside a folder output.
pub use crate::output_set::WARNINGS_CSV;

/// Parse the arguments, run, print errors and warnings, return the exit code.
pub fn main_exit_code() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { ExitKind::Usage.code() } else { ExitKind::Finished.code() });
        }
    };
    crate::progress::set_quiet(cli.quiet);
    let list = cli.command.warnings_file();
    let own = cli.command.own_warnings_file().is_some();
    let always = matches!(cli.command, Command::Validate(_));
    let result = run(cli);
    let warnings: &[Warning] = match &result {
        Ok(Outcome::Warnings(w)) | Err(CliError::Failed { warnings: w, .. }) => w,
        _ => &[],
    };
    let list = match (own, &result) {
        // A warnings list of its own (validate, calibrate, roc) belongs to the files the command published: it
        // is rewritten after a run that finished — header-only after a clean one, so no older run's rows
        // remain (validate always writes the FILE it was given; calibrate and roc write it when there are
        // warnings or an older list is there) — and left with the old outputs when the command failed.
        (true, Ok(_)) => {
            list.filter(|f| !warnings.is_empty() || always || f.exists()).and_then(|f| write_warnings(&f, warnings))
        }
        (true, Err(_)) => None,
        (false, _) => list.filter(|_| !warnings.is_empty()).and_then(|f| write_warnings(&f, warnings)),
    };
    if !warnings.is_empty() && !crate::progress::quiet() {
        for line in crate::warnings::grouped_warnings(warnings, list.as_deref()) {
            eprintln!("{}", crate::progress::unstaged(&line));
        }
    }
    match result {
        Ok(o) => ExitCode::from(exit::outcome_kind(&o).code()),
        Err(e) => {
            // An error may name a file in a staging folder: it is named by its final path.
            eprintln!("error: {}", crate::progress::unstaged(&e.to_string()));
            ExitCode::from(e.exit_code())
        }
    }
}

/// Writes every warning to `file` ([`crate::warnings::warnings_csv`]) when its folder exists (it does not when the
/// command failed before publishing); returns the path to name in the terminal summary.
fn write_warnings(file: &Path, warnings: &[Warning]) -> Option<String> {
    if !crate::atomic::parent_dir(file).is_dir() {
        return None;
    }
    let text = crate::progress::unstaged(&crate::warnings::warnings_csv(warnings));
    match crate::atomic::write_file(file, text.as_bytes()) {
        Ok(()) => Some(file.display().to_string()),
        Err(e) => {
            eprintln!("error: cannot write the warning list {}: {e}", file.display());
            None
        }
    }
}

/// Build the context, check the input paths and dispatch; every error is classified here
/// ([`CliError::from_error`]).
pub fn run(cli: Cli) -> Result<Outcome, CliError> {
    let config = match &cli.config {
        Some(p) => PipelineConfig::load(p).map_err(|e| CliError::from_error(e.into()))?,
        None => PipelineConfig::default(),
    };
    check_own_warnings_file(&cli.command).map_err(CliError::from_error)?;
    let jobs = cli.jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(1);
    let ctx = Ctx { jobs, verbose: cli.verbose, strict: cli.strict, config };
    // A local pool so that `--jobs` is honoured and the global pool is untouched (tests run commands in-process).
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().map_err(|e| CliError::from_error(e.into()))?;
    pool.install(|| match cli.command {
        Command::Synth(a) => commands::synth::run(&ctx, a),
        Command::Import(a) => commands::import::run(&ctx, a),
        Command::Validate(a) => commands::validate::run(&ctx, a),
        Command::Extract(a) => commands::extract::run(&ctx, a),
        Command::Merge(a) => commands::merge::run(&ctx, a),
        Command::Calibrate(a) => commands::calibrate::run(&ctx, a),
        Command::Roc(a) => commands::roc::run(&ctx, a),
        Command::Simulate(a) => commands::simulate::run(&ctx, a),
        Command::Replay(a) => commands::replay::run(&ctx, a),
        Command::Alarms(a) => commands::alarms::run(&ctx, a),
        Command::Run(a) => commands::run::run(&ctx, a),
    })
    .map_err(CliError::from_error)
}
