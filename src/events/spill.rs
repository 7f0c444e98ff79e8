//! Bounded-memory series output: `extract` spills each trip's event series to a temporary file as soon as the
//! trip is extracted, keeps only the (small) event and onset rows in memory, and at the end streams the spills in
//! (trip, event_id) order into `series.parquet` ([`super::tables::SeriesWriter`]). Peak memory then follows the
//! trips in flight and one write batch, not the dataset (a 1.1 GB log set produced 6.7 M series rows, ≈ 0.6 GB
//! as `EventSeries`, all of which used to be held until the end).
//!
//! The spill format is private and short-lived (written and read by the same process): per series, the trip id
//! (u32 length + UTF-8), event_id (u32), row count n (u64), then the nine f64 columns of [`EventSeries`] in
//! declaration order, n little-endian values each. f64 bits round-trip exactly (NaN payloads included).

use super::model::EventSeries;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Spill files of one run, in a temporary folder removed on drop.
#[derive(Debug)]
pub struct Spill {
    dir: tempfile::TempDir,
}

fn columns(s: &EventSeries) -> [&Vec<f64>; 9] {
    [&s.t, &s.v_host, &s.a_host, &s.v_target, &s.gap, &s.ittc, &s.tm, &s.thw, &s.dy]
}

fn columns_mut(s: &mut EventSeries) -> [&mut Vec<f64>; 9] {
    [&mut s.t, &mut s.v_host, &mut s.a_host, &mut s.v_target, &mut s.gap, &mut s.ittc, &mut s.tm, &mut s.thw, &mut s.dy]
}

fn bad(path: &Path, what: &str) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidData, format!("spill file {}: {what}", path.display()))
}

impl Spill {
    /// A new spill folder inside `parent` (the output folder, so the spills are on the same disk as the result).
    pub fn new_in(parent: &Path) -> std::io::Result<Self> {
        Ok(Self { dir: tempfile::Builder::new().prefix(".ndrisk-spill-").tempdir_in(parent)? })
    }

    /// Writes `series` as spill number `index`; returns its path.
    pub fn write(&self, index: usize, series: &[EventSeries]) -> std::io::Result<PathBuf> {
        let path = self.dir.path().join(format!("{index:08}.bin"));
        let mut w = BufWriter::new(std::fs::File::create(&path)?);
        for s in series {
            let trip = s.trip.as_bytes();
            let n = s.t.len();
            if columns(s).iter().any(|c| c.len() != n) {
                return Err(bad(
                    &path,
                    &format!("series {} event {} has columns of unequal length", s.trip, s.event_id),
                ));
            }
            let trip_len = u32::try_from(trip.len()).map_err(|_| bad(&path, "trip id longer than 4 GiB"))?;
            w.write_all(&trip_len.to_le_bytes())?;
            w.write_all(trip)?;
            w.write_all(&s.event_id.to_le_bytes())?;
            w.write_all(&(n as u64).to_le_bytes())?;
            for c in columns(s) {
                for v in c {
                    w.write_all(&v.to_le_bytes())?;
                }
            }
        }
        w.flush()?;
        Ok(path)
    }

    /// Reads a spill written by [`Spill::write`] back.
    pub fn read(path: &Path) -> std::io::Result<Vec<EventSeries>> {
        let bytes = std::fs::read(path)?;
        let mut cur = Cursor { rest: &bytes, path };
        let mut out = Vec::new();
        while !cur.rest.is_empty() {
            let trip_len = cur.u32()? as usize;
            let trip =
                String::from_utf8(cur.take(trip_len)?.to_vec()).map_err(|_| bad(path, "trip id is not UTF-8"))?;
            let event_id = cur.u32()?;
            let n = usize::try_from(cur.u64()?).map_err(|_| bad(path, "row count too large"))?;
            let len = n.checked_mul(8).ok_or_else(|| bad(path, "row count too large"))?;
            let mut s = EventSeries { trip, event_id, ..Default::default() };
            for c in columns_mut(&mut s) {
                let raw = cur.take(len)?;
                c.extend(raw.chunks_exact(8).map(|b| {
                    let mut a = [0u8; 8];
                    a.copy_from_slice(b);
                    f64::from_le_bytes(a)
                }));
            }
            out.push(s);
        }
        Ok(out)
    }
}

/// Reads little-endian values off the front of a byte slice; running short is an error naming the file.
struct Cursor<'a> {
    rest: &'a [u8],
    path: &'a Path,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> std::io::Result<&'a [u8]> {
        if self.rest.len() < n {
            return Err(bad(self.path, "truncated"));
        }
        let (head, tail) = self.rest.split_at(n);
        self.rest = tail;
        Ok(head)
    }
    fn u32(&mut self) -> std::io::Result<u32> {
        let mut a = [0u8; 4];
        a.copy_from_slice(self.take(4)?);
        Ok(u32::from_le_bytes(a))
    }
    fn u64(&mut self) -> std::io::Result<u64> {
        let mut a = [0u8; 8];
        a.copy_from_slice(self.take(8)?);
        Ok(u64::from_le_bytes(a))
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
    fn round_trip_is_bit_exact() {
        let dir = tempfile::tempdir().unwrap();
        let spill = Spill::new_in(dir.path()).unwrap();
        let input = vec![series("a/1-2", 1, 5), series("a/1-2", 3, 0), series("ü", 2, 17)];
        let p = spill.write(7, &input).unwrap();
        let back = Spill::read(&p).unwrap();
        assert_eq!(back.len(), 3);
        for (a, b) in input.iter().zip(&back) {
            assert_eq!((&a.trip, a.event_id), (&b.trip, b.event_id));
            for (ca, cb) in columns(a).iter().zip(columns(b)) {
                let bits = |c: &Vec<f64>| c.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(ca), bits(cb));
            }
        }
        // The folder goes with the Spill.
        let folder = p.parent().unwrap().to_path_buf();
        drop(spill);
        assert!(!folder.exists());
    }

    #[test]
    fn truncated_spill_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let spill = Spill::new_in(dir.path()).unwrap();
        let p = spill.write(0, &[series("a", 1, 4)]).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 3]).unwrap();
        assert!(Spill::read(&p).is_err());
        let mut ragged = series("a", 1, 4);
        ragged.gap.pop();
        assert!(spill.write(1, &[ragged]).unwrap_err().to_string().contains("unequal length"));
    }
}
