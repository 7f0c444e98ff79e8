//! Criterion benches of issue 5: one controller step (lateral and longitudinal, Np = Nu = 10) with gains
//! recomputed, found in the gain table and reused, the full longitudinal per-sample path, a replay-like κ-ramp
//! run through one controller with and without the gain table (issue 6), and whole 12 s scenarios.
//! `CARGO_TARGET_DIR=target/takeover-only cargo bench -p takeover --bench controller`
#![allow(clippy::unwrap_used)]

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use takeover::model::{VehicleParams, discretise, lateral_continuous, longitudinal_continuous};
use takeover::sim::{KappaMode, Scenario, SimSettings, run};
use takeover::{
    Calibration, Lead, LongitudinalController, LongitudinalInput, LongitudinalSettings, MpcSettings, NashMpc,
};

fn fill_targets(mpc: &mut NashMpc, a: f64, b: f64) {
    let (t1, t2) = mpc.targets_mut();
    for j in 0..10 {
        t1[2 * j] = a;
        t1[2 * j + 1] = b;
        t2[2 * j] = a * 0.5;
        t2[2 * j + 1] = b * 0.8;
    }
}

fn steps(c: &mut Criterion) {
    let lon = discretise(&longitudinal_continuous(), 0.01).unwrap();
    let lat = discretise(&lateral_continuous(&VehicleParams::default(), 20.0).unwrap(), 0.01).unwrap();
    for (name, model, x, w, lambda) in [
        ("longitudinal", lon, vec![10.0, 8.0], vec![5.0], (100.0, 100.0)),
        ("lateral", lat, vec![0.5, 0.1, 0.02, 0.01], vec![], (2.0, 2.0)),
    ] {
        // Without the gain table a different κ every call forces eq. 28 + eq. 25 to be recomputed …
        let no_table = MpcSettings { gain_cache_entries: 0, ..MpcSettings::default() };
        let mut mpc = NashMpc::new(model.clone(), no_table).unwrap();
        fill_targets(&mut mpc, x[0], x[1]);
        let mut flip = false;
        c.bench_function(&format!("step_{name}_gains_recomputed"), |b| {
            b.iter(|| {
                flip = !flip;
                let k = if flip { 0.04 } else { 0.06 };
                black_box(mpc.step(black_box(&x), &w, (k, 0.1 - k), lambda).unwrap())
            })
        });
        // … with it (default settings) the same alternation finds both weight sets in the table.
        let mut cached = NashMpc::new(model, MpcSettings::default()).unwrap();
        fill_targets(&mut cached, x[0], x[1]);
        c.bench_function(&format!("step_{name}_gains_from_table"), |b| {
            b.iter(|| {
                flip = !flip;
                let k = if flip { 0.04 } else { 0.06 };
                let o = cached.step(black_box(&x), &w, (k, 0.1 - k), lambda).unwrap();
                black_box(o)
            })
        });
        assert!(cached.gain_cache_stats().misses <= 2, "{:?}", cached.gain_cache_stats());
        mpc.step(&x, &w, (0.05, 0.05), lambda).unwrap();
        c.bench_function(&format!("step_{name}_gains_reused"), |b| {
            b.iter(|| black_box(mpc.step(black_box(&x), &w, (0.05, 0.05), lambda).unwrap()))
        });
    }
    let cal = Calibration::paper();
    let mut ctl = LongitudinalController::new(&cal, LongitudinalSettings::default()).unwrap();
    let input = LongitudinalInput {
        lead: Lead::Gap(40.0),
        v_host: 20.0,
        v_target: 19.0,
        driver_speed: 20.0,
        driver_accel: 0.0,
        driver_intent: false,
    };
    c.bench_function("longitudinal_controller_step_reused", |b| {
        b.iter(|| black_box(ctl.step(black_box(&input)).unwrap()))
    });
}

