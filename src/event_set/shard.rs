//! Sharded extraction (docs/scale.md): which trips belong to shard I of N, content digests of trips and outputs,
//! and the manifest `ndrisk extract` writes into every output folder.
//!
//! **Partition.** A trip's key is its path relative to LOGS, components joined with `/` (`.` when LOGS is the
//! trip itself). Its shard is `u64::from_be_bytes(sha256(key)[0..8]) mod N`. The rule depends on nothing but the
//! key and N, so adding or removing a trip never moves another trip, and every machine computes the same split.
//!
//! **Digests.** Hex SHA-256. An `.mcap` trip: the file's bytes. A CSV trip folder: its regular files directly
//! inside (subfolders such as camera frames are not read by ndrisk and not hashed), sorted by name, each as
//! name bytes, one 0x00 byte, the length as u64 little-endian, then the content.
//!
//! **Manifest** (`manifest.json`, data-schema/extract-manifest.schema.json): see [`Manifest`]. It is written last,
//! after every table, so a folder with a manifest whose output digests match holds a complete event set.

use crate::ingest::TripSource;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Read;
use std::path::{Path, PathBuf};

pub use super::files::MANIFEST_JSON;
/// Value of [`Manifest::format`] written by this version.
pub const MANIFEST_FORMAT: &str = "ndrisk-extract-manifest/1";
/// Value of [`Manifest::partition`]: the partition rule, spelled out.
pub const PARTITION_RULE: &str = "u64 big-endian of sha256(path relative to LOGS)[0..8] mod count";

/// A problem with shards or manifests; names the folders involved.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    /// `--shard` is not `I/N` with 0 ≤ I < N.
    #[error("--shard `{0}`: expected I/N with 0 <= I < N (shards are numbered 0..N-1), e.g. 0/4")]
    BadSpec(String),
    /// Filesystem.
    #[error("{path}: {source}")]
    Io {
        /// File or folder.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A folder without a (readable) manifest.
    #[error("{dir}: no usable {MANIFEST_JSON} ({why}); it was not written by `ndrisk extract` of this version")]
    NoManifest {
        /// Folder.
        dir: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// Two folders disagree on something that must be equal.
    #[error("{a} and {b} cannot be combined: {what} differs ({va} vs {vb})")]
    Mismatch {
        /// First folder.
        a: PathBuf,
        /// Second folder.
        b: PathBuf,
        /// What differs.
        what: &'static str,
        /// Value in `a`.
        va: String,
        /// Value in `b`.
        vb: String,
    },
    /// The same shard (or the same trip) in two folders.
    #[error("{a} and {b} overlap: both hold {what}")]
    Overlap {
        /// First folder.
        a: PathBuf,
        /// Second folder.
        b: PathBuf,
        /// Shard or trip.
        what: String,
    },
    /// Shards missing from a set.
    #[error("shard(s) {missing} of {count} missing (given: {given})")]
    Missing {
        /// The missing shards, `I/N`, comma separated.
        missing: String,
        /// N.
        count: u32,
        /// The folders given.
        given: String,
    },
    /// A manifest that contradicts itself.
    #[error("{dir}: {message}")]
    Inconsistent {
        /// Folder.
        dir: PathBuf,
        /// What is wrong.
        message: String,
    },
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ShardError + '_ {
    move |source| ShardError::Io { path: path.to_path_buf(), source }
}

/// Shard `index` of `count` (0 ≤ index < count); written `I/N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardSpec {
    /// I, from 0.
    pub index: u32,
    /// N, at least 1.
    pub count: u32,
}

impl ShardSpec {
    /// All trips: shard 0 of 1 (an unsharded `extract`).
    pub const WHOLE: ShardSpec = ShardSpec { index: 0, count: 1 };

    /// Whether the trip with relative path `key` belongs to this shard.
    pub fn contains(&self, key: &str) -> bool {
        shard_of(key, self.count) == self.index
    }
}

