//! The one atomic file writer. Every file ndrisk writes goes through [`AtomicFile`] (or [`write_file`], its
//! one-call form), with one guarantee:
//!
//! 1. the bytes go to a temporary file `.ndrisk-*` in the destination folder, created with mode 0666 minus the
//!    process umask — what `File::create` gives, not the owner-only 0600 `tempfile` uses by default: outputs are
//!    shared with a team like any other file;
//! 2. the temporary file is synced (`fsync`) when complete;
//! 3. it is renamed onto the final name (a reader sees the old file or the whole new one, never half a file);
//! 4. the folder is synced, so the rename survives a crash of the machine.
//!
//! A file dropped before [`AtomicFile::commit`] is removed and the old file stays. Files written into the
//! staging folder of an output set ([`crate::output_set`]) may skip step 4 ([`AtomicFile::staged`]): the set's
//! publication syncs the staging folder before the rename that publishes it.

use std::io::Write;
use std::path::{Path, PathBuf};

/// A file being written atomically; [`AtomicFile::commit`] publishes it.
#[derive(Debug)]
pub struct AtomicFile {
    tmp: tempfile::NamedTempFile,
    path: PathBuf,
    sync_dir: bool,
}

impl AtomicFile {
    /// Starts writing `path` (its folder is created).
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Self::with_suffix(path, "")
    }

    /// [`AtomicFile::create`] for a file inside an output set's staging folder: no folder sync at the commit.
    pub fn staged(path: &Path) -> std::io::Result<Self> {
        let mut f = Self::create(path)?;
        f.sync_dir = false;
        Ok(f)
    }

    /// [`AtomicFile::create`] with a suffix on the temporary file's name (e.g. `.png` for writers that pick the
    /// format from the name).
    pub fn with_suffix(path: &Path, suffix: &str) -> std::io::Result<Self> {
        let dir = parent_dir(path);
        std::fs::create_dir_all(dir)?;
        let mut b = tempfile::Builder::new();
        b.prefix(".ndrisk-").suffix(suffix);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // The kernel applies the umask to the mode of a created file.
            b.permissions(std::fs::Permissions::from_mode(0o666));
        }
        Ok(Self { tmp: b.tempfile_in(dir)?, path: path.to_path_buf(), sync_dir: true })
    }

    /// The open temporary file.
    pub fn file(&mut self) -> &mut std::fs::File {
        self.tmp.as_file_mut()
    }

    /// The temporary file's path (for writers that open the file by name themselves).
    pub fn temp_path(&self) -> &Path {
        self.tmp.path()
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Syncs the file, renames it onto its final name and syncs the folder.
    pub fn commit(self) -> std::io::Result<()> {
        self.tmp.as_file().sync_all()?;
        self.tmp.persist(&self.path).map_err(|e| e.error)?;
        if self.sync_dir {
            sync_dir(parent_dir(&self.path))?;
        }
        Ok(())
    }
}

/// Syncs a folder so the renames in it are durable. Platforms that cannot open a folder for syncing (not Unix)
/// skip it.
pub fn sync_dir(dir: &Path) -> std::io::Result<()> {
    if cfg!(unix) { std::fs::File::open(dir)?.sync_all() } else { Ok(()) }
}

/// The folder `path` is in (`.` for a bare file name).
pub fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Creates the folder `path` and its parents (an output's subfolder that may stay empty, e.g. `synth`'s `csv/`
/// with no trips); the one folder maker outside the output sets.
pub fn make_dir(path: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(path)
}

/// Writes `bytes` to `path` atomically ([`AtomicFile`]), creating the folder.
pub fn write_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_with(path, |f| f.write_all(bytes))
}

/// Writes `path` atomically with `fill`, which gets the open temporary file (buffer it for many small writes).
/// An error of `fill` leaves the old file.
pub fn write_with<E: From<std::io::Error>>(
    path: &Path,
    fill: impl FnOnce(&mut std::fs::File) -> Result<(), E>,
) -> Result<(), E> {
    let mut f = AtomicFile::create(path)?;
    fill(f.file())?;
    f.commit()?;
    Ok(())
}

/// [`write_file`] for a file in an output set's staging folder (no folder sync; [`AtomicFile::staged`]).
pub fn write_staged(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = AtomicFile::staged(path)?;
    f.file().write_all(bytes)?;
    f.commit()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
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
    fn a_failed_fill_or_a_dropped_file_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.txt");
        write_file(&p, b"old").unwrap();
        let r: std::io::Result<()> = write_with(&p, |f| {
            f.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        });
        assert_eq!(r.unwrap_err().to_string(), "disk full");
        drop(AtomicFile::create(&p).unwrap());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn output_mode_is_what_the_umask_gives() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        write_file(&path, b"x").unwrap();
        write_staged(&dir.path().join("staged.txt"), b"x").unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
            let probe = dir.path().join("probe");
            std::fs::File::create(&probe).unwrap();
            assert_eq!(mode(&path), mode(&probe), "same mode as File::create");
            assert_eq!(mode(&dir.path().join("staged.txt")), mode(&probe));
            assert_eq!(mode(&path) & 0o600, 0o600);
        }
    }
}
