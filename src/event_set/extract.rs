//! The extraction stage: the event set of every trip under LOGS (docs/events.md §8), published whole.
//!
//! Trips are found in path order ([`crate::ingest::discover`]), read, checked
//! ([`crate::ingest::validate::validate_trip_with`]) and extracted ([`crate::events::extract_trip`]) in parallel
//! with rayon; the results are merged sorted by (trip, event_id), so the output is byte-identical for any thread
//! count. A trip that cannot be read or extracted is skipped and listed with its reason (file, channel, row);
//! validation findings are listed too, but the trip's events are kept when it could be extracted. `strict` stops
//! with an error at the first problem in path order.
//!
//! Writes `events.parquet`, `events.csv`, `onsets.csv`, `series.parquet` and `summary.json` into the staging
//! folder of `out`, each atomically, and last `manifest.json` ([`super::shard::Manifest`]: inputs with content
//! digests, settings digest, tool version, shard), then publishes the folder. The series are streamed to disk
//! trip by trip ([`super::spill`]), so computing and writing are one step; the tables are read back with
//! [`super::read_tables`]. Nothing is printed: [`ExtractReport`] carries the summary, the measurements and the
//! notes the command prints (timings are printed only, never written, so the files stay reproducible).
//!
//! A `shard` processes only the trips the partition rule ([`super::shard`]) puts into it; [`super::merge()`]
//! combines the N folders into the tables of an unsharded run. A folder whose manifest matches the trips (paths
//! and digests), settings and tool is up to date and not redone (`force` redoes it); docs/scale.md.

use super::publish::{check_enough_read, write_json, write_manifest};
use super::shard::{self, Digest256, Listing, Manifest, ShardSpec, TripRecord, UnusedOverride};
use super::spill::Spill;
use super::summary::{Summary, count_events, summarise};
use super::{SUMMARY_JSON, tables};
use crate::config::PipelineConfig;
use crate::events::{self, TripEvents, label};
use crate::ingest::validate::validate_trip_with;
use crate::ingest::{Mapping, TripSource, read_trip_noted};
use anyhow::Context;
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What to extract, and where: the plain form of `ndrisk extract`'s arguments.
#[derive(Debug, Clone)]
pub struct ExtractRequest {
    /// A folder searched recursively for trips (CSV folders and .mcap files), or one trip.
    pub logs: PathBuf,
    /// The output folder, replaced as a whole when it holds an earlier extract set.
    pub out: PathBuf,
    /// Replace `out` even when it is not an earlier output of `extract`.
    pub replace: bool,
    /// Manual labels `trip,event_id,label` overriding the computed ones.
    pub labels: Option<PathBuf>,
    /// Mapping TOML (or `preset:NAME`) for foreign names and units.
    pub mapping: Option<PathBuf>,
    /// The shard of the trips to process ([`ShardSpec::WHOLE`]: all).
    pub shard: ShardSpec,
    /// Redo the extraction even when `out` is up to date.
    pub force: bool,
    /// Drivers file `trip,driver`.
    pub drivers: Option<PathBuf>,
}

/// One trip's record, and its events with the spill file holding their series when it was extracted.
type TripResult = (TripRecord, Option<(TripEvents, PathBuf)>);

/// Ego samples with ADAS engaged, and ego samples with an `adas` column, over the trips read (to say why no
/// event is dangerous: brakings under ADAS are not the driver's).
#[derive(Debug, Default)]
struct AdasCount {
    on: std::sync::atomic::AtomicUsize,
    of: std::sync::atomic::AtomicUsize,
}

