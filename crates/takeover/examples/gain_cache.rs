//! Hit rate and cost of the Nash-gain table (`MpcSettings::gain_cache_entries`) on replay-like dangerous
//! events, to choose its default; numbers go to docs/performance.md "## Controller". Run in release:
//!
//!     CARGO_TARGET_DIR=target/takeover-only cargo run -p takeover --release --example gain_cache -- [EVENTS]
//!
//! Each event is 10 s at T = 0.01 s (1000 closed-loop steps, point-mass ego), shaped like the dangerous events of
//! `examples/replay_bench.rs` (ndrisk) but with every parameter different per event (low-discrepancy draws, so
//! no two events repeat): ego 12–24 m/s, lead 18–30 m ahead at the same speed braking at 4–7 m/s² from t = 3 s
//! to a stop. Three driver players per event, as the replay's variants: `as-recorded` (brakes at decel + 1 from
//! t = 4 s), `late` (the same from t = 5 s), `distracted` (keeps his speed). One controller with online κ (paper
//! calibration) serves every run, `reset()` between runs, as a replay worker would. Printed per table size: the
//! cold pass (fresh controller over N events, what a replay worker sees) and a warm pass over N other events;
//! for the default size also a pass over the first N events on a new controller after `prefill_gain_table()`.

use std::time::Instant;
use takeover::{Calibration, Lead, LongitudinalController, LongitudinalInput, LongitudinalSettings, MpcSettings};

const T: f64 = 0.01;
const STEPS: usize = 1000;

/// One system-on run; returns the number of steps that solved the gains.
fn run(c: &mut LongitudinalController, i: usize, driver_brake_t: Option<f64>) -> Result<usize, String> {
    c.reset();
    let u = |a: f64| (i as f64 * a).fract();
    let v0 = 12.0 + 12.0 * u(0.618_033_988_749_895);
    let gap0 = 18.0 + 12.0 * u(0.414_213_562_373_095);
    let decel = 4.0 + 3.0 * u(0.732_050_807_568_877);
    let (mut gap, mut v, mut vt) = (gap0, v0, v0);
    let mut solves = 0;
    for k in 0..STEPS {
        let t = k as f64 * T;
        let braking = driver_brake_t.is_some_and(|tb| t >= tb);
        let (driver_speed, driver_accel) = match driver_brake_t {
            Some(tb) if braking => ((v0 - (decel + 1.0) * (t - tb)).max(0.0), -(decel + 1.0)),
            _ => (v0, 0.0),
        };
        let o = c
            .step(&LongitudinalInput {
                lead: Lead::from_gap(gap),
                v_host: v,
                v_target: vt,
                driver_speed,
                driver_accel: if driver_speed > 0.0 { driver_accel } else { 0.0 },
                driver_intent: braking,
            })
            .map_err(|e| format!("event {i} step {k}: {e}"))?;
        solves += usize::from(o.recomputed);
        let a_t = if t >= 3.0 && vt > 0.0 { -decel } else { 0.0 };
        let vtn = (vt + a_t * T).max(0.0);
        let vn = (v + o.u * T).max(0.0);
        gap += 0.5 * ((vt + vtn) - (v + vn)) * T;
        vt = vtn;
        v = vn;
    }
    Ok(solves)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(200);
    let cal = Calibration::paper();
    println!("{n} dangerous events × 3 driver variants, system on, 1000 steps per run, one controller, 1 thread");
    println!("entries pass | solves/run | hits | misses | evictions | occupied | µs/run | events/s (3 runs each)");
    for entries in [0usize, 256, 1024, 2048, 4096] {
        let mut s = LongitudinalSettings::default();
        s.mpc.gain_cache_entries = entries;
        s.limits.min_accel = -9.0;
        s.limits.max_accel = 4.0;
        let mut c = LongitudinalController::new(&cal, s)?;
        let mut passes = vec![("cold", 1usize), ("warm", n + 1)];
        if entries == MpcSettings::default().gain_cache_entries {
            // A controller whose table was filled ahead with every lattice κ (prefill_gain_table), same events.
            passes.push(("prefilled", 1));
        }
        for (pass, first) in passes {
            if pass == "prefilled" {
                c = LongitudinalController::new(&cal, s)?;
                let t = Instant::now();
                let solved = c.prefill_gain_table()?;
                println!("prefill_gain_table: {solved} solves in {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
            }
            let before = c.mpc().gain_cache_stats();
            let start = Instant::now();
            let mut solves = 0;
            for i in first..first + n {
                for tb in [Some(4.0), Some(5.0), None] {
                    solves += run(&mut c, i, tb)?;
                }
            }
            let secs = start.elapsed().as_secs_f64();
            let after = c.mpc().gain_cache_stats();
            let runs = (3 * n) as f64;
            println!(
                "{entries:>7} {pass:>9} | {:>10.1} | {:>7} | {:>6} | {:>9} | {:>8} | {:>6.1} | {:>8.0}",
                solves as f64 / runs,
                after.hits - before.hits,
                after.misses - before.misses,
                after.evictions - before.evictions,
                after.entries,
                secs / runs * 1e6,
                n as f64 / secs
            );
        }
    }
    Ok(())
}
