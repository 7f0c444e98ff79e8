//! `ndrisk extract LOGS --out DIR [--labels FILE]`: the event set (docs/events.md §8) of every trip under LOGS,
//! made by [`crate::event_set::extract()`]; this file parses the arguments and prints the summary and the
//! throughput.

use super::Ctx;
use super::event_set::print_summary;
use crate::event_set::shard::ShardSpec;
use crate::event_set::{ExtractReport, ExtractRequest, shard};
use crate::progress::{say, tell};
use crate::warnings::Outcome;
use std::path::{Path, PathBuf};

/// Arguments of `ndrisk extract`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A folder searched recursively for trips (CSV folders and .mcap files), or one trip.
    #[arg(value_parser = super::args::existing)]
    pub logs: PathBuf,
    /// `--out DIR` and `--replace`.
    #[command(flatten)]
    pub out: super::args::FolderOut,
    /// `--labels`, `--mapping`, `--drivers`.
    #[command(flatten)]
    pub inputs: super::args::ExtractInputs,
    /// Process only shard I of N (0 <= I < N) of the trips under LOGS; combine the N folders with `ndrisk merge`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<ShardSpec>,
    /// Redo the extraction even when DIR/manifest.json shows it is up to date.
    #[arg(long)]
    pub force: bool,
}

/// Prints the summary, and unless up to date the throughput (and with `-v` the timing).
pub(crate) fn print_report(ctx: &Ctx, r: &ExtractReport, out: &Path) {
    for n in &r.notes {
        tell!("{n}");
    }
    print_results(ctx, r, out);
}

/// [`print_report`] without the notes (`run` prints them in order with its own).
pub(crate) fn print_results(ctx: &Ctx, r: &ExtractReport, out: &Path) {
    let summary = &r.summary;
    if let Some(u) = r.up_to_date {
        say!(
            "up to date: {} matches the {} trip(s) of shard {}, the settings and the tool; nothing redone \
             (--force redoes it)",
            out.join(shard::MANIFEST_JSON).display(),
            u.trips,
            r.shard
        );
        if let Some((now, before)) = u.listing_updated {
            say!("  trips under LOGS: {now} (was {before}); listing updated");
        }
        print_summary(summary, out, false);
        return;
    }
    let secs = r.total_s.max(1e-9);
    if ctx.verbose > 0 {
        tell!(
            "timing: read + extract {:.2} s ({} threads), merge + write {:.2} s (one thread)",
            r.extracted_s,
            ctx.jobs,
            secs - r.extracted_s
        );
    }
    print_summary(summary, out, true);
    if let Some(line) = r.why_none_dangerous() {
        say!("{line}");
    }
    say!(
        "throughput: {:.0} samples/s, {:.1} MB/s ({} samples, {:.1} MB in {:.2} s, {} threads{})",
        summary.samples as f64 / secs,
        r.bytes as f64 / 1e6 / secs,
        summary.samples,
        r.bytes as f64 / 1e6,
        secs,
        ctx.jobs,
        if r.shard == ShardSpec::WHOLE { String::new() } else { format!(", shard {}", r.shard) }
    );
}

impl Args {
    /// The library's request for these arguments.
    pub fn request(&self) -> ExtractRequest {
        ExtractRequest {
            logs: self.logs.clone(),
            out: self.out.out.clone(),
            replace: self.out.replace,
            labels: self.inputs.labels.clone(),
            mapping: self.inputs.mapping.clone(),
            shard: self.shard.unwrap_or(ShardSpec::WHOLE),
            force: self.force,
            drivers: self.inputs.drivers.clone(),
        }
    }
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let r = crate::event_set::extract(&args.request(), &ctx.config, ctx.strict)?;
    print_report(ctx, &r, &args.out.out);
    Ok(crate::event_set::outcome(&r.summary))
}
