//! `ndrisk merge DIR... --out DIR`: combines the folders of `ndrisk extract --shard I/N` (all N of them) into the
//! event set an unsharded `extract` of the same LOGS writes, byte for byte ([`crate::event_set::merge()`];
//! docs/scale.md "Merge").

use super::Ctx;
use super::event_set::print_summary;
use crate::event_set::{self, MergeRequest};
use crate::progress::{say, tell};
use crate::warnings::Outcome;
use std::path::PathBuf;

/// Arguments of `ndrisk merge`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The folders written by `ndrisk extract --shard I/N`, one per shard (any order).
    #[arg(required = true, num_args = 1.., value_name = "DIR", value_parser = super::args::existing)]
    pub dirs: Vec<PathBuf>,
    /// `--out DIR` and `--replace`.
    #[command(flatten)]
    pub out: super::args::FolderOut,
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let started = std::time::Instant::now();
    let req = MergeRequest { dirs: args.dirs, out: args.out.out, replace: args.out.replace };
    let r = event_set::merge(&req, &ctx.config, ctx.strict)?;
    for n in &r.notes {
        tell!("{n}");
    }
    let shards: Vec<String> = r.shards.iter().map(|(d, s)| format!("{} ({s})", d.display())).collect();
    say!("merged {} shard(s) of {}: {}", r.shards.len(), r.logs, shards.join(", "));
    print_summary(&r.summary, &req.out, true);
    let secs = started.elapsed().as_secs_f64().max(1e-9);
    say!(
        "merge: {} events, {} series rows in {secs:.2} s ({:.2} s per million series rows)",
        r.summary.events,
        r.series_rows,
        secs / (r.series_rows.max(1) as f64 / 1e6)
    );
    Ok(event_set::outcome(&r.summary))
}
