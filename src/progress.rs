//! Progress bars for long work: shown on a terminal, hidden when stderr is not a TTY or `CI` is set.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// Whether progress should be drawn.
pub fn enabled() -> bool {
    std::env::var_os("CI").is_none() && std::io::stderr().is_terminal()
}

/// A bar of `len` steps labelled `what` (hidden when [`enabled`] is false).
pub fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if enabled() {
        if let Ok(style) = ProgressStyle::with_template("{msg:>10} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}")
        {
            pb.set_style(style.progress_chars("=> "));
        }
        pb.set_message(what.to_string());
    } else {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb
}
