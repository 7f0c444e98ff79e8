//! Finding trips under a folder: a folder holding `ego.csv` (or the ego file a mapping names, `[ego] file`) is a
//! CSV trip (not searched further), every other `*.mcap` file is an MCAP trip. Recursive, sorted by path, so the order is the same on every
//! machine.

use super::error::IngestError;
use super::limits::IngestLimits;
use std::collections::HashMap;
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

fn is_mcap(p: &Path) -> bool {
    p.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// Name of the ego file that marks a CSV trip folder.
pub const EGO_CSV: &str = "ego.csv";

/// What a search found: the trips (each file or folder once, by canonical path) and what was not searched.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Discovery {
    /// Trips in path order.
    pub trips: Vec<TripSource>,
    /// One line per thing passed over, naming the path: a link back to a folder already searched (symlink
    /// loop), a second path to a trip already found, a folder deeper than `max_folder_depth`, an unreadable
    /// folder.
    pub skipped: Vec<String>,
}

/// All trips under `root` (or `root` itself when it is a trip folder or an `.mcap` file).
pub fn find_trips(root: &Path) -> Result<Vec<TripSource>, IngestError> {
    find_trips_with(root, EGO_CSV)
}

/// [`find_trips`] where a CSV trip folder is one holding `ego_file` (a mapping's `[ego] file`).
pub fn find_trips_with(root: &Path, ego_file: &str) -> Result<Vec<TripSource>, IngestError> {
    Ok(discover(root, ego_file, &IngestLimits::default())?.trips)
}

/// The search behind [`find_trips_with`], within `limits.max_folder_depth`.
///
/// Links are followed, but every folder is entered once and every trip reported once, by canonical path: a
/// symlink loop ends at the first repeat. A folder holding anything named `ego_file` (a regular file, but also
/// a directory, FIFO or dangling link of that name) is a CSV trip, and every entry named `*.mcap` that is not
/// a folder is an MCAP trip — the reader then refuses what is not a regular file with a message, so nothing
/// is silently ignored and nothing blocks.
pub fn discover(root: &Path, ego_file: &str, limits: &IngestLimits) -> Result<Discovery, IngestError> {
    let meta = std::fs::metadata(root).map_err(|e| IngestError::io(root.display(), e))?;
    let mut w = Walk { ego_file, max_depth: limits.max_folder_depth, seen: HashMap::new(), out: Discovery::default() };
    if !meta.is_dir() {
        if is_mcap(root) {
            w.out.trips.push(TripSource::Mcap(root.to_path_buf()));
        }
        return Ok(w.out);
    }
    let canon = std::fs::canonicalize(root).map_err(|e| IngestError::io(root.display(), e))?;
    w.seen.insert(canon, root.to_path_buf());
    w.walk(root, 0)?;
    w.out.trips.sort_by(|a, b| a.path().cmp(b.path()));
    Ok(w.out)
}

struct Walk<'a> {
    ego_file: &'a str,
    max_depth: usize,
    /// Canonical path → the path it was first reached by (folders entered and trips found).
    seen: HashMap<PathBuf, PathBuf>,
    out: Discovery,
}

impl Walk<'_> {
    /// Records `p` (canonical `canon`); `false` with a note when it was reached before by another path.
    fn first_visit(&mut self, p: &Path, canon: PathBuf, what: &str) -> bool {
        match self.seen.get(&canon) {
            Some(first) => {
                self.out.skipped.push(format!(
                    "{}: same {what} as {} (symbolic link or loop); not read twice",
                    p.display(),
                    first.display()
                ));
                false
            }
            None => {
                self.seen.insert(canon, p.to_path_buf());
                true
            }
        }
    }

    fn walk(&mut self, dir: &Path, depth: usize) -> Result<(), IngestError> {
        if std::fs::symlink_metadata(dir.join(self.ego_file)).is_ok() {
            // A trip folder is a leaf: its subfolders (camera frames, raw dumps, …) are not searched.
            self.out.trips.push(TripSource::CsvDir(dir.to_path_buf()));
            return Ok(());
        }
        let rd = match std::fs::read_dir(dir) {
            Ok(rd) => rd,
            Err(e) if depth > 0 => {
                self.out.skipped.push(format!("{}: cannot search folder: {e}", dir.display()));
                return Ok(());
            }
            Err(e) => return Err(IngestError::io(dir.display(), e)),
        };
        let mut entries: Vec<PathBuf> = Vec::new();
        for e in rd {
            let e = e.map_err(|e| IngestError::io(dir.display(), e))?;
            entries.push(e.path());
        }
        entries.sort();
        for p in entries {
            let hidden = p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.'));
            if hidden {
                continue;
            }
            // `metadata` follows links; a dangling link has none.
            let is_dir = std::fs::metadata(&p).is_ok_and(|m| m.is_dir());
            if is_dir {
                if depth + 1 > self.max_depth {
                    self.out.skipped.push(format!(
                        "{}: folder deeper than [ingest.limits] max_folder_depth = {}; not searched",
                        p.display(),
                        self.max_depth
                    ));
                    continue;
                }
                let Ok(canon) = std::fs::canonicalize(&p) else { continue };
                if self.first_visit(&p, canon, "folder") {
                    self.walk(&p, depth + 1)?;
                }
            } else if is_mcap(&p) {
                let canon = std::fs::canonicalize(&p).unwrap_or_else(|_| p.clone());
                if self.first_visit(&p, canon, "file") {
                    self.out.trips.push(TripSource::Mcap(p));
                }
            }
        }
        Ok(())
    }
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

    #[cfg(unix)]
    #[test]
    fn symlink_loops_and_duplicates_are_visited_once_and_reported() {
        use std::os::unix::fs::symlink;
        let d = tempfile::tempdir().unwrap();
        let r = d.path();
        std::fs::create_dir_all(r.join("a/trip1")).unwrap();
        std::fs::write(r.join("a/trip1/ego.csv"), "t,speed\n").unwrap();
        std::fs::write(r.join("a/x.mcap"), b"").unwrap();
        symlink(r, r.join("a/loop")).unwrap(); // a/loop -> root: a loop
        symlink(r.join("a/trip1"), r.join("b_link")).unwrap(); // second path to a trip
        symlink(r.join("a/x.mcap"), r.join("c.mcap")).unwrap(); // second path to a file
        symlink(r.join("nowhere.mcap"), r.join("dangling.mcap")).unwrap();
        std::fs::create_dir_all(r.join("d/trip2")).unwrap();
        symlink(r.join("nowhere.csv"), r.join("d/trip2/ego.csv")).unwrap(); // dangling ego file: still a trip
        let found = discover(r, EGO_CSV, &IngestLimits::default()).unwrap();
        let paths: Vec<_> = found.trips.iter().map(|t| t.path().strip_prefix(r).unwrap().to_path_buf()).collect();
        assert_eq!(
            paths,
            ["a/trip1", "a/x.mcap", "d/trip2", "dangling.mcap"].map(PathBuf::from).to_vec(),
            "{:?}",
            found.skipped
        );
        assert_eq!(found.skipped.len(), 3, "{:?}", found.skipped);
        assert!(found.skipped.iter().any(|l| l.contains("a/loop") && l.contains("same folder")), "{:?}", found.skipped);
        let deep = IngestLimits { max_folder_depth: 1, ..IngestLimits::default() };
        let found = discover(r, EGO_CSV, &deep).unwrap();
        assert!(found.skipped.iter().any(|l| l.contains("max_folder_depth = 1")), "{:?}", found.skipped);
    }
}
