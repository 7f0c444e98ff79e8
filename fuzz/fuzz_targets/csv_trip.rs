//! A CSV trip folder from fuzzed bytes: `ego.csv`, `targets.csv` and `lanes.csv` are the input cut at the first
//! two `\0` bytes (a missing part leaves its file out). Read with small limits, then validated and extracted:
//! any panic is a bug; errors are expected.
#![no_main]
use libfuzzer_sys::fuzz_target;
use ndrisk::ingest::limits::IngestLimits;

fuzz_target!(|data: &[u8]| {
    let Ok(dir) = tempfile::Builder::new().prefix("fz").tempdir_in(scratch()) else { return };
    let mut parts = data.splitn(3, |&b| b == 0);
    for name in ["ego.csv", "targets.csv", "lanes.csv"] {
        if let Some(p) = parts.next() {
            let _ = std::fs::write(dir.path().join(name), p);
        }
    }
    let limits = IngestLimits {
        max_samples_per_trip: 100_000,
        max_targets_per_frame: 64,
        max_csv_line_bytes: 4096,
        ..IngestLimits::default()
    };
    if let Ok(trip) = ndrisk::ingest::csv::read_trip_with(dir.path(), None, &limits) {
        let cfg = ndrisk::config::PipelineConfig::default();
        let _ = ndrisk::ingest::validate::validate_trip_with(&trip, "fuzz", &cfg.ingest.validate);
        let _ = ndrisk::events::extract_trip(&trip, &cfg.events, &cfg.ingest);
    }
});

/// tmpfs when there is one: the target writes a folder per input.
fn scratch() -> std::path::PathBuf {
    let shm = std::path::Path::new("/dev/shm");
    if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() }
}
