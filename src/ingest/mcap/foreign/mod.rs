//! Foreign MCAP topics through the mapping: which topics feed which channel ([`Role`]), the dotted-path
//! extraction of a decoded message into cells ([`Plan`]), and the columns taken from other topics
//! ([`AuxSeries`]), aligned onto the channel's rows after reading by the nearest sample within the mapping's
//! `align_tolerance_s` (ties take the earlier sample; beyond the tolerance a number is NaN, and a flag, id or
//! class is an error naming the row).
//!
//! The product reads every mapped message through [`slots`]: a planned message is decoded into slots, any other
//! message into a tree whose needed paths are then looked up into the same slots
//! (`decode::slots::Rows::fill_from_tree`). The tree reader of `tree_reader.rs` (tests only) — `Getter::get`,
//! `Plan::extract`, `AuxSeries::push` — is the reference the slot reader is tested against
//! (`container::DecodePath::TreeReference`, `plan_tests.rs` and `file_tests.rs`); it defines what a mapping's
//! path means.

use super::decode::Need;
use crate::ingest::channels::{Channel, Kind};
use crate::ingest::columns::Cell;
use crate::ingest::mapping::{ChannelMapping, FieldSource, FieldSpec, Mapping};

#[cfg(test)]
mod file_tests;
#[cfg(test)]
mod plan_tests;
pub(crate) mod slots;
#[cfg(test)]
mod tree_reader;

/// What one topic is for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Role {
    /// The channel's own topic (index into [`Channel::ALL`]).
    Primary(usize),
    /// A column of channel `.0` from this topic: index into the aux series list.
    Aux(usize),
}

/// What one column reads from a decoded message: a path, a sum or a norm of paths; then an offset, a flag
/// threshold, or (the `id` column) an array of bytes such as a UUID hashed into one integer.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Getter {
    read: Read,
    offset: Option<f64>,
    above: Option<f64>,
    /// The `id` column: an array of integers (a UUID's bytes) becomes one integer.
    id: bool,
}

#[derive(Debug, Clone, PartialEq)]
enum Read {
    Path(Path),
    Sum(Vec<(Path, f64)>),
    Norm(Vec<Path>),
}

/// A dotted path.
#[derive(Debug, Clone, PartialEq)]
struct Path {
    text: String,
}

impl Path {
    fn new(text: &str) -> Self {
        Self { text: text.to_string() }
    }
}

impl Getter {
    /// A plain path.
    pub fn path(p: &str) -> Self {
        Self { read: Read::Path(Path::new(p)), offset: None, above: None, id: false }
    }

    fn from_spec(s: &FieldSpec) -> Self {
        let read = match (&s.field, &s.sum, &s.norm) {
            (Some(f), _, _) => Read::Path(Path::new(f)),
            (None, Some(sum), _) => Read::Sum(sum.iter().map(|(p, k)| (Path::new(p), *k)).collect()),
            (None, None, n) => Read::Norm(n.iter().flatten().map(|p| Path::new(p)).collect()),
        };
        Self { read, offset: s.offset, above: s.above, id: false }
    }

    /// The dotted paths this column reads.
    fn paths(&self) -> Vec<&str> {
        match &self.read {
            Read::Path(p) => vec![p.text.as_str()],
            Read::Sum(terms) => terms.iter().map(|(p, _)| p.text.as_str()).collect(),
            Read::Norm(paths) => paths.iter().map(|p| p.text.as_str()).collect(),
        }
    }

    /// A plain path without dots, offset or threshold (what the flat JSON reader handles).
    pub fn flat_name(&self) -> Option<&str> {
        match &self.read {
            Read::Path(p) if !p.text.contains('.') && self.offset.is_none() && self.above.is_none() => Some(&p.text),
            _ => None,
        }
    }

    /// The offset, then the flag threshold.
    fn adjust(&self, cell: Cell) -> Cell {
        let cell = match (self.offset, &cell) {
            (Some(o), c) => c.as_f64().map_or(cell, |x| Cell::F(x + o)),
            (None, _) => cell,
        };
        match (self.above, &cell) {
            (Some(a), c) => c.as_f64().map_or(cell, |x| Cell::B(x > a)),
            (None, _) => cell,
        }
    }
}

/// How to read one channel's own messages from a decoded tree.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    /// What each canonical column reads (`None`: from another topic); column 0 (`t`) is handled by `time`.
    pub paths: Vec<Option<Getter>>,
    /// Stamp path; `None`: the `t_path` field when the message has it, else `log_time`.
    pub time: Option<String>,
    /// Field holding `t` in the mapping's units (`fields.t`, default `t`).
    pub t_path: Option<String>,
    /// Targets: path of the repeated field holding a frame's objects.
    pub array: Option<String>,
}

