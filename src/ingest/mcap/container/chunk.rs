//! An MCAP chunk record decompressed by ndrisk instead of the `mcap` crate's streaming chunk reader: the chunk
//! (yielded whole by the reader, within the size limits) goes in one call into a buffer kept for the whole
//! file — zstd by `zstd::bulk` straight into the buffer's spare capacity, lz4 through its frame decoder — its
//! CRC is checked, and its records are walked with every length checked against what the chunk holds.
//! The library's chunk reader copies the records through a zero-filled staging buffer (10 % of the profile of
//! ndrisk's JSON layout) and trusts inner record lengths (fixtures/fuzz/README.md).
//!
//! Chunk layout (<https://mcap.dev/spec#chunk-op0x06>): message start and end time, uncompressed size (u64),
//! uncompressed CRC-32 (u32, 0 = none), compression (string: "", "zstd", "lz4"), then the compressed records
//! (u64 length + bytes). The records inside are `opcode (u8), length (u64), body`, as in the data section.

use crate::ingest::limits::IngestLimits;
use std::io::Read;

/// Why a chunk cannot be read.
#[derive(Debug)]
pub(crate) enum ChunkError {
    /// Its uncompressed size is above `mcap_max_chunk_bytes`.
    TooLarge,
    /// Damaged: the `mcap` crate's error of the same kind, so the message reads as the crate's own.
    Mcap(mcap::McapError),
}

/// What reading chunks keeps between chunks of one file.
#[derive(Default)]
pub(crate) struct Chunks {
    buf: Vec<u8>,
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

impl Chunks {
    /// The records of the chunk record `data` (its body, after opcode and length): uncompressed, CRC checked.
    pub(crate) fn open<'a>(&'a mut self, data: &'a [u8], limits: &IngestLimits) -> Result<&'a [u8], ChunkError> {
        let rec = mcap::parse_record(0x06, data).map_err(ChunkError::Mcap)?;
        let mcap::records::Record::Chunk { header, data: compressed } = rec else {
            return Err(ChunkError::Mcap(mcap::McapError::UnexpectedEoc));
        };
        let size = usize::try_from(header.uncompressed_size)
            .ok()
            .filter(|&n| n <= limits.mcap_max_chunk_bytes)
            .ok_or(ChunkError::TooLarge)?;
        // Parsing a chunk borrows its records from `data`.
        let compressed: &'a [u8] = match compressed {
            std::borrow::Cow::Borrowed(b) => b,
            std::borrow::Cow::Owned(b) => &data[data.len() - b.len().min(data.len())..],
        };
        let records: &[u8] = match header.compression.as_str() {
            "" => compressed,
            "zstd" => {
                self.buf.clear();
                self.buf.reserve(size);
                let z = match &mut self.zstd {
                    Some(z) => z,
                    None => {
                        let z = zstd::bulk::Decompressor::new().map_err(decompression)?;
                        self.zstd.insert(z)
                    }
                };
                if z.decompress_to_buffer(compressed, &mut self.buf).is_err() {
                    // A frame followed by padding, or frames the one-shot call refuses: the streaming decoder
                    // reads exactly the declared size and leaves anything after it, as the library does.
                    self.buf.clear();
                    let d = zstd::stream::read::Decoder::with_buffer(compressed).map_err(decompression)?;
                    read_exactly(d, size, &mut self.buf)?;
                }
                &self.buf
            }
            "lz4" => {
                self.buf.clear();
                self.buf.reserve(size);
                let d = lz4::Decoder::new(compressed).map_err(decompression)?;
                read_exactly(d, size, &mut self.buf)?;
                &self.buf
            }
            other => return Err(ChunkError::Mcap(mcap::McapError::UnsupportedCompression(other.into()))),
        };
        if records.len() != size {
            let message = format!("chunk decompressed to {} bytes, its header says {size}", records.len());
            return Err(ChunkError::Mcap(mcap::McapError::DecompressionError(message)));
        }
        if header.uncompressed_crc != 0 {
            let calculated = crc32fast::hash(records);
            if calculated != header.uncompressed_crc {
                return Err(ChunkError::Mcap(mcap::McapError::BadChunkCrc {
                    saved: header.uncompressed_crc,
                    calculated,
                }));
            }
        }
        Ok(records)
    }
}

fn decompression(e: std::io::Error) -> ChunkError {
    ChunkError::Mcap(mcap::McapError::DecompressionError(e.to_string()))
}

/// Reads `size` bytes of `r` into `buf` (reserved): fewer is an error, more is not read.
fn read_exactly(r: impl Read, size: usize, buf: &mut Vec<u8>) -> Result<(), ChunkError> {
    let got = r.take(size as u64).read_to_end(buf).map_err(decompression)?;
    if got != size {
        let message = format!("chunk decompressed to {got} bytes, its header says {size}");
        return Err(ChunkError::Mcap(mcap::McapError::DecompressionError(message)));
    }
    Ok(())
}

