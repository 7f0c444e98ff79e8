//! Atomic output files. Every file ndrisk writes goes to a temporary file in the destination folder first and is
//! renamed into place when complete, so a reader never sees half a file and an interrupted run leaves the old file
//! (or none) behind.
//!
//! The temporary file is created with mode 0666 minus the process umask — what `File::create` gives — and not
//! with the owner-only 0600 `tempfile` uses by default: outputs are shared with a team like any other file.

use std::path::Path;

/// A temporary file in `dir` to fill and then `persist` to its final name in the same folder.
pub fn temp_file_in(dir: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    temp_file_with_suffix_in(dir, "")
}

/// [`temp_file_in`] with a file-name suffix (e.g. `.png` for writers that pick the format from the name).
pub fn temp_file_with_suffix_in(dir: &Path, suffix: &str) -> std::io::Result<tempfile::NamedTempFile> {
    let mut b = tempfile::Builder::new();
    b.prefix(".ndrisk-").suffix(suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
}

/// The folder `path` is in (`.` for a bare file name).
pub fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Writes `bytes` to `path` atomically, creating the folder; the data are synced to disk before the rename.
pub fn write_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = parent_dir(path);
    std::fs::create_dir_all(dir)?;
    let mut tmp = temp_file_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_file_replaces_and_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub").join("x.txt");
        write_file(&p, b"one").unwrap();
        write_file(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(p.parent().unwrap()).unwrap().count(), 1);
        assert_eq!(parent_dir(Path::new("a.txt")), Path::new("."));
    }

    #[test]
    fn output_is_readable_by_others_as_umask_allows() {
        let dir = tempfile::tempdir().unwrap();
        let tmp = temp_file_in(dir.path()).unwrap();
        let path = dir.path().join("out.txt");
        tmp.persist(&path).unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
            // umask can only remove bits; the owner keeps read/write and the file is no longer forced to 0600.
            assert_eq!(mode & 0o600, 0o600);
            let umask = {
                let probe = dir.path().join("probe");
                std::fs::File::create(&probe).unwrap();
                std::fs::metadata(&probe).unwrap().permissions().mode() & 0o777
            };
            assert_eq!(mode, umask, "same mode as File::create");
        }
    }
}
