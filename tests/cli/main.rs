//! End-to-end CLI tests: one test binary (`cargo test --test cli`), one module per command.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

mod calibrate;
mod extract;
mod import;
mod replay;
mod run;
mod synth;
mod validate;

/// Where the real development data lives: `NDRISK_REAL_DATA`, else `../shared/data/real` beside the repository
/// (the layout of developer machines and CI), else `/work/shared/data/real`.
pub fn real_data_root() -> std::path::PathBuf {
    if let Some(p) = std::env::var_os("NDRISK_REAL_DATA") {
        return p.into();
    }
    let beside = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/real");
    if beside.is_dir() { beside } else { std::path::PathBuf::from("/work/shared/data/real") }
}
