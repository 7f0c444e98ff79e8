//! The merge stage: combines the folders of `ndrisk extract --shard I/N` (all N of them) into the
//! event set an unsharded `extract` of the same LOGS writes, byte for byte: `events.parquet`, `events.csv`,
//! `onsets.csv`, `series.parquet`, `summary.json` and `manifest.json`.
//!
//! The folders must be one complete set ([`super::shard::check_set`]): same tool version, settings digest, LOGS,
//! trip listing and N, each shard exactly once, and each folder's outputs as its manifest records them; anything
//! else is an error naming the folders. Trips are taken in path order over the whole set, so a trip id used by
//! two trips keeps the first one as an unsharded run does ([`super::summarise`]). Event and onset
//! rows are small and sorted in memory. The series are not decoded at all: `series.parquet` holds one row group
//! per trip, so each kept trip's row group is spliced out of its shard's file, in trip-id order, through the same
//! [`super::SeriesWriter`] `extract` uses (docs/scale.md "Merge"). The set is staged beside
//! `--out` and published whole ([`crate::output_set::OutputSet`]), as `extract` does.

//! Nothing is printed: [`MergeReport`] carries what the command prints.

use super::publish::{check_enough_read, write_json, write_manifest};
use super::read::{Plan, plan, read_rows};
use super::shard::{self, Manifest, ShardSpec};
use super::summary::{Summary, count_events};
use super::{OUTPUT_FILES, SERIES_PARQUET, SUMMARY_JSON, SeriesFile, SeriesWriter, tables};
use anyhow::Context;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The shard folders to merge and where: the plain form of `ndrisk merge`'s arguments.
#[derive(Debug, Clone)]
pub struct MergeRequest {
    /// The folders written by `extract --shard I/N`, one per shard (any order).
    pub dirs: Vec<PathBuf>,
    /// The output folder, replaced as a whole when it holds an earlier merge.
    pub out: PathBuf,
    /// Replace `out` even when it is not an earlier output of `merge`.
    pub replace: bool,
}

/// What a merge wrote, for the command to print.
#[derive(Debug, Clone)]
pub struct MergeReport {
    /// The merged `summary.json`.
    pub summary: Summary,
    /// Each folder with its shard, as given.
    pub shards: Vec<(PathBuf, ShardSpec)>,
    /// LOGS of the extraction, as the manifests record it.
    pub logs: String,
    /// Series rows written.
    pub series_rows: u64,
    /// What was done to `out` before writing, one line each.
    pub notes: Vec<String>,
}

/// Splices the row group of every kept trip, in trip-id order, from its shard's `series.parquet` into
/// `out/series.parquet`; returns the rows written.
fn merge_series(plan: &Plan, out: &Path) -> anyhow::Result<u64> {
    let series_file = |d: &Path| d.join(SERIES_PARQUET).display().to_string();
    let mut files = Vec::with_capacity(plan.sets.len());
    for (d, _) in &plan.sets {
        files.push(SeriesFile::open(d).with_context(|| format!("cannot read {}", series_file(d)))?);
    }
    let mut w = SeriesWriter::create(out).with_context(|| format!("cannot write {}", series_file(out)))?;
    let mut rows = 0u64;
    for (trip, &i) in &plan.kept {
        let d = &plan.sets[i].0;
        if let Some(n) = files[i].rows_of(trip) {
            rows += n;
            w.copy_trip(&files[i], trip).with_context(|| format!("cannot copy trip {trip} from {}", series_file(d)))?;
        }
    }
    w.finish().with_context(|| format!("cannot write {}", series_file(out)))?;
    Ok(rows)
}

fn same_folder(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Merges the shard folders `args.dirs` into `args.out`, published whole.
pub fn merge(args: &MergeRequest, config: &crate::config::PipelineConfig, strict: bool) -> anyhow::Result<MergeReport> {
    if let Some(d) = args.dirs.iter().find(|d| same_folder(d, &args.out)) {
        let (out, shard) = (args.out.display().to_string(), d.display().to_string());
        return Err(super::RequestError::OutIsShard { out, shard }.into());
    }
    let inputs: Vec<&Path> = args.dirs.iter().map(PathBuf::as_path).collect();
    let mut notes = Vec::new();
    let set = crate::output_set::begin_out(&args.out, &inputs, "merge", args.replace, &mut notes)?;
    let out = set.staging().to_path_buf();
    let plan = plan(&args.dirs, strict)?;
    let mut summary = plan.summary.clone();
    check_enough_read(&summary, config.outcome.max_skipped_share, &plan.sets[0].1.logs, &args.out)?;
    let tables = read_rows(&plan, false)?;
    let unused = shard::unused_overrides(&plan.sets, &plan.kept);
    // The labels file as the shards quoted it (its path and bytes are in the settings digest, so all agree).
    let first_summary: Summary = {
        let p = plan.sets[0].0.join(SUMMARY_JSON);
        let text = std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        serde_json::from_str(&text).with_context(|| format!("{} is not an extract summary", p.display()))?
    };
    if let Some(file) = first_summary.labels_file {
        if strict && let Some(u) = unused.first() {
            anyhow::bail!("--strict: {}", u.warning);
        }
        summary.warnings.extend(unused.iter().map(|u| u.warning.clone()));
        summary.labels_file = Some(file);
    }
    // Every shard was extracted with the same settings digest, which holds the drivers file.
    summary.drivers_file = first_summary.drivers_file;
    count_events(&mut summary, &tables);

    tables::write_event_rows(&out, &tables)
        .with_context(|| format!("cannot write event tables into {}", out.display()))?;
    let rows = merge_series(&plan, &out)?;
    write_json(&out.join(SUMMARY_JSON), &summary)?;
    let m0 = &plan.sets[0].1;
    let mut manifest = Manifest {
        format: shard::MANIFEST_FORMAT.to_string(),
        tool: m0.tool.clone(),
        shard: ShardSpec::WHOLE,
        partition: m0.partition.clone(),
        logs: m0.logs.clone(),
        listing: m0.listing.clone(),
        settings_sha256: m0.settings_sha256.clone(),
        inputs: plan.records.iter().map(|(_, r)| r.clone()).collect(),
        labels_unused: if summary.labels_file.is_some() { unused } else { Vec::new() },
        outputs: BTreeMap::new(),
    };
    write_manifest(&out, &mut manifest)?;
    debug_assert_eq!(OUTPUT_FILES.len(), manifest.outputs.len());
    let what = format!(
        "{} events merged from {} shards of {} ({} trips read)",
        summary.events,
        plan.sets.len(),
        plan.sets[0].1.logs,
        summary.trips_read
    );
    let replaced =
        set.publish(&what).with_context(|| format!("cannot publish the merged event set as {}", args.out.display()))?;
    notes.extend(replaced);

    let shards = plan.sets.iter().map(|(d, m)| (d.clone(), m.shard)).collect();
    Ok(MergeReport { summary, shards, logs: m0.logs.clone(), series_rows: rows, notes })
}
