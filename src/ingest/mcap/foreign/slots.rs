//! The mapping's reader: the reads of one channel over a row of [`Slot`]s — written by a decode plan, or looked
//! up in a decoded tree — instead of over the tree: every path of a [`Plan`] or an [`AuxSeries`] gets a slot of
//! the channel's [`Want`], and the cells are computed from the slots exactly as the reference tree readers
//! `Getter::get`, `Plan::extract` and `AuxSeries::push` compute them from the tree.

use crate::ingest::columns::{Builder, Cell, ColData};
use crate::ingest::error::IngestError;
use crate::ingest::mcap::decode::slots::{Rows, Scalar, Slot, Want, text};
use crate::ingest::mcap::decode::value::MAX_KEPT;
use crate::ingest::mcap::foreign::{AuxSeries, Getter, Plan, Read};

/// The slots of a stamp path: the path, then its `sec`, `seconds`, `nanosec` and `nanos` fields.
#[derive(Debug, Clone)]
struct Stamp([usize; 5]);

impl Stamp {
    fn new(want: &mut Want, p: &str) -> Self {
        let mut at = |suffix: &str| want.root.add(&format!("{p}{suffix}"));
        Self([at(""), at(".sec"), at(".seconds"), at(".nanosec"), at(".nanos")])
    }

    /// `Value::seconds` of the value at the path (`None` when missing or not a stamp / number).
    fn seconds(&self, s: &[Slot]) -> Option<f64> {
        let num = |v: &Slot| match v.scalar()? {
            Scalar::I(x) => Some(x as f64),
            Scalar::U(x) => Some(x as f64),
            Scalar::F(x) => Some(x),
            _ => None,
        };
        let either = |a: usize, b: usize| if s[a] == Slot::Missing { &s[b] } else { &s[a] };
        let [p, sec, seconds, nanosec, nanos] = self.0;
        match &s[p] {
            Slot::Obj => {
                let secs = num(either(sec, seconds))?;
                let n = num(either(nanosec, nanos)).unwrap_or(0.0);
                Some(secs + n * 1e-9)
            }
            v => num(v),
        }
    }
}

/// The cell a tree lookup gives for the value at a slot (`None`: the path is missing), as `Value::to_cell`;
/// `strs`: the message's strings.
#[inline]
fn cell_of(s: &Slot, strs: &[String]) -> Option<Cell> {
    Some(match s {
        Slot::Missing => return None,
        Slot::V(Scalar::F(x)) => Cell::F(*x),
        Slot::V(Scalar::I(x)) => Cell::I(*x),
        Slot::V(Scalar::U(x)) => Cell::U(*x),
        Slot::V(Scalar::Bool(b)) => Cell::B(*b),
        Slot::V(Scalar::Null) => Cell::Null,
        Slot::S(i) => {
            let t = text(strs, *i);
            Cell::of_text(t)
        }
        Slot::Obj => Cell::Absent,
        Slot::Arr { n, .. } if *n <= MAX_KEPT => Cell::Absent,
        Slot::Arr { .. } => Cell::Null,
    })
}

impl Getter {
    /// The slots of this getter's paths in one scope.
    fn slots_in(&self, scope: &mut crate::ingest::mcap::decode::slots::Scope) -> Vec<usize> {
        self.paths().into_iter().map(|p| scope.add(p)).collect()
    }

    /// `Getter::get` over slots: `ids` are the slots of [`Getter::paths`] in `s`, `strs` the message's strings.
    /// A plain path, read as it is (no id, offset or threshold).
    fn is_plain(&self) -> bool {
        matches!((&self.read, self.id, self.offset, self.above), (Read::Path(_), false, None, None))
    }

    #[inline]
    fn get_slots(&self, ids: &[usize], s: &[Slot], strs: &[String]) -> Cell {
        if self.is_plain() {
            return ids.first().and_then(|&k| cell_of(&s[k], strs)).unwrap_or(Cell::Absent);
        }
        self.get_slots_other(ids, s, strs)
    }

