//! `step` allocates nothing once a controller is built (README "No allocation in `step`").
//!
//! Counted by the `allocation-counter` dev-dependency, whose global allocator is linked into this test binary
//! alone (the workspace forbids unsafe code, so the crate does not write one). `measure` counts the calling
//! thread's allocations, reallocations and zeroed allocations only, so tests running in parallel on other threads
//! do not count. No warm-up: every buffer, the Nash-gain table included, is allocated by `new`, so the count
//! starts with the first step. Nothing inside a measured closure allocates on the passing path (no `Vec`, no
//! `format!`; the checks' messages are built only when a check fails).
#![allow(clippy::unwrap_used)]

use allocation_counter::{AllocationInfo, measure};
use takeover::sim::plant::LateralPlant;
use takeover::{
    ActuatorLimits, Calibration, LateralController, LateralInput, LateralSettings, Lead, Level, LongitudinalController,
    LongitudinalInput, LongitudinalSettings,
};

/// Steps of each measured run (10 s at T = 0.01 s).
const STEPS: usize = 1000;

/// What a run went through, gathered without allocating.
#[derive(Debug, Default)]
struct Seen {
    /// Steps at each risk level RL0–RL3.
    levels: [usize; 4],
    /// Largest κ₂ (the system's privilege).
    max_kappa2: f64,
    /// κ₂ on the last step.
    last_kappa2: f64,
    /// Steps whose Nash gains were solved (not reused or found in the gain table).
    solves: usize,
}

impl Seen {
    fn add(&mut self, out: &takeover::StepOutput) {
        self.levels[out.rl.index()] += 1;
        self.max_kappa2 = self.max_kappa2.max(out.kappa2);
        self.last_kappa2 = out.kappa2;
        self.solves += usize::from(out.recomputed);
    }
}

/// The settings replay validated (−9 … +4 m/s², README "Controller settings").
fn replay_settings() -> LongitudinalSettings {
    LongitudinalSettings {
        limits: ActuatorLimits { min_accel: -9.0, max_accel: 4.0, ..ActuatorLimits::default() },
        ..LongitudinalSettings::default()
    }
}

/// The measurements of step `k` of a closing-in in slow traffic, scripted (the command does not feed back: what
/// is measured is `step`, not a plant). The host keeps 5 m/s; 1 s behind a lead 12 m ahead at the same speed
/// (RL0); the lead slows to 3 m/s and the gap closes at 2 m/s to 1 m over 5.5 s — with the paper's thresholds at
/// 5 m/s RL1 (OR1 and PR1) from 6.1 m, RL2 from 3.6 m, RL3 from 1.5 m, and the privilege goes to the system;
/// 0.5 s of overlap (a cut-in beside the bumper, confirmed after 0.2 s: RL3); then the lead leaves the lane (no
/// lead, RL0) and the driver, who shows takeover intent, gets the privilege back (return Mode 1, 2 s).
fn closing_in(k: usize) -> LongitudinalInput {
    let t = k as f64 * 0.01;
    let (lead, v_target) = if t < 1.0 {
        (Lead::Gap(12.0), 5.0)
    } else if t < 6.5 {
        (Lead::from_gap(12.0 - 2.0 * (t - 1.0)), 3.0)
    } else if t < 7.0 {
        (Lead::Overlap, 3.0)
    } else {
        (Lead::None, f64::NAN)
    };
    LongitudinalInput { lead, v_host: 5.0, v_target, driver_speed: 5.0, driver_accel: 0.0, driver_intent: true }
}

/// Runs [`closing_in`] through `c` and counts the allocations of the steps alone.
fn measure_longitudinal(c: &mut LongitudinalController) -> (AllocationInfo, Seen) {
    let mut seen = Seen::default();
    let info = measure(|| {
        for k in 0..STEPS {
            let out = c.step(&closing_in(k)).unwrap();
            seen.add(&out);
        }
    });
    (info, seen)
}

fn assert_went_through_rl0_to_rl3_and_a_handover(seen: &Seen, what: &str) {
    assert!(seen.levels.iter().all(|&n| n > 0), "{what}: steps per RL0..RL3 {:?}", seen.levels);
    let total = Calibration::paper().handover.total_privilege;
    assert!(seen.max_kappa2 >= total - 1e-12, "{what}: the system got the privilege: {seen:?}");
    assert_eq!(seen.last_kappa2, 0.0, "{what}: and gave it back: {seen:?}");
}

