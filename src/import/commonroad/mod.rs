//! CommonRoad scenarios (XML, format 2020a and later) → one [`Trip`] per vehicle, seen from it.
//!
//! CommonRoad (Technical University of Munich, <https://commonroad.in.tum.de>) publishes recorded traffic —
//! NGSIM, highD, INTERACTION and others converted — as scenarios: a lanelet network and dynamic obstacles with a
//! state per time step. Every dynamic obstacle of type car, truck, bus or motorcycle whose trajectory spans at
//! least `min_duration_s` becomes an ego: trip id `<benchmarkID>/<obstacle id>`, t = time step × `timeStepSize`,
//! targets = the other dynamic obstacles in range (ids = obstacle ids), lanes = the bounds of the ego's lanelet.
//! Geometry in [`network`] (lanes, Frenet projection) and [`crate::import::egocentric`] (gap, offsets, speeds);
//! the conversion of one ego in [`ego`]; the XML in [`xml`]. docs/import.md has the conventions and a drawing.
//!
//! Reported, never guessed: obstacles entering after the first or leaving before the last time step of the
//! scenario, time steps without a state (a hole in the ego's time), states that are not exact, an ego outside
//! every lanelet (those rows dropped), targets beyond the ends of the ego's lane (dropped, counted).

pub mod ego;
pub mod network;
#[cfg(test)]
mod tests;
pub mod xml;

use super::egocentric::TrajectorySettings;
use super::{ImportError, Problem, file_problem};
use crate::ingest::{TargetClass, Trip};
use network::Network;
use rayon::prelude::*;
use std::collections::HashMap;
use std::io::BufRead;
use xml::{Obstacle, Scenario};

/// Attribution written into every trip's notes (the scenario's own `source`, `author` and `affiliation`
/// attributes follow it).
pub const ATTRIBUTION: &str = "CommonRoad scenario (Technical University of Munich, https://commonroad.in.tum.de)";

/// Obstacle types that can be an ego.
pub const EGO_TYPES: [&str; 4] = ["car", "truck", "bus", "motorcycle"];

/// Result of importing one scenario.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CommonroadImport {
    /// The scenario's benchmark id.
    pub benchmark_id: String,
    /// One trip per ego, in obstacle id order.
    pub trips: Vec<Trip>,
    /// Everything reported.
    pub warnings: Vec<Problem>,
}

/// Canonical class of a CommonRoad obstacle type.
pub fn class_of(kind: &str) -> TargetClass {
    match kind {
        "car" | "taxi" | "priorityVehicle" => TargetClass::Car,
        "truck" | "bus" => TargetClass::Truck,
        "motorcycle" => TargetClass::Motorcycle,
        "bicycle" => TargetClass::Bicycle,
        "pedestrian" => TargetClass::Pedestrian,
        _ => TargetClass::Unknown,
    }
}

/// Time of step `k`, s: `k / (1/dt)` when 1/dt is a whole number (0.1 s → 10 Hz: step 28 is 2.8, not
/// 2.8000000000000003 as `28 × 0.1` would give), else `k × dt`.
pub fn step_time(k: i64, dt: f64) -> f64 {
    let rate = 1.0 / dt;
    if (rate - rate.round()).abs() < 1e-9 && rate.round() >= 1.0 { k as f64 / rate.round() } else { k as f64 * dt }
}

/// Steps `a..=b` of a scenario as text: `time steps 3–7 (t = 0.3–0.7 s)`.
pub(crate) fn steps_text(a: i64, b: i64, dt: f64) -> String {
    let t = |k: i64| crate::format::Num(step_time(k, dt));
    if a == b {
        format!("time step {a} (t = {} s)", t(a))
    } else {
        format!("time steps {a}–{b} (t = {}–{} s)", t(a), t(b))
    }
}

/// Consecutive runs of sorted steps.
pub(crate) fn step_runs(steps: &[i64]) -> Vec<(i64, i64)> {
    let mut out: Vec<(i64, i64)> = Vec::new();
    for &k in steps {
        match out.last_mut() {
            Some(r) if r.1 + 1 == k => r.1 = k,
            _ => out.push((k, k)),
        }
    }
    out
}

/// Keep an obstacle's states with strictly increasing time steps; report the rest and the holes.
fn clean_states(o: &mut Obstacle, file: &str, dt: f64, warnings: &mut Vec<Problem>) {
    let channel = format!("dynamicObstacle {}", o.id);
    let mut kept: Vec<xml::State> = Vec::with_capacity(o.states.len());
    let mut dropped = 0usize;
    for st in &o.states {
        if kept.last().is_none_or(|l| st.step > l.step) && st.velocity >= 0.0 {
            kept.push(*st);
        } else {
            dropped += 1;
        }
    }
    if dropped > 0 {
        warnings.push(file_problem(
            file,
            &channel,
            format!("{dropped} state(s) with a time step not after the previous one or a negative velocity: dropped"),
        ));
    }
    if o.inexact_states > 0 {
        warnings.push(file_problem(
            file,
            &channel,
            format!(
                "{} state(s) without an exact position, orientation, time and velocity: not used",
                o.inexact_states
            ),
        ));
    }
    let missing: Vec<i64> = kept.windows(2).flat_map(|w| (w[0].step + 1)..w[1].step).collect();
    for (a, b) in step_runs(&missing) {
        warnings.push(file_problem(
            file,
            &channel,
            format!("no state at {}: a hole, not interpolated", steps_text(a, b, dt)),
        ));
    }
    o.states = kept;
}

