//! `ndrisk import openacc|comma2k19|commonroad|highd INPUT --out DIR`: real public datasets → canonical CSV trip folders
//! (docs/data-format.md). The parsing is in [`crate::import`]; this file finds the input files, reads
//! them, writes one folder per trip (`DIR/<trip id>/`, atomically via [`crate::ingest::csv::write_trip`]) and turns
//! the importers' warnings into [`Outcome::Warnings`] (exit 3; `--strict` stops at the first, exit 1).

use super::UsageError;
use crate::commands::Ctx;
use crate::import::{comma2k19, openacc};
use crate::output_set::Prior;
use crate::progress::{say, tell};
use crate::warnings::Outcome;

mod groups;
mod trajectories;
use crate::ingest::Trip;
use anyhow::Context;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Datasets `ndrisk import` understands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Dataset {
    /// JRC OpenACC platoon CSV files: one trip per leader → follower pair.
    Openacc,
    /// comma2k19 CSV exports (`<segment>_ego_can.csv`, `<segment>_radar_tracks.csv`): one trip per segment.
    Comma2k19,
    /// CommonRoad XML scenarios (`.xml`): one trip per vehicle of ≥ 5 s, seen from it.
    Commonroad,
    /// highD-layout recordings (`XX_tracks.csv`, `XX_tracksMeta.csv`, `XX_recordingMeta.csv`): one trip per
    /// vehicle of ≥ 5 s, seen from it.
    Highd,
}

