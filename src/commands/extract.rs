//! `ndrisk extract LOGS --out DIR [--labels FILE]`: event tables (SPEC "Event tables") of every trip under LOGS.
//!
//! Trips are found in path order ([`crate::log::find_trips`]), read, checked ([`crate::log::validate_trip_with`])
//! and extracted ([`crate::events::extract_trip`]) in parallel with rayon; the results are merged sorted by
//! (trip, event_id), so the output is byte-identical for any `--jobs`. A trip that cannot be read or extracted
//! is skipped and listed with its reason (file, channel, row); validation findings are listed too, but the trip's
//! events are kept when it could be extracted (nothing else is lost). Any of these gives exit 3; `--strict`
//! stops with an error at the first problem in path order.
//!
//! Writes `events.parquet`, `events.csv`, `onsets.csv`, `series.parquet` and `summary.json` (trips read,
//! skipped with reasons, warnings, events by kind and label) into DIR, each atomically; prints the summary and
//! the throughput (timings are printed only, never written, so the files stay reproducible).

use crate::cli::Ctx;
use crate::error::Outcome;
use crate::events::spill::Spill;
use crate::events::{self, EventKind, Label, TripEvents, label};
use crate::log::validate::validate_trip_with;
use crate::log::{Mapping, TripSource, read_trip_with};
use anyhow::Context;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Arguments of `ndrisk extract`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A folder searched recursively for trips (CSV folders and .mcap files), or one trip.
    pub logs: PathBuf,
    /// Output folder for the event tables and summary.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Manual labels `trip,event_id,label` overriding the computed ones.
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Mapping TOML for foreign column/topic names and units (data-schema/mapping.schema.json).
    #[arg(long)]
    pub mapping: Option<PathBuf>,
}

/// A skipped trip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    /// Folder or file of the trip.
    pub source: String,
    /// Why (file, channel, row, values).
    pub reason: String,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Summary {
    /// Trips found under LOGS.
    pub trips_found: usize,
    /// Trips read and extracted.
    pub trips_read: usize,
    /// Trips skipped, with reasons.
    pub skipped: Vec<Skipped>,
    /// Problems that did not stop a trip (validation findings, empty channels, unused label overrides).
    pub warnings: Vec<String>,
    /// Trips extracted with the default lane throughout (no lane lines).
    pub trips_default_lane: usize,
    /// Samples over all channels of the trips read.
    pub samples: usize,
    /// Number of events.
    pub events: usize,
    /// Events by kind, then label.
    pub events_by_kind: BTreeMap<String, BTreeMap<String, usize>>,
    /// Rows of onsets.csv.
    pub onsets: usize,
    /// Whether a labels file overrode labels.
    pub labels_file: Option<String>,
}

enum TripResult {
    /// Extracted; the series were moved into the spill file `spill` (`events.series` is empty).
    Done {
        events: TripEvents,
        problems: Vec<String>,
        spill: PathBuf,
    },
    Skipped(Skipped),
}

fn process(index: usize, src: &TripSource, mapping: Option<&Mapping>, ctx: &Ctx, spill: &Spill) -> TripResult {
    let name = src.display_name();
    let mut trip = match read_trip_with(src, mapping, &ctx.config.ingest.limits) {
        Ok(t) => t,
        Err(e) => return TripResult::Skipped(Skipped { source: name, reason: e.to_string() }),
    };
    if trip.meta.id.is_empty() {
        trip.meta.id = name.clone();
    }
    let problems: Vec<String> =
        validate_trip_with(&trip, &name, &ctx.config.ingest.validate).iter().map(ToString::to_string).collect();
    match events::extract_trip(&trip, &ctx.config.events, &ctx.config.ingest) {
        Ok(mut ev) => {
            drop(trip);
            let series = std::mem::take(&mut ev.series);
            match spill.write(index, &series) {
                Ok(path) => TripResult::Done { events: ev, problems, spill: path },
                Err(e) => TripResult::Skipped(Skipped {
                    source: name,
                    reason: format!("cannot spill the event series to a temporary file: {e}"),
                }),
            }
        }
        Err(e) => {
            let mut reason = format!("{name}: {e}");
            if !problems.is_empty() {
                reason.push_str(&format!(" (validation: {})", problems.join("; ")));
            }
            TripResult::Skipped(Skipped { source: name, reason })
        }
    }
}

fn input_bytes(src: &TripSource) -> u64 {
    match src {
        TripSource::Mcap(p) => std::fs::metadata(p).map(|m| m.len()).unwrap_or(0),
        TripSource::CsvDir(d) => std::fs::read_dir(d)
            .map(|rd| rd.flatten().filter_map(|e| e.metadata().ok()).filter(|m| m.is_file()).map(|m| m.len()).sum())
            .unwrap_or(0),
    }
}

