//! The layer rules of docs/architecture.md "Layers", checked on the source tree:
//!
//! 1. **Which folder may name which.** Every top-level module of `src/` (a folder or a file) names other
//!    top-level modules (`crate::X`) only as [`MAY_USE`] allows: nothing but `cli` names `commands`, nothing
//!    names `cli`, no library folder names `report`, the science folders do not name the event set's files
//!    (`event_set`) or the formats they do not read.
//! 2. **A stage's internals stay inside it.** A path `crate::X::m::…` into another folder X names only the
//!    modules X offers to the others ([`CONTRACTS`]); everything else is reached through X's root re-exports.
//! 3. **The file system is written by the writers only.** Creating, writing, renaming, linking or removing files
//!    (`fs::write`, `File::create`, `OpenOptions`, `create_dir`, `rename`, `hard_link`, `remove_*`, …) happens in
//!    [`WRITERS`] alone; every other module writes through `crate::atomic` (an atomic file) or
//!    `crate::output_set` (a whole output set).
//!
//! Comments and test code (a `#[cfg(test)]` item to the end of its file, `tests.rs`, `*_tests.rs`,
//! `test_util.rs`) are not checked. [`planted_violations_are_found`] plants one breach of each rule in a scratch
//! tree and checks that each is reported.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Top-level module → the top-level modules it may name. `*` = any but the ones listed with `!`.
const MAY_USE: &[(&str, &[&str])] = &[
    ("atomic", &[]),
    ("format", &[]),
    ("error", &["format"]),
    ("progress", &[]),
    ("stats", &["error", "format"]),
    ("output_set", &["atomic", "error", "format"]),
    ("ingest", &["atomic", "error", "format", "stats"]),
    ("warnings", &["ingest", "format"]),
    ("import", &["ingest", "atomic", "error", "format", "stats"]),
    ("events", &["ingest", "stats", "error", "format"]),
    ("synth", &["events", "ingest", "calibrate", "stats", "error", "format", "atomic", "config"]),
    ("calibrate", &["events", "event_set", "stats", "error", "format", "atomic", "config"]),
    ("roc", &["calibrate", "events", "stats", "error", "format", "atomic"]),
    ("replay", &["events", "stats", "error", "format", "atomic", "progress"]),
    (
        "event_set",
        &["events", "ingest", "output_set", "config", "stats", "atomic", "error", "format", "warnings", "progress"],
    ),
    (
        "alarms",
        &[
            "events",
            "ingest",
            "event_set",
            "roc",
            "stats",
            "config",
            "atomic",
            "error",
            "format",
            "warnings",
            "progress",
        ],
    ),
    ("config", &["*", "!commands", "!cli", "!report", "!event_set", "!output_set", "!alarms"]),
    ("report", &["*", "!commands", "!cli"]),
    ("schema", &["*", "!commands", "!cli"]),
    ("commands", &["*", "!cli"]),
    ("cli", &["*"]),
    ("lib", &["*"]),
    ("main", &["*"]),
];

/// Folder → the submodules it offers to the other folders (`crate::X::m`); the rest is reached through the
/// folder's root.
const CONTRACTS: &[(&str, &[&str])] = &[
    ("ingest", &["discover", "drivers", "error", "limits", "mapping", "mcap", "search", "trip", "validate", "csv"]),
    ("import", &["comma2k19", "commonroad", "highd", "openacc"]),
    ("events", &["model", "extract", "label"]),
    ("stats", &["bootstrap", "cluster", "mixed", "ols", "quantile", "roc"]),
    ("calibrate", &["drivers", "provenance", "stage"]),
    ("roc", &["cases", "compare", "cut_in", "delong", "folds", "personal", "stage"]),
    ("replay", &["driver", "scene", "sim", "simulate", "stage", "summary", "system"]),
    (
        "event_set",
        &["shard", "tables", "series_file", "parquet_io", "spill", "extract", "merge", "publish", "files", "ordinary"],
    ),
    ("report", &["alarm_plots", "html", "plots", "driver_plots", "replay_plots", "series_plot", "sim_plots", "run"]),
    ("alarms", &["count"]),
    ("synth", &["drivers", "truth"]),
    ("output_set", &[]),
    ("config", &["validate"]),
    (
        "commands",
        &["args", "calibrate", "extract", "import", "merge", "replay", "roc", "run", "simulate", "synth", "validate"],
    ),
];

/// The modules that may write to the file system themselves (paths under `src/`; a folder ends in `/`).
const WRITERS: &[&str] = &[
    "atomic.rs",
    "output_set/",
    "event_set/tables.rs",
    "event_set/series_file.rs",
    "event_set/spill.rs",
    "ingest/csv/mod.rs",
    "ingest/mcap/mod.rs",
];

/// Calls that create, change or remove files and folders.
const FS_WRITES: &[&str] = &[
    "fs::write",
    "File::create",
    "OpenOptions",
    "create_dir",
    "fs::rename",
    "fs::copy",
    "hard_link",
    "remove_file",
    "remove_dir",
    "set_permissions",
    "symlink(",
];

/// One breach: file (relative to `src/`), line, what.
type Breach = (String, usize, String);

fn is_test_file(rel: &str) -> bool {
    let name = rel.rsplit('/').next().unwrap_or(rel);
    name == "tests.rs" || name.ends_with("_tests.rs") || name == "test_util.rs"
}