impl std::fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for ShardSpec {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || ShardError::BadSpec(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = i.trim().parse().map_err(|_| bad())?;
        let count: u32 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

/// The shard (0..count) of the trip with relative path `key` (module docs). `count` 0 is treated as 1.
pub fn shard_of(key: &str, count: u32) -> u32 {
    let d = Sha256::digest(key.as_bytes());
    let mut b = [0u8; 8];
    b.copy_from_slice(&d[..8]);
    (u64::from_be_bytes(b) % u64::from(count.max(1))) as u32
}

/// The partition key of `trip` found under `logs`: its relative path with `/` separators, `.` for LOGS itself.
pub fn relative_key(logs: &Path, trip: &Path) -> String {
    let rel = trip.strip_prefix(logs).unwrap_or(trip);
    let parts: Vec<String> = rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
    if parts.is_empty() { ".".to_string() } else { parts.join("/") }
}

/// This binary's tool version, as written into manifests.
pub fn tool_version() -> String {
    format!("ndrisk {}", env!("CARGO_PKG_VERSION"))
}

/// Size and hex SHA-256 of a file or a trip.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Digest256 {
    /// Bytes hashed (the content only).
    pub bytes: u64,
    /// Hex SHA-256 (module docs for trips).
    pub sha256: String,
}

fn hex(d: &[u8]) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(d.len() * 2);
    for b in d {
        let _ = write!(s, "{b:02x}");
    }
    s
}

fn hash_reader(h: &mut Sha256, path: &Path) -> Result<u64, ShardError> {
    let mut f = std::fs::File::open(path).map_err(io_err(path))?;
    let mut buf = vec![0u8; 1 << 20];
    let mut n = 0u64;
    loop {
        let k = f.read(&mut buf).map_err(io_err(path))?;
        if k == 0 {
            return Ok(n);
        }
        h.update(&buf[..k]);
        n += k as u64;
    }
}

/// Digest of one file's bytes.
pub fn digest_file(path: &Path) -> Result<Digest256, ShardError> {
    // Never open a FIFO or device to hash it (it could block for ever); the trip is refused when read.
    let meta = std::fs::metadata(path).map_err(io_err(path))?;
    if !meta.is_file() {
        return Err(ShardError::Io { path: path.to_path_buf(), source: std::io::Error::other("not a regular file") });
    }
    let mut h = Sha256::new();
    let bytes = hash_reader(&mut h, path)?;
    Ok(Digest256 { bytes, sha256: hex(&h.finalize()) })
}

/// Digest of a trip (module docs).
pub fn digest_trip(src: &TripSource) -> Result<Digest256, ShardError> {
    match src {
        TripSource::Mcap(p) => digest_file(p),
        TripSource::CsvDir(d) => {
            let mut files: Vec<PathBuf> = Vec::new();
            for e in std::fs::read_dir(d).map_err(io_err(d))? {
                let p = e.map_err(io_err(d))?.path();
                if p.is_file() {
                    files.push(p);
                }
            }
            files.sort();
            let mut h = Sha256::new();
            let mut total = 0u64;
            for p in files {
                let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                let len = std::fs::metadata(&p).map_err(io_err(&p))?.len();
                h.update(name.as_bytes());
                h.update([0u8]);
                h.update(len.to_le_bytes());
                let read = hash_reader(&mut h, &p)?;
                if read != len {
                    return Err(ShardError::Io {
                        path: p,
                        source: std::io::Error::other("file changed while it was hashed"),
                    });
                }
                total += len;
            }
            Ok(Digest256 { bytes: total, sha256: hex(&h.finalize()) })
        }
    }
}

/// The trips found under LOGS (all shards): how many, and a digest of their relative paths in path order (each
/// followed by `\n`). Shards of one set must agree on it, so shards made from different contents of LOGS (a trip
/// added between two array tasks) are refused.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Listing {
    /// Trips under LOGS.
    pub trips: usize,
    /// Hex SHA-256 of the relative paths.
    pub sha256: String,
}

impl Listing {
    /// The listing of these keys (in path order).
    pub fn of(keys: &[String]) -> Self {
        let mut h = Sha256::new();
        for k in keys {
            h.update(k.as_bytes());
            h.update(b"\n");
        }
        Self { trips: keys.len(), sha256: hex(&h.finalize()) }
    }
}