fn process(
    (index, src): (usize, &TripSource),
    base: TripRecord,
    mapping: Option<&Mapping>,
    drivers: Option<&BTreeMap<String, String>>,
    config: &PipelineConfig,
    spill: &Spill,
    adas: &AdasCount,
) -> TripResult {
    let name = src.display_name();
    let skip = |reason: String| (TripRecord { skipped: Some(reason), ..base.clone() }, None);
    let (mut trip, read) = match read_trip_noted(src, mapping, &config.ingest.limits) {
        Ok(t) => t,
        Err(e) => return skip(e.to_string()),
    };
    if trip.meta.id.is_empty() {
        trip.meta.id = name.clone();
    }
    if let Some(d) = drivers.and_then(|m| m.get(&trip.meta.id)) {
        trip.meta.driver = Some(d.clone());
    }
    if let Some(a) = &trip.ego.adas {
        use std::sync::atomic::Ordering::Relaxed;
        adas.on.fetch_add(a.iter().filter(|x| **x).count(), Relaxed);
        adas.of.fetch_add(a.len(), Relaxed);
    }
    let mut problems: Vec<String> = read.iter().map(ToString::to_string).collect();
    problems.extend(validate_trip_with(&trip, &name, &config.ingest.validate).iter().map(ToString::to_string));
    let epoch_time = trip.epoch_time_note();
    match events::extract_trip(&trip, &config.events, &config.ingest) {
        Ok(mut ev) => {
            drop(trip);
            let mut series = std::mem::take(&mut ev.series);
            match spill.write(index, &mut series) {
                Ok(path) => {
                    let mut warnings = problems;
                    warnings.extend(ev.warnings.iter().cloned());
                    let rec = TripRecord {
                        trip: Some(ev.trip.clone()),
                        warnings,
                        samples: ev.samples,
                        default_lane: ev.default_lane,
                        ego_lane_changes: ev.ego_lane_changes.len(),
                        epoch_time,
                        ..base
                    };
                    (rec, Some((ev, path)))
                }
                Err(e) => skip(format!("cannot spill the event series to a temporary file: {e}")),
            }
        }
        Err(e) => {
            let mut reason = format!("{name}: {e}");
            if !problems.is_empty() {
                reason.push_str(&format!(" (validation: {})", problems.join("; ")));
            }
            skip(reason)
        }
    }
}

/// The manifest and summary of `out` when its manifest matches `expected` (tool, shard, LOGS, settings, and this
/// shard's trips with their digests) and its outputs are intact; `None` means the work must be done. The listing
/// of the other shards' trips does not matter: adding a trip elsewhere leaves this shard's tables valid. With
/// `--strict` a folder with problems is redone (so they stop the run again).
fn up_to_date(out: &Path, expected: &Manifest, strict: bool) -> Option<(Manifest, Summary)> {
    let m = Manifest::read(out).ok()?;
    let same = m.tool == expected.tool
        && m.shard == expected.shard
        && m.partition == expected.partition
        && m.logs == expected.logs
        && m.settings_sha256 == expected.settings_sha256
        && m.inputs.len() == expected.inputs.len()
        && m.inputs.iter().zip(&expected.inputs).all(|(a, b)| a.path == b.path && a.input == b.input);
    if !same || !m.outputs_intact(out) {
        return None;
    }
    let text = std::fs::read_to_string(out.join(SUMMARY_JSON)).ok()?;
    let summary: Summary = serde_json::from_str(&text).ok()?;
    if strict && (!summary.skipped.is_empty() || !summary.warnings.is_empty()) {
        return None;
    }
    Some((m, summary))
}

fn read_optional(path: Option<&Path>, what: &str) -> anyhow::Result<Option<Vec<u8>>> {
    path.map(|p| {
        let f =
            crate::ingest::open_regular(p, "file").with_context(|| format!("cannot read {what} {}", p.display()))?;
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut std::io::Read::take(f, MAX_LABELS_BYTES + 1), &mut bytes)
            .with_context(|| format!("cannot read {what} {}", p.display()))?;
        if bytes.len() as u64 > MAX_LABELS_BYTES {
            anyhow::bail!("cannot read {what} {}: larger than {MAX_LABELS_BYTES} bytes", p.display());
        }
        Ok(bytes)
    })
    .transpose()
}

