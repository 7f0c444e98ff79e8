//! `ndrisk synth --out DIR [--trips N] [--seed S] [--format csv|mcap|both] [--profile default|paper]
//! [--scale K] [--drivers N [--driver-sd-ittc S] [--driver-sd-tm S]]`: realistic synthetic FOT logs with ground
//! truth (see `ndrisk::synth` and docs/synth.md).
//!
//! Layout: `DIR/csv/<trip>/{ego,targets,lanes}.csv + trip.toml`, `DIR/mcap/<trip>.mcap` (the same content),
//! `DIR/truth.csv` (`trip,event_id,kind,label,onset_t,lead_id,crossing_t`), `DIR/truth_events.csv`,
//! `DIR/truth_onsets.csv`, `DIR/truth_nonevents.csv`, `DIR/truth_drivers.csv` (with `--drivers`) and
//! `DIR/synth_settings.toml` (the settings and arguments used).
//! Trips are generated in parallel; each depends only on (settings, profile, trips, seed, index).

use super::UsageError;
use crate::commands::Ctx;
use crate::progress::say;
use crate::synth::{self, Profile, TripTruth};
use crate::warnings::Outcome;
use anyhow::Context;
use rayon::prelude::*;

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// CSV trip folders under DIR/csv/.
    Csv,
    /// One MCAP file per trip under DIR/mcap/.
    Mcap,
    /// Both, with identical content.
    Both,
}

/// Arguments of `ndrisk synth`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// `--out DIR` and `--replace`.
    #[command(flatten)]
    pub out: super::args::FolderOut,
    /// Number of trips.
    #[arg(long, default_value_t = 10)]
    pub trips: usize,
    /// Random seed (output is a function of seed, trips, profile and settings only).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Both)]
    pub format: Format,
    /// Episode population: `default` (settings `default_mix` per trip) or `paper` (the paper's 75/822/77/249
    /// spread over the trips).
    #[arg(long, value_enum, default_value_t = Profile::Default)]
    pub profile: Profile,
    /// With `--profile paper`: K times the paper's population (K × 75/822/77/249 events and K × the ADAS
    /// stretches of `paper_mix`), an integer from 1 to 1000.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=MAX_SCALE))]
    pub scale: u64,
    /// Assign the trips to N drivers: trip i → driver i mod N, ids d01… (zero-padded to the width of N), written
    /// as `driver` into every trip and listed with their true offsets in `truth_drivers.csv`; needs at least N
    /// trips. 0: no drivers. Default: `[synth.drivers] count` (0).
    #[arg(long, value_name = "N")]
    pub drivers: Option<usize>,
    /// SD of the drivers' true offsets of the 1/TTC intercept of eq. 4, s⁻¹ (0: none); below the population SD
    /// of the intercept (0.378 with the default `[synth.onset]`). Default: `[synth.drivers] sd_ittc` (0).
    #[arg(long, value_name = "S")]
    pub driver_sd_ittc: Option<f64>,
    /// SD of the drivers' true offsets of TM at onset, s (0: none); below the population SD of TM (0.432 with
    /// the default `[synth.onset]`). Default: `[synth.drivers] sd_tm` (0).
    #[arg(long, value_name = "S")]
    pub driver_sd_tm: Option<f64>,
}

/// Largest `--scale`.
pub const MAX_SCALE: u64 = 1000;