/// The records of a chunk, `(opcode, body)` each; a record longer than what is left is
/// [`mcap::McapError::UnexpectedEoc`] (the library's error for a chunk that ends inside a record).
pub(crate) fn records(mut rest: &[u8]) -> impl Iterator<Item = Result<(u8, &[u8]), mcap::McapError>> {
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let Some((head, body)) = rest.split_first_chunk::<9>() else {
            rest = &[];
            return Some(Err(mcap::McapError::UnexpectedEoc));
        };
        let (opcode, len) =
            (head[0], u64::from_le_bytes([head[1], head[2], head[3], head[4], head[5], head[6], head[7], head[8]]));
        match usize::try_from(len).ok().filter(|&n| n <= body.len()) {
            Some(n) => {
                let (data, after) = body.split_at(n);
                rest = after;
                Some(Ok((opcode, data)))
            }
            None => {
                rest = &[];
                Some(Err(mcap::McapError::UnexpectedEoc))
            }
        }
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn chunk(compression: &str, records: &[u8], crc: u32) -> Vec<u8> {
        let body = match compression {
            "" => records.to_vec(),
            "zstd" => zstd::bulk::compress(records, 3).unwrap(),
            "lz4" => {
                let mut e = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
                std::io::Write::write_all(&mut e, records).unwrap();
                e.finish().0
            }
            _ => records.to_vec(),
        };
        let mut c = Vec::new();
        c.extend_from_slice(&1u64.to_le_bytes());
        c.extend_from_slice(&2u64.to_le_bytes());
        c.extend_from_slice(&(records.len() as u64).to_le_bytes());
        c.extend_from_slice(&crc.to_le_bytes());
        c.extend_from_slice(&(compression.len() as u32).to_le_bytes());
        c.extend_from_slice(compression.as_bytes());
        c.extend_from_slice(&(body.len() as u64).to_le_bytes());
        c.extend_from_slice(&body);
        c
    }

    fn two_records() -> Vec<u8> {
        let mut r = vec![0x0c];
        r.extend_from_slice(&3u64.to_le_bytes());
        r.extend_from_slice(b"abc");
        r.push(0x05);
        r.extend_from_slice(&0u64.to_le_bytes());
        r
    }

    #[test]
    fn every_compression_gives_the_records_crc_checked() {
        let recs = two_records();
        let crc = crc32fast::hash(&recs);
        let limits = IngestLimits::default();
        for comp in ["", "zstd", "lz4"] {
            let mut c = Chunks::default();
            for crc in [crc, 0] {
                let data = chunk(comp, &recs, crc);
                let got = c.open(&data, &limits).unwrap();
                assert_eq!(got, &recs[..], "{comp}");
                let list: Vec<(u8, &[u8])> = records(got).map(Result::unwrap).collect();
                assert_eq!(list, vec![(0x0c, &b"abc"[..]), (0x05, &b""[..])]);
            }
            let bad = chunk(comp, &recs, crc ^ 1);
            let e = c.open(&bad, &limits).unwrap_err();
            assert!(matches!(e, ChunkError::Mcap(mcap::McapError::BadChunkCrc { .. })), "{comp}: {e:?}");
        }
    }

    #[test]
    fn sizes_and_lengths_that_do_not_fit_are_errors() {
        let recs = two_records();
        let limits = IngestLimits { mcap_max_chunk_bytes: recs.len() - 1, ..IngestLimits::default() };
        let data = chunk("zstd", &recs, 0);
        assert!(matches!(Chunks::default().open(&data, &limits), Err(ChunkError::TooLarge)));
        // The header claims one byte more than the frame holds (all three compressions).
        for comp in ["", "zstd", "lz4"] {
            let mut data = chunk(comp, &recs, 0);
            data[16..24].copy_from_slice(&(recs.len() as u64 + 1).to_le_bytes());
            let e = Chunks::default().open(&data, &IngestLimits::default()).unwrap_err();
            assert!(matches!(e, ChunkError::Mcap(_)), "{comp}: {e:?}");
        }
        let data = chunk("brotli", &recs, 0);
        let e = Chunks::default().open(&data, &IngestLimits::default()).unwrap_err();
        assert!(matches!(e, ChunkError::Mcap(mcap::McapError::UnsupportedCompression(ref c)) if c == "brotli"));
        // A record claiming more than the chunk holds ends the walk with an error, also at u64::MAX.
        for len in [4u64, u64::MAX] {
            let mut r = vec![0x0c];
            r.extend_from_slice(&len.to_le_bytes());
            r.extend_from_slice(b"abc");
            let got: Vec<_> = records(&r).collect();
            assert_eq!(got.len(), 1);
            assert!(matches!(got[0], Err(mcap::McapError::UnexpectedEoc)));
        }
        // A header cut short.
        assert!(matches!(records(&[0x0c, 1, 0]).next(), Some(Err(mcap::McapError::UnexpectedEoc))));
    }
}
