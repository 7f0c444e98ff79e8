//! Importers for real public driving datasets into the canonical [`Trip`](crate::ingest::Trip) (docs/data-format.md;
//! `ndrisk import openacc|comma2k19 INPUT --out DIR`).
//!
//! - [`openacc`]: JRC OpenACC platoon files (Makridis et al., Transportation Research Part C 125 (2021) 103047).
//!   Every leader → follower pair becomes one trip seen from the follower.
//! - [`comma2k19`]: comma.ai comma2k19 CSV exports (MIT licence): CAN speed as ego, radar slots as targets.
//! - [`commonroad`]: CommonRoad XML scenarios (NGSIM, highD, … converted by TUM): every vehicle an ego.
//! - [`highd`]: the highD CSV layout (`XX_tracks.csv`, `XX_tracksMeta.csv`, `XX_recordingMeta.csv`): every
//!   vehicle an ego. Both trajectory importers share [`egocentric`] (gap, offsets and speeds in the ego lane).
//!
//! Both are pure functions from text to trips plus a list of warnings ([`Problem`]s naming file, column and data
//! row); nothing is invented: a bad cell drops the rows that need it and is reported. The acceleration, which
//! neither source records in the vehicle frame, is derived from speed by [`derive_accel`]: the slope of a local
//! least-squares line through the speed samples within ±`accel_half_window_s` of each sample. On uniformly
//! sampled data this is exactly the Savitzky–Golay first-derivative filter of polynomial order 1 (identical to
//! order 2) with window 2m+1, m = half window / Δt; on irregular times (CAN at ~83 Hz, rows dropped) it uses the
//! true sample times and never reaches across a hole wider than the window.
//! docs/import.md has the column mappings and the reasoning behind every setting.

pub mod comma2k19;
pub mod commonroad;
pub mod egocentric;
pub mod highd;
pub mod openacc;
pub mod truncated;

pub use comma2k19::{Comma2k19Import, Comma2k19Settings, parse_comma2k19};
pub use openacc::{MixedAcc, OpenaccImport, OpenaccSettings, parse_openacc};

use serde::{Deserialize, Serialize};

/// One import warning: data that was dropped or could not be used, naming file, column (the `channel`; `file`
/// for the whole file, `header` for the header lines) and 1-based data row (the first row after the table header
/// is row 1), with the values: the ingest [`Problem`](crate::ingest::Problem), displayed as
/// `file: column row N: message`.
pub use crate::ingest::Problem;

/// Settings of the importers (`[import]` in the pipeline TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ImportSettings {
    /// JRC OpenACC.
    pub openacc: OpenaccSettings,
    /// comma2k19.
    pub comma2k19: Comma2k19Settings,
    /// CommonRoad scenarios.
    pub commonroad: egocentric::TrajectorySettings,
    /// highD-layout recordings.
    pub highd: egocentric::TrajectorySettings,
}

/// Settings of the speed-derivative filter ([`derive_accel`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AccelFilter {
    /// Half width of the centred window, s (0.5 s: 11 samples at 10 Hz, the "decel over 1 s" of the data README).
    pub half_window_s: f64,
    /// Fewest samples inside the window for a slope; a sample with fewer (isolated between holes) is dropped.
    pub min_points: usize,
}

impl Default for AccelFilter {
    fn default() -> Self {
        Self { half_window_s: 0.5, min_points: 3 }
    }
}

/// An importer could not read its input at all (a bad cell is a warning instead, see [`Problem`]).
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file does not have the expected layout (header lines, table header).
    #[error("{file}: {message}")]
    Format {
        /// File.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A required column is absent.
    #[error("{file}: missing column `{column}`")]
    MissingColumn {
        /// File.
        file: String,
        /// Column.
        column: String,
    },
    /// The CSV reader failed (invalid UTF-8, broken quoting).
    #[error("{file}: data row {row}: {message}")]
    Csv {
        /// File.
        file: String,
        /// 1-based data row.
        row: usize,
        /// Reader message.
        message: String,
    },
    /// A setting is out of range.
    #[error("import setting `{name}` = {value}: {message}")]
    Setting {
        /// Setting name.
        name: &'static str,
        /// Value given.
        value: String,
        /// Allowed range.
        message: &'static str,
    },
}

