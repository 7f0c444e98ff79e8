//! A CommonRoad scenario (XML) from fuzzed bytes, imported with the default settings: the streaming XML reader,
//! the lanelet network and the ego-centric trips. Any panic is a bug.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let settings = ndrisk::config::PipelineConfig::default().import.commonroad;
    let _ = ndrisk::import::commonroad::import_commonroad(data, "fuzz.xml", &settings);
});
