//! `ndrisk validate LOGS`: reads every trip under LOGS and lists every problem with file, channel and row.
//!
//! Exit 0 when all trips are clean, 3 when some have problems (all trips are still checked), 1 with
//! `--strict` at the first trip (in path order) that has a problem.

use crate::cli::Ctx;
use crate::error::Outcome;
use crate::ingest::{Problem, validate::check_source_noted};
use rayon::prelude::*;
use std::path::PathBuf;

/// Arguments of `ndrisk validate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A folder searched recursively for trips (CSV folders and .mcap files), or one trip.
    pub logs: PathBuf,
    /// Mapping TOML for foreign column/topic names and units (data-schema/mapping.schema.json), or a shipped
    /// preset `preset:autoware` / `preset:osi` (docs/mcap.md).
    #[arg(long)]
    pub mapping: Option<PathBuf>,
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let limits = &ctx.config.ingest.limits;
    let (mapping, sources, skipped) = super::mapping_and_trips(&args.logs, args.mapping.as_deref(), limits)?;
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
        println!("validated {} trip(s): all clean", sources.len());
        return Ok(Outcome::Success);
    }
    let (results, notes): (Vec<Vec<Problem>>, Vec<Option<String>>) = sources.par_iter().map(check).unzip();
    bar.finish_and_clear();
    let bad = results.iter().filter(|p| !p.is_empty()).count();
    let n_problems: usize = results.iter().map(Vec::len).sum();
    for ((src, ps), note) in sources.iter().zip(&results).zip(&notes) {
        let status = if ps.is_empty() { "ok".to_string() } else { format!("{} problem(s)", ps.len()) };
        match note {
            Some(n) => println!("{}: {status}; {n}", src.display_name()),
            None => println!("{}: {status}", src.display_name()),
        }
        for p in ps {
            println!("  {p}");
        }
    }
    println!(
        "validated {} trip(s): {} clean, {bad} with problems ({n_problems} problem(s))",
        sources.len(),
        sources.len() - bad
    );
    // Problems are listed above (stdout); the warnings name the trips that have them (stderr, exit 3).
    for line in &skipped {
        println!("not searched: {line}");
    }
    let mut warnings = skipped;
    warnings.extend(
        sources
            .iter()
            .zip(&results)
            .filter(|(_, ps)| !ps.is_empty())
            .map(|(s, ps)| format!("{}: {} problem(s), first: {}", s.display_name(), ps.len(), ps[0])),
    );
    Ok(Outcome::from_warnings(warnings))
}
