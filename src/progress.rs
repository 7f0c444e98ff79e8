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

/// `println!` unless `-q`: what a command wrote and its headline (staging paths named by their final path:
/// [`unstaged`]).
macro_rules! say {
    ($($arg:tt)*) => {
        if !$crate::progress::quiet() {
            println!("{}", $crate::progress::unstaged(&format!($($arg)*)));
        }
    };
}
pub(crate) use say;

/// `eprintln!` unless `-q`: notes and warnings on stderr (staging paths named by their final path:
/// [`unstaged`]).
macro_rules! tell {
    ($($arg:tt)*) => {
        if !$crate::progress::quiet() {
            eprintln!("{}", $crate::progress::unstaged(&format!($($arg)*)));
        }
    };
}
pub(crate) use tell;

/// `text` with every staging name of an output set (`.NAME.staging-<pid>`, docs/reliability.md "Output sets":
/// the folder or file a writer fills before it publishes it as `NAME`) replaced by `NAME`, so a message names
/// the path the user gave and will find (`small/.ev.staging-27974/series.parquet` → `small/ev/series.parquet`),
/// never the staging folder. Every line ndrisk prints goes through it ([`say!`], [`tell!`], errors and warnings).
pub fn unstaged(text: &str) -> String {
    const MARK: &str = ".staging-";
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(MARK) {
        let (before, after) = (&rest[..i], &rest[i + MARK.len()..]);
        let digits = after.bytes().take_while(u8::is_ascii_digit).count();
        // The name starts after the last separator before the mark and must begin with a dot.
        let start = before.rfind(|c: char| c == '/' || c == '\\' || c.is_whitespace() || "`'\"(".contains(c));
        let name_at = start.map_or(0, |s| s + before[s..].chars().next().map_or(1, char::len_utf8));
        let name = &before[name_at..];
        if digits > 0 && name.len() > 1 && name.starts_with('.') {
            out.push_str(&before[..name_at]);
            out.push_str(&name[1..]);
            rest = &after[digits..];
        } else {
            out.push_str(&rest[..i + MARK.len()]);
            rest = after;
        }
    }
    out.push_str(rest);
    out
}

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

#[cfg(test)]
mod tests {
    #[test]
    fn staging_names_become_the_final_names() {
        for (from, to) in [
            (
                "cannot write small/.ev.staging-27974/series.parquet: No space",
                "cannot write small/ev/series.parquet: No space",
            ),
            ("replacing ./.runint.staging-27646/events", "replacing ./runint/events"),
            (".out.staging-1/x and `/a/.cal.toml.staging-12`", "out/x and `/a/cal.toml`"),
            ("a.staging-1 b/.c.staging-x .staging-3", "a.staging-1 b/.c.staging-x .staging-3"),
        ] {
            assert_eq!(super::unstaged(from), to);
        }
    }
}
