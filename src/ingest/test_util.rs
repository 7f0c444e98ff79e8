//! Small hand-made trips for unit tests.

use super::trip::{EgoChannel, LaneChannel, TargetChannel, TargetClass, Trip, TripMeta};

/// A 10-sample trip with every optional column, awkward floats (-0.0, subnormal, 1e300, 0.1) and two targets
/// per frame.
pub(crate) fn sample_trip() -> Trip {
    let n = 10;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.05).collect();
    let speed: Vec<f64> = (0..n).map(|i| 20.0 + 0.1 * i as f64).collect();
    let mut accel: Vec<f64> = (0..n).map(|i| -0.3 + 0.01 * i as f64).collect();
    accel[1] = -0.0;
    accel[2] = 5e-324;
    accel[3] = 1e300;
    let mut tt = Vec::new();
    let mut id = Vec::new();
    for i in 0..4 {
        for k in 0..2 {
            tt.push(0.0667 * i as f64);
            id.push(3 + k);
        }
    }
    let m = tt.len();
    Trip {
        meta: TripMeta {
            id: "trip_0001".into(),
            vehicle: "test car".into(),
            source: "unit test".into(),
            notes: "".into(),
            driver: None,
        },
        ego: EgoChannel {
            t: t.clone(),
            speed,
            accel: Some(accel),
            brake: Some((0..n).map(|i| i % 3 == 0).collect()),
            brake_pressure: Some((0..n).map(|i| i as f64 * 1.5).collect()),
            yaw_rate: Some(vec![0.01; n]),
            steer: Some(vec![-0.002; n]),
            adas: Some(vec![false; n]),
        },
        targets: TargetChannel {
            t: tt,
            id,
            class: (0..m).map(|i| if i % 2 == 0 { TargetClass::Car } else { TargetClass::Truck }).collect(),
            dx: (0..m).map(|i| 30.0 - i as f64 * 0.3).collect(),
            dy: (0..m).map(|i| if i % 2 == 0 { 0.1 } else { 3.4 }).collect(),
            vx_rel: vec![-1.25; m],
            ax_rel: Some(vec![0.0; m]),
            width: Some(vec![1.8; m]),
            length: Some(vec![4.5; m]),
        },
        lanes: Some(LaneChannel { t, left: vec![1.75; n], right: vec![-1.75; n], quality: Some(vec![3.0; n]) }),
    }
}

/// A tiny deterministic generator for randomised tests (xorshift64, Marsaglia 2003): each call returns the next
/// state; the same seed gives the same sequence.
pub(crate) fn xorshift(seed: u64) -> impl FnMut() -> u64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}
