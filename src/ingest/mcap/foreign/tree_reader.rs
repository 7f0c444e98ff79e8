//! The mapping's tree reader — the reference the product's slot reader (`slots.rs`) is tested against, and what
//! defines a mapping's path: [`Getter::get`], [`Plan::extract`] and [`AuxSeries::push`] read the cells of a
//! message straight from its decoded [`Value`] tree. Tests only: `container/reference.rs`
//! (`DecodePath::TreeReference`), `plan_tests.rs`, `file_tests.rs` and the unit tests of `mod.rs`.

use super::{AuxSeries, Getter, Path, Plan, Read};
use crate::ingest::columns::Cell;
use crate::ingest::mcap::decode::Value;

impl Path {
    fn get<'v>(&self, v: &'v Value) -> Option<&'v Value> {
        v.get(&self.text)
    }
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::F(x) => Some(*x),
        Value::I(x) => Some(*x as f64),
        Value::U(x) => Some(*x as f64),
        Value::Bool(b) => Some(f64::from(u8::from(*b))),
        _ => None,
    }
}

/// FNV-1a (64 bit) of the bytes, as a non-negative `i64`: a UUID (`uint8[16]`) as a track id.
fn bytes_id(items: &[Value]) -> Option<i64> {
    let mut h = crate::ingest::mcap::decode::slots::FNV0;
    for it in items {
        let b = match it {
            Value::U(x) => u8::try_from(*x).ok()?,
            Value::I(x) => u8::try_from(*x).ok()?,
            _ => return None,
        };
        h = crate::ingest::mcap::decode::slots::fnv(h, b);
    }
    Some((h & (i64::MAX as u64)) as i64)
}

impl Getter {
    /// The cell of this column in message `v` (`Absent` when a path is missing).
    pub fn get(&self, v: &Value) -> Cell {
        let cell = match &self.read {
            Read::Path(p) => match p.get(v) {
                Some(Value::Arr(items)) if self.id => bytes_id(items).map_or(Cell::Absent, Cell::I),
                Some(x) => x.to_cell(),
                None => Cell::Absent,
            },
            Read::Sum(terms) => {
                let mut acc = 0.0;
                for (p, k) in terms {
                    match p.get(v).and_then(number) {
                        Some(x) => acc += x * k,
                        None => return Cell::Absent,
                    }
                }
                Cell::F(acc)
            }
            Read::Norm(paths) => {
                let mut acc = 0.0;
                for p in paths {
                    match p.get(v).and_then(number) {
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

impl Plan {
    /// The message's time in seconds (or the `t` cell to scale by the mapping's units).
    pub fn time_cell(&self, v: &Value, log_time: u64) -> Result<Cell, String> {
        if let Some(p) = &self.time {
            return v
                .get(p)
                .and_then(Value::seconds)
                .map(Cell::F)
                .ok_or_else(|| format!("time field `{p}` is missing or not a stamp / number of seconds"));
        }
        match self.t_path.as_deref().and_then(|p| v.get(p)) {
            Some(x) => Ok(x.to_cell()),
            None => Ok(Cell::F(log_time as f64 / 1e9)),
        }
    }

    /// Fills `cells` (the message's own columns) and, for a frame with an object array, `rows` (`width` cells
    /// per object, at most `max_rows`). Returns whether the message had the array; `Err(None)` for too many
    /// objects.
    pub fn extract(
        &self,
        v: &Value,
        log_time: u64,
        cells: &mut [Cell],
        rows: &mut Vec<Cell>,
        max_rows: usize,
    ) -> Result<bool, Option<String>> {
        cells[0] = self.time_cell(v, log_time).map_err(Some)?;
        let items = self.array.as_deref().and_then(|a| match v.get(a) {
            Some(Value::Arr(items)) => Some(items),
            _ => None,
        });
        let Some(items) = items else {
            for (c, g) in cells.iter_mut().zip(&self.paths).skip(1) {
                if let Some(g) = g {
                    *c = g.get(v);
                }
            }
            return Ok(false);
        };
        if items.len() > max_rows {
            return Err(None);
        }
        let width = cells.len();
        for item in items {
            let start = rows.len();
            rows.resize(start + width, Cell::Absent);
            for (c, g) in rows[start..].iter_mut().zip(&self.paths).skip(1) {
                if let Some(g) = g {
                    *c = g.get(item);
                }
            }
        }
        Ok(true)
    }
}

impl AuxSeries {
    /// Adds the sample of one decoded message.
    pub fn push(&mut self, v: &Value, log_time: u64) -> Result<(), String> {
        let t = match &self.time {
            Some(p) => v
                .get(p)
                .and_then(Value::seconds)
                .ok_or_else(|| format!("time field `{p}` is missing or not a stamp / number of seconds"))?,
            None => log_time as f64 / 1e9,
        };
        let cell = self.field.get(v);
        self.t.push(t);
        self.v.push(cell);
        Ok(())
    }
}