impl AccelFilter {
    /// Check ranges.
    pub fn check(&self) -> Result<(), ImportError> {
        if !(self.half_window_s.is_finite() && self.half_window_s > 0.0) {
            return Err(ImportError::Setting {
                name: "accel.half_window_s",
                value: self.half_window_s.to_string(),
                message: "must be a positive number of seconds",
            });
        }
        if self.min_points < 2 {
            return Err(ImportError::Setting {
                name: "accel.min_points",
                value: self.min_points.to_string(),
                message: "must be at least 2 (a slope needs two samples)",
            });
        }
        Ok(())
    }
}

/// Acceleration (m/s²) at every sample: slope of the least-squares line through the samples `(t_j, v_j)` with
/// `|t_j − t_i| ≤ half_window_s`, i.e. `Σ (t_j − t̄)(v_j − v̄) / Σ (t_j − t̄)²`. `None` where fewer than
/// `min_points` samples (or all at one time) fall in the window. `t` must be increasing; slices of equal length.
///
/// Uniform Δt, window 2m+1: coefficients `k / (Δt Σk²)`, k = −m..m — the Savitzky–Golay derivative filter.
pub fn derive_accel(t: &[f64], v: &[f64], filter: &AccelFilter) -> Vec<Option<f64>> {
    let n = t.len().min(v.len());
    let h = filter.half_window_s;
    let mut out = Vec::with_capacity(n);
    let (mut lo, mut hi) = (0usize, 0usize); // window [lo, hi)
    for i in 0..n {
        while lo < i && t[i] - t[lo] > h * (1.0 + 1e-9) {
            lo += 1;
        }
        if hi < i + 1 {
            hi = i + 1;
        }
        while hi < n && t[hi] - t[i] <= h * (1.0 + 1e-9) {
            hi += 1;
        }
        let count = hi - lo;
        if count < filter.min_points {
            out.push(None);
            continue;
        }
        let (ts, vs) = (&t[lo..hi], &v[lo..hi]);
        let tm = ts.iter().sum::<f64>() / count as f64;
        let vm = vs.iter().sum::<f64>() / count as f64;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for (tj, vj) in ts.iter().zip(vs) {
            sxy += (tj - tm) * (vj - vm);
            sxx += (tj - tm) * (tj - tm);
        }
        out.push(if sxx > 0.0 { Some(sxy / sxx) } else { None });
    }
    out
}

/// Consecutive data rows with the same problem, reported as one warning.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Run {
    /// First 1-based data row.
    pub first_row: usize,
    /// Last 1-based data row.
    pub last_row: usize,
    /// Time at the first row (s), when readable.
    pub t_first: f64,
    /// Time at the last row (s).
    pub t_last: f64,
    /// Rows in the run.
    pub count: usize,
}

/// Groups row problems into runs of consecutive data rows (`rows` ascending, with their times).
pub(crate) fn runs(rows: &[(usize, f64)]) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    for &(row, t) in rows {
        match out.last_mut() {
            Some(r) if r.last_row + 1 == row => {
                r.last_row = row;
                r.t_last = t;
                r.count += 1;
            }
            _ => out.push(Run { first_row: row, last_row: row, t_first: t, t_last: t, count: 1 }),
        }
    }
    out
}