/// The `--labels` file's bytes (part of the settings digest) and its overrides.
fn read_labels(path: Option<&Path>) -> anyhow::Result<(Option<Vec<u8>>, Option<label::Overrides>)> {
    let bytes = read_optional(path, "labels file")?;
    let overrides = match (path, &bytes) {
        (Some(p), Some(b)) => {
            let text = std::str::from_utf8(b)
                .with_context(|| format!("cannot read labels file {}: not UTF-8", p.display()))?;
            Some(label::parse_overrides(text, &p.display().to_string())?)
        }
        _ => None,
    };
    Ok((bytes, overrides))
}

/// The `--drivers` file's bytes (part of the settings digest) and its trip → driver table.
pub type DriversFile = (Option<Vec<u8>>, Option<BTreeMap<String, String>>);

pub fn read_drivers(path: Option<&Path>) -> anyhow::Result<DriversFile> {
    let bytes = read_optional(path, "drivers file")?;
    let map = match (path, &bytes) {
        (Some(p), Some(b)) => {
            let name = p.display().to_string();
            let text = std::str::from_utf8(b).with_context(|| format!("cannot read drivers file {name}: not UTF-8"))?;
            Some(crate::ingest::drivers::parse_drivers(text, &name)?)
        }
        _ => None,
    };
    Ok((bytes, map))
}

/// Trips of the drivers file that were not read: a warning when this run saw every trip (an unsharded run; a
/// shard sees only its own), an error under `strict`. Records the file in the summary.
fn note_unused_drivers(
    m: &BTreeMap<String, String>,
    p: &Path,
    manifest: &Manifest,
    strict: bool,
    summary: &mut Summary,
) -> anyhow::Result<()> {
    let read: BTreeSet<&str> = manifest.inputs.iter().filter_map(|r| r.trip.as_deref()).collect();
    let unused: Vec<&String> = m.keys().filter(|t| !read.contains(t.as_str())).collect();
    if let Some(first) = unused.first()
        && manifest.shard == ShardSpec::WHOLE
    {
        let w = format!(
            "drivers file {}: {} of {} listed trips were not read in this run (first: `{first}`)",
            p.display(),
            unused.len(),
            m.len()
        );
        if strict {
            anyhow::bail!("--strict: {w}");
        }
        summary.warnings.push(w);
    }
    summary.drivers_file = Some(p.display().to_string());
    Ok(())
}

/// Largest `--labels` file read, bytes (one short line per event: 256 MiB is millions of events).
const MAX_LABELS_BYTES: u64 = 256 << 20;

/// Apply the `--labels` overrides to the tables; overrides matching no event become warnings (recorded in the
/// manifest so a merge reports them once).
fn apply_labels(
    tables: &mut crate::events::EventTables,
    o: &label::Overrides,
    p: &Path,
    strict: bool,
    summary: &mut Summary,
    manifest: &mut Manifest,
) -> anyhow::Result<()> {
    let w = label::apply_overrides(tables, o, &p.display().to_string());
    if strict && let Some(first) = w.first() {
        anyhow::bail!("--strict: {first}");
    }
    let present: BTreeSet<(&str, u32)> = tables.events.iter().map(|e| (e.trip.as_str(), e.event_id)).collect();
    let unused: Vec<&(String, u32)> = o.keys().filter(|(t, id)| !present.contains(&(t.as_str(), *id))).collect();
    if unused.len() == w.len() {
        manifest.labels_unused = unused
            .into_iter()
            .zip(&w)
            .map(|((trip, event_id), warning)| UnusedOverride {
                trip: trip.clone(),
                event_id: *event_id,
                warning: warning.clone(),
            })
            .collect();
    }
    summary.warnings.extend(w);
    summary.labels_file = Some(p.display().to_string());
    Ok(())
}

