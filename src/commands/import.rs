//! `ndrisk import` (placeholder until its issue lands).

use crate::cli::Ctx;
use crate::error::Outcome;

/// Arguments of `ndrisk import`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Run the command.
pub fn run(_ctx: &Ctx, _args: Args) -> anyhow::Result<Outcome> {
    anyhow::bail!("`ndrisk import` is not implemented yet")
}
