//! What a command prints besides its errors: progress bars for long work (shown on a terminal, hidden when
//! stderr is not a TTY or `CI` is set), and the `-q` switch that silences everything but errors ([`say!`] for
//! results on stdout, [`tell!`] for notes on stderr).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};

static QUIET: AtomicBool = AtomicBool::new(false);

/// Silences [`say!`], [`tell!`], warnings and progress bars for the rest of the process (`-q`).
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// Whether `-q` was given.
pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// `println!` unless `-q`: what a command wrote and its headline.
macro_rules! say {
    ($($arg:tt)*) => {
        if !$crate::progress::quiet() {
            println!($($arg)*);
        }
    };
}
pub(crate) use say;

/// `eprintln!` unless `-q`: notes and warnings on stderr.
macro_rules! tell {
    ($($arg:tt)*) => {
        if !$crate::progress::quiet() {
            eprintln!($($arg)*);
        }
    };
}
pub(crate) use tell;

/// Whether progress should be drawn.
pub fn enabled() -> bool {
    !quiet() && std::env::var_os("CI").is_none() && std::io::stderr().is_terminal()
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