/// The manifest of this run before extraction: the trips' content digests first (they decide whether the folder
/// is up to date, and go into the manifest); records and outputs are filled in later.
fn new_manifest(
    logs: &Path,
    shard: ShardSpec,
    listing: Listing,
    settings_sha256: String,
    sources: &[TripSource],
    keys: &[String],
) -> Manifest {
    let inputs: Vec<TripRecord> = sources
        .par_iter()
        .zip(keys.par_iter())
        .map(|(src, key)| TripRecord {
            path: key.clone(),
            source: src.display_name(),
            input: shard::digest_trip(src)
                .unwrap_or_else(|e| Digest256 { bytes: 0, sha256: format!("unreadable: {e}") }),
            trip: None,
            skipped: None,
            warnings: Vec::new(),
            samples: 0,
            default_lane: false,
            ego_lane_changes: 0,
            epoch_time: None,
        })
        .collect();
    Manifest {
        format: shard::MANIFEST_FORMAT.to_string(),
        tool: shard::tool_version(),
        shard,
        partition: shard::PARTITION_RULE.to_string(),
        logs: logs.display().to_string(),
        listing,
        settings_sha256,
        inputs,
        labels_unused: Vec::new(),
        outputs: BTreeMap::new(),
    }
}

/// An up-to-date `--out`: this shard's trips, and the new and old trip counts when the listing was updated.
#[derive(Debug, Clone, Copy)]
pub struct UpToDate {
    /// Trips of the shard.
    pub trips: usize,
    /// `(now, before)` trips under LOGS, when trips were added or removed in other shards.
    pub listing_updated: Option<(usize, usize)>,
}

/// The typed result of `extract`: the summary written into `--out` (or found there up to date) and what the run
/// measured (printed by [`run`], never written).
#[derive(Debug, Clone)]
pub struct ExtractReport {
    /// `summary.json`.
    pub summary: Summary,
    /// The folder was up to date and nothing was redone.
    pub up_to_date: Option<UpToDate>,
    /// Bytes of the trips read.
    pub bytes: u64,
    /// Seconds spent reading and extracting (parallel part).
    pub extracted_s: f64,
    /// Seconds in all.
    pub total_s: f64,
    /// The shard processed.
    pub shard: ShardSpec,
    /// Peak deceleration of every event, g (to say why none is dangerous when that happens).
    pub peak_decel_g: Vec<f64>,
    /// `[events] dangerous_decel_g`.
    pub dangerous_decel_g: f64,
    /// Ego samples with ADAS engaged, and ego samples with an `adas` column.
    pub adas_samples: (usize, usize),
    /// What was done to `out` (cleaning up after a killed writer; after publishing, the earlier set replaced), one
    /// line each, for the command to print.
    pub notes: Vec<String>,
}

/// Trip id → driver, from a `--drivers` file.
type DriversTable = BTreeMap<String, String>;

/// The settings digest of a run (config, mapping, labels and drivers files: a change of any redoes the set), the
/// `--labels` overrides and the `--drivers` table.
fn settings_of(
    args: &ExtractRequest,
    config: &PipelineConfig,
) -> anyhow::Result<(String, Option<label::Overrides>, Option<DriversTable>)> {
    let (labels_bytes, overrides) = read_labels(args.labels.as_deref())?;
    // A preset's bytes are its embedded text (part of the settings digest like a mapping file's bytes).
    let mapping_bytes = args
        .mapping
        .as_deref()
        .map(|p| {
            crate::ingest::mapping::presets::mapping_bytes(p)
                .with_context(|| format!("cannot read mapping {}", p.display()))
        })
        .transpose()?;
    let labels_name = args.labels.as_ref().map(|p| p.display().to_string());
    let (drivers_bytes, drivers) = read_drivers(args.drivers.as_deref())?;
    let drivers_name = args.drivers.as_ref().map(|p| p.display().to_string());
    let settings_sha256 = shard::settings_digest(
        config,
        mapping_bytes.as_deref(),
        labels_name.as_deref().zip(labels_bytes.as_deref()),
        drivers_name.as_deref().zip(drivers_bytes.as_deref()),
    )?;
    Ok((settings_sha256, overrides, drivers))
}

