//! Length prefixes inside an MCAP record checked against the record's own size before the `mcap` crate parses
//! it. The crate reserves a string's or byte array's claimed length up front, so a record of a few bytes that
//! claims a 2 GiB string reserved 2 GiB (found by fuzzing, target `mcap_trip`; docs/reliability.md "Fuzzing").
//! Field layouts are those of the MCAP specification (<https://mcap.dev/spec>); fields appended by later
//! versions of the format are ignored, as readers must.

/// One field of a record.
#[derive(Clone, Copy)]
enum F {
    U16,
    U32,
    U64,
    /// u32 length + UTF-8 bytes.
    Str,
    /// u32 length + bytes.
    Bytes32,
    /// u64 length + bytes.
    Bytes64,
    /// u32 byte length + entries of fixed size (arrays, maps of integers).
    Fixed,
    /// u32 byte length + (string, string) entries.
    StrMap,
}

fn layout(op: u8) -> &'static [F] {
    use F::*;
    match op {
        0x01 => &[Str, Str],                                      // Header: profile, library
        0x03 => &[U16, Str, Str, Bytes32],                        // Schema
        0x04 => &[U16, U16, Str, Str, StrMap],                    // Channel
        0x06 => &[U64, U64, U64, U32, Str, Bytes64],              // Chunk
        0x07 => &[U16, Fixed],                                    // MessageIndex
        0x08 => &[U64, U64, U64, U64, Fixed, U64, Str, U64, U64], // ChunkIndex
        0x09 => &[U64, U64, Str, Str, Bytes64],                   // Attachment
        0x0A => &[U64, U64, U64, U64, U64, Str, Str],             // AttachmentIndex
        0x0B => &[U64, U16, U32, U32, U32, U32, U64, U64, Fixed], // Statistics
        0x0C => &[Str, StrMap],                                   // Metadata
        0x0D => &[U64, U64, Str],                                 // MetadataIndex
        _ => &[],
    }
}

struct Cur<'a> {
    rest: &'a [u8],
}

impl<'a> Cur<'a> {
    fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        match usize::try_from(n).ok().filter(|&n| n <= self.rest.len()) {
            Some(n) => {
                let (h, t) = self.rest.split_at(n);
                self.rest = t;
                Ok(h)
            }
            None => Err(format!("{what} claims {n} bytes but {} are left in the record", self.rest.len())),
        }
    }

    fn int(&mut self, size: u64, what: &str) -> Result<u64, String> {
        let b = self.take(size, what)?;
        let mut a = [0u8; 8];
        a[..b.len()].copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    fn field(&mut self, f: F) -> Result<(), String> {
        match f {
            F::U16 => self.int(2, "a field").map(drop),
            F::U32 => self.int(4, "a field").map(drop),
            F::U64 => self.int(8, "a field").map(drop),
            F::Str | F::Bytes32 | F::Fixed => {
                let n = self.int(4, "a length")?;
                self.take(n, "a string or array").map(drop)
            }
            F::Bytes64 => {
                let n = self.int(8, "a length")?;
                self.take(n, "a byte array").map(drop)
            }
            F::StrMap => {
                let n = self.int(4, "a length")?;
                let mut map = Cur { rest: self.take(n, "a map")? };
                while !map.rest.is_empty() {
                    map.field(F::Str)?;
                    map.field(F::Str)?;
                }
                Ok(())
            }
        }
    }
}

/// Every length prefix of record `op` fits inside `data`; else what claims too much.
pub(crate) fn check(op: u8, data: &[u8]) -> Result<(), String> {
    let mut c = Cur { rest: data };
    for &f in layout(op) {
        c.field(f)?;
    }
    Ok(())
}

