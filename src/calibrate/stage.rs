//! The calibration stage as the commands use it: the event tables in, [`Calibrated`] out (the report, the TOML
//! text, the warnings naming the input), the files it is written to ([`write`], [`report_path`]), how to tell
//! them from a user's file ([`is_calibration`], [`is_report`]) and the lines that say what was calibrated
//! ([`final_block`]). Nothing is printed here.

use super::CalibrationReport;
use crate::config::PipelineConfig;
use crate::events::EventTables;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically; the error names the file.
fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    crate::atomic::write_file(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// Default report path: `calibration.toml` → `calibration.report.json` in the same folder.
pub fn report_path(out: &Path) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "calibration".into());
    out.with_file_name(format!("{stem}.report.json"))
}

/// The typed result of the calibration stage: what `calibration.toml` and its report JSON hold.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// The report (`<stem>.report.json`), with the calibration in it.
    pub report: CalibrationReport,
    /// The calibration TOML text, as written.
    pub toml: String,
    /// The stage's warnings, each naming the input.
    pub warnings: Vec<String>,
}

/// Calibrate from the event tables read from `input` (named in errors and warnings).
pub fn calibrate(config: &PipelineConfig, tables: &EventTables, input: &str) -> anyhow::Result<Calibrated> {
    calibrate_with(config, &config.calibrate, tables, input)
}

/// [`calibrate`] with `settings` instead of the config's `[calibrate]`.
pub fn calibrate_with(
    config: &PipelineConfig,
    settings: &super::CalibrateSettings,
    tables: &EventTables,
    input: &str,
) -> anyhow::Result<Calibrated> {
    let report = super::calibrate(tables, settings).map_err(|e| {
        let hint = match e {
            super::CalibrateError::TooFewOnsets { .. } => format!(
                "; an event is dangerous when its peak deceleration reaches [events] dangerous_decel_g = {} g \
                 (docs/events.md \"6. Labels\"); [calibrate] min_onsets = {}",
                crate::format::Num(config.events.dangerous_decel_g),
                config.calibrate.min_onsets
            ),
            _ => String::new(),
        };
        anyhow::anyhow!("cannot calibrate from {input}: {e}{hint}")
    })?;
    let mut report = report;
    let changed = config.non_default();
    if !changed.is_empty() {
        report.calibration.provenance.notes = format!("settings that differ from the defaults: {}", changed.join("; "));
    }
    let toml = report.calibration.to_toml_string().context("cannot serialise the calibration")?;
    let warnings = report.warnings.iter().map(|w| format!("{input}: {w}")).collect();
    Ok(Calibrated { report, toml, warnings })
}

/// The report JSON text.
pub fn report_json(c: &Calibrated) -> anyhow::Result<String> {
    let mut json = serde_json::to_string_pretty(&c.report).context("cannot serialise the calibration report")?;
    json.push('\n');
    Ok(json)
}

/// Writes the calibration TOML to `out` and the report JSON to `report_file`, each atomically (for a caller that
/// publishes the folder holding them as a whole, like `ndrisk run`; the command publishes the pair with
/// [`FileSet`]).
pub fn write(c: &Calibrated, out: &Path, report_file: &Path) -> anyhow::Result<()> {
    write_file(out, c.toml.as_bytes())?;
    write_file(report_file, report_json(c)?.as_bytes())
}