#[test]
fn longitudinal_step_allocates_nothing_after_construction() {
    let cal = Calibration::paper();
    let build = measure(|| drop(LongitudinalController::new(&cal, replay_settings()).unwrap()));
    let mut c = LongitudinalController::new(&cal, replay_settings()).unwrap();
    let (first, seen) = measure_longitudinal(&mut c);
    println!("LongitudinalController::new: {build:?}");
    println!("{STEPS} steps from construction: {first:?}; {seen:?}");
    assert_went_through_rl0_to_rl3_and_a_handover(&seen, "first run");
    assert!(seen.solves > 100, "the ramps solve gains on most of their steps: {seen:?}");
    assert!(build.count_total > 0, "the counter counts (construction allocates)");
    assert_eq!(first.count_total, 0, "{STEPS} steps from construction allocated: {first:?}");

    // After reset() (the gain table kept: every κ is found there) and on the error path of a bad input.
    c.reset();
    let (again, seen) = measure_longitudinal(&mut c);
    assert_went_through_rl0_to_rl3_and_a_handover(&seen, "after reset");
    assert_eq!(seen.solves, 0, "{seen:?}");
    assert_eq!(again.count_total, 0, "{STEPS} steps after reset() allocated: {again:?}");
    let bad = LongitudinalInput { v_host: f64::NAN, ..closing_in(0) };
    let refused = measure(|| assert!(c.step(&bad).is_err()));
    assert_eq!(refused.count_total, 0, "a refused input allocated: {refused:?}");
}

#[test]
fn longitudinal_step_allocates_nothing_without_a_gain_table_either() {
    // Without the table every κ change is an eq. 28 / eq. 25 solve: the solver's path allocates nothing either.
    let mut s = replay_settings();
    s.mpc.gain_cache_entries = 0;
    let mut c = LongitudinalController::new(&Calibration::paper(), s).unwrap();
    let (info, seen) = measure_longitudinal(&mut c);
    assert_went_through_rl0_to_rl3_and_a_handover(&seen, "no gain table");
    assert!(seen.solves > 100, "{seen:?}");
    assert_eq!(info.count_total, 0, "{STEPS} steps allocated: {info:?}");
}

/// The paper's lane change (section 5.2) at a constant 20 m/s, online privilege, with a faster car (30 m/s)
/// approaching from 30 m behind in the target lane until it draws level and passes (RL back to 0).
#[test]
fn lateral_step_allocates_nothing_at_a_constant_speed() {
    let cal = Calibration::paper();
    let s = LateralSettings::default();
    let (speed, v_rear, rear_gap0) = (20.0, 30.0, 30.0);
    let mut c = LateralController::new(&cal, s, speed).unwrap();
    let mut plant = LateralPlant::new(&s.vehicle, speed, s.mpc.dt).unwrap();
    let mut path = vec![0.0; 2 * s.mpc.np];
    let lane_change = |x: f64| {
        let xi = ((x - 40.0) / 80.0).clamp(0.0, 1.0);
        let y = 3.5 * (10.0 * xi.powi(3) - 15.0 * xi.powi(4) + 6.0 * xi.powi(5));
        let dy = 3.5 * (30.0 * xi * xi - 60.0 * xi.powi(3) + 30.0 * xi.powi(4)) / 80.0;
        (y, dy.atan())
    };
    let mut seen = Seen::default();
    let info = measure(|| {
        for k in 0..STEPS {
            let t = k as f64 * s.mpc.dt;
            for (j, p) in path.chunks_exact_mut(2).enumerate() {
                let (y, psi) = lane_change(speed * (t + (j + 1) as f64 * s.mpc.dt));
                p[0] = y;
                p[1] = psi;
            }
            let input = LateralInput {
                x: plant.x,
                speed,
                driver_path: &path,
                rear_gap: rear_gap0 - (v_rear - speed) * t,
                v_rear,
                driver_intent: false,
            };
            let out = c.step(&input).unwrap();
            plant.step(out.u);
            seen.add(&out);
        }
    });
    println!("LateralController: {STEPS} steps from construction: {info:?}; {seen:?}");
    assert!(seen.levels[0] > 0 && seen.levels[1..].iter().any(|&n| n > 0), "{seen:?}");
    assert!(seen.max_kappa2 > 0.0 && seen.solves > 0, "the privilege moved: {seen:?}");
    assert_eq!(info.count_total, 0, "{STEPS} lateral steps allocated: {info:?}");
    // A new speed rebuilds the model (documented to allocate): the counter sees it.
    let input = LateralInput {
        x: plant.x,
        speed: 21.0,
        driver_path: &path,
        rear_gap: f64::NAN,
        v_rear: 0.0,
        driver_intent: false,
    };
    let rebuild = measure(|| {
        c.step(&input).unwrap();
    });
    println!("LateralController: a step at a new speed: {rebuild:?}");
    assert!(rebuild.count_total > 0, "{rebuild:?}");
}

#[test]
fn the_scripted_closing_in_is_level_ordered() {
    // The script itself: the level never falls while the gap closes (t < 6.5 s).
    let mut c = LongitudinalController::new(&Calibration::paper(), replay_settings()).unwrap();
    let mut last = Level::L0;
    for k in 0..650 {
        let rl = c.step(&closing_in(k)).unwrap().rl;
        assert!(rl >= last, "step {k}: {rl:?} after {last:?}");
        last = rl;
    }
    assert_eq!(last, Level::L3);
}