impl Plan {
    /// The plan of channel `ch` under mapping `cm`.
    pub fn new(ch: Channel, cm: Option<&ChannelMapping>) -> Self {
        let paths = ch
            .columns()
            .iter()
            .map(|c| {
                let mut g = match cm.and_then(|m| m.fields.get(c.name)) {
                    Some(FieldSource::Path(p)) => Getter::path(p),
                    Some(FieldSource::Spec(s)) if s.topic.is_some() => return None,
                    Some(FieldSource::Spec(s)) => Getter::from_spec(s),
                    None => Getter::path(c.name),
                };
                g.id = c.kind == Kind::I64;
                Some(g)
            })
            .collect();
        // Like the flat reader: `fields.t` when mapped, else a field named `t`, else `log_time`.
        let t_path = Some(cm.and_then(|m| m.fields.get("t")).map_or_else(|| "t".to_string(), FieldSource::path));
        let array =
            (ch == Channel::Targets).then(|| cm.and_then(|m| m.array.clone()).unwrap_or_else(|| "targets".into()));
        Self { paths, time: cm.and_then(|m| m.time.clone()), t_path, array }
    }

    /// Adds the fields this plan reads to `need` (its stamp or `t` field, every column, inside and outside the
    /// object array).
    pub fn need(&self, need: &mut Need) {
        for p in self.time.iter().chain(self.t_path.iter()) {
            need.add(p);
        }
        for p in self.paths.iter().skip(1).flatten().flat_map(Getter::paths) {
            need.add(p);
            if let Some(a) = &self.array {
                need.add(&format!("{a}.{p}"));
            }
        }
    }

    /// Whether the fast flat-JSON reader can do it (no stamp, no nested path, no column from elsewhere).
    pub fn is_flat(&self) -> bool {
        let not_flat = |g: &Option<Getter>| g.as_ref().and_then(Getter::flat_name).is_none();
        self.time.is_none()
            && !self.paths.iter().skip(1).any(not_flat)
            && !self.t_path.as_ref().is_some_and(|p| p.contains('.'))
            && !self.array.as_ref().is_some_and(|a| a.contains('.'))
    }
}

/// Samples of one column taken from another topic.
#[derive(Debug, Clone)]
pub(crate) struct AuxSeries {
    /// Channel index into [`Channel::ALL`] and canonical column index.
    pub k: usize,
    pub col: usize,
    pub field: Getter,
    pub time: Option<String>,
    pub t: Vec<f64>,
    pub v: Vec<Cell>,
}

impl AuxSeries {
    /// Adds the fields this series reads to `need`.
    pub fn need(&self, need: &mut Need) {
        for p in self.field.paths().into_iter().chain(self.time.as_deref()) {
            need.add(p);
        }
    }

    /// The value for each time of `at`: the nearest sample within `tol` seconds, else `Absent`.
    pub fn align(&self, at: &[f64], tol: f64) -> Vec<Cell> {
        let mut order: Vec<usize> = (0..self.t.len()).collect();
        order.sort_by(|&a, &b| self.t[a].total_cmp(&self.t[b]));
        let ts: Vec<f64> = order.iter().map(|&i| self.t[i]).collect();
        // `j`: the first sample not before `t`. For times that do not decrease it only moves forward, so it is
        // found by walking on from the last one (the same index as the binary search; with a NaN among the
        // samples or in `at`, the binary search itself).
        let walk = !ts.iter().any(|x| x.is_nan());
        let mut last: Option<(f64, usize)> = None;
        at.iter()
            .map(|&t| {
                let j = match last {
                    Some((prev, mut j)) if walk && t >= prev => {
                        while j < ts.len() && ts[j] < t {
                            j += 1;
                        }
                        j
                    }
                    _ => ts.partition_point(|&x| x < t),
                };
                last = (!t.is_nan()).then_some((t, j));
                let best = [j.checked_sub(1), (j < ts.len()).then_some(j)]
                    .into_iter()
                    .flatten()
                    .min_by(|&a, &b| (ts[a] - t).abs().total_cmp(&(ts[b] - t).abs()));
                match best {
                    Some(b) if (ts[b] - t).abs() <= tol => self.v[order[b]].clone(),
                    _ => Cell::Absent,
                }
            })
            .collect()
    }
}