/// Digest of the settings that decide an extraction's output: the `[ingest]` and `[events]` tables of the effective
/// pipeline config (canonical JSON), the mapping file's bytes and the labels file's path (it is quoted in the
/// summary) and bytes.
pub fn settings_digest(
    config: &crate::config::PipelineConfig,
    mapping: Option<&[u8]>,
    labels: Option<(&str, &[u8])>,
    drivers: Option<(&str, &[u8])>,
) -> Result<String, ShardError> {
    let json = serde_json::to_string(&serde_json::json!({ "ingest": &config.ingest, "events": &config.events }))
        .map_err(|e| ShardError::Io { path: PathBuf::from("<settings>"), source: std::io::Error::other(e) })?;
    let mut h = Sha256::new();
    h.update(b"settings\0");
    h.update(json.as_bytes());
    h.update(b"\0mapping\0");
    if let Some(m) = mapping {
        h.update(Sha256::digest(m));
    }
    h.update(b"\0labels\0");
    if let Some((path, bytes)) = labels {
        h.update(path.as_bytes());
        h.update([0u8]);
        h.update(Sha256::digest(bytes));
    }
    // Only when given, so the digest of a run without a drivers file is what it was before the option existed.
    if let Some((path, bytes)) = drivers {
        h.update(b"\0drivers\0");
        h.update(path.as_bytes());
        h.update([0u8]);
        h.update(Sha256::digest(bytes));
    }
    Ok(hex(&h.finalize()))
}

/// What one trip of a shard gave, before trips with the same id are resolved (that happens over the whole set,
/// in path order, exactly as an unsharded `extract` does it).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TripRecord {
    /// Path relative to LOGS (the partition key).
    pub path: String,
    /// The trip as named in messages (LOGS as given, joined with the path).
    pub source: String,
    /// Size and digest of the trip's content (module docs).
    pub input: Digest256,
    /// Trip id when it was read and extracted.
    pub trip: Option<String>,
    /// Why it was skipped (when it was).
    pub skipped: Option<String>,
    /// Validation findings and extraction warnings.
    pub warnings: Vec<String>,
    /// Samples over all channels.
    pub samples: usize,
    /// Default lane used throughout.
    pub default_lane: bool,
    /// The ego's own lane changes found (never cut-ins; docs/events.md §5).
    #[serde(default)]
    pub ego_lane_changes: usize,
    /// The trip's times are absolute epoch stamps: the note saying so (`Trip::epoch_time_note`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epoch_time: Option<String>,
}

/// A label override (`--labels`) that matched no event of this folder, with its warning.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnusedOverride {
    /// Trip id.
    pub trip: String,
    /// Event id.
    pub event_id: u32,
    /// The warning `extract` gave for it.
    pub warning: String,
}

/// `manifest.json` of an extract (or merge) output folder.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// Tool and version that wrote the tables ([`tool_version`]).
    pub tool: String,
    /// Which shard this folder holds (`0/1`: all trips).
    pub shard: ShardSpec,
    /// [`PARTITION_RULE`].
    pub partition: String,
    /// LOGS as given on the command line (trip ids fall back to paths under it).
    pub logs: String,
    /// All trips under LOGS, every shard.
    pub listing: Listing,
    /// [`settings_digest`].
    pub settings_sha256: String,
    /// The trips of this shard, in path order.
    pub inputs: Vec<TripRecord>,
    /// Label overrides that matched no event here.
    pub labels_unused: Vec<UnusedOverride>,
    /// Size and digest of every table and summary.json.
    pub outputs: BTreeMap<String, Digest256>,
}

