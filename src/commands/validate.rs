//! `ndrisk validate LOGS`: reads every trip under LOGS and lists every problem with file, channel and row.
//!
//! Exit 0 when all trips are clean, 3 when some have problems (all trips are still checked), 1 with
//! `--strict` at the first trip (in path order) that has a problem.

use crate::commands::Ctx;
use crate::ingest::{Problem, validate::check_source_noted};
use crate::progress::say;
use crate::warnings::{Outcome, Warning};
use rayon::prelude::*;
use std::path::PathBuf;

/// Arguments of `ndrisk validate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A folder searched recursively for trips (CSV folders and .mcap files), or one trip.
    #[arg(value_parser = super::args::existing)]
    pub logs: PathBuf,
    /// Mapping TOML for foreign column/topic names and units (data-schema/mapping.schema.json), or a shipped
    /// preset `preset:autoware` / `preset:osi` (docs/mcap.md).
    #[arg(long, value_parser = super::args::mapping)]
    pub mapping: Option<PathBuf>,
    /// Write every problem to FILE as CSV (`file,channel,row,message`; rows are data rows from 1).
    /// FILE must be outside LOGS; an existing FILE that is not an ndrisk warnings list is refused unless
    /// --replace.
    #[arg(long, value_name = "FILE")]
    pub warnings: Option<PathBuf>,
    /// Overwrite a --warnings FILE that is not an ndrisk warnings list.
    #[arg(long, requires = "warnings")]
    pub replace: bool,
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let limits = &ctx.config.ingest.limits;
    let (mapping, sources, skipped) =
        crate::ingest::search::mapping_and_trips(&args.logs, args.mapping.as_deref(), limits)?;
    let settings = &ctx.config.ingest.validate;
    let bar = crate::progress::bar(sources.len() as u64, "validate");
    let check = |s: &crate::ingest::TripSource| {
        let ps = check_source_noted(s, mapping.as_ref(), settings, limits);
        bar.inc(1);
        ps
    };
    if ctx.strict {
        if let Some(first) = skipped.first() {
            anyhow::bail!("--strict: {first}");
        }
        let first = sources.par_iter().find_map_first(|s| {
            let (ps, _) = check(s);
            (!ps.is_empty()).then(|| (s.display_name(), ps))
        });
        bar.finish_and_clear();
        if let Some((name, ps)) = first {
            let lines: Vec<String> = ps.iter().map(Problem::to_string).collect();
            anyhow::bail!("--strict: trip {name} has {} problem(s):\n  {}", ps.len(), lines.join("\n  "));
        }
        say!("validated {} trip(s): all clean", sources.len());
        return Ok(Outcome::Success);
    }
    let (results, notes): (Vec<Vec<Problem>>, Vec<Option<String>>) = sources.par_iter().map(check).unzip();
    bar.finish_and_clear();
    let bad = results.iter().filter(|p| !p.is_empty()).count();
    let n_problems: usize = results.iter().map(Vec::len).sum();
    for ((src, ps), note) in sources.iter().zip(&results).zip(&notes) {
        let status = if ps.is_empty() { "ok".to_string() } else { format!("{} problem(s)", ps.len()) };
        match note {
            Some(n) => say!("{}: {status}; {n}", src.display_name()),
            None => say!("{}: {status}", src.display_name()),
        }
        for p in ps {
            say!("  {p}");
        }
    }
    say!(
        "validated {} trip(s): {} clean, {bad} with problems ({n_problems} problem(s))",
        sources.len(),
        sources.len() - bad
    );
    // Problems are listed above (stdout); the warnings are every problem, grouped by kind on stderr and listed in
    // full in `--warnings FILE` (exit 3).
    let mut warnings: Vec<Warning> = skipped.into_iter().map(Warning::from).collect();
    warnings.extend(results.iter().flatten().map(Warning::from));
    Ok(Outcome::from_warnings(warnings))
}
