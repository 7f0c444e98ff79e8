//! Throughput of `ndrisk::replay` (events/s) on synthetic 10 s events, one thread; numbers go to
//! docs/performance.md "## Replay". Run in release:
//!
//!     cargo run --release --example replay_bench -- [EVENTS] [REPEATS]
//!
//! Three sets, each replayed with the three driver variants, system off and on (6 runs per event, fewer when
//! variants coincide):
//! - `normal`: lead at constant speed 30–50 m ahead, no braking onset (RL0 throughout; the variants coincide);
//! - `dangerous`: lead brakes at 4–7 m/s², the recorded driver brakes 1 s later (RL1–3, κ ramps);
//! - `mix`: 80 % normal, 20 % dangerous.

use ndrisk::events::{Event, EventKind, EventSeries, EventTables, Label};
use ndrisk::replay::{ReplaySettings, Variant, replay_tables, system};
use std::time::Instant;

fn event(i: usize, dangerous: bool) -> (Event, EventSeries) {
    let dt = 0.1;
    let dur = 10.0;
    let n = (dur / dt) as usize + 1;
    let v0 = 12.0 + (i % 7) as f64 * 2.0;
    let gap0 = if dangerous { 18.0 + (i % 5) as f64 * 3.0 } else { 30.0 + (i % 5) as f64 * 5.0 };
    let decel = 4.0 + (i % 4) as f64;
    let (t_brake, t_onset) = (3.0, 4.0);
    let trip = format!("bench_{:05}", i);
    let mut s = EventSeries { trip: trip.clone(), event_id: 1, ..Default::default() };
    let (mut xt, mut vt, mut xh, mut vh) = (gap0, v0, 0.0, v0);
    for k in 0..n {
        let t = k as f64 * dt;
        let ah = if dangerous && t >= t_onset && vh > 0.0 { -(decel + 1.0) } else { 0.0 };
        s.t.push(t);
        s.v_host.push(vh);
        s.a_host.push(ah);
        s.v_target.push(vt);
        s.gap.push(xt - xh);
        s.ittc.push(0.0);
        s.tm.push(0.0);
        s.thw.push(0.0);
        s.dy.push(0.0);
        let at = if dangerous && t >= t_brake && vt > 0.0 { -decel } else { 0.0 };
        let vtn = (vt + at * dt).max(0.0);
        let vhn = (vh + ah * dt).max(0.0);
        xt += 0.5 * (vt + vtn) * dt;
        xh += 0.5 * (vh + vhn) * dt;
        vt = vtn;
        vh = vhn;
    }
    let e = Event {
        trip,
        event_id: 1,
        kind: EventKind::CarFollowing,
        label: if dangerous { Label::Dangerous } else { Label::Normal },
        t_start: 0.0,
        t_end: dur,
        lead_id: 1,
        onset_t: dangerous.then_some(t_onset),
        peak_decel: 0.0,
        min_ttc: f64::INFINITY,
        min_tm: f64::INFINITY,
        min_thw: f64::INFINITY,
        crossing_t: None,
        section_at_onset: None,
        entry_t: None,
        truncated: None,
        alarm_start_t: 0.0,
        exposure_s: 15.0,
        driver: None,
    };
    (e, s)
}

fn tables(n: usize, dangerous_every: Option<usize>) -> EventTables {
    let mut t = EventTables::default();
    for i in 0..n {
        let d = match dangerous_every {
            Some(0) => true,
            Some(k) => i % k == 0,
            None => false,
        };
        let (e, s) = event(i, d);
        t.events.push(e);
        t.series.push(s);
    }
    t
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(500);
    let repeats: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(3);
    let cal = takeover::Calibration::paper();
    let set = ReplaySettings::default();
    let f = system::factory(&cal, &set)?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    println!("events of 10 s (100 Hz closed loop, 1000 steps per run), 3 variants × system off/on, 1 thread");
    for (name, every) in [("normal", None), ("dangerous", Some(0)), ("mix 80/20", Some(5))] {
        let t = tables(n, every);
        let mut best = f64::INFINITY;
        let mut rows = 0;
        for _ in 0..repeats {
            let start = Instant::now();
            let r = pool.install(|| replay_tables(&t, &cal, &set, &Variant::ALL, &f))?;
            best = best.min(start.elapsed().as_secs_f64());
            rows = r.rows.len();
        }
        println!(
            "{name:>10}: {n} events, {rows} rows, best of {repeats}: {:.3} s → {:.0} events/s per core",
            best,
            n as f64 / best
        );
    }
    Ok(())
}