/// Arguments of `ndrisk import`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Which dataset INPUT holds.
    #[arg(value_enum)]
    pub dataset: Dataset,
    /// OpenACC: a .csv file or a folder searched recursively for .csv files. comma2k19: a folder searched
    /// recursively for `<segment>_ego_can.csv` + `<segment>_radar_tracks.csv` (or one of those files).
    /// commonroad: a .xml file or a folder searched recursively for .xml files. highd: a folder searched
    /// recursively for recordings (the three files sharing an `XX_` prefix).
    #[arg(value_parser = super::args::existing)]
    pub input: PathBuf,
    /// Output root: one trip folder per trip, `DIR/<file stem>/<leader>-<follower>/`, `DIR/<segment>/`,
    /// `DIR/<benchmark id>/<obstacle id>/` or `DIR/<recording>/<vehicle id>/`.
    /// Replaced as a whole only when it holds an earlier output of this command (its `.ndrisk-set` marker
    /// says so); an existing non-empty folder that does not is refused unless --replace.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace --out even when it is not an earlier output of this command: everything in it is deleted.
    #[arg(long)]
    pub replace: bool,
    /// Add the trips to the import set already in --out: the set stays whole (the earlier and the new trips are
    /// published together); a trip id already there is skipped with a warning.
    #[arg(long, conflicts_with = "replace")]
    pub append: bool,
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    // The trip folders are written into a staging folder and published as one set (docs/reliability.md, "Output
    // sets"). Taken before the input is read, so a second writer or an --out holding the input is refused at once.
    // An earlier import in DIR is kept only with --append: its trips are linked into the staging folder first.
    let mut set = super::begin_out_as(&args.out, &[&args.input], "import")?;
    let earlier = match set.prior().clone() {
        Prior::Empty => 0,
        Prior::Other(found) if args.replace => {
            set.replaces(format!("--replace; it {found}"));
            0
        }
        Prior::Other(found) => {
            super::refuse_unless_replace(&args.out, &found, args.replace)?;
            0
        }
        Prior::Own(m) if args.append => {
            let n = crate::output_set::link_tree(&args.out, set.staging(), crate::ingest::EGO_CSV)
                .with_context(|| format!("cannot take over the trips of {}", args.out.display()))?;
            tell!("appending to {}: {}", args.out.display(), m.what);
            n
        }
        Prior::Own(m) if args.replace => {
            set.replaces(format!("previous contents: {}", m.what));
            0
        }
        Prior::Own(m) => {
            return Err(UsageError(format!(
                "--out {} already holds an import ({}); pass --append to add these trips to it, --replace to \
                 replace it, or choose another --out",
                args.out.display(),
                m.what
            ))
            .into());
        }
    };
    let (trips, mut warnings, sources) = match args.dataset {
        Dataset::Openacc => import_openacc(ctx, &args.input)?,
        Dataset::Comma2k19 => import_comma2k19(ctx, &args.input)?,
        Dataset::Commonroad => trajectories::import_commonroad(ctx, &args.input)?,
        Dataset::Highd => trajectories::import_highd(ctx, &args.input)?,
    };
    if ctx.strict
        && let Some(w) = warnings.first()
    {
        anyhow::bail!("--strict: {w}");
    }
    if trips.is_empty() {
        let mut msg = format!("no trip imported from {}", args.input.display());
        for w in &warnings {
            msg.push_str(&format!("\n  {w}"));
        }
        anyhow::bail!(msg);
    }
    let per_unit = match args.dataset {
        Dataset::Openacc | Dataset::Commonroad => 1,
        Dataset::Comma2k19 => 2,
        Dataset::Highd => 3,
    };
    check_skipped_share(&warnings, sources / per_unit, ctx.config.outcome.max_skipped_share, &args)?;
    let (trips, already): (Vec<&Trip>, Vec<&Trip>) =
        trips.iter().partition(|t| !set.staging().join(&t.meta.id).join(crate::ingest::EGO_CSV).exists());
    for t in &already {
        warnings.push(format!(
            "{}: trip {} is already in {}; the earlier one is kept",
            args.input.display(),
            t.meta.id,
            args.out.display()
        ));
    }
    let bar = crate::progress::bar(trips.len() as u64, "import");
    trips.par_iter().try_for_each(|trip| {
        let dir = set.staging().join(&trip.meta.id);
        crate::ingest::csv::write_trip(&dir, trip)
            .with_context(|| format!("cannot write trip {}", args.out.join(&trip.meta.id).display()))?;
        bar.inc(1);
        anyhow::Ok(())
    })?;
    bar.finish_and_clear();
    let what = if earlier > 0 {
        format!("{} trips: {earlier} earlier and {} from {}", earlier + trips.len(), trips.len(), args.input.display())
    } else {
        format!("{} trips from {}", trips.len(), args.input.display())
    };
    let replaced =
        set.publish(&what).with_context(|| format!("cannot publish the imported trips as {}", args.out.display()))?;
    super::print_notes(&Vec::from_iter(replaced));
    say!(
        "imported {} trip(s) from {} file(s) into {} ({} warning(s))",
        trips.len(),
        sources,
        args.out.display(),
        warnings.len()
    );
    Ok(Outcome::from_warnings(warnings))
}

/// An import that skipped more than `[outcome] max_skipped_share` of its `units` input files (segments,
/// recordings) has failed (exit 1, nothing published); the error names the setting and the first skipped ones.
fn check_skipped_share(warnings: &[String], units: usize, max_share: f64, args: &Args) -> anyhow::Result<()> {
    let skipped: Vec<&String> = warnings
        .iter()
        .filter(|w| [" file skipped", " segment skipped", " recording skipped"].iter().any(|e| w.ends_with(e)))
        .collect();
    if units == 0 || skipped.len() as f64 / units as f64 <= max_share {
        return Ok(());
    }
    let share = skipped.len() as f64 / units as f64;
    let mut msg = format!(
        "skipped {} of {units} inputs under {} ({:.0} %), more than [outcome] max_skipped_share = {} ({:.0} %); \
         nothing written ({} is left as it was)",
        skipped.len(),
        args.input.display(),
        share * 100.0,
        crate::format::Num(max_share),
        max_share * 100.0,
        args.out.display()
    );
    for w in skipped.iter().take(3) {
        msg.push_str(&format!("\n  {w}"));
    }
    anyhow::bail!(msg)
}

