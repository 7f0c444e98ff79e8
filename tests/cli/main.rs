//! End-to-end CLI tests: one test binary (`cargo test --test cli`), one module per command.

mod calibrate;
mod extract;
mod import;
mod replay;
mod run;
mod synth;
mod validate;
