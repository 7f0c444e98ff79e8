//! Criterion benches of issue 5: one controller step (lateral and longitudinal, Np = Nu = 10) with gains
//! recomputed and reused, the full longitudinal per-sample path, and whole 12 s scenarios.
//! `CARGO_TARGET_DIR=/work/target-takeover cargo bench -p takeover`
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use takeover::model::{VehicleParams, discretise, lateral_continuous, longitudinal_continuous};
use takeover::sim::{KappaMode, Scenario, SimSettings, run};
use takeover::{Calibration, LongitudinalController, LongitudinalInput, LongitudinalSettings, MpcSettings, NashMpc};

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
        let mut mpc = NashMpc::new(model, MpcSettings::default()).unwrap();
        fill_targets(&mut mpc, x[0], x[1]);
        let mut flip = false;
        c.bench_function(&format!("step_{name}_gains_recomputed"), |b| {
            b.iter(|| {
                // A different κ every call forces eq. 28 + eq. 25 to be recomputed.
                flip = !flip;
                let k = if flip { 0.04 } else { 0.06 };
                black_box(mpc.step(black_box(&x), &w, (k, 0.1 - k), lambda).unwrap())
            })
        });
        mpc.step(&x, &w, (0.05, 0.05), lambda).unwrap();
        c.bench_function(&format!("step_{name}_gains_reused"), |b| {
            b.iter(|| black_box(mpc.step(black_box(&x), &w, (0.05, 0.05), lambda).unwrap()))
        });
    }
    let cal = Calibration::paper();
    let mut ctl = LongitudinalController::new(&cal, LongitudinalSettings::default()).unwrap();
    let input = LongitudinalInput {
        gap: 40.0,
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

criterion_group!(benches, steps, scenarios);
criterion_main!(benches);
