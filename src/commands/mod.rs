//! One file per subcommand; each exposes `Args` (clap) and `run(ctx, args) -> Result<Outcome>`.
//! Commands wire library stages to files; the science lives in the library modules.

pub mod calibrate;
pub mod extract;
pub mod import;
pub mod replay;
pub mod roc;
pub mod run;
pub mod simulate;
pub mod synth;
pub mod validate;