    /// [`Self::get_slots`] of an id, sum, norm, offset or threshold.
    fn get_slots_other(&self, ids: &[usize], s: &[Slot], strs: &[String]) -> Cell {
        let at = |i: usize| ids.get(i).map_or(&Slot::Missing, |&k| &s[k]);
        let num = |v: &Slot| v.scalar().and_then(Scalar::number);
        let cell = match &self.read {
            Read::Path(_) => match at(0) {
                a @ Slot::Arr { n, .. } if *n <= MAX_KEPT && self.id => a.bytes_id().map_or(Cell::Absent, Cell::I),
                a => cell_of(a, strs).unwrap_or(Cell::Absent),
            },
            Read::Sum(terms) => {
                let mut acc = 0.0;
                for (i, (_, k)) in terms.iter().enumerate() {
                    match num(at(i)) {
                        Some(x) => acc += x * k,
                        None => return Cell::Absent,
                    }
                }
                Cell::F(acc)
            }
            Read::Norm(paths) => {
                let mut acc = 0.0;
                for i in 0..paths.len() {
                    match num(at(i)) {
                        Some(x) => acc += x * x,
                        None => return Cell::Absent,
                    }
                }
                Cell::F(acc.sqrt())
            }
        };
        self.adjust(cell)
    }
}

/// A column's getter with the slots of its paths in the message and in an object (targets).
type ColSlots = (Getter, Vec<usize>, Vec<usize>);

/// A channel's own columns over slots.
#[derive(Debug, Clone)]
pub(crate) struct PlanSlots {
    /// Per column: its getter and the slots of its paths in the message, and in an object (targets).
    cols: Vec<Option<ColSlots>>,
    /// Per column whose getter is a plain path: its slot in the message and in an object.
    plain: Vec<(Option<usize>, Option<usize>)>,
    time: Option<(String, Stamp)>,
    t: Option<usize>,
}

impl PlanSlots {
    /// The slots `plan` reads, added to `want`.
    pub(crate) fn new(plan: &Plan, want: &mut Want) -> Self {
        if let Some(a) = &plan.array {
            want.array = Some(a.clone());
        }
        let cols: Vec<Option<ColSlots>> = plan
            .paths
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let g = g.as_ref().filter(|_| i > 0)?;
                let root = g.slots_in(&mut want.root);
                let elem = if plan.array.is_some() { g.slots_in(&mut want.elem) } else { Vec::new() };
                Some((g.clone(), root, elem))
            })
            .collect();
        let time = plan.time.as_ref().map(|p| (p.clone(), Stamp::new(want, p)));
        let t = plan.t_path.as_ref().map(|p| want.root.add(p));
        let plain = cols
            .iter()
            .map(|c| match c {
                Some((g, root, elem)) if g.is_plain() => (root.first().copied(), elem.first().copied()),
                _ => (None, None),
            })
            .collect();
        Self { cols, plain, time, t }
    }

    /// The message's time cell (column 0), as `Plan::time_cell`.
    fn time_cell(&self, m: &Rows, log_time: u64) -> Result<Cell, String> {
        Ok(match &self.time {
            Some((p, stamp)) => stamp
                .seconds(&m.root)
                .map(Cell::F)
                .ok_or_else(|| format!("time field `{p}` is missing or not a stamp / number of seconds"))?,
            None => self.t.and_then(|k| cell_of(&m.root[k], &m.strs)).unwrap_or(Cell::F(log_time as f64 / 1e9)),
        })
    }

    /// [`Self::extract`] and [`Builder::push_cells`] of its rows in one pass, with no row of cells between
    /// them: the same cells go to the same columns in the same order, so the columns, and the first error,
    /// are the same.
    pub(crate) fn push(&self, m: &Rows, log_time: u64, b: &mut Builder<'_>, max_rows: usize) -> Result<(), PushError> {
        let t = self.time_cell(m, log_time).map_err(PushError::Message)?;
        if !m.had_array {
            let row = b.rows + 1;
            b.push_one(0, t, row)?;
            for (i, col) in self.cols.iter().enumerate().skip(1) {
                if push_float(b, i, self.plain[i].0, &m.root) {
                    continue;
                }
                let cell = col.as_ref().map_or(Cell::Absent, |(g, ids, _)| g.get_slots(ids, &m.root, &m.strs));
                b.push_one(i, cell, row)?;
            }
            b.end_row();
            return Ok(());
        }
        let n = m.n_objects();
        if n > max_rows {
            return Err(PushError::TooManyObjects);
        }
        for k in 0..n {
            let obj = m.object(k);
            let row = b.rows + 1;
            // An object's `t` is the frame's (its other columns have no frame value to fill in).
            b.push_one(0, t.clone(), row)?;
            for (i, col) in self.cols.iter().enumerate().skip(1) {
                if push_float(b, i, self.plain[i].1, obj) {
                    continue;
                }
                let cell = col.as_ref().map_or(Cell::Absent, |(g, _, ids)| g.get_slots(ids, obj, &m.strs));
                b.push_one(i, cell, row)?;
            }
            b.end_row();
        }
        Ok(())
    }

    /// `Plan::extract` over a message decoded into `m` (tests: the reference of [`Self::push`]).
    #[cfg(test)]
    pub(crate) fn extract(
        &self,
        m: &Rows,
        log_time: u64,
        cells: &mut [Cell],
        rows: &mut Vec<Cell>,
        max_rows: usize,
    ) -> Result<bool, Option<String>> {
        cells[0] = self.time_cell(m, log_time).map_err(Some)?;
        if !m.had_array {
            for (c, col) in cells.iter_mut().zip(&self.cols).skip(1) {
                if let Some((g, ids, _)) = col {
                    *c = g.get_slots(ids, &m.root, &m.strs);
                }
            }
            return Ok(false);
        }
        let n = m.n_objects();
        if n > max_rows {
            return Err(None);
        }
        let width = cells.len();
        for i in 0..n {
            let obj = m.object(i);
            let start = rows.len();
            rows.resize(start + width, Cell::Absent);
            for (c, col) in rows[start..].iter_mut().zip(&self.cols).skip(1) {
                if let Some((g, _, ids)) = col {
                    *c = g.get_slots(ids, obj, &m.strs);
                }
            }
        }
        Ok(true)
    }
}