/// Extracts the events of `args.logs` into the folder `args.out`, published whole. The series are streamed to
/// disk trip by trip, so computing and writing are one step here; the tables are read back with
/// [`super::read_tables`].
pub fn extract(args: &ExtractRequest, config: &PipelineConfig, strict: bool) -> anyhow::Result<ExtractReport> {
    let started = std::time::Instant::now();
    let (mapping, all_sources, not_searched) =
        crate::ingest::search::mapping_and_trips(&args.logs, args.mapping.as_deref(), &config.ingest.limits)?;
    let shard = args.shard;
    let all_keys: Vec<String> = all_sources.iter().map(|s| shard::relative_key(&args.logs, s.path())).collect();
    let listing = Listing::of(&all_keys);
    let (sources, keys): (Vec<TripSource>, Vec<String>) =
        all_sources.into_iter().zip(all_keys).filter(|(_, k)| shard.contains(k)).unzip();
    let (settings_sha256, overrides, drivers) = settings_of(args, config)?;
    let mut manifest = new_manifest(&args.logs, shard, listing, settings_sha256, &sources, &keys);
    if !args.force
        && let Some((mut old, summary)) = up_to_date(&args.out, &manifest, strict)
    {
        let path = args.out.join(shard::MANIFEST_JSON);
        let mut listing_updated = None;
        if old.listing != manifest.listing {
            // Trips were added or removed in other shards: record the new listing so `merge` sees one set.
            listing_updated = Some((manifest.listing.trips, old.listing.trips));
            old.listing = manifest.listing;
            crate::atomic::write_file(&path, old.to_json()?.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        return Ok(ExtractReport {
            summary,
            up_to_date: Some(UpToDate { trips: manifest.inputs.len(), listing_updated }),
            bytes: 0,
            extracted_s: 0.0,
            total_s: started.elapsed().as_secs_f64(),
            shard,
            peak_decel_g: Vec::new(),
            dangerous_decel_g: config.events.dangerous_decel_g,
            adas_samples: (0, 0),
            notes: Vec::new(),
        });
    }

    // The new set is written into a staging folder beside --out and published whole (crate::output_set); a
    // second writer of the same --out is refused. Series go to spill files in it as each trip finishes; only event
    // and onset rows stay in memory.
    let mut inputs: Vec<&Path> = vec![&args.logs];
    inputs.extend(args.labels.iter().chain(&args.mapping).chain(&args.drivers).map(PathBuf::as_path));
    let mut notes = Vec::new();
    let set = crate::output_set::begin_out(&args.out, &inputs, "extract", args.replace, &mut notes)?;
    let out = set.staging().to_path_buf();
    let spill =
        Spill::new_in(&out).with_context(|| format!("cannot create a temporary folder in {}", out.display()))?;
    let bar = crate::progress::bar(sources.len() as u64, "extract");
    let adas = AdasCount::default();
    let results: Vec<TripResult> = sources
        .par_iter()
        .zip(manifest.inputs.par_iter())
        .enumerate()
        .map(|(i, (s, base))| {
            let r = process((i, s), base.clone(), mapping.as_ref(), drivers.as_ref(), config, &spill, &adas);
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let extracted_s = started.elapsed().as_secs_f64();
    let bytes: u64 = results.iter().map(|(r, _)| r.input.bytes).sum();

    let records: Vec<&TripRecord> = results.iter().map(|(r, _)| r).collect();
    let (mut summary, kept) = summarise(&records, strict)?;
    // Discovery problems (link repeats, folders too deep) come first, as in an unsharded run; a merge of shards
    // recomputes the summary from the trip records and does not carry them.
    summary.warnings.splice(0..0, not_searched);
    check_enough_read(&summary, config.outcome.max_skipped_share, &args.logs.display().to_string(), &args.out)?;
    let mut done = Vec::new();
    let mut spills: Vec<(String, PathBuf)> = Vec::new();
    let mut new_inputs = Vec::with_capacity(results.len());
    for ((rec, res), keep) in results.into_iter().zip(kept) {
        if keep && let Some((events, path)) = res {
            spills.push((events.trip.clone(), path));
            done.push(events);
        }
        new_inputs.push(rec);
    }
    manifest.inputs = new_inputs;
    let mut tables = events::merge(done);
    if let (Some(o), Some(p)) = (&overrides, &args.labels) {
        apply_labels(&mut tables, o, p, strict, &mut summary, &mut manifest)?;
    }
    if let (Some(m), Some(p)) = (&drivers, &args.drivers) {
        note_unused_drivers(m, p, &manifest, shard == ShardSpec::WHOLE && strict, &mut summary)?;
    }
    count_events(&mut summary, &tables);
    tables::write_event_rows(&out, &tables)
        .with_context(|| format!("cannot write event tables into {}", out.display()))?;
    write_series(&out, spills)?;
    drop(spill);
    write_json(&out.join(SUMMARY_JSON), &summary)?;
    write_manifest(&out, &mut manifest)?;
    let what = format!(
        "{} events from {} of {} trips under {}",
        summary.events,
        summary.trips_read,
        summary.trips_found,
        args.logs.display()
    );
    let replaced =
        set.publish(&what).with_context(|| format!("cannot publish the event tables as {}", args.out.display()))?;
    notes.extend(replaced);

    let peak_decel_g = tables.events.iter().map(|e| e.peak_decel / crate::events::STANDARD_GRAVITY).collect();
    Ok(ExtractReport {
        summary,
        up_to_date: None,
        bytes,
        extracted_s,
        total_s: started.elapsed().as_secs_f64(),
        shard,
        peak_decel_g,
        dangerous_decel_g: config.events.dangerous_decel_g,
        adas_samples: (adas.on.into_inner(), adas.of.into_inner()),
        notes,
    })
}

impl ExtractReport {
    /// When events were found but none is dangerous: the peak decelerations against `[events] dangerous_decel_g`.
    pub fn why_none_dangerous(&self) -> Option<String> {
        why_none_dangerous(self)
    }
}

fn why_none_dangerous(r: &ExtractReport) -> Option<String> {
    let dangerous: usize = r.summary.events_by_kind.values().filter_map(|m| m.get("dangerous")).sum();
    if dangerous > 0 || r.peak_decel_g.is_empty() {
        return None;
    }
    let mut v: Vec<f64> = r.peak_decel_g.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v.get(((v.len() - 1) as f64 * p).round() as usize).copied().unwrap_or(f64::NAN);
    let (on, of) = r.adas_samples;
    let adas = if of > 0 {
        format!("ADAS engaged in {:.0} % of the ego samples with an adas column; ", 100.0 * on as f64 / of as f64)
    } else {
        "no adas column; ".to_string()
    };
    Some(format!(
        "  no dangerous event: {adas}the peak decelerations of the {} events are median {:.2} g, 90th percentile \
         {:.2} g, max {:.2} g, below [events] dangerous_decel_g = {} g (docs/events.md); lower the setting to label \
         harder brakings dangerous",
        v.len(),
        q(0.5),
        q(0.9),
        q(1.0),
        crate::format::Num(r.dangerous_decel_g)
    ))
}

/// Splices the spilled series fragments into `series.parquet` in trip-id order — the order of the event rows.
fn write_series(out: &Path, mut spills: Vec<(String, PathBuf)>) -> anyhow::Result<()> {
    spills.sort();
    let file = || out.join(super::SERIES_PARQUET).display().to_string();
    let mut w = super::SeriesWriter::create(out).with_context(|| format!("cannot write {}", file()))?;
    for (trip, path) in spills {
        let fragment =
            Spill::read(&path).with_context(|| format!("cannot read back the event series of trip {trip}"))?;
        if !fragment.is_empty() {
            w.push_fragment(&trip, fragment).with_context(|| format!("cannot write {}", file()))?;
        }
    }
    w.finish().with_context(|| format!("cannot write {}", file()))
}
