//! Atomic output files. Every file ndrisk writes goes to a temporary file in the destination folder first and is
//! renamed into place when complete, so a reader never sees half a file and an interrupted run leaves the old file
//! (or none) behind.
//!
//! The temporary file is created with mode 0666 minus the process umask — what `File::create` gives — and not
//! with the owner-only 0600 `tempfile` uses by default: outputs are shared with a team like any other file.

use std::path::Path;

/// A temporary file in `dir` to fill and then `persist` to its final name in the same folder.
pub fn temp_file_in(dir: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let mut b = tempfile::Builder::new();
    b.prefix(".ndrisk-");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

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
