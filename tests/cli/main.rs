//! End-to-end CLI tests: one test binary (`cargo test --test cli`), one module per command.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

mod alarms;
mod architecture;
mod calibrate;
mod default_output;
mod drivers;
mod exit_codes;
mod extract;
mod foreign;
mod hostile;
mod import;
mod import_traj;
mod messages;
mod output_sets;
mod ownership;
mod replay;
mod roc;
mod run;
mod scale;
mod schemas;
mod synth;
mod validate;

/// Where the real development data lives: `NDRISK_REAL_DATA`, else `../shared/data/real` beside the repository
/// (the layout of developer machines and CI). Tests that need it are `#[ignore]`d and named `real_data_*`.
pub fn real_data_root() -> std::path::PathBuf {
    match std::env::var_os("NDRISK_REAL_DATA") {
        Some(p) => p.into(),
        None => std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/real"),
    }
}

// Helpers shared by the command modules.

/// Run the `ndrisk` binary with progress bars off (`CI` set).
pub fn ndrisk(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ndrisk"))
        .args(args)
        .env("CI", "1")
        .output()
        .unwrap_or_else(|e| panic!("cannot run ndrisk: {e}"))
}

/// Like [`ndrisk`], with `SOURCE_DATE_EPOCH` fixed so provenance timestamps are reproducible.
pub fn ndrisk_reproducible(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ndrisk"))
        .args(args)
        .env("CI", "1")
        .env("SOURCE_DATE_EPOCH", "1700000000")
        .output()
        .unwrap_or_else(|e| panic!("cannot run ndrisk: {e}"))
}

/// A path as an argument string.
pub fn s(p: &std::path::Path) -> String {
    p.display().to_string()
}

/// Assert the exact exit code `code` of a command (0 success, 1 error, 2 usage, 3 finished with warnings; README
/// "Exit codes"), printing its stderr otherwise.
pub fn exit(out: &std::process::Output, code: i32, what: &str) {
    assert_eq!(
        out.status.code(),
        Some(code),
        "{what}: exit {:?}, expected {code}:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The repository root.
pub fn repo() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every file under `dir` (relative path → bytes).
pub fn snap(dir: &std::path::Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    fn walk(root: &std::path::Path, dir: &std::path::Path, out: &mut std::collections::BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(p.strip_prefix(root).unwrap().display().to_string(), std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = std::collections::BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}