/// One replay-like system-on run: 10 s at T = 0.01 s, point-mass ego at 12 m/s, lead 12 m ahead at 10 m/s braking
/// at 3 m/s² for 1.5 s then holding its speed; the driver keeps his speed. Online κ escalates (RL1–RL3) and
/// returns (Mode 2). Returns the number of steps that solved the gains.
fn ramp_run(c: &mut LongitudinalController) -> usize {
    let (mut gap, mut v, mut vt) = (12.0, 12.0, 10.0);
    let mut solved = 0;
    for k in 0..1000 {
        let o = c
            .step(&LongitudinalInput {
                lead: Lead::from_gap(gap),
                v_host: v,
                v_target: vt,
                driver_speed: 12.0,
                driver_accel: 0.0,
                driver_intent: false,
            })
            .unwrap();
        solved += usize::from(o.recomputed);
        vt = (vt + if k < 150 { -0.03 } else { 0.0 }).max(0.0);
        v = (v + o.u * 0.01).max(0.0);
        gap += (vt - v) * 0.01;
    }
    solved
}

fn ramps(c: &mut Criterion) {
    let cal = Calibration::paper();
    let settings = |entries: usize| {
        let mut s = LongitudinalSettings::default();
        s.mpc.gain_cache_entries = entries;
        s
    };
    let fresh = |entries: usize| LongitudinalController::new(&cal, settings(entries)).unwrap();
    // The scenario, twice through one new controller with reset() between (construction not timed).
    for (name, entries) in [("no_table", 0), ("table", MpcSettings::default().gain_cache_entries)] {
        let mut probe = fresh(entries);
        let first = ramp_run(&mut probe);
        probe.reset();
        let second = ramp_run(&mut probe);
        println!("ramp_twice_reset_{name}: {first} solves in run 1, {second} in run 2");
        c.bench_function(&format!("ramp_twice_reset_{name}"), |b| {
            b.iter_batched(
                || fresh(entries),
                |mut ctl| {
                    let a = ramp_run(&mut ctl);
                    ctl.reset();
                    black_box(a + ramp_run(&mut ctl))
                },
                BatchSize::SmallInput,
            )
        });
    }
    // A replay worker in steady state: the table already holds the ramp's κ, each run is reset() + 1000 hits.
    let mut warm = fresh(MpcSettings::default().gain_cache_entries);
    ramp_run(&mut warm);
    c.bench_function("ramp_run_after_reset_table_warm", |b| {
        b.iter(|| {
            warm.reset();
            black_box(ramp_run(&mut warm))
        })
    });
    // The replay's clone-per-run pattern: a prototype whose table was prefilled with the whole κ lattice,
    // cloned (≈ 0.7 MB copied) for every run.
    let mut proto = fresh(MpcSettings::default().gain_cache_entries);
    c.bench_function("prefill_gain_table", |b| {
        b.iter_batched(
            || fresh(MpcSettings::default().gain_cache_entries),
            |mut ctl| black_box(ctl.prefill_gain_table().unwrap()),
            BatchSize::SmallInput,
        )
    });
    proto.prefill_gain_table().unwrap();
    c.bench_function("ramp_run_clone_of_prefilled", |b| {
        b.iter(|| {
            let mut ctl = proto.clone();
            black_box(ramp_run(&mut ctl))
        })
    });
    let mut plain = fresh(0);
    c.bench_function("ramp_run_after_reset_no_table", |b| {
        b.iter(|| {
            plain.reset();
            black_box(ramp_run(&mut plain))
        })
    });
}

fn scenarios(c: &mut Criterion) {
    let cal = Calibration::paper();
    let s = SimSettings::default();
    for name in ["lane-change-1", "cut-in-1"] {
        let sc = Scenario::paper(name).unwrap();
        for mode in [KappaMode::Scripted, KappaMode::Online] {
            c.bench_function(&format!("scenario_{name}_{}_12s", mode.name()), |b| {
                b.iter(|| black_box(run(&sc, mode, &cal, &s).unwrap()))
            });
        }
    }
}

criterion_group!(benches, steps, ramps, scenarios);
criterion_main!(benches);