/// Run the command.
pub fn run(ctx: &Ctx, args: Args) -> anyhow::Result<Outcome> {
    if args.trips == 0 {
        return Err(UsageError("--trips must be at least 1".into()).into());
    }
    if !(1..=MAX_SCALE).contains(&args.scale) {
        return Err(UsageError(format!("--scale must be an integer from 1 to {MAX_SCALE}, got {}", args.scale)).into());
    }
    if args.scale != 1 && args.profile != Profile::Paper {
        return Err(UsageError("--scale applies to --profile paper only".into()).into());
    }
    let mut scaled = ctx.config.synth.clone();
    scaled.paper_mix = scaled.paper_mix.scaled(args.scale as usize);
    apply_driver_flags(&mut scaled.drivers, &args, &scaled.onset)?;
    let s = &scaled;
    let drivers = synth::drivers::drivers(s, args.seed);
    // Written into a staging folder and published as one set (docs/reliability.md, "Output sets").
    let set = super::begin_out(&args.out.out, &[], "synth", args.out.replace)?;
    let out = set.staging().to_path_buf();
    let csv_dir = out.join("csv");
    let mcap_dir = out.join("mcap");
    let (want_csv, want_mcap) = match args.format {
        Format::Csv => (true, false),
        Format::Mcap => (false, true),
        Format::Both => (true, true),
    };
    for (want, d) in [(want_csv, &csv_dir), (want_mcap, &mcap_dir)] {
        if want {
            crate::atomic::make_dir(d).with_context(|| format!("cannot create {}", d.display()))?;
        }
    }
    let pb = crate::progress::bar(args.trips as u64, "synth");
    let opts = crate::ingest::mcap::McapWriteOptions::default();
    let truths: Vec<TripTruth> = (0..args.trips)
        .into_par_iter()
        .map(|i| -> anyhow::Result<TripTruth> {
            let driver = drivers.get(synth::drivers::driver_of_trip(i, drivers.len()));
            let (trip, truth) = synth::generate_trip_for(s, args.profile, args.trips, args.seed, i, driver);
            if want_csv {
                let d = csv_dir.join(&trip.meta.id);
                crate::ingest::csv::write_trip(&d, &trip).with_context(|| {
                    format!("cannot write trip {}", args.out.out.join("csv").join(&trip.meta.id).display())
                })?;
            }
            if want_mcap {
                let p = mcap_dir.join(format!("{}.mcap", trip.meta.id));
                crate::ingest::mcap::write_trip(&p, &trip, &opts).with_context(|| {
                    format!(
                        "cannot write trip {}",
                        args.out.out.join("mcap").join(format!("{}.mcap", trip.meta.id)).display()
                    )
                })?;
            }
            pb.inc(1);
            Ok(truth)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    pb.finish_and_clear();
    let events: Vec<_> = truths.iter().flat_map(|t| t.events.iter().cloned()).collect();
    let rows: Vec<_> = events.iter().map(|e| e.row.clone()).collect();
    let onsets: Vec<_> = truths.iter().flat_map(|t| t.onsets.iter().cloned()).collect();
    let non: Vec<_> = truths.iter().flat_map(|t| t.nonevents.iter().cloned()).collect();
    super::write_atomic(&out.join("truth.csv"), synth::truth::truth_csv(&rows).as_bytes())?;
    super::write_atomic(&out.join("truth_events.csv"), synth::truth::truth_events_csv(&events).as_bytes())?;
    super::write_atomic(&out.join("truth_onsets.csv"), synth::truth::truth_onsets_csv(&onsets).as_bytes())?;
    super::write_atomic(&out.join("truth_nonevents.csv"), synth::truth::truth_nonevents_csv(&non).as_bytes())?;
    if !drivers.is_empty() {
        let rows: Vec<synth::TruthDriver> = drivers.iter().map(synth::TruthDriver::from).collect();
        super::write_atomic(&out.join("truth_drivers.csv"), synth::truth::truth_drivers_csv(&rows).as_bytes())?;
    }
    let settings = toml::to_string(s).context("cannot serialise the synth settings")?;
    let with_drivers = if drivers.is_empty() { String::new() } else { format!(" --drivers {}", drivers.len()) };
    let header = format!(
        "# ndrisk synth --trips {} --seed {} --profile {:?} --scale {}{with_drivers} (format {:?}); settings used \
         (paper_mix scaled):\n",
        args.trips, args.seed, args.profile, args.scale, args.format
    )
    .to_lowercase();
    super::write_atomic(&out.join("synth_settings.toml"), format!("{header}{settings}").as_bytes())?;
    let mut what = format!(
        "{} (seed {}, profile {:?})",
        crate::format::plural(args.trips, "synthetic trip"),
        args.seed,
        args.profile
    )
    .to_lowercase();
    if !drivers.is_empty() {
        what = format!("{what} of {} drivers", drivers.len());
    }
    let replaced = set
        .publish(&what)
        .with_context(|| format!("cannot publish the synthetic logs as {}", args.out.out.display()))?;
    super::print_notes(&Vec::from_iter(replaced));
    let n = |l: crate::events::Label| rows.iter().filter(|r| r.label == l).count();
    say!(
        "{what}, {}: {} dangerous, {} normal, {} ambiguous",
        crate::format::plural(rows.len(), "true event"),
        n(crate::events::Label::Dangerous),
        n(crate::events::Label::Normal),
        n(crate::events::Label::Ambiguous)
    );
    let mut files: Vec<&str> = Vec::new();
    files.extend(want_csv.then_some("csv/"));
    files.extend(want_mcap.then_some("mcap/"));
    files.extend(["truth.csv", "truth_events.csv", "truth_onsets.csv", "truth_nonevents.csv"]);
    files.extend((!drivers.is_empty()).then_some("truth_drivers.csv"));
    files.push("synth_settings.toml");
    say!("wrote {}/{{{}}}", args.out.out.display(), files.join(","));
    Ok(Outcome::Success)
}

/// The driver flags over `[synth.drivers]`, checked: a usage error names the flag (or the setting) and value.
fn apply_driver_flags(
    d: &mut synth::DriversSettings,
    args: &Args,
    onset: &synth::OnsetSettings,
) -> Result<(), UsageError> {
    let name = |flag: &str, key: &str, given: bool, v: &dyn std::fmt::Display| {
        if given { format!("{flag} {v}") } else { format!("[synth.drivers] {key} = {v}") }
    };
    d.count = args.drivers.unwrap_or(d.count);
    d.sd_ittc = args.driver_sd_ittc.unwrap_or(d.sd_ittc);
    d.sd_tm = args.driver_sd_tm.unwrap_or(d.sd_tm);
    let count = name("--drivers", "count", args.drivers.is_some(), &d.count);
    if d.count > synth::drivers::MAX_DRIVERS {
        return Err(UsageError(format!("{count}: at most {} drivers", synth::drivers::MAX_DRIVERS)));
    }
    if d.count > args.trips {
        return Err(UsageError(format!("{count}: needs at least as many trips (--trips {})", args.trips)));
    }
    let (pc, pt) = synth::drivers::population_sds(onset);
    for (flag, key, given, v, pop, unit) in [
        ("--driver-sd-ittc", "sd_ittc", args.driver_sd_ittc.is_some(), d.sd_ittc, pc, "s⁻¹ (1/TTC intercept)"),
        ("--driver-sd-tm", "sd_tm", args.driver_sd_tm.is_some(), d.sd_tm, pt, "s (TM)"),
    ] {
        let shown = name(flag, key, given, &v);
        if !(v.is_finite() && v >= 0.0 && v < pop) {
            return Err(UsageError(format!(
                "{shown}: a driver SD must be >= 0 and below the population SD {pop:.4} {unit} (the within-driver \
                 SD is √(σ² − τ²))"
            )));
        }
        if v > 0.0 && d.count == 0 {
            return Err(UsageError(format!("{shown}: needs --drivers N (N ≥ 1)")));
        }
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::expect_used)] // tests may use expect (workspace lints warn on it elsewhere)
mod tests {
    use crate::cli::{Cli, Command};
    use clap::Parser;

    fn scale(args: &[&str]) -> Result<u64, String> {
        let mut all = vec!["ndrisk", "synth", "--out", "x", "--profile", "paper"];
        all.extend_from_slice(args);
        match Cli::try_parse_from(all) {
            Ok(Cli { command: Command::Synth(a), .. }) => Ok(a.scale),
            Ok(_) => Err("not synth".into()),
            Err(e) => Err(e.to_string()),
        }
    }

    #[test]
    fn scale_is_a_positive_integer_up_to_the_limit() {
        assert_eq!(scale(&[]), Ok(1));
        assert_eq!(scale(&["--scale", "12"]), Ok(12));
        for bad in ["0", "-1", "1.5", "1001", "many"] {
            let e = scale(&[&format!("--scale={bad}")]).expect_err(bad);
            assert!(e.contains("--scale"), "{bad}: {e}");
        }
    }
}
