//! A highD recording (`XX_tracks.csv`, `XX_tracksMeta.csv`, `XX_recordingMeta.csv` text, cut at the first two
//! `\0`) from fuzzed bytes, imported with the default settings. Any panic is a bug.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let mut parts = text.splitn(3, '\0');
    let (tracks, meta, rec) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let settings = ndrisk::config::PipelineConfig::default().import.highd;
    let files = ndrisk::import::highd::HighdFiles {
        prefix: "01",
        tracks: ("01_tracks.csv", tracks),
        tracks_meta: ("01_tracksMeta.csv", meta),
        recording_meta: ("01_recordingMeta.csv", rec),
    };
    let _ = ndrisk::import::highd::import_highd(files, &settings);
});