/// The common case of [`PlanSlots::push`]'s cells, with no cell: a plain path at slot `k` holding a float,
/// for an `f64` column already declared (what [`cell_of`] and [`Builder::push_one`] do with it). Returns
/// whether it pushed.
#[inline]
fn push_float(b: &mut Builder<'_>, i: usize, k: Option<usize>, s: &[Slot]) -> bool {
    if let (Some(Slot::V(Scalar::F(x))), Some(Some(ColData::F64(v)))) = (k.and_then(|k| s.get(k)), b.cols.get_mut(i)) {
        v.push(*x);
        return true;
    }
    false
}

/// Why [`PlanSlots::push`] stopped.
#[derive(Debug)]
pub(crate) enum PushError {
    /// The message's time field (the channel names file, topic and row).
    Message(String),
    /// More objects than `max_targets_per_frame`.
    TooManyObjects,
    /// A cell the column does not take.
    Column(IngestError),
}

impl From<IngestError> for PushError {
    fn from(e: IngestError) -> Self {
        Self::Column(e)
    }
}

/// A column from another topic over slots.
#[derive(Debug, Clone)]
pub(crate) struct AuxSlots {
    field: Vec<usize>,
    time: Option<Stamp>,
}

impl AuxSlots {
    /// The slots `a` reads, added to `want`.
    pub(crate) fn new(a: &AuxSeries, want: &mut Want) -> Self {
        Self { field: a.field.slots_in(&mut want.root), time: a.time.as_ref().map(|p| Stamp::new(want, p)) }
    }
}

impl AuxSeries {
    /// `AuxSeries::push` over a message decoded into `m`.
    pub(crate) fn push_slots(&mut self, s: &AuxSlots, m: &Rows, log_time: u64) -> Result<(), String> {
        let t = match (&self.time, &s.time) {
            (Some(p), Some(stamp)) => stamp
                .seconds(&m.root)
                .ok_or_else(|| format!("time field `{p}` is missing or not a stamp / number of seconds"))?,
            _ => log_time as f64 / 1e9,
        };
        let cell = self.field.get_slots(&s.field, &m.root, &m.strs);
        self.t.push(t);
        self.v.push(cell);
        Ok(())
    }
}