/// The code of a file without comments and without its test items (`#[cfg(test)]` to the end of the file: the
/// tree keeps tests last).
fn code_of(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if t.starts_with("#[cfg(test)]") {
            break;
        }
        if t.starts_with("//") {
            continue;
        }
        let code = match line.find("//") {
            Some(k) if !line[..k].contains('"') => &line[..k],
            _ => line,
        };
        out.push((i + 1, code.to_string()));
    }
    out
}

fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            rs_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The submodules of folder `top` under `src` (its `.rs` files and folders).
fn submodules(src: &Path, top: &str) -> Vec<String> {
    let Ok(rd) = std::fs::read_dir(src.join(top)) else { return Vec::new() };
    rd.flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let p = e.path();
            if p.is_dir() { Some(name) } else { name.strip_suffix(".rs").filter(|n| *n != "mod").map(str::to_string) }
        })
        .collect()
}

fn allowed(from: &str, to: &str) -> bool {
    let Some((_, list)) = MAY_USE.iter().find(|(m, _)| *m == from) else { return false };
    if list.contains(&to) {
        return true;
    }
    list.contains(&"*") && !list.iter().any(|x| x.strip_prefix('!') == Some(to))
}

/// Every breach of the three rules in the tree `src`.
fn check(src: &Path) -> Vec<Breach> {
    let mut files = Vec::new();
    rs_files(src, &mut files);
    files.sort();
    let mut subs: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut breaches = Vec::new();
    for f in files {
        let rel = f.strip_prefix(src).unwrap_or(&f).to_string_lossy().replace('\\', "/");
        if is_test_file(&rel) {
            continue;
        }
        let top = rel.split('/').next().unwrap_or("").trim_end_matches(".rs").to_string();
        let text = std::fs::read_to_string(&f).unwrap_or_default();
        let writer = WRITERS.iter().any(|w| if w.ends_with('/') { rel.starts_with(w) } else { rel == *w });
        for (line, code) in code_of(&text) {
            let mut rest = code.as_str();
            while let Some(k) = rest.find("crate::") {
                rest = &rest[k + "crate::".len()..];
                let path: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':').collect();
                let mut parts = path.split("::").filter(|s| !s.is_empty());
                let Some(to) = parts.next() else { continue };
                if to == top {
                    continue;
                }
                if !allowed(&top, to) {
                    breaches.push((rel.clone(), line, format!("{top} names crate::{to} (not in MAY_USE)")));
                    continue;
                }
                if let Some(m) = parts.next() {
                    let known = subs.entry(to.to_string()).or_insert_with(|| submodules(src, to));
                    let offered = CONTRACTS.iter().find(|(x, _)| *x == to).map(|(_, l)| *l).unwrap_or(&[]);
                    if known.iter().any(|s| s == m) && !offered.contains(&m) && !matches!(top.as_str(), "lib") {
                        breaches.push((
                            rel.clone(),
                            line,
                            format!("{top} reaches into crate::{to}::{m} (not a contract)"),
                        ));
                    }
                }
            }
            if !writer && let Some(call) = FS_WRITES.iter().find(|c| code.contains(**c)) {
                breaches.push((rel.clone(), line, format!("{call} outside the writers")));
            }
        }
    }
    breaches
}

fn show(b: &[Breach]) -> String {
    b.iter().map(|(f, l, w)| format!("src/{f}:{l}: {w}")).collect::<Vec<_>>().join("\n")
}

#[test]
fn the_tree_keeps_its_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let b = check(&src);
    assert!(b.is_empty(), "layer rules broken (docs/architecture.md \"Layers\"):\n{}", show(&b));
    // Every top-level module of src/ has a row: a new one must be placed in the layers.
    let mut tops: Vec<String> = std::fs::read_dir(&src)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    tops.sort();
    for t in &tops {
        assert!(MAY_USE.iter().any(|(m, _)| m == t), "src/{t} has no row in MAY_USE");
    }
}

#[test]
fn planted_violations_are_found() {
    let d = tempfile::tempdir().unwrap();
    let src = d.path();
    let write = |rel: &str, text: &str| {
        let p = src.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    };
    write("events/mod.rs", "pub mod onset;\n");
    write("events/onset.rs", "use crate::commands::Ctx;\n// crate::report in a comment is fine\n");
    write("roc/mod.rs", "pub mod curves;\n");
    write("roc/curves.rs", "pub fn x() {}\n");
    write("report/mod.rs", "use crate::roc::curves::x;\nuse crate::roc::RocSummary;\n");
    write(
        "replay/stage.rs",
        "fn w() { let _ = std::fs::write(\"a\", b\"b\"); }\n#[cfg(test)]\nmod t { fn f() { std::fs::write(\"x\", \"y\").unwrap(); } }\n",
    );
    write("event_set/tables.rs", "fn w() { let _ = std::fs::File::create(\"a\"); }\n");
    let b = check(src);
    let found: Vec<(&str, &str)> = b.iter().map(|(f, _, w)| (f.as_str(), w.as_str())).collect();
    assert_eq!(
        found,
        [
            ("events/onset.rs", "events names crate::commands (not in MAY_USE)"),
            ("replay/stage.rs", "fs::write outside the writers"),
            ("report/mod.rs", "report reaches into crate::roc::curves (not a contract)"),
        ],
        "{}",
        show(&b)
    );
}
