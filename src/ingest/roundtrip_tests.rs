//! Property test (issue 2 "Must show"): CSV → MCAP → CSV keeps every value bit-exact, for random trips with
//! random optional columns, awkward floats (±0, subnormals, extremes) and every MCAP layout.

#![allow(clippy::unwrap_used)]

use super::mcap::{Compression, Encoding, McapWriteOptions};
use super::trip::{EgoChannel, LaneChannel, TargetChannel, TargetClass, Trip, TripMeta};
use proptest::prelude::*;

/// Any finite f64, with the awkward ones over-represented.
fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => any::<f64>().prop_filter("finite", |x| x.is_finite()),
        2 => -1e3f64..1e3,
        1 => Just(-0.0),
        1 => Just(5e-324),
        1 => Just(f64::MAX),
        1 => Just(0.1),
    ]
}

fn col(n: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(float(), n)
}
fn opt_col(n: usize) -> impl Strategy<Value = Option<Vec<f64>>> {
    prop::option::of(col(n))
}
fn opt_flags(n: usize) -> impl Strategy<Value = Option<Vec<bool>>> {
    prop::option::of(prop::collection::vec(any::<bool>(), n))
}
fn class() -> impl Strategy<Value = TargetClass> {
    prop_oneof![
        Just(TargetClass::Car),
        Just(TargetClass::Truck),
        Just(TargetClass::Motorcycle),
        Just(TargetClass::Bicycle),
        Just(TargetClass::Pedestrian),
        Just(TargetClass::Unknown),
    ]
}

fn ego() -> impl Strategy<Value = EgoChannel> {
    (1usize..40).prop_flat_map(|n| {
        (col(n), col(n), opt_col(n), opt_flags(n), opt_col(n), opt_col(n), opt_col(n), opt_flags(n)).prop_map(
            |(t, speed, accel, brake, brake_pressure, yaw_rate, steer, adas)| EgoChannel {
                t,
                speed,
                accel,
                brake,
                brake_pressure,
                yaw_rate,
                steer,
                adas,
            },
        )
    })
}

fn targets() -> impl Strategy<Value = TargetChannel> {
    (1usize..40).prop_flat_map(|n| {
        // Times with repeats (several targets per frame).
        let t = prop::collection::vec((float(), 1usize..4), n)
            .prop_map(move |v| v.into_iter().flat_map(|(t, k)| std::iter::repeat_n(t, k)).take(n).collect::<Vec<_>>())
            .prop_filter("n rows", move |v| v.len() == n);
        (
            t,
            prop::collection::vec(any::<i64>(), n),
            prop::collection::vec(class(), n),
            col(n),
            col(n),
            col(n),
            opt_col(n),
            opt_col(n),
            opt_col(n),
        )
            .prop_map(|(t, id, class, dx, dy, vx_rel, ax_rel, width, length)| TargetChannel {
                t,
                id,
                class,
                dx,
                dy,
                vx_rel,
                ax_rel,
                width,
                length,
            })
    })
}

fn lanes() -> impl Strategy<Value = Option<LaneChannel>> {
    prop::option::of((1usize..30).prop_flat_map(|n| {
        (col(n), col(n), col(n), opt_col(n)).prop_map(|(t, left, right, quality)| LaneChannel {
            t,
            left,
            right,
            quality,
        })
    }))
}

fn trip() -> impl Strategy<Value = Trip> {
    (ego(), targets(), lanes(), "[a-z0-9_]{1,12}", "[ -~]{0,20}").prop_map(|(ego, targets, lanes, id, notes)| Trip {
        meta: TripMeta { id, vehicle: "v".into(), source: "proptest".into(), notes, driver: Some("d-01".into()) },
        ego,
        targets,
        lanes,
    })
}

fn layout() -> impl Strategy<Value = McapWriteOptions> {
    (
        prop_oneof![Just(Compression::None), Just(Compression::Zstd), Just(Compression::Lz4)],
        prop_oneof![Just(128u64), Just(1u64 << 20)],
        any::<bool>(),
        prop_oneof![Just(Encoding::Json), Just(Encoding::Cdr)],
    )
        .prop_map(|(compression, chunk_size, with_summary, encoding)| McapWriteOptions {
            compression,
            chunk_size,
            with_summary,
            encoding,
        })
}

/// Bit patterns of every float of a trip, so that -0.0 vs 0.0 would differ.
fn bits(t: &Trip) -> Vec<u64> {
    let mut v: Vec<u64> = Vec::new();
    let mut add = |c: &[f64]| v.extend(c.iter().map(|x| x.to_bits()));
    let e = &t.ego;
    add(&e.t);
    add(&e.speed);
    for c in [&e.accel, &e.brake_pressure, &e.yaw_rate, &e.steer].into_iter().flatten() {
        add(c);
    }
    let g = &t.targets;
    for c in [&g.t, &g.dx, &g.dy, &g.vx_rel] {
        add(c);
    }
    for c in [&g.ax_rel, &g.width, &g.length].into_iter().flatten() {
        add(c);
    }
    if let Some(l) = &t.lanes {
        add(&l.t);
        add(&l.left);
        add(&l.right);
        if let Some(q) = &l.quality {
            add(q);
        }
    }
    v
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    #[test]
    fn csv_mcap_csv_is_bit_exact(trip in trip(), opts in layout()) {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a");
        super::csv::write_trip(&a, &trip).unwrap();
        let from_csv = super::csv::read_trip(&a, None).unwrap();
        let mut want = trip.clone();
        want.meta.id = trip.meta.id.clone();
        prop_assert_eq!(&from_csv, &want);
        let m = dir.path().join("t.mcap");
        super::mcap::write_trip(&m, &from_csv, &opts).unwrap();
        let from_mcap = super::mcap::read_trip(&m, None).unwrap();
        prop_assert_eq!(&from_mcap, &want);
        let b = dir.path().join("b");
        super::csv::write_trip(&b, &from_mcap).unwrap();
        let back = super::csv::read_trip(&b, None).unwrap();
        prop_assert_eq!(bits(&back), bits(&trip));
        prop_assert_eq!(&back, &trip);
        // The CSV text itself is identical after the trip through MCAP.
        for f in ["ego.csv", "targets.csv", "lanes.csv", "trip.toml"] {
            let x = std::fs::read(a.join(f)).ok();
            let y = std::fs::read(b.join(f)).ok();
            prop_assert_eq!(x, y, "{}", f);
        }
    }
}
