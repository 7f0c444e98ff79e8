//! Mapping presets shipped in the binary (`--mapping preset:NAME`): the files of `mappings/` in the repository,
//! embedded, so a preset works from any folder and a user can copy its file to start their own mapping.
//! Documented column by column in docs/mcap.md.

use super::Mapping;
use crate::ingest::error::IngestError;

/// Prefix of a `--mapping` argument naming a preset.
pub const PREFIX: &str = "preset:";

/// Name, file in `mappings/`, and text of every preset.
pub const PRESETS: &[(&str, &str, &str)] = &[
    ("autoware", "mappings/autoware.toml", include_str!("../../../mappings/autoware.toml")),
    ("osi", "mappings/osi.toml", include_str!("../../../mappings/osi.toml")),
];

/// The preset's name when `arg` is `preset:NAME`.
pub fn preset_name(arg: &str) -> Option<&str> {
    arg.strip_prefix(PREFIX)
}

/// The text of preset `name`; an unknown name is an error listing the presets.
pub fn preset_text(name: &str) -> Result<&'static str, IngestError> {
    PRESETS.iter().find(|(n, _, _)| *n == name).map(|(_, _, text)| *text).ok_or_else(|| {
        let known: Vec<String> = PRESETS.iter().map(|(n, _, _)| format!("{PREFIX}{n}")).collect();
        IngestError::Mapping {
            file: format!("{PREFIX}{name}"),
            message: format!("no such preset (presets: {})", known.join(", ")),
        }
    })
}

/// Largest mapping file read, bytes (a mapping is a few kB of TOML).
pub const MAX_MAPPING_BYTES: u64 = 16 << 20;

/// The bytes of a `--mapping` argument: the preset's text for `preset:NAME`, else the file's bytes.
pub fn mapping_bytes(path: &std::path::Path) -> Result<Vec<u8>, IngestError> {
    match path.to_str().and_then(preset_name) {
        Some(name) => Ok(preset_text(name)?.as_bytes().to_vec()),
        None => {
            // A regular file (a FIFO is never opened) of at most MAX_MAPPING_BYTES.
            let f = crate::ingest::open_regular(path, "file")?;
            let mut bytes = Vec::new();
            std::io::Read::read_to_end(&mut std::io::Read::take(f, MAX_MAPPING_BYTES + 1), &mut bytes)
                .map_err(|e| IngestError::io(path.display(), e))?;
            if bytes.len() as u64 > MAX_MAPPING_BYTES {
                let message = format!("larger than {MAX_MAPPING_BYTES} bytes: not a mapping file");
                return Err(IngestError::Format { file: path.display().to_string(), channel: "file".into(), message });
            }
            Ok(bytes)
        }
    }
}

/// The parsed and checked preset `name`.
pub fn preset(name: &str) -> Result<Mapping, IngestError> {
    Mapping::from_toml_str(preset_text(name)?, &format!("{PREFIX}{name}"))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_and_is_its_repository_file() {
        for (name, file, text) in PRESETS {
            let m = preset(name).unwrap();
            assert!(m.ego.topic.is_some() && m.targets.topic.is_some(), "{name}");
            let on_disk = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file)).unwrap();
            assert_eq!(&on_disk, text, "{file}");
        }
    }

    #[test]
    fn unknown_preset_lists_the_presets() {
        let e = preset("nope").unwrap_err().to_string();
        assert!(e.starts_with("preset:nope: mapping: no such preset"), "{e}");
        assert!(e.contains("preset:autoware") && e.contains("preset:osi"), "{e}");
    }
}
