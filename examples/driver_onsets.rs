//! Writes an event-table folder of many dangerous car-following onsets of many drivers, for the benchmark of
//! `ndrisk calibrate --by driver` (docs/performance.md "Per-driver calibration"):
//!
//!     cargo run --release --example driver_onsets -- OUT [ONSETS] [DRIVERS]      (default 100000 1000)
//!
//! Onsets are drawn as in `examples/bench_mixed.rs`: v ~ U(4, 25) m/s, 1/TTC = 1.1 − 0.0717·v + uᵢ + ε with
//! uᵢ ~ N(0, 0.2²), ε ~ N(0, 0.38²), and TM = 0.6 − 0.01·v + wᵢ + ε' with wᵢ ~ N(0, 0.15²), ε' ~ N(0, 0.4²); one
//! trip per driver (`trip_0001` … driven by `d0001` …), each onset one dangerous car-following event. OUT gets
//! `events.parquet`, `events.csv`, `onsets.csv` and an empty `series.parquet`, as `ndrisk extract` writes them.

use ndrisk::event_set::write_tables;
use ndrisk::events::{Event, EventKind, EventTables, Label, Onset};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(out) = args.next() else {
        eprintln!("usage: driver_onsets OUT [ONSETS] [DRIVERS]");
        std::process::exit(2);
    };
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let drivers: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1000).max(2);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let normal = |sd: f64| Normal::new(0.0, sd).unwrap_or_else(|e| panic!("{e}"));
    let (u, w, e1, e2) = (normal(0.2), normal(0.15), normal(0.38), normal(0.4));
    let offsets: Vec<(f64, f64)> = (0..drivers).map(|_| (u.sample(&mut rng), w.sample(&mut rng))).collect();
    let mut t = EventTables::default();
    for k in 0..n {
        let d = k % drivers;
        let (trip, driver) = (format!("trip_{:04}", d + 1), Some(format!("d{:04}", d + 1)));
        let id = u32::try_from(k / drivers + 1).unwrap_or(u32::MAX);
        let onset_t = 30.0 * f64::from(id);
        let v: f64 = rng.random_range(4.0..25.0);
        let ittc = 1.1 - 0.0717 * v + offsets[d].0 + e1.sample(&mut rng);
        let tm = 0.6 - 0.01 * v + offsets[d].1 + e2.sample(&mut rng);
        t.events.push(Event {
            trip: trip.clone(),
            event_id: id,
            kind: EventKind::CarFollowing,
            label: Label::Dangerous,
            t_start: onset_t - 15.0,
            t_end: onset_t + 5.0,
            lead_id: 1,
            onset_t: Some(onset_t),
            peak_decel: 5.0,
            min_ttc: 1.0,
            min_tm: tm.min(0.0),
            min_thw: 0.8,
            crossing_t: None,
            section_at_onset: None,
            entry_t: None,
            truncated: None,
            alarm_start_t: onset_t - 15.0,
            exposure_s: 15.0,
            driver: driver.clone(),
        });
        t.onsets.push(Onset {
            trip,
            event_id: id,
            label: Label::Dangerous,
            onset_t,
            v_host: v,
            v_target: v - 3.0,
            gap: 10.0,
            ittc,
            tm,
            thw: 1.0,
            driver,
        });
    }
    t.events.sort_by(|a, b| (&a.trip, a.event_id).cmp(&(&b.trip, b.event_id)));
    t.onsets.sort_by(|a, b| (&a.trip, a.event_id).cmp(&(&b.trip, b.event_id)));
    if let Err(e) = write_tables(std::path::Path::new(&out), &t) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
    println!("wrote {n} dangerous onsets of {drivers} drivers into {out}");
}