/// Topics the mapping reads: `(topic, role)` pairs, and the aux series (empty).
pub(crate) fn roles(mapping: Option<&Mapping>) -> (Vec<(String, Role)>, Vec<AuxSeries>) {
    let mut out = Vec::new();
    let mut aux = Vec::new();
    for (k, ch) in Channel::ALL.into_iter().enumerate() {
        let cm = mapping.map(|m| m.channel(ch));
        let topic = cm.and_then(|m| m.topic.clone()).unwrap_or_else(|| ch.topic().to_string());
        out.push((topic, Role::Primary(k)));
        for (name, f) in cm.map(|m| &m.fields).into_iter().flatten() {
            if let (FieldSource::Spec(spec), Some(col)) = (f, ch.column_index(name))
                && let Some(topic) = &spec.topic
            {
                out.push((topic.clone(), Role::Aux(aux.len())));
                aux.push(AuxSeries {
                    k,
                    col,
                    field: Getter::from_spec(spec),
                    time: spec.time.clone(),
                    t: Vec::new(),
                    v: Vec::new(),
                });
            }
        }
    }
    (out, aux)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn spec(toml_text: &str) -> FieldSpec {
        toml::from_str(toml_text).unwrap()
    }

    #[test]
    fn sums_norms_offsets_thresholds_and_uuids() {
        let v = crate::ingest::mcap::decode::from_json(
            serde_json::from_str(
                r#"{"p":{"x":10.0,"y":-2},"size":{"x":4.0},"v":{"x":3.0,"y":4.0},"pedal":0.25,"off":0,
                    "uuid":[0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15],"bad":[1,300]}"#,
            )
            .unwrap(),
        );
        let g = Getter::from_spec(&spec("sum = { \"p.x\" = 1.0, \"size.x\" = -0.5 }\noffset = -0.25"));
        assert_eq!(g.get(&v), Cell::F(7.75));
        assert_eq!(Getter::from_spec(&spec("norm = [\"v.x\", \"v.y\"]")).get(&v), Cell::F(5.0));
        assert_eq!(Getter::from_spec(&spec("norm = [\"v.x\", \"v.z\"]")).get(&v), Cell::Absent);
        assert_eq!(Getter::from_spec(&spec("field = \"pedal\"\nabove = 0.0")).get(&v), Cell::B(true));
        assert_eq!(Getter::from_spec(&spec("field = \"off\"\nabove = 0.0")).get(&v), Cell::B(false));
        let mut id = Getter::path("uuid");
        id.id = true;
        // FNV-1a 64 of the bytes 0..=15, computed independently: masked to 63 bits.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in 0u8..16 {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        assert_eq!(id.get(&v), Cell::I((h & (i64::MAX as u64)) as i64));
        id.read = Read::Path(Path::new("bad"));
        assert_eq!(id.get(&v), Cell::Absent);
        assert_eq!(Getter::path("uuid").get(&v), Cell::Absent, "an array is no cell outside the id column");
    }

    #[test]
    fn aligns_to_nearest_within_tolerance() {
        let a = AuxSeries {
            k: 0,
            col: 2,
            field: Getter::path("x"),
            time: None,
            t: vec![0.2, 0.0, 0.1],
            v: vec![Cell::F(2.0), Cell::F(0.0), Cell::F(1.0)],
        };
        let got = a.align(&[-0.01, 0.04, 0.05, 0.16, 0.5], 0.05);
        assert_eq!(got, vec![Cell::F(0.0), Cell::F(0.0), Cell::F(0.0), Cell::F(2.0), Cell::Absent]);
    }

    #[test]
    fn aligning_walks_like_the_binary_search() {
        let mut rng = crate::ingest::test_util::xorshift(0x9E37_79B9_7F4A_7C15);
        let mut next = || (rng() >> 11) as f64 / (1u64 << 53) as f64;
        for case in 0..300 {
            let n = (next() * 40.0) as usize;
            let mut t: Vec<f64> = (0..n).map(|_| (next() * 20.0).round() / 4.0).collect();
            let mut at: Vec<f64> = (0..(next() * 60.0) as usize).map(|_| (next() * 22.0).round() / 4.0 - 0.5).collect();
            // Mostly increasing times (the walk), some unordered, repeated or NaN (the search).
            if case % 3 != 0 {
                at.sort_by(f64::total_cmp);
            }
            if case % 7 == 0 && !at.is_empty() {
                at[0] = f64::NAN;
            }
            if case % 11 == 0 && !t.is_empty() {
                t[0] = f64::NAN;
            }
            let a = AuxSeries {
                k: 0,
                col: 2,
                field: Getter::path("x"),
                time: None,
                v: (0..t.len()).map(|i| Cell::I(i as i64)).collect(),
                t,
            };
            // The reference: the binary search for every time.
            let mut order: Vec<usize> = (0..a.t.len()).collect();
            order.sort_by(|&x, &y| a.t[x].total_cmp(&a.t[y]));
            let ts: Vec<f64> = order.iter().map(|&i| a.t[i]).collect();
            let want: Vec<Cell> = at
                .iter()
                .map(|&t| {
                    let j = ts.partition_point(|&x| x < t);
                    let best = [j.checked_sub(1), (j < ts.len()).then_some(j)]
                        .into_iter()
                        .flatten()
                        .min_by(|&x, &y| (ts[x] - t).abs().total_cmp(&(ts[y] - t).abs()));
                    match best {
                        Some(b) if (ts[b] - t).abs() <= 0.3 => a.v[order[b]].clone(),
                        _ => Cell::Absent,
                    }
                })
                .collect();
            assert_eq!(a.align(&at, 0.3), want, "case {case}");
        }
    }
}