/// The usable obstacles of a scenario and what the file says about entering and leaving.
fn check_obstacles(sc: &mut Scenario, file: &str, warnings: &mut Vec<Problem>) -> Vec<bool> {
    let dt = sc.dt;
    for o in &mut sc.obstacles {
        clean_states(o, file, dt, warnings);
    }
    let mut seen = HashMap::new();
    let mut usable = Vec::with_capacity(sc.obstacles.len());
    for (k, o) in sc.obstacles.iter().enumerate() {
        let shape_ok = o.length.is_finite() && o.width.is_finite() && o.length > 0.0 && o.width > 0.0;
        let dup = seen.insert(o.id, k).is_some();
        if dup {
            warnings.push(file_problem(
                file,
                &format!("dynamicObstacle {}", o.id),
                "id used twice: the later one is not used".into(),
            ));
        } else if !shape_ok {
            warnings.push(file_problem(
                file,
                &format!("dynamicObstacle {}", o.id),
                "no rectangle or circle shape with positive size: not used".into(),
            ));
        }
        usable.push(shape_ok && !dup && !o.states.is_empty());
    }
    let first = sc.obstacles.iter().filter_map(|o| o.states.first()).map(|s| s.step).min();
    let last = sc.obstacles.iter().filter_map(|o| o.states.last()).map(|s| s.step).max();
    if let (Some(first), Some(last)) = (first, last) {
        let list = |pick: &dyn Fn(&Obstacle) -> Option<i64>| -> Vec<String> {
            sc.obstacles
                .iter()
                .zip(&usable)
                .filter(|(_, u)| **u)
                .filter_map(|(o, _)| {
                    pick(o).map(|k| format!("{} (t = {} s)", o.id, crate::format::Num(step_time(k, dt))))
                })
                .collect()
        };
        let entering = list(&|o| o.states.first().map(|s| s.step).filter(|&k| k > first));
        let leaving = list(&|o| o.states.last().map(|s| s.step).filter(|&k| k < last));
        for (what, ids) in [("enter the scenario after its first", entering), ("leave it before its last", leaving)] {
            if !ids.is_empty() {
                warnings.push(file_problem(
                    file,
                    "dynamicObstacle",
                    format!("{} obstacle(s) {what} time step (first/last state): {}", ids.len(), ids.join(", ")),
                ));
            }
        }
    }
    usable
}

/// Import one scenario read from `input` (`file` names it in messages and notes).
pub fn import_commonroad<R: BufRead>(
    input: R,
    file: &str,
    settings: &TrajectorySettings,
) -> Result<CommonroadImport, ImportError> {
    settings.check()?;
    let mut sc = xml::read_scenario(input, file)?;
    let mut warnings = Vec::new();
    let (net, bad) = Network::new(&sc.lanelets);
    if !bad.is_empty() {
        warnings.push(file_problem(
            file,
            "lanelet",
            format!("lanelet(s) with a bound of fewer than 2 points: not used: {bad:?}"),
        ));
    }
    if net.is_empty() {
        return Err(ImportError::Format {
            file: file.to_string(),
            message: "no lanelet: no lane to see targets in".into(),
        });
    }
    let usable = check_obstacles(&mut sc, file, &mut warnings);
    let mut egos = Vec::new();
    let mut short = Vec::new();
    for (k, o) in sc.obstacles.iter().enumerate() {
        if !usable[k] || !EGO_TYPES.contains(&o.kind.as_str()) {
            continue;
        }
        let span = match (o.states.first(), o.states.last()) {
            (Some(a), Some(b)) => (b.step - a.step) as f64 * sc.dt,
            _ => 0.0,
        };
        if span + 1e-9 >= settings.min_duration_s {
            egos.push(k);
        } else {
            short.push(format!("{} ({} s)", o.id, crate::format::Num((span * 1e6).round() / 1e6)));
        }
    }
    egos.sort_by_key(|&k| sc.obstacles[k].id);
    if !short.is_empty() {
        warnings.push(file_problem(
            file,
            "dynamicObstacle",
            format!(
                "{} vehicle(s) with less than {} s of trajectory are targets only, not egos: {}",
                short.len(),
                settings.min_duration_s,
                short.join(", ")
            ),
        ));
    }
    let ctx = ego::Context::new(&sc, &net, &usable, file, settings);
    let results: Vec<(Option<Trip>, Vec<Problem>)> = egos.par_iter().map(|&k| ctx.trip(k)).collect();
    let mut trips = Vec::new();
    for (trip, w) in results {
        warnings.extend(w);
        trips.extend(trip);
    }
    if trips.is_empty() {
        warnings.push(file_problem(file, "file", "no vehicle could be an ego: nothing imported".into()));
    }
    Ok(CommonroadImport { benchmark_id: sc.benchmark_id.clone(), trips, warnings })
}
