//! Finding trips under a folder: a folder holding `ego.csv` (or the ego file a mapping names, `[ego] file`) is a
//! CSV trip (not searched further), every other `*.mcap` file is an MCAP trip. Recursive, sorted by path, so the order is the same on every
//! machine.

use super::error::LogError;
use std::path::{Path, PathBuf};

/// Where one trip is stored.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum TripSource {
    /// A folder with `ego.csv`, `targets.csv`, … .
    CsvDir(PathBuf),
    /// One `.mcap` file.
    Mcap(PathBuf),
}

impl TripSource {
    /// The folder or file.
    pub fn path(&self) -> &Path {
        match self {
            Self::CsvDir(p) | Self::Mcap(p) => p,
        }
    }
    /// The path as shown in messages.
    pub fn display_name(&self) -> String {
        self.path().display().to_string()
    }
}

/// Why a path that should be a regular file is not one, for messages ("is a directory, not a regular file").
pub fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    let ft = meta.file_type();
    if ft.is_dir() {
        return "is a directory, not a regular file";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "is a FIFO (named pipe), not a regular file";
        }
        if ft.is_char_device() || ft.is_block_device() {
            return "is a device, not a regular file";
        }
        if ft.is_socket() {
            return "is a socket, not a regular file";
        }
    }
    if ft.is_file() { "is a regular file" } else { "is not a regular file" }
}

/// Folders deeper than this are not searched (guards against symlink loops).
const MAX_DEPTH: usize = 64;

fn is_mcap(p: &Path) -> bool {
    p.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// Name of the ego file that marks a CSV trip folder.
pub const EGO_CSV: &str = "ego.csv";

/// All trips under `root` (or `root` itself when it is a trip folder or an `.mcap` file).
pub fn find_trips(root: &Path) -> Result<Vec<TripSource>, LogError> {
    find_trips_with(root, EGO_CSV)
}

/// [`find_trips`] where a CSV trip folder is one holding `ego_file` (a mapping's `[ego] file`).
pub fn find_trips_with(root: &Path, ego_file: &str) -> Result<Vec<TripSource>, LogError> {
    let meta = std::fs::metadata(root).map_err(|e| LogError::io(root.display(), e))?;
    let mut out = Vec::new();
    if meta.is_file() {
        if is_mcap(root) {
            out.push(TripSource::Mcap(root.to_path_buf()));
        }
        return Ok(out);
    }
    walk(root, ego_file, 0, &mut out)?;
    out.sort_by(|a, b| a.path().cmp(b.path()));
    Ok(out)
}

fn walk(dir: &Path, ego_file: &str, depth: usize, out: &mut Vec<TripSource>) -> Result<(), LogError> {
    if dir.join(ego_file).is_file() {
        // A trip folder is a leaf: its subfolders (camera frames, raw dumps, …) are not searched.
        out.push(TripSource::CsvDir(dir.to_path_buf()));
        return Ok(());
    }
    if depth >= MAX_DEPTH {
        return Ok(());
    }
    let rd = std::fs::read_dir(dir).map_err(|e| LogError::io(dir.display(), e))?;
    let mut entries: Vec<PathBuf> = Vec::new();
    for e in rd {
        let e = e.map_err(|e| LogError::io(dir.display(), e))?;
        entries.push(e.path());
    }
    entries.sort();
    for p in entries {
        let hidden = p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.'));
        if hidden {
            continue;
        }
        if p.is_dir() {
            walk(&p, ego_file, depth + 1, out)?;
        } else if p.is_file() && is_mcap(&p) {
            out.push(TripSource::Mcap(p));
        }
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn finds_csv_folders_and_mcap_files_sorted() {
        let d = tempfile::tempdir().unwrap();
        let r = d.path();
        std::fs::create_dir_all(r.join("b/trip2")).unwrap();
        std::fs::create_dir_all(r.join("a/trip1")).unwrap();
        std::fs::create_dir_all(r.join(".hidden/t")).unwrap();
        std::fs::write(r.join("b/trip2/ego.csv"), "t,speed\n").unwrap();
        std::fs::write(r.join("a/trip1/ego.csv"), "t,speed\n").unwrap();
        std::fs::write(r.join(".hidden/t/ego.csv"), "t,speed\n").unwrap();
        std::fs::write(r.join("a/x.mcap"), b"").unwrap();
        std::fs::write(r.join("a/notes.txt"), b"").unwrap();
        let found = find_trips(r).unwrap();
        assert_eq!(
            found,
            vec![
                TripSource::CsvDir(r.join("a/trip1")),
                TripSource::Mcap(r.join("a/x.mcap")),
                TripSource::CsvDir(r.join("b/trip2")),
            ]
        );
        assert_eq!(find_trips(&r.join("a/x.mcap")).unwrap(), vec![TripSource::Mcap(r.join("a/x.mcap"))]);
        assert!(find_trips(&r.join("nope")).unwrap_err().to_string().contains("nope"));
        // Nothing inside a trip folder is a trip of its own.
        std::fs::create_dir_all(r.join("a/trip1/inner")).unwrap();
        std::fs::write(r.join("a/trip1/inner/ego.csv"), "t,speed\n").unwrap();
        std::fs::write(r.join("a/trip1/video.mcap"), b"").unwrap();
        assert_eq!(find_trips(&r.join("a")).unwrap().len(), 2);
        // A mapping that renames the ego file finds folders by that name instead.
        std::fs::create_dir_all(r.join("c/trip3")).unwrap();
        std::fs::write(r.join("c/trip3/can.csv"), "t,VehicleSpeed\n").unwrap();
        assert_eq!(find_trips_with(&r.join("c"), "can.csv").unwrap(), vec![TripSource::CsvDir(r.join("c/trip3"))]);
        assert!(find_trips(&r.join("c")).unwrap().is_empty());
    }
}
