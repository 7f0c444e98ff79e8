//! Bounded-memory series output: `extract` encodes each trip's event series into a one-row-group Parquet
//! fragment ([`super::series_file::encode_trip`]) on the worker thread as soon as the trip is extracted and spills
//! it to a temporary file; only the (small) event and onset rows stay in memory. At the end the fragments are
//! spliced in trip-id order into `series.parquet` ([`super::series_file::SeriesWriter::push_fragment`]) without
//! decoding them again. Peak memory then follows the trips in flight, not the dataset, and the encoding runs in
//! parallel with the extraction instead of in a serial write phase.
//!
//! A spill file is the fragment's bytes, or empty when the trip has no series. It is private and short-lived
//! (written and read by the same process) and its folder is removed when the [`Spill`] is dropped.

use crate::events::model::EventSeries;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Spill files of one run, in a temporary folder removed on drop.
#[derive(Debug)]
pub struct Spill {
    dir: tempfile::TempDir,
}

fn bad(path: &Path, what: &str) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidData, format!("spill file {}: {what}", path.display()))
}

impl Spill {
    /// A new spill folder inside `parent` (the output folder, so the spills are on the same disk as the result).
    pub fn new_in(parent: &Path) -> std::io::Result<Self> {
        Ok(Self { dir: tempfile::Builder::new().prefix(".ndrisk-spill-").tempdir_in(parent)? })
    }

    /// Encodes one trip's `series` (any event order) and writes them as spill number `index`; returns its path.
    pub fn write(&self, index: usize, series: &mut [EventSeries]) -> std::io::Result<PathBuf> {
        let path = self.dir.path().join(format!("{index:08}.parquet"));
        let bytes = super::series_file::encode_trip(series).map_err(|e| bad(&path, &e))?.unwrap_or_default();
        let mut f = std::fs::File::create(&path)?;
        f.write_all(&bytes)?;
        Ok(path)
    }

    /// The fragment of a spill written by [`Spill::write`] (empty: no series).
    pub fn read(path: &Path) -> std::io::Result<Vec<u8>> {
        std::fs::read(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(trip: &str, id: u32, n: usize) -> EventSeries {
        let v = |k: f64| (0..n).map(|i| i as f64 * k).collect::<Vec<_>>();
        EventSeries {
            trip: trip.into(),
            event_id: id,
            t: v(0.1),
            v_host: v(1.0),
            a_host: vec![f64::NAN; n],
            v_target: v(-0.5),
            gap: vec![f64::INFINITY; n],
            ittc: vec![-0.0; n],
            tm: v(f64::MIN_POSITIVE),
            thw: vec![f64::MAX; n],
            dy: v(3.0),
        }
    }

    #[test]
    fn round_trip_is_bit_exact_and_the_folder_goes_with_the_spill() {
        let dir = tempfile::tempdir().unwrap();
        let spill = Spill::new_in(dir.path()).unwrap();
        let input = vec![series("a/1-2", 3, 0), series("a/1-2", 1, 5), series("a/1-2", 2, 17)];
        let p = spill.write(7, &mut input.clone()).unwrap();
        let out = tempfile::tempdir().unwrap();
        let mut w = super::super::series_file::SeriesWriter::create(out.path()).unwrap();
        w.push_fragment("a/1-2", Spill::read(&p).unwrap()).unwrap();
        w.finish().unwrap();
        let back = super::super::series_file::read_series(&out.path().join("series.parquet")).unwrap();
        // Sorted by event_id; the empty series has no rows, so it is not in the file.
        assert_eq!(back.iter().map(|s| s.event_id).collect::<Vec<_>>(), [1, 2]);
        let bits = |c: &Vec<f64>| c.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        for (a, b) in [(&back[0], &input[1]), (&back[1], &input[2])] {
            for (ca, cb) in [
                (&a.t, &b.t),
                (&a.a_host, &b.a_host),
                (&a.gap, &b.gap),
                (&a.ittc, &b.ittc),
                (&a.tm, &b.tm),
                (&a.thw, &b.thw),
            ] {
                assert_eq!(bits(ca), bits(cb));
            }
        }
        assert!(spill.write(8, &mut []).is_ok_and(|p| Spill::read(&p).is_ok_and(|b| b.is_empty())));
        let folder = p.parent().unwrap().to_path_buf();
        drop(spill);
        assert!(!folder.exists());
    }

    #[test]
    fn ragged_series_are_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let spill = Spill::new_in(dir.path()).unwrap();
        let mut ragged = series("a", 1, 4);
        ragged.gap.pop();
        assert!(spill.write(1, &mut [ragged]).unwrap_err().to_string().contains("unequal length"));
    }
}
