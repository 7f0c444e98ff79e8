//! The replay stage as the commands use it: the event tables and a calibration in, [`Replayed`] out (the
//! `replay_summary.json` content [`SummaryFile`], the rows of `replay.csv`, one warning per skipped event);
//! [`write`] writes the two files and [`CONTROLLER_FILE`], the controller settings the replay validated, as a file
//! `takeover::LongitudinalSettings::load` reads (docs/replay.md "The validated controller"). Nothing is printed here; the figures are drawn by
//! [`crate::report::replay_plots::draw_replay_figures`].

use super::summary;
use super::{ReplaySettings, Variant};
use crate::events::EventTables;
use anyhow::Context;
use std::path::Path;

/// Writes `bytes` to `path` atomically; the error names the file.
fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    crate::atomic::write_file(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// The controller settings replay ran (`[replay.controller]`, actuator limits included), in the layout
/// `takeover::LongitudinalSettings::load` reads: a vehicle team embeds exactly the controller that was validated.
pub const CONTROLLER_FILE: &str = "controller.toml";

/// The text of [`CONTROLLER_FILE`]: a comment naming what it is, then every key of the settings.
pub fn controller_toml(settings: &ReplaySettings, calibration: &str) -> anyhow::Result<String> {
    let body = settings.controller.to_toml_string().context("cannot serialise the controller settings")?;
    Ok(format!(
        "# Longitudinal controller settings validated by `ndrisk replay` (ndrisk {}).\n\
         # Calibration replayed with: {calibration}\n\
         # Load with takeover::LongitudinalSettings::load; the thresholds come from the calibration file\n\
         # (takeover::Calibration::load). The actuator limits are also the replay plant's.\n{body}",
        env!("CARGO_PKG_VERSION")
    ))
}

/// `replay_summary.json`: the typed result of the stage (with [`super::ReplayResult`] for the rows).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct SummaryFile {
    /// `ndrisk <version>`.
    pub tool: String,
    /// The event folder(s) replayed.
    pub events_dir: String,
    /// The calibration file used.
    pub calibration: String,
    /// The settings used (`[replay]` of the config, `--late-delay` applied).
    pub settings: ReplaySettings,
    /// Counts and outcomes per variant.
    #[serde(flatten)]
    pub summary: super::summary::ReplaySummary,
}

/// What the replay stage computed: the summary file's content, the rows of `replay.csv` and the stage's
/// warnings (one per skipped event).
#[derive(Debug, Clone)]
pub struct Replayed {
    /// `replay_summary.json`.
    pub file: SummaryFile,
    /// Rows of `replay.csv` and the skipped events.
    pub result: super::ReplayResult,
    /// The variants replayed.
    pub variants: Vec<Variant>,
    /// One per skipped event, naming trip and event.
    pub warnings: Vec<String>,
}

/// What to replay with: the calibration (and the name of its file), the variants and the late delay.
#[derive(Debug, Clone)]
pub struct ReplayInput<'a> {
    /// The calibration.
    pub calibration: &'a takeover::Calibration,
    /// Its file, as recorded in the summary.
    pub calibration_name: String,
    /// `--variants` (empty: all three).
    pub variants: &'a [String],
    /// `--late-delay`.
    pub late_delay: Option<f64>,
}

