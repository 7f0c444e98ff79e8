//! An MCAP file from fuzzed bytes, read without a mapping (ndrisk's own layout, JSON), with each MCAP mapping of
//! the fixtures (ROS 2 CDR, protobuf) and with each shipped preset (`preset:autoware`, `preset:osi`: their decode
//! plans, integer class codes, UUID ids, OSI sums), with small limits. Any panic is a bug.
#![no_main]
use libfuzzer_sys::fuzz_target;
use ndrisk::ingest::limits::IngestLimits;
use ndrisk::ingest::mapping::Mapping;

const MAPPINGS: [(&str, &str); 2] = [
    ("mapping.toml", include_str!("../../fixtures/foreign/mapping.toml")),
    ("mapping-protobuf.toml", include_str!("../../fixtures/foreign/mapping-protobuf.toml")),
];

fuzz_target!(|data: &[u8]| {
    let shm = std::path::Path::new("/dev/shm");
    let tmp = if shm.is_dir() { tempfile::NamedTempFile::new_in(shm) } else { tempfile::NamedTempFile::new() };
    let Ok(tmp) = tmp else { return };
    if std::fs::write(tmp.path(), data).is_err() {
        return;
    }
    let limits = IngestLimits {
        mcap_max_record_bytes: 1 << 20,
        mcap_max_chunk_bytes: 4 << 20,
        max_messages_per_trip: 100_000,
        max_samples_per_trip: 100_000,
        max_targets_per_frame: 64,
        ..IngestLimits::default()
    };
    let _ = ndrisk::ingest::mcap::read_trip_with(tmp.path(), None, &limits);
    for (name, text) in MAPPINGS {
        if let Ok(m) = Mapping::from_toml_str(text, name) {
            let _ = ndrisk::ingest::mcap::read_trip_with(tmp.path(), Some(&m), &limits);
        }
    }
    for name in ["autoware", "osi"] {
        if let Ok(m) = ndrisk::ingest::mapping::presets::preset(name) {
            let _ = ndrisk::ingest::mcap::read_trip_with(tmp.path(), Some(&m), &limits);
        }
    }
});