fn write_json_atomic(path: &Path, value: &impl Serialize) -> anyhow::Result<()> {
    let json = serde_json::to_string_pretty(value).with_context(|| format!("cannot write {}", path.display()))?;
    super::calibrate::write_atomic(path, format!("{json}\n").as_bytes())
}

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    let started = std::time::Instant::now();
    let (mapping, sources, not_searched) =
        super::mapping_and_trips(&args.logs, args.mapping.as_deref(), &ctx.config.ingest.limits)?;
    let overrides = match &args.labels {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("cannot read labels file {}", p.display()))?;
            Some(label::parse_overrides(&text, &p.display().to_string())?)
        }
        None => None,
    };
    // Series go to spill files as each trip finishes; only event and onset rows stay in memory.
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let spill = Spill::new_in(&args.out)
        .with_context(|| format!("cannot create a temporary folder in {}", args.out.display()))?;
    let bar = crate::progress::bar(sources.len() as u64, "extract");
    let results: Vec<TripResult> = sources
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let r = process(i, s, mapping.as_ref(), ctx, &spill);
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let extracted_s = started.elapsed().as_secs_f64();
    let bytes: u64 = sources.par_iter().map(input_bytes).sum();

    let mut summary = Summary { trips_found: sources.len(), warnings: not_searched, ..Default::default() };
    let mut done = Vec::new();
    let mut spills: Vec<(String, PathBuf)> = Vec::new();
    let mut seen_ids = BTreeSet::new();
    for (src, r) in sources.iter().zip(results) {
        match r {
            TripResult::Skipped(s) => summary.skipped.push(s),
            TripResult::Done { events, problems, spill: path } => {
                if !seen_ids.insert(events.trip.clone()) {
                    summary.skipped.push(Skipped {
                        source: src.display_name(),
                        reason: format!("trip id `{}` already used by an earlier trip; skipped", events.trip),
                    });
                    continue;
                }
                summary.warnings.extend(problems);
                summary.warnings.extend(events.warnings.iter().cloned());
                summary.trips_read += 1;
                summary.samples += events.samples;
                summary.trips_default_lane += usize::from(events.default_lane);
                spills.push((events.trip.clone(), path));
                done.push(events);
            }
        }
        if ctx.strict {
            if let Some(s) = summary.skipped.first() {
                anyhow::bail!("--strict: {}", s.reason);
            }
            if let Some(w) = summary.warnings.first() {
                anyhow::bail!("--strict: {w}");
            }
        }
    }
    let mut tables = events::merge(done);
    if let (Some(o), Some(p)) = (&overrides, &args.labels) {
        let w = label::apply_overrides(&mut tables, o, &p.display().to_string());
        if ctx.strict {
            if let Some(first) = w.first() {
                anyhow::bail!("--strict: {first}");
            }
        }
        summary.warnings.extend(w);
        summary.labels_file = Some(p.display().to_string());
    }
    summary.events = tables.events.len();
    summary.onsets = tables.onsets.len();
    for kind in [EventKind::CarFollowing, EventKind::CutIn] {
        let m = summary.events_by_kind.entry(kind.as_str().to_string()).or_default();
        for l in [Label::Dangerous, Label::Normal, Label::Ambiguous] {
            m.insert(l.as_str().to_string(), tables.events.iter().filter(|e| e.kind == kind && e.label == l).count());
        }
    }
    events::tables::write_event_rows(&args.out, &tables)
        .with_context(|| format!("cannot write event tables into {}", args.out.display()))?;
    write_series(&args.out, spills)?;
    drop(spill);
    write_json_atomic(&args.out.join("summary.json"), &summary)?;

    let secs = started.elapsed().as_secs_f64().max(1e-9);
    if ctx.verbose > 0 {
        eprintln!(
            "timing: read + extract {extracted_s:.2} s ({} threads), merge + write {:.2} s (one thread)",
            ctx.jobs,
            secs - extracted_s
        );
    }
    print_summary(&summary, &args.out);
    println!(
        "throughput: {:.0} samples/s, {:.1} MB/s ({} samples, {:.1} MB in {:.2} s, {} threads)",
        summary.samples as f64 / secs,
        bytes as f64 / 1e6 / secs,
        summary.samples,
        bytes as f64 / 1e6,
        secs,
        ctx.jobs
    );
    let mut warnings: Vec<String> = summary.skipped.iter().map(|s| format!("skipped: {}", s.reason)).collect();
    warnings.extend(summary.warnings.iter().cloned());
    Ok(Outcome::from_warnings(warnings))
}

/// Streams the spilled series into `series.parquet` in (trip, event_id) order — the order of the event rows.
fn write_series(out: &Path, mut spills: Vec<(String, PathBuf)>) -> anyhow::Result<()> {
    spills.sort();
    let mut w = events::tables::SeriesWriter::create(out)
        .with_context(|| format!("cannot write {}", out.join(events::tables::SERIES_PARQUET).display()))?;
    for (trip, path) in spills {
        let mut series =
            Spill::read(&path).with_context(|| format!("cannot read back the event series of trip {trip}"))?;
        series.sort_by_key(|s| s.event_id);
        for s in series {
            w.push(s).with_context(|| format!("cannot write {}", out.display()))?;
        }
    }
    w.finish().with_context(|| format!("cannot write {}", out.join(events::tables::SERIES_PARQUET).display()))
}

fn print_summary(s: &Summary, out: &Path) {
    println!("trips: {} found, {} read, {} skipped", s.trips_found, s.trips_read, s.skipped.len());
    for k in &s.skipped {
        println!("  skipped {}: {}", k.source, k.reason);
    }
    if s.trips_default_lane > 0 {
        println!("  {} trip(s) without lane lines: default lane used", s.trips_default_lane);
    }
    println!("events: {} ({} with onsets)", s.events, s.onsets);
    for (kind, m) in &s.events_by_kind {
        let parts: Vec<String> = m.iter().map(|(l, n)| format!("{l} {n}")).collect();
        println!("  {kind}: {}", parts.join(", "));
    }
    println!("wrote {}/{{events.parquet,events.csv,onsets.csv,series.parquet,summary.json}}", out.display());
}