/// The lines `calibrate` prints when it has written `files`: the onsets used, Table 1's two fits, the thresholds, the
/// files (also the calibration block of `run`'s final block).
pub fn final_block(c: &Calibrated, input: &str, files: &[&Path]) -> Vec<String> {
    let (r, k) = (&c.report, &c.report.calibration);
    let fit = |f: &crate::stats::ols::OlsFit| {
        format!("{:.3} + {:.4}·v (p = {:.3}, R² = {:.2}, n = {})", f.intercept, f.slope, f.p, f.r2, f.n)
    };
    let o = &k.obvious_risk;
    let pr = &k.potential_risk;
    let mut lines = vec![
        format!(
            "calibrated from {input}: {} braking onsets used of {} dangerous car-following events",
            r.counts.used, r.counts.dangerous_car_following
        ),
        format!("  Table 1: 1/TTC = {} 1/s; TM = {} s", fit(&r.fit_ittc), fit(&r.fit_tm)),
        format!(
            "  obvious risk (1/TTC, 1/s): c5 / c50 / c95 = {:.3} / {:.3} / {:.3}{}",
            o.intercept_p5,
            o.intercept_p50,
            o.intercept_p95,
            if o.speed_dependent { format!(" + {:.4}·v", o.slope) } else { " (not speed dependent)".into() }
        ),
        format!("  potential risk (TM, s): PR1 / PR2 / PR3 = {:.2} / {:.2} / {:.2}", pr.tm_pr1, pr.tm_pr2, pr.tm_pr3),
    ];
    if let Some(st) = &k.speed_test {
        let naive = st.method.starts_with("naive");
        let one =
            |name: &str, f: &crate::stats::ols::OlsFit, r: Option<takeover::calibration::ClusterRobustFit>| match r {
                Some(r) if naive => format!(
                    "{name} slope SE {:.4} naive (p = {:.3}; CR1 {:.4}, p = {:.3}, not used)",
                    f.se_slope, f.p, r.se_slope, r.p
                ),
                Some(r) => format!(
                    "{name} slope SE {:.4} CR1 vs {:.4} naive (naive p = {:.3}; deciding p = {:.3})",
                    r.se_slope, f.se_slope, f.p, r.p_decision
                ),
                None => format!("{name} slope SE {:.4} naive (p = {:.3})", f.se_slope, f.p),
            };
        let what = if naive { st.method.clone() } else { format!("{}, {} {}s", st.method, st.clusters, st.cluster_by) };
        lines.push(format!(
            "  speed dependence ({what}): {}; {}",
            one("1/TTC", &r.fit_ittc, st.ittc),
            one("TM", &r.fit_tm, st.tm)
        ));
    }
    lines.push(format!("  intervals: {}", r.bootstrap_method.label));
    if let Some(ne) = &k.not_estimable {
        let keys: Vec<String> = k.fallbacks().iter().map(|f| format!("{} = {:.3}", f.key, f.value)).collect();
        lines.push(format!(
            "  NOT ESTIMABLE ({}): omitted from the TOML; readers fall back to {}",
            ne.reason,
            if keys.len() > 6 {
                format!("{} and {} more", keys[..6].join(", "), keys.len() - 6)
            } else {
                keys.join(", ")
            }
        ));
    }
    if let Some(d) = &r.drivers {
        lines.extend(driver_lines(d));
    }
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    if !names.is_empty() {
        lines.push(format!("wrote {}", names.join(" and ")));
    }
    lines
}

/// The per-driver lines of the final block: the model of each measure in words and the risk-level changes.
fn driver_lines(d: &super::drivers::DriverReport) -> Vec<String> {
    let m = &d.model;
    let words = |tau: f64, ci: [f64; 2], icc: f64, icc_ci: [f64; 2], p: f64, unit: &str| {
        format!(
            "τ = {tau:.3} {unit} (95 % CI {:.3}–{:.3}), ICC = {icc:.2} ({:.2}–{:.2}), LR test of τ² = 0: p {}",
            ci[0],
            ci[1],
            icc_ci[0],
            icc_ci[1],
            if p < 0.001 { "< 0.001".to_string() } else { format!("= {p:.3}") }
        )
    };
    let c = &d.risk_level_changes;
    vec![
        format!("  drivers: {} drivers, {} dangerous onsets", m.n_drivers, d.onsets),
        format!("    1/TTC: {}", words(m.tau_ittc, d.tau_ittc_ci, m.icc_ittc, m.icc_ittc_ci, m.lrt_p_ittc, "1/s")),
        format!("    TM:    {}", words(m.tau_tm, d.tau_tm_ci, m.icc_tm, m.icc_tm_ci, m.lrt_p_tm, "s")),
        format!(
            "    a driver's own thresholds change the risk level at {} of {} onsets ({} higher, {} lower)",
            c.higher + c.lower,
            c.onsets,
            c.higher,
            c.lower
        ),
    ]
}

/// Whether `bytes` are a calibration TOML ndrisk wrote (its `[provenance] tool` names ndrisk).
pub fn is_calibration(bytes: &[u8]) -> bool {
    let Ok(t) = std::str::from_utf8(bytes).map(toml::from_str::<toml::Table>) else { return false };
    t.ok().and_then(|t| t.get("provenance")?.get("tool")?.as_str().map(|s| s.starts_with("ndrisk"))).unwrap_or(false)
}

/// Whether `bytes` are a calibration report JSON (an object with the calibration in it).
pub fn is_report(bytes: &[u8]) -> bool {
    serde_json::from_slice::<serde_json::Value>(bytes).is_ok_and(|v| v.get("calibration").is_some())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn report_sits_next_to_the_toml() {
        assert_eq!(report_path(Path::new("out/cal.toml")), PathBuf::from("out/cal.report.json"));
        assert_eq!(report_path(Path::new("calibration.toml")), PathBuf::from("calibration.report.json"));
    }

    #[test]
    fn atomic_write_replaces_content() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/x.txt");
        write_file(&p, b"one").unwrap();
        write_file(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path().join("sub")).unwrap().count(), 1);
    }
}
