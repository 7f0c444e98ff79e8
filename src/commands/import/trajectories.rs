//! `ndrisk import commonroad|highd`: the trajectory datasets recorded from above, every vehicle an ego
//! ([`crate::import::commonroad`], [`crate::import::highd`]). Files are read in parallel (and each file's egos
//! too); results are collected in path order, so the output does not depend on the thread count.

use super::{Imported, files, read};
use crate::commands::Ctx;
use crate::import::{commonroad, highd};
use anyhow::Context;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Import every CommonRoad scenario (`.xml`) under `input`; a file that is not one is skipped with a warning
/// (an error when it was given alone).
pub fn import_commonroad(ctx: &Ctx, input: &Path) -> anyhow::Result<Imported> {
    let settings = &ctx.config.import.commonroad;
    let (paths, walk_notes) =
        files(input, &|n| n.to_ascii_lowercase().ends_with(".xml"), ctx.config.ingest.limits.max_folder_depth)?;
    if paths.is_empty() {
        // The path exists, it holds nothing usable: a failure (exit 1), as every command has it.
        anyhow::bail!("{}: no .xml file found", input.display());
    }
    let single = input.is_file();
    let bar = crate::progress::bar(paths.len() as u64, "read");
    let results: Vec<anyhow::Result<commonroad::CommonroadImport>> = paths
        .par_iter()
        .map(|p| {
            let name = p.display().to_string();
            let f = super::open_input(p, &ctx.config.ingest.limits)?;
            let r = commonroad::import_commonroad(std::io::BufReader::new(f), &name, settings)
                .with_context(|| format!("cannot import {name} as a CommonRoad scenario"));
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let (mut trips, mut warnings) = (Vec::new(), walk_notes);
    let mut seen: BTreeMap<String, PathBuf> = BTreeMap::new();
    for (p, r) in paths.iter().zip(results) {
        let imp = match r {
            Ok(imp) => imp,
            Err(e) if !single && !ctx.strict => {
                warnings.push(format!("{}: file skipped", crate::error::chain(&e)));
                continue;
            }
            Err(e) => return Err(e),
        };
        if let Some(first) = seen.get(&imp.benchmark_id) {
            warnings.push(format!(
                "{}: benchmark id `{}` also in {}: trip ids would collide, file skipped",
                p.display(),
                imp.benchmark_id,
                first.display()
            ));
            continue;
        }
        seen.insert(imp.benchmark_id.clone(), p.clone());
        warnings.extend(imp.warnings.iter().map(ToString::to_string));
        trips.extend(imp.trips);
    }
    Ok((trips, warnings, paths.len()))
}

/// Import every highD-layout recording under `input` (a folder, or one of a recording's files).
pub fn import_highd(ctx: &Ctx, input: &Path) -> anyhow::Result<Imported> {
    let settings = &ctx.config.import.highd;
    let suffixes = [highd::TRACKS_SUFFIX, highd::TRACKS_META_SUFFIX, highd::RECORDING_META_SUFFIX];
    let layout = super::groups::Layout {
        dataset: "highD",
        unit: "recording",
        prefix: &highd::recording_prefix,
        required: &suffixes,
        suffixes: &suffixes,
    };
    let max_depth = ctx.config.ingest.limits.max_folder_depth;
    let (groups, mut warnings, _) = super::groups::file_groups(&layout, input, max_depth)?;
    let jobs: Vec<(String, [PathBuf; 3])> = groups
        .into_iter()
        .filter_map(|(prefix, files)| <[PathBuf; 3]>::try_from(files).ok().map(|f| (prefix, f)))
        .collect();
    let results: Vec<anyhow::Result<highd::HighdImport>> = jobs
        .par_iter()
        .map(|(prefix, [t, m, r])| {
            let lim = &ctx.config.ingest.limits;
            let (tt, mt, rt) = (read(t, lim)?, read(m, lim)?, read(r, lim)?);
            let (tn, mn, rn) = (t.display().to_string(), m.display().to_string(), r.display().to_string());
            let f =
                highd::HighdFiles { prefix, tracks: (&tn, &tt), tracks_meta: (&mn, &mt), recording_meta: (&rn, &rt) };
            highd::import_highd(f, settings).with_context(|| format!("cannot import highD recording {prefix}"))
        })
        .collect();
    let mut trips = Vec::new();
    for r in results {
        match r {
            Ok(imp) => {
                warnings.extend(imp.warnings.iter().map(ToString::to_string));
                trips.extend(imp.trips);
            }
            Err(e) if !ctx.strict && jobs.len() > 1 => {
                warnings.push(format!("{}: recording skipped", crate::error::chain(&e)))
            }
            Err(e) => return Err(e),
        }
    }
    Ok((trips, warnings, jobs.len() * 3))
}