pub(crate) type Imported = (Vec<Trip>, Vec<String>, usize);

/// Files under `root` (or `root` itself) whose name satisfies `keep`, sorted, and one warning per path passed
/// over: a second path to a folder or file already found (a symbolic link, or a loop), a folder deeper than
/// `max_depth` (as `extract`'s discovery reports them).
pub(crate) fn files(
    root: &Path,
    keep: &dyn Fn(&str) -> bool,
    max_depth: usize,
) -> anyhow::Result<(Vec<PathBuf>, Vec<String>)> {
    if root.is_file() {
        return Ok((vec![root.to_path_buf()], Vec::new()));
    }
    // Links are followed, but each folder and file is taken once by canonical path (a symlink loop ends).
    let mut seen: std::collections::HashMap<PathBuf, PathBuf> = std::collections::HashMap::new();
    let (mut out, mut notes) = (Vec::new(), Vec::new());
    let mut stack = vec![(root.to_path_buf(), 0usize)];
    let mut first_time = |path: &Path, notes: &mut Vec<String>, what: &str| match std::fs::canonicalize(path) {
        Ok(c) => match seen.get(&c) {
            Some(first) => {
                notes.push(format!(
                    "{}: same {what} as {} (symbolic link or loop); not read twice",
                    path.display(),
                    first.display()
                ));
                false
            }
            None => {
                seen.insert(c, path.to_path_buf());
                true
            }
        },
        Err(_) => true, // the reader names what is wrong with it
    };
    while let Some((dir, depth)) = stack.pop() {
        if depth > max_depth {
            notes.push(format!(
                "{}: deeper than [ingest.limits] max_folder_depth = {max_depth} below {}; not searched",
                dir.display(),
                root.display()
            ));
            continue;
        }
        if !first_time(&dir, &mut notes, "folder") {
            continue;
        }
        let mut entries = Vec::new();
        for entry in std::fs::read_dir(&dir).with_context(|| format!("cannot list {}", dir.display()))? {
            entries.push(entry.with_context(|| format!("cannot list {}", dir.display()))?.path());
        }
        entries.sort(); // the first path to a file or folder is the same on every run
        for path in entries.into_iter().rev() {
            if path.is_dir() {
                stack.push((path, depth + 1));
            } else if path.file_name().and_then(|n| n.to_str()).is_some_and(keep) {
                out.push(path);
            }
        }
    }
    out.sort();
    let mut kept = Vec::with_capacity(out.len());
    for p in out {
        if first_time(&p, &mut notes, "file") {
            kept.push(p);
        }
    }
    Ok((kept, notes))
}

/// Opens an input file after checking that it is a regular file (a FIFO, device or directory is refused before
/// opening: it could block) no larger than `[ingest.limits] max_import_file_bytes`.
pub(crate) fn open_input(path: &Path, limits: &crate::ingest::IngestLimits) -> anyhow::Result<std::fs::File> {
    let f = crate::ingest::open_regular(path, "file")?;
    let len = f.metadata().with_context(|| format!("cannot read {}", path.display()))?.len();
    if len > limits.max_import_file_bytes as u64 {
        let e = limits.exceeded("max_import_file_bytes", &path.display().to_string(), "file", None);
        anyhow::bail!("{e} (the file has {len} bytes)");
    }
    Ok(f)
}

/// Reads a whole input file ([`open_input`]'s checks; at most the limit is read even if the file grows).
pub(crate) fn read(path: &Path, limits: &crate::ingest::IngestLimits) -> anyhow::Result<String> {
    let mut text = String::new();
    let f = open_input(path, limits)?;
    std::io::Read::read_to_string(&mut std::io::Read::take(f, limits.max_import_file_bytes as u64), &mut text)
        .with_context(|| format!("cannot read {}", path.display()))?;
    Ok(text)
}