/// Walks the top-level records of an MCAP file (after its 8-byte magic, up to the footer) and, inside every
/// uncompressed chunk, the records' length prefixes: each inner record must fit in what is left of its chunk. The
/// `mcap` crate (0.26) subtracts an inner record's length from the chunk's remaining bytes without this check
/// (found by fuzzing, fixtures/fuzz/README.md). Reads headers only (compressed chunks are skipped by a seek); a
/// file cut short ends the walk quietly, the library then reports it. Returns what does not fit.
pub(crate) fn check_uncompressed_chunks(file: &mut std::fs::File, size: u64) -> Result<(), String> {
    use std::io::{Read, Seek};
    let mut r = std::io::BufReader::with_capacity(64 << 10, &mut *file);
    let mut pos = 8u64;
    let seek_to = |r: &mut std::io::BufReader<&mut std::fs::File>, at: u64| r.seek(std::io::SeekFrom::Start(at));
    let mut head = [0u8; 9];
    let read_head = |r: &mut std::io::BufReader<&mut std::fs::File>, head: &mut [u8; 9]| -> Option<(u8, u64)> {
        r.read_exact(head).ok()?;
        let mut len = [0u8; 8];
        len.copy_from_slice(&head[1..]);
        Some((head[0], u64::from_le_bytes(len)))
    };
    if seek_to(&mut r, pos).is_err() {
        return Ok(());
    }
    // `cur`: where the reader is; moves are relative, so records inside the buffer cost no system call.
    let mut cur = pos;
    let skip = |r: &mut std::io::BufReader<&mut std::fs::File>, cur: &mut u64, to: u64| -> bool {
        let ok = i64::try_from(i128::from(to) - i128::from(*cur)).is_ok_and(|d| r.seek_relative(d).is_ok());
        *cur = to;
        ok
    };
    while pos.saturating_add(9) <= size {
        let Some((op, len)) = read_head(&mut r, &mut head) else { return Ok(()) };
        cur += 9;
        let body = pos + 9;
        // A chunk is read as a stream, so one claiming more than the file holds is still walked up to its end.
        let end = body.saturating_add(len);
        if op == 0x02 || (end > size && op != 0x06) {
            return Ok(()); // the footer (the magic follows), or a record the library will find cut short
        }
        let end = end.min(size);
        if op == 0x06 && end - body >= 28 + 4 {
            let mut fixed = [0u8; 32];
            if r.read_exact(&mut fixed).is_err() {
                return Ok(());
            }
            cur += 32;
            let clen = u64::from(u32::from_le_bytes([fixed[28], fixed[29], fixed[30], fixed[31]]));
            if clen == 0 && end - body >= 32 + 8 {
                let mut rl = [0u8; 8];
                if r.read_exact(&mut rl).is_err() {
                    return Ok(());
                }
                cur += 8;
                // The declared length of the records, as the library counts it down.
                let mut left = u64::from_le_bytes(rl);
                let mut at = body + 40;
                while left > 0 {
                    let Some((_, l)) = read_head(&mut r, &mut head) else { return Ok(()) };
                    cur += 9;
                    let need = l.saturating_add(9);
                    if need > left {
                        return Err(format!(
                            "chunk at byte {pos}: the record at byte {at} claims {need} bytes (9-byte header + {l}), \
                             the chunk's records have {left} left"
                        ));
                    }
                    left -= need;
                    at = at.saturating_add(need);
                    if !skip(&mut r, &mut cur, at) {
                        return Ok(());
                    }
                }
            }
        }
        pos = end;
        if !skip(&mut r, &mut cur, pos) {
            return Ok(());
        }
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn s(v: &str) -> Vec<u8> {
        let mut b = u32::try_from(v.len()).unwrap().to_le_bytes().to_vec();
        b.extend_from_slice(v.as_bytes());
        b
    }

    #[test]
    fn valid_records_pass_and_huge_claims_are_refused() {
        let header = [s("ros2"), s("ndrisk")].concat();
        assert!(check(0x01, &header).is_ok());
        // Fields appended by a later version are ignored.
        assert!(check(0x01, &[header.clone(), vec![1, 2, 3]].concat()).is_ok());
        // A profile string claiming 2 GiB in a 12-byte record.
        let bad = [0x8000_0000u32.to_le_bytes().to_vec(), b"ndrisk!!".to_vec()].concat();
        let e = check(0x01, &bad).unwrap_err();
        assert!(e.contains("2147483648") && e.contains("8 are left"), "{e}");
        // Channel metadata: a map entry whose key claims more than the map holds.
        let map = [s("k"), 0xFFFF_FFF0u32.to_le_bytes().to_vec()].concat();
        let channel = [vec![1, 0, 2, 0], s("/t"), s("json"), s(""), vec![]].concat();
        let channel_ok = [vec![1, 0, 2, 0], s("/t"), s("json"), (0u32).to_le_bytes().to_vec()].concat();
        assert!(check(0x04, &channel_ok).is_ok());
        let mut channel_bad = [vec![1, 0, 2, 0], s("/t"), s("json")].concat();
        channel_bad.extend_from_slice(&u32::try_from(map.len()).unwrap().to_le_bytes());
        channel_bad.extend_from_slice(&map);
        assert!(check(0x04, &channel_bad).is_err());
        assert!(check(0x04, &channel).is_ok());
        // Messages and unknown opcodes are not length-prefixed: nothing to check.
        assert!(check(0x05, &[0xFF; 3]).is_ok() && check(0x80, &[]).is_ok());
    }

    #[test]
    fn fuzz_regression_string_length() {
        // fixtures/fuzz/README.md: the input reserved 2.3 GB before this check.
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fuzz/mcap_trip-oom-string-length.mcap");
        let e = crate::ingest::mcap::read_trip(&p, None).unwrap_err().to_string();
        assert!(e.contains("mcap_trip-oom-string-length.mcap") && e.contains("claims"), "{e}");
    }

    #[test]
    fn fuzz_regression_chunk_record_overflow() {
        // fixtures/fuzz/README.md: an uncompressed chunk whose inner record claims more bytes than the chunk holds;
        // the mcap crate's reader panicked (subtract with overflow) with overflow checks on.
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let p = root.join("fixtures/fuzz/mcap_trip-chunk-record-overflow.mcap");
        let e = crate::ingest::mcap::read_trip(&p, None).unwrap_err().to_string();
        assert!(e.contains("mcap_trip-chunk-record-overflow.mcap") && e.contains("claims"), "{e}");
        let text = std::fs::read_to_string(root.join("fixtures/foreign/mapping-protobuf.toml")).unwrap();
        let m = crate::ingest::mapping::Mapping::from_toml_str(&text, "mapping-protobuf.toml").unwrap();
        let e = crate::ingest::mcap::read_trip(&p, Some(&m)).unwrap_err().to_string();
        assert!(e.contains("mcap_trip-chunk-record-overflow.mcap"), "{e}");
    }

    #[test]
    fn fuzz_regression_protobuf_unknown_syntax() {
        // fixtures/fuzz/README.md: prost-reflect panicked on this schema's `syntax` before the check in
        // decode/protobuf.rs. Read as the fuzz target reads it: with the protobuf fixture mapping.
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let p = root.join("fixtures/fuzz/mcap_trip-protobuf-unknown-syntax.mcap");
        let text = std::fs::read_to_string(root.join("fixtures/foreign/mapping-protobuf.toml")).unwrap();
        let m = crate::ingest::mapping::Mapping::from_toml_str(&text, "mapping-protobuf.toml").unwrap();
        let e = crate::ingest::mcap::read_trip(&p, Some(&m)).unwrap_err().to_string();
        assert!(e.contains("mcap_trip-protobuf-unknown-syntax.mcap") && e.contains("protobuf syntax"), "{e}");
    }
}