impl Manifest {
    /// Reads `dir/manifest.json`.
    pub fn read(dir: &Path) -> Result<Self, ShardError> {
        let path = dir.join(MANIFEST_JSON);
        let no = |why: String| ShardError::NoManifest { dir: dir.to_path_buf(), why };
        let text = std::fs::read_to_string(&path).map_err(|e| no(e.to_string()))?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| no(e.to_string()))?;
        if m.format != MANIFEST_FORMAT {
            return Err(no(format!("format `{}`, expected `{MANIFEST_FORMAT}`", m.format)));
        }
        Ok(m)
    }

    /// The JSON text written to `manifest.json` (pretty, trailing newline).
    pub fn to_json(&self) -> Result<String, ShardError> {
        serde_json::to_string_pretty(self)
            .map(|s| s + "\n")
            .map_err(|e| ShardError::Io { path: PathBuf::from(MANIFEST_JSON), source: std::io::Error::other(e) })
    }

    /// Whether the outputs named in the manifest are in `dir` with these sizes and digests.
    pub fn outputs_intact(&self, dir: &Path) -> bool {
        !self.outputs.is_empty()
            && self.outputs.iter().all(|(name, d)| {
                let p = dir.join(name);
                std::fs::metadata(&p).is_ok_and(|m| m.len() == d.bytes)
                    && digest_file(&p).is_ok_and(|x| x.sha256 == d.sha256)
            })
    }
}

/// Size and digest of each of `names` in `dir`.
pub fn digest_outputs(dir: &Path, names: &[&str]) -> Result<BTreeMap<String, Digest256>, ShardError> {
    names.iter().map(|n| Ok((n.to_string(), digest_file(&dir.join(n))?))).collect()
}

/// Checks that `sets` (folder, manifest) are the complete shards of one extraction: same tool, settings, LOGS,
/// listing and N; every shard 0..N-1 exactly once; no trip twice; each trip in the shard the rule gives it.
pub fn check_set(sets: &[(PathBuf, Manifest)]) -> Result<(), ShardError> {
    let Some((d0, m0)) = sets.first() else {
        return Err(ShardError::Missing { missing: "all".into(), count: 0, given: "none".into() });
    };
    let mut by_index: BTreeMap<u32, &PathBuf> = BTreeMap::new();
    let mut by_trip: BTreeMap<&str, &PathBuf> = BTreeMap::new();
    for (d, m) in sets {
        let mismatch = |what, va: &str, vb: &str| ShardError::Mismatch {
            a: d0.clone(),
            b: d.clone(),
            what,
            va: va.to_string(),
            vb: vb.to_string(),
        };
        if m.tool != m0.tool {
            return Err(mismatch("tool version", &m0.tool, &m.tool));
        }
        if m.settings_sha256 != m0.settings_sha256 {
            return Err(mismatch("settings digest", &m0.settings_sha256, &m.settings_sha256));
        }
        if m.partition != m0.partition {
            return Err(mismatch("partition rule", &m0.partition, &m.partition));
        }
        if m.shard.count != m0.shard.count {
            return Err(mismatch("shard count N", &m0.shard.to_string(), &m.shard.to_string()));
        }
        if m.logs != m0.logs {
            return Err(mismatch("LOGS as given", &m0.logs, &m.logs));
        }
        if m.listing != m0.listing {
            let show = |l: &Listing| format!("{} trips, listing {}", l.trips, &l.sha256[..l.sha256.len().min(12)]);
            return Err(mismatch("trips found under LOGS", &show(&m0.listing), &show(&m.listing)));
        }
        if let Some(prev) = by_index.insert(m.shard.index, d) {
            return Err(ShardError::Overlap { a: prev.clone(), b: d.clone(), what: format!("shard {}", m.shard) });
        }
        for r in &m.inputs {
            if !m.shard.contains(&r.path) {
                return Err(ShardError::Inconsistent {
                    dir: d.clone(),
                    message: format!("trip {} is not in shard {} by the partition rule", r.path, m.shard),
                });
            }
            if let Some(prev) = by_trip.insert(&r.path, d) {
                return Err(ShardError::Overlap { a: prev.clone(), b: d.clone(), what: format!("trip {}", r.path) });
            }
        }
    }
    let missing: Vec<String> =
        (0..m0.shard.count).filter(|i| !by_index.contains_key(i)).map(|i| format!("{i}/{}", m0.shard.count)).collect();
    if !missing.is_empty() {
        let given: Vec<String> = sets.iter().map(|(d, m)| format!("{} ({})", d.display(), m.shard)).collect();
        return Err(ShardError::Missing {
            missing: missing.join(", "),
            count: m0.shard.count,
            given: given.join(", "),
        });
    }
    if by_trip.len() != m0.listing.trips {
        return Err(ShardError::Inconsistent {
            dir: d0.clone(),
            message: format!(
                "the shards hold {} trips but LOGS had {} when they were made",
                by_trip.len(),
                m0.listing.trips
            ),
        });
    }
    Ok(())
}