/// Import every OpenACC file; a file that is not OpenACC is skipped with a warning (an error for a single file).
fn import_openacc(ctx: &Ctx, input: &Path) -> anyhow::Result<Imported> {
    let settings = &ctx.config.import.openacc;
    let (paths, walk_notes) =
        files(input, &|n| n.to_ascii_lowercase().ends_with(".csv"), ctx.config.ingest.limits.max_folder_depth)?;
    let single = input.is_file();
    let bar = crate::progress::bar(paths.len() as u64, "read");
    let results: Vec<anyhow::Result<openacc::OpenaccImport>> = paths
        .par_iter()
        .map(|p| {
            let text = read(p, &ctx.config.ingest.limits)?;
            let r = openacc::parse_openacc(&text, &p.display().to_string(), settings)
                .with_context(|| format!("cannot import {} as OpenACC", p.display()));
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let mut trips = Vec::new();
    let mut warnings = walk_notes;
    let mut seen = BTreeMap::new();
    for (p, r) in paths.iter().zip(results) {
        let imp = match r {
            Ok(imp) => imp,
            Err(e) if !single && !ctx.strict => {
                warnings.push(format!("{}: file skipped", crate::error::chain(&e)));
                continue;
            }
            Err(e) => return Err(e),
        };
        let stem = openacc::file_stem(&p.display().to_string());
        if let Some(first) = seen.insert(stem.clone(), p.clone()) {
            warnings.push(format!(
                "{}: same file stem `{stem}` as {}: trip ids would collide, file skipped",
                p.display(),
                first.display()
            ));
            seen.insert(stem, first);
            continue;
        }
        warnings.extend(imp.warnings.iter().map(|w| w.to_string()));
        trips.extend(imp.trips);
    }
    Ok((trips, warnings, paths.len()))
}

/// Import every comma2k19 segment (CAN + radar file pair sharing a prefix in one folder).
fn import_comma2k19(ctx: &Ctx, input: &Path) -> anyhow::Result<Imported> {
    let settings = &ctx.config.import.comma2k19;
    let layout = groups::Layout {
        dataset: "comma2k19",
        unit: "segment",
        prefix: &comma2k19::segment_prefix,
        required: &[comma2k19::EGO_SUFFIX, comma2k19::RADAR_SUFFIX],
        suffixes: &[comma2k19::EGO_SUFFIX, comma2k19::RADAR_SUFFIX, comma2k19::IMU_SUFFIX],
    };
    let (groups, mut warnings, _) = groups::file_groups(&layout, input, ctx.config.ingest.limits.max_folder_depth)?;
    let jobs: Vec<(String, PathBuf, PathBuf)> = groups
        .into_iter()
        .filter_map(|(prefix, files)| <[PathBuf; 2]>::try_from(files).ok().map(|[ego, radar]| (prefix, ego, radar)))
        .collect();
    let results: Vec<anyhow::Result<comma2k19::Comma2k19Import>> = jobs
        .par_iter()
        .map(|(prefix, ego, radar)| {
            let lim = &ctx.config.ingest.limits;
            let (et, rt) = (read(ego, lim)?, read(radar, lim)?);
            comma2k19::parse_comma2k19(
                &et,
                &ego.display().to_string(),
                &rt,
                &radar.display().to_string(),
                prefix,
                settings,
            )
            .with_context(|| format!("cannot import comma2k19 segment {prefix}"))
        })
        .collect();
    let mut trips = Vec::new();
    for r in results {
        match r {
            Ok(imp) => {
                warnings.extend(imp.warnings.iter().map(|w| w.to_string()));
                trips.push(imp.trip);
            }
            Err(e) if !ctx.strict && jobs.len() > 1 => {
                warnings.push(format!("{}: segment skipped", crate::error::chain(&e)))
            }
            Err(e) => return Err(e),
        }
    }
    let sources = jobs.len() * 2;
    Ok((trips, warnings, sources))
}
