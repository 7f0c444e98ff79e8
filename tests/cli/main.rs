//! End-to-end CLI tests: one test binary (`cargo test --test cli`), one module per command.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

mod calibrate;
mod extract;
mod import;
mod replay;
mod run;
mod synth;
mod validate;
