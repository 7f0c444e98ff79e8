//! `ndrisk` binary: parse, run, map the outcome to an exit code. Everything else lives in the library.

use std::process::ExitCode;

/// mimalloc instead of the system allocator: per-trip column buffers are reused instead of being returned to the
/// kernel and faulted in again (a fifth of CSV ingest time went to page faults; docs/performance.md).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    ndrisk::cli::main_exit_code()
}
