//! `ndrisk run` (placeholder until its issue lands).

use crate::cli::Ctx;
use crate::error::Outcome;

/// Arguments of `ndrisk run`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Run the command.
pub fn run(_ctx: &Ctx, _args: Args) -> anyhow::Result<Outcome> {
    anyhow::bail!("`ndrisk run` is not implemented yet")
}
