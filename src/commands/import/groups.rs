//! Datasets whose recordings are groups of files `<prefix><suffix>` in one folder (comma2k19 segments, highD
//! recordings): find the groups under the input (a folder, or one file of a group), keep those with every
//! required file, and skip with a warning a group with a file missing or a prefix seen in another folder (the trip
//! ids would collide).

use super::files;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// How a dataset names its files.
pub(super) struct Layout<'a> {
    /// The dataset's name in messages.
    pub dataset: &'a str,
    /// What one group is called (`segment`, `recording`).
    pub unit: &'a str,
    /// The group prefix of a file name, `None` when the file is not one of the dataset's.
    pub prefix: &'a dyn Fn(&str) -> Option<&str>,
    /// The suffixes every group must have, in the order the paths are returned.
    pub required: &'a [&'a str],
    /// Every suffix of the dataset (for the message on a wrong file name).
    pub suffixes: &'a [&'a str],
}

/// One complete group: its prefix and its required files, in [`Layout::required`] order.
pub(super) type Group = (String, Vec<PathBuf>);

/// The complete groups under `input`, the warnings on skipped ones, and how many files were listed.
pub(super) fn file_groups(
    layout: &Layout<'_>,
    input: &Path,
    max_depth: usize,
) -> anyhow::Result<(Vec<Group>, Vec<String>, usize)> {
    let Layout { dataset, unit, prefix: prefix_of, required, suffixes } = layout;
    let name_of = |p: &Path| p.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
    let root = if input.is_file() { input.parent().unwrap_or(Path::new(".")) } else { input };
    let only = input.is_file().then(|| prefix_of(&name_of(input)).map(str::to_string));
    if let Some(None) = only {
        // The path exists, it holds nothing usable: a failure (exit 1), as every command has it.
        anyhow::bail!("{}: not a {dataset} file (expected a name ending in {})", input.display(), suffixes.join(", "));
    }
    let only = only.flatten();
    let (paths, walk_notes) = files(root, &|n| prefix_of(n).is_some(), max_depth)?;
    let mut groups: BTreeSet<(PathBuf, String)> = BTreeSet::new();
    for p in &paths {
        if let Some(prefix) = prefix_of(&name_of(p))
            && only.as_deref().is_none_or(|o| o == prefix)
        {
            groups.insert((p.parent().map(Path::to_path_buf).unwrap_or_default(), prefix.to_string()));
        }
    }
    let mut warnings = walk_notes;
    let mut complete = Vec::new();
    let mut seen: BTreeMap<String, PathBuf> = BTreeMap::new();
    for (folder, prefix) in groups {
        let names: Vec<PathBuf> = required.iter().map(|s| folder.join(format!("{prefix}{s}"))).collect();
        if let Some(missing) = names.iter().find(|p| !p.is_file()) {
            let (f, m) = (folder.display(), missing.display());
            warnings.push(format!("{f}: {unit} `{prefix}` skipped: {m} is missing"));
            continue;
        }
        if let Some(first) = seen.get(&prefix) {
            let (f, o) = (folder.display(), first.display());
            warnings.push(format!("{f}: {unit} `{prefix}` also in {o}: trip ids would collide, skipped"));
            continue;
        }
        seen.insert(prefix.clone(), folder);
        complete.push((prefix, names));
    }
    if complete.is_empty() && warnings.is_empty() {
        let named: Vec<String> = required.iter().map(|s| format!("<{unit}>{s}")).collect();
        anyhow::bail!("{}: no {dataset} {unit} found (files named {})", input.display(), named.join(", "));
    }
    Ok((complete, warnings, paths.len()))
}