/// The unused label overrides of a whole set: an override is unused when the folder holding the kept trip of
/// that id did not use it, or when no folder kept a trip of that id. `kept` maps trip id → index into `sets`.
pub fn unused_overrides(sets: &[(PathBuf, Manifest)], kept: &BTreeMap<String, usize>) -> Vec<UnusedOverride> {
    let mut candidates: BTreeMap<(String, u32), &UnusedOverride> = BTreeMap::new();
    for (_, m) in sets {
        for u in &m.labels_unused {
            candidates.entry((u.trip.clone(), u.event_id)).or_insert(u);
        }
    }
    let unused_in: Vec<BTreeSet<(String, u32)>> =
        sets.iter().map(|(_, m)| m.labels_unused.iter().map(|u| (u.trip.clone(), u.event_id)).collect()).collect();
    candidates
        .into_iter()
        .filter(|(k, _)| match kept.get(&k.0) {
            Some(&i) => unused_in.get(i).is_some_and(|s| s.contains(k)),
            None => true,
        })
        .map(|(_, u)| u.clone())
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn spec_parses_and_rejects() {
        assert_eq!("2/4".parse::<ShardSpec>().unwrap(), ShardSpec { index: 2, count: 4 });
        assert_eq!(ShardSpec { index: 2, count: 4 }.to_string(), "2/4");
        for bad in ["4/4", "1/0", "x/2", "3", "-1/2", ""] {
            assert!(bad.parse::<ShardSpec>().is_err(), "{bad}");
        }
    }

    #[test]
    fn partition_is_stable_and_spread() {
        // Fixed values (computed independently with Python's hashlib): the rule must never change silently, or
        // existing shard folders would no longer merge (docs/scale.md quotes it).
        assert_eq!(shard_of("trip_0000", 1), 0);
        assert_eq!([shard_of("trip_0000", 4), shard_of("trip_0000", 3), shard_of("trip_0000", 1000)], [0, 1, 296]);
        assert_eq!([shard_of("fleet/car1/trip_0042", 4), shard_of("fleet/car1/trip_0042", 1000)], [2, 894]);
        assert_eq!([shard_of("a/b.mcap", 4), shard_of("a/b.mcap", 3), shard_of("a/b.mcap", 1000)], [3, 0, 351]);
        let keys: Vec<String> = (0..400).map(|i| format!("fleet/car{}/trip_{i:04}", i % 7)).collect();
        let mut counts = [0usize; 4];
        for k in &keys {
            counts[shard_of(k, 4) as usize] += 1;
        }
        assert!(counts.iter().all(|&c| c > 70), "{counts:?}");
        let d = Sha256::digest(b"trip_0000");
        let mut b = [0u8; 8];
        b.copy_from_slice(&d[..8]);
        assert_eq!(shard_of("trip_0000", 3) as u64, u64::from_be_bytes(b) % 3);
    }

    #[test]
    fn relative_keys_use_slashes() {
        assert_eq!(relative_key(Path::new("/a/logs"), Path::new("/a/logs/x/y.mcap")), "x/y.mcap");
        assert_eq!(relative_key(Path::new("/a/logs"), Path::new("/a/logs")), ".");
        assert_eq!(relative_key(Path::new("logs/"), Path::new("logs/t1")), "t1");
    }

    #[test]
    fn trip_digest_covers_names_and_content() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("ego.csv"), "t,speed\n0,1\n").unwrap();
        let a = digest_trip(&TripSource::CsvDir(d.path().to_path_buf())).unwrap();
        std::fs::write(d.path().join("ego.csv"), "t,speed\n0,2\n").unwrap();
        let b = digest_trip(&TripSource::CsvDir(d.path().to_path_buf())).unwrap();
        assert_ne!(a.sha256, b.sha256);
        assert_eq!(a.bytes, 12);
        std::fs::create_dir(d.path().join("frames")).unwrap();
        std::fs::write(d.path().join("frames/0.jpg"), "x").unwrap();
        assert_eq!(digest_trip(&TripSource::CsvDir(d.path().to_path_buf())).unwrap(), b);
    }

    fn manifest(index: u32, count: u32, paths: &[&str]) -> Manifest {
        Manifest {
            format: MANIFEST_FORMAT.into(),
            tool: tool_version(),
            shard: ShardSpec { index, count },
            partition: PARTITION_RULE.into(),
            logs: "logs".into(),
            listing: Listing { trips: 3, sha256: "abc".into() },
            settings_sha256: "s".into(),
            inputs: paths
                .iter()
                .map(|p| TripRecord {
                    path: p.to_string(),
                    source: format!("logs/{p}"),
                    input: Digest256 { bytes: 0, sha256: String::new() },
                    trip: Some(p.to_string()),
                    skipped: None,
                    warnings: vec![],
                    samples: 0,
                    default_lane: false,
                    ego_lane_changes: 0,
                    epoch_time: None,
                })
                .collect(),
            labels_unused: vec![],
            outputs: BTreeMap::new(),
        }
    }

    #[test]
    fn set_checks_name_the_folders() {
        let keys = ["a", "b", "c"];
        let by = |i: u32| keys.iter().copied().filter(|k| shard_of(k, 2) == i).collect::<Vec<_>>();
        let s0 = (PathBuf::from("out/s0"), manifest(0, 2, &by(0)));
        let s1 = (PathBuf::from("out/s1"), manifest(1, 2, &by(1)));
        assert!(check_set(&[s0.clone(), s1.clone()]).is_ok());
        let e = check_set(std::slice::from_ref(&s0)).unwrap_err().to_string();
        assert!(e.contains("1/2") && e.contains("out/s0"), "{e}");
        let e = check_set(&[s0.clone(), s0.clone()]).unwrap_err().to_string();
        assert!(e.contains("overlap") && e.contains("shard 0/2"), "{e}");
        let mut other = s1.clone();
        other.1.settings_sha256 = "t".into();
        let e = check_set(&[s0.clone(), other]).unwrap_err().to_string();
        assert!(e.contains("out/s0") && e.contains("out/s1") && e.contains("settings"), "{e}");
        let mut other = s1.clone();
        other.1.tool = "ndrisk 9.9.9".into();
        let e = check_set(&[s0.clone(), other]).unwrap_err().to_string();
        assert!(e.contains("tool version") && e.contains("9.9.9"), "{e}");
        let mut other = s1;
        other.1.listing.trips = 4;
        assert!(check_set(&[s0, other]).unwrap_err().to_string().contains("trips found under LOGS"));
    }

    #[test]
    fn schema_names_every_key_of_the_manifest() {
        let schema: serde_json::Value =
            serde_json::from_str(include_str!("../../data-schema/extract-manifest.schema.json")).unwrap();
        let mut m = manifest(0, 1, &["a"]);
        m.labels_unused.push(UnusedOverride { trip: "a".into(), event_id: 1, warning: "w".into() });
        m.outputs.insert("events.csv".into(), Digest256 { bytes: 1, sha256: "x".into() });
        let v = serde_json::to_value(&m).unwrap();
        let keys = |o: &serde_json::Value| {
            let mut k: Vec<String> = o.as_object().unwrap().keys().cloned().collect();
            k.sort();
            k
        };
        let props = |s: &serde_json::Value| keys(&s["properties"]);
        let req = |s: &serde_json::Value| {
            let mut r: Vec<String> =
                s["required"].as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_string()).collect();
            r.sort();
            r
        };
        let p = &schema["properties"];
        assert_eq!(keys(&v), props(&schema));
        assert_eq!(keys(&v), req(&schema));
        for (field, sch) in [
            (&v["shard"], &p["shard"]),
            (&v["listing"], &p["listing"]),
            (&v["inputs"][0], &p["inputs"]["items"]),
            (&v["labels_unused"][0], &p["labels_unused"]["items"]),
            (&v["inputs"][0]["input"], &schema["$defs"]["digest"]),
        ] {
            assert_eq!(keys(field), props(sch));
            assert_eq!(keys(field), req(sch));
        }
        assert_eq!(p["format"]["const"], MANIFEST_FORMAT);
    }
}