/// The `--variants` list (empty: all three), checked.
pub fn parse_variants(v: &[String]) -> anyhow::Result<Vec<Variant>> {
    if v.is_empty() {
        return Ok(Variant::ALL.to_vec());
    }
    let mut out = Vec::new();
    for s in v {
        let Some(x) = Variant::parse(s.trim()) else {
            return Err(super::RequestError::UnknownVariant(s.clone()).into());
        };
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out.sort();
    Ok(out)
}

/// Replays the event tables read from `input` (named in errors and warnings).
pub fn replay_stage(
    config: &ReplaySettings,
    max_skipped_share: f64,
    strict: bool,
    tables: &EventTables,
    input: &str,
    what: &ReplayInput<'_>,
) -> anyhow::Result<Replayed> {
    let settings = checked_settings(config, what.late_delay)?;
    let variants = parse_variants(what.variants)?;
    let cal = what.calibration;
    let factory = super::system::factory(cal, &settings)
        .with_context(|| format!("cannot build the takeover controller from {}", what.calibration_name))?;
    let bar = crate::progress::bar(tables.events.len() as u64, "replay");
    let result = super::replay_tables_with_progress(tables, cal, &settings, &variants, &factory, &|| bar.inc(1))?;
    bar.finish_and_clear();
    if strict && let Some((trip, ev, why)) = result.skipped.first() {
        anyhow::bail!("{input}: trip {trip} event {ev}: {why}");
    }
    check_enough_replayed(tables.events.len(), &result.skipped, max_skipped_share, input)?;
    drop(factory);
    let summary = super::summarise(&result.rows, &result.skipped, &variants);
    let warnings = result
        .skipped
        .iter()
        .map(|(trip, ev, why)| format!("{input}: trip {trip} event {ev} skipped: {why}"))
        .collect();
    let file = SummaryFile {
        tool: format!("ndrisk {}", env!("CARGO_PKG_VERSION")),
        events_dir: input.to_string(),
        calibration: what.calibration_name.clone(),
        settings,
        summary,
    };
    Ok(Replayed { file, result, variants, warnings })
}

/// A replay that replayed none of its N > 0 events, or skipped more than `[outcome] max_skipped_share` of them,
/// has failed (README.md "Exit codes": exit 1, nothing published, the previous outputs stay); the error names the
/// counts, the setting and the first reasons. An empty event set (0 of 0) succeeds.
fn check_enough_replayed(
    found: usize,
    skipped: &[(String, u32, super::SkipReason)],
    max_skipped_share: f64,
    input: &str,
) -> anyhow::Result<()> {
    if found == 0 {
        return Ok(());
    }
    let n = skipped.len().min(found);
    let share = n as f64 / found as f64;
    let mut msg = if n == found {
        format!("replayed 0 of {found} event(s) of {input}")
    } else if share > max_skipped_share {
        format!(
            "skipped {n} of {found} events of {input} ({:.0} %), more than [outcome] max_skipped_share = {} ({:.0} %)",
            share * 100.0,
            crate::format::Num(max_skipped_share),
            max_skipped_share * 100.0
        )
    } else {
        return Ok(());
    };
    msg.push_str("; no replay published");
    for (trip, ev, why) in skipped.iter().take(3) {
        msg.push_str(&format!("\n  skipped trip {trip} event {ev}: {why}"));
    }
    if skipped.len() > 3 {
        msg.push_str(&format!("\n  … and {} more", skipped.len() - 3));
    }
    anyhow::bail!(msg)
}

/// `[replay]` of the config with `--late-delay` applied, checked.
pub fn checked_settings(config: &ReplaySettings, late_delay: Option<f64>) -> anyhow::Result<ReplaySettings> {
    let mut settings = config.clone();
    if let Some(d) = late_delay {
        settings.late_delay_s = d;
    }
    settings.check().map_err(super::RequestError::Setting)?;
    Ok(settings)
}

/// Writes `out/replay.csv`, `out/replay_summary.json` and `out/`[`CONTROLLER_FILE`], each atomically (the
/// figures are [`crate::report::replay_plots::draw_replay_figures`]).
pub fn write(r: &Replayed, out: &Path) -> anyhow::Result<()> {
    write_file(&out.join("replay.csv"), summary::to_csv(&r.result.rows).as_bytes())?;
    let controller = controller_toml(&r.file.settings, &r.file.calibration)?;
    write_file(&out.join(CONTROLLER_FILE), controller.as_bytes())?;
    let mut json = serde_json::to_string_pretty(&r.file).context("cannot serialise the replay summary")?;
    json.push('\n');
    write_file(&out.join("replay_summary.json"), json.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The takeover crate's committed example `data/controller.toml` (crates/takeover/data/README.md) is what
    /// replay validates by default: a change of `[replay.controller]`'s defaults must regenerate it.
    #[test]
    fn takeover_example_controller_file_is_replays_default() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/takeover/data/controller.toml");
        let committed = takeover::LongitudinalSettings::load(&path).unwrap();
        assert_eq!(committed, ReplaySettings::default().controller);
        // And the file replay writes reads back to the settings it was written from.
        let mut s = ReplaySettings::default();
        s.controller.limits.min_accel = -8.0;
        let text = controller_toml(&s, "cal.toml").unwrap();
        assert_eq!(takeover::LongitudinalSettings::from_toml_str(&text, "controller.toml").unwrap(), s.controller);
        assert!(text.contains("# Calibration replayed with: cal.toml\n"), "{text}");
    }
}
