//! One CommonRoad ego → one [`Trip`]: at each of the ego's time steps, the lanelet holding its centre gives the
//! lane ([`Network::lane`]: the lanelet with its predecessors and successors); the ego and every other usable
//! obstacle with a state at that step are projected on that lane's centre line and turned into target rows by
//! [`relative`]; the lane row is the lanelet's bounds relative to the ego's centre. When the ego changes lane,
//! the next step's lanelet is the adjacent one and the frame follows it (a lane change seen from the car).
//!
//! Ego `t` = [`super::step_time`]. Ego columns: `speed` = the state's velocity, `accel` = the states' acceleration when every state has one, else
//! the local least-squares slope of speed ([`derive_accel`]), `yaw_rate` = the slope of the unwrapped orientation
//! ([`TrajectorySettings::yaw_rate`]). No brake signal: the extractor finds onsets from deceleration.

use super::network::{Lane, Network, Projection};
use super::xml::{Obstacle, Scenario, State};
use super::{ATTRIBUTION, class_of, step_runs, steps_text};
use crate::import::egocentric::{Pose, TrajectorySettings, relative, unwrap};
use crate::import::{Problem, derive_accel, file_problem};
use crate::ingest::{EgoChannel, LaneChannel, TargetChannel, Trip, TripMeta};
use std::collections::{BTreeSet, HashMap};

/// What every ego of a scenario shares.
#[derive(Debug)]
pub struct Context<'a> {
    sc: &'a Scenario,
    net: &'a Network,
    usable: &'a [bool],
    /// Per obstacle: time step → index into its states.
    at: Vec<HashMap<i64, usize>>,
    file: &'a str,
    settings: &'a TrajectorySettings,
}

/// The ego's columns before rows are dropped.
#[derive(Debug, Default)]
struct Rows {
    ego: EgoChannel,
    accel: Vec<f64>,
    yaw: Vec<f64>,
    targets: TargetChannel,
    lanes: LaneChannel,
    beyond: usize,
}

impl<'a> Context<'a> {
    /// Index the scenario.
    pub fn new(
        sc: &'a Scenario,
        net: &'a Network,
        usable: &'a [bool],
        file: &'a str,
        settings: &'a TrajectorySettings,
    ) -> Self {
        let at = sc.obstacles.iter().map(|o| o.states.iter().enumerate().map(|(i, s)| (s.step, i)).collect()).collect();
        Self { sc, net, usable, at, file, settings }
    }

    fn pose(&self, o: &Obstacle, st: &State, p: &Projection) -> Pose {
        Pose { s: p.s, d: p.d, psi: st.orientation - p.heading, length: o.length, width: o.width, speed: st.velocity }
    }

    /// The targets at step `step` seen from `ego` (index `k`) on `lane`.
    fn targets_at(&self, k: usize, (e, xy): (&Pose, [f64; 2]), step: i64, lane: &Lane, rows: &mut Rows, t: f64) {
        let set = self.settings;
        for (j, o) in self.sc.obstacles.iter().enumerate() {
            if j == k || !self.usable[j] {
                continue;
            }
            let Some(st) = self.at[j].get(&step).map(|&i| &o.states[i]) else { continue };
            let Some(p) = lane.line.project([st.x, st.y]) else {
                if (st.x - xy[0]).hypot(st.y - xy[1]) <= set.max_ahead_m.max(set.max_behind_m) {
                    rows.beyond += 1;
                }
                continue;
            };
            let tp = self.pose(o, st, &p);
            let ds = tp.s - e.s;
            if ds > set.max_ahead_m || ds < -set.max_behind_m || (tp.d - e.d).abs() > set.max_lateral_m {
                continue;
            }
            let r = relative(e, &tp);
            let tg = &mut rows.targets;
            tg.t.push(t);
            tg.id.push(o.id);
            tg.class.push(class_of(&o.kind));
            tg.dx.push(r.dx);
            tg.dy.push(r.dy);
            tg.vx_rel.push(r.vx_rel);
            tg.width.get_or_insert_with(Vec::new).push(r.width);
            tg.length.get_or_insert_with(Vec::new).push(r.length);
        }
    }

