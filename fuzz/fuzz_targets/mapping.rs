//! A mapping file (TOML) from fuzzed text: parsed and checked. Any panic is a bug.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = ndrisk::ingest::mapping::Mapping::from_toml_str(text, "fuzz.toml");
    }
});
