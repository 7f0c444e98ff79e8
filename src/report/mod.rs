//! The report stage: figures (plotters, SVG + PNG) and one self-contained `report.html`.
//!
//! - [`plots`]: the paper's figures from plain data — Fig. 6 (1/TTC at onset vs speed, eq. 4 lines),
//!   Fig. 7 (TM at onset vs speed, eq. 6 thresholds), Fig. 9–12 (example event time series), Fig. 13 (ROC),
//!   Fig. 16 (cut-in lateral section at onset).
//! - [`sim_plots`]: `ndrisk simulate` figures in the style of Figs. 18, 19, 21, 22.
//! - [`html`]: the report page (inline CSS, inline SVG / base64 PNG, no external requests).
//!
//! Both are pure: data structs in, files (or a string) out; the `run` command gathers the data.

pub mod html;
pub mod plots;
pub mod replay_plots;
pub mod series_plot;
pub mod sim_plots;

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir)?;
    let mut tmp = tempfile::Builder::new().prefix(".ndrisk-").tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.flush()?;
    publish_permissions(tmp.as_file())?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Temporary files are created 0600; outputs are meant to be read by others (0644 on Unix).
pub(crate) fn publish_permissions(file: &std::fs::File) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        file.set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    #[cfg(not(unix))]
    let _ = file;
    Ok(())
}