    /// The trip of obstacle `k` and what was dropped.
    pub fn trip(&self, k: usize) -> (Option<Trip>, Vec<Problem>) {
        let o = &self.sc.obstacles[k];
        let (dt, file) = (self.sc.dt, self.file);
        let channel = format!("dynamicObstacle {}", o.id);
        let mut warnings = Vec::new();
        let t: Vec<f64> = o.states.iter().map(|s| super::step_time(s.step, dt)).collect();
        let v: Vec<f64> = o.states.iter().map(|s| s.velocity).collect();
        let given: Option<Vec<f64>> = o.states.iter().map(|s| s.acceleration).collect();
        let accel: Vec<Option<f64>> = match &given {
            Some(a) => a.iter().map(|&x| Some(x)).collect(),
            None => derive_accel(&t, &v, &self.settings.accel),
        };
        let heading = unwrap(&o.states.iter().map(|s| s.orientation).collect::<Vec<_>>());
        let yaw = derive_accel(&t, &heading, &self.settings.yaw_rate);

        // Lanelet of every state; the visited set decides where a lane branches.
        let mut lanelet = Vec::with_capacity(o.states.len());
        let mut prev = None;
        for s in &o.states {
            prev = self.net.locate([s.x, s.y], prev);
            lanelet.push(prev);
        }
        let visited: BTreeSet<i64> = lanelet.iter().flatten().copied().collect();
        let mut lanes_cache: HashMap<i64, Option<Lane>> = HashMap::new();
        let mut rows = Rows::default();
        let (mut outside, mut no_deriv) = (Vec::new(), Vec::new());
        let mut changes = Vec::new();
        let mut last_lane: Option<i64> = None;
        for (i, st) in o.states.iter().enumerate() {
            let Some(lid) = lanelet[i] else {
                outside.push(st.step);
                continue;
            };
            let lane = lanes_cache.entry(lid).or_insert_with(|| self.net.lane(lid, &visited));
            let Some(lane) = lane.as_ref() else {
                outside.push(st.step);
                continue;
            };
            let Some(p) = lane.line.project([st.x, st.y]) else {
                outside.push(st.step);
                continue;
            };
            let (Some(a), Some(w)) = (accel[i], yaw[i]) else {
                no_deriv.push(st.step);
                continue;
            };
            if let Some(l) = last_lane
                && !lane.lanelets.contains(&l)
            {
                changes.push(format!("{} s (lanelet {l} → {lid})", crate::format::Num(t[i])));
            }
            last_lane = Some(lid);
            let e = self.pose(o, st, &p);
            rows.ego.t.push(t[i]);
            rows.ego.speed.push(st.velocity);
            rows.accel.push(a);
            rows.yaw.push(w);
            rows.lanes.t.push(t[i]);
            rows.lanes.left.push(p.half_width - p.d);
            rows.lanes.right.push(-p.half_width - p.d);
            self.targets_at(k, (&e, [st.x, st.y]), st.step, lane, &mut rows, t[i]);
        }
        for (a, b) in step_runs(&outside) {
            warnings.push(file_problem(
                file,
                &channel,
                format!("ego outside every usable lanelet at {}: ego rows dropped", steps_text(a, b, dt)),
            ));
        }
        for (a, b) in step_runs(&no_deriv) {
            warnings.push(file_problem(
                file,
                &channel,
                format!("too few states around {} for a derivative: ego rows dropped", steps_text(a, b, dt)),
            ));
        }
        if rows.beyond > 0 {
            warnings.push(file_problem(
                file,
                &channel,
                format!("{} target state(s) beyond the ends of the ego's lane: not seen", rows.beyond),
            ));
        }
        if rows.ego.t.is_empty() {
            warnings.push(file_problem(file, &channel, "no usable ego row: not imported".into()));
            return (None, warnings);
        }
        let notes = self.notes(o, given.is_some(), &changes);
        rows.ego.accel = Some(rows.accel);
        rows.ego.yaw_rate = Some(rows.yaw);
        let trip = Trip {
            meta: TripMeta {
                id: format!("{}/{}", self.sc.benchmark_id, o.id),
                vehicle: format!("{} {}", o.kind, o.id),
                source: "commonroad".into(),
                notes,
                // A recorded vehicle is its own driver (docs/import.md "Drivers").
                driver: Some(format!("{}/{}", self.sc.benchmark_id, o.id)),
            },
            ego: rows.ego,
            targets: rows.targets,
            lanes: Some(rows.lanes),
        };
        (Some(trip), warnings)
    }

    fn notes(&self, o: &Obstacle, accel_given: bool, changes: &[String]) -> String {
        let sc = self.sc;
        let set = self.settings;
        let base = self.file.rsplit(['/', '\\']).next().unwrap_or(self.file);
        let lane_changes = if changes.is_empty() { "none".to_string() } else { changes.join(", ") };
        format!(
            "{ATTRIBUTION}: benchmark {id}, CommonRoad {ver}, source \"{src}\", author {author}, affiliation \
             {aff}, date {date}; file {base}. Ego = dynamic obstacle {oid} ({kind}, {l} × {w} m); targets = the \
             other dynamic obstacles within {ahead} m ahead, {behind} m behind and {lat} m to the side along the \
             ego's lane (ids = obstacle ids); lanes = the bounds of the ego's lanelet. Ego lane changes: {lc}. \
             Imported by `ndrisk import commonroad`: t = time step × {dt} s, accel = {acc}, yaw rate = slope of \
             the orientation over ±{yh} s.",
            id = sc.benchmark_id,
            ver = sc.version,
            src = sc.source,
            author = sc.author,
            aff = sc.affiliation,
            date = sc.date,
            oid = o.id,
            kind = o.kind,
            l = o.length,
            w = o.width,
            ahead = set.max_ahead_m,
            behind = set.max_behind_m,
            lat = set.max_lateral_m,
            lc = lane_changes,
            dt = sc.dt,
            acc = if accel_given {
                "the states' acceleration".to_string()
            } else {
                format!("slope of the velocity over ±{} s", set.accel.half_window_s)
            },
            yh = set.yaw_rate.half_window_s,
        )
    }
}