impl Run {
    /// `rows 12–15 (t = 1.1–1.4 s)` or `row 12 (t = 1.1 s)`.
    pub fn describe(&self) -> String {
        match (self.count, self.t_first.is_finite() && self.t_last.is_finite()) {
            (1, true) => format!("row {} (t = {} s)", self.first_row, crate::format::Num(self.t_first)),
            (1, false) => format!("row {}", self.first_row),
            (_, true) => format!(
                "rows {}–{} (t = {}–{} s, {} rows)",
                self.first_row,
                self.last_row,
                crate::format::Num(self.t_first),
                crate::format::Num(self.t_last),
                self.count
            ),
            (_, false) => format!("rows {}–{} ({} rows)", self.first_row, self.last_row, self.count),
        }
    }
}

/// A warning at one run of rows.
pub(crate) fn run_problem(file: &str, column: &str, run: &Run, what: &str) -> Problem {
    Problem {
        file: file.to_string(),
        channel: column.to_string(),
        row: Some(run.first_row),
        message: format!("{}: {what}", run.describe()),
    }
}

/// A warning about a whole file or column.
pub(crate) fn file_problem(file: &str, column: &str, message: String) -> Problem {
    Problem { file: file.to_string(), channel: column.to_string(), row: None, message }
}

/// Parses a numeric cell: `None` for empty, unparseable or non-finite text.
pub(crate) fn number(cell: Option<&str>) -> Option<f64> {
    let s = cell?.trim();
    if s.is_empty() {
        return None;
    }
    s.parse::<f64>().ok().filter(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derive_accel_is_exact_on_a_line_and_matches_savitzky_golay() {
        // v = 3 − 2t at 10 Hz: slope −2 everywhere, also at the truncated edges.
        let t: Vec<f64> = (0..30).map(|i| i as f64 * 0.1).collect();
        let v: Vec<f64> = t.iter().map(|x| 3.0 - 2.0 * x).collect();
        let a = derive_accel(&t, &v, &AccelFilter::default());
        assert_eq!(a.len(), 30);
        for x in &a {
            let x = x.unwrap_or(f64::NAN);
            assert!((x + 2.0).abs() < 1e-9, "{x}");
        }
        // Savitzky–Golay derivative, window 11, order 2 (scipy.signal.savgol_coeffs(11, 2, deriv=1, delta=0.1)
        // = k / (0.1 · 110), k = −5..5): on v = t² the centre value is 2t exactly.
        let v2: Vec<f64> = t.iter().map(|x| x * x).collect();
        let a2 = derive_accel(&t, &v2, &AccelFilter::default());
        let sg: f64 = (-5i32..=5).map(|k| k as f64 * v2[(15 + k) as usize]).sum::<f64>() / (0.1 * 110.0);
        assert!((a2[15].unwrap_or(f64::NAN) - sg).abs() < 1e-12);
        assert!((sg - 2.0 * t[15]).abs() < 1e-9);
    }

    #[test]
    fn derive_accel_does_not_bridge_holes() {
        // An isolated sample 5 s away from the others gets no slope.
        let t = [0.0, 0.1, 0.2, 0.3, 5.0, 9.0, 9.1, 9.2];
        let v = [1.0, 1.0, 1.0, 1.0, 7.0, 2.0, 2.1, 2.2];
        let a = derive_accel(&t, &v, &AccelFilter::default());
        assert_eq!(a[4], None);
        assert!((a[0].unwrap_or(f64::NAN)).abs() < 1e-12);
        assert!((a[6].unwrap_or(f64::NAN) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn runs_group_consecutive_rows() {
        let r = runs(&[(3, 0.3), (4, 0.4), (5, 0.5), (9, 0.9)]);
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].first_row, r[0].last_row, r[0].count), (3, 5, 3));
        assert_eq!(r[1].describe(), "row 9 (t = 0.9 s)");
        assert_eq!(r[0].describe(), "rows 3–5 (t = 0.3–0.5 s, 3 rows)");
    }

    #[test]
    fn settings_are_checked() {
        assert!(AccelFilter { half_window_s: 0.0, min_points: 3 }.check().is_err());
        assert!(AccelFilter { half_window_s: 0.5, min_points: 1 }.check().is_err());
        assert!(AccelFilter::default().check().is_ok());
    }
}
