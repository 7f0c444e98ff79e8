//! Foreign MCAP topics through the mapping: which topics feed which channel ([`Role`]), the dotted-path
//! extraction of a decoded message into cells ([`Plan`]), and the columns taken from other topics
//! ([`AuxSeries`]), aligned onto the channel's rows after reading by the nearest sample within the mapping's
//! `align_tolerance_s` (ties take the earlier sample; beyond the tolerance a number is NaN, and a flag, id or
//! class is an error naming the row).

use super::columns::Cell;
use super::decode::Value;
use super::mapping::{ChannelMapping, FieldSource, Mapping};
use super::schema::Channel;

/// What one topic is for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Role {
    /// The channel's own topic (index into [`Channel::ALL`]).
    Primary(usize),
    /// A column of channel `.0` from this topic: index into the aux series list.
    Aux(usize),
}

/// How to read one channel's own messages from a decoded tree.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    /// Field path per canonical column (`None`: from another topic); column 0 (`t`) is handled by `time`.
    pub paths: Vec<Option<String>>,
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
            .map(|c| match cm.and_then(|m| m.fields.get(c.name)) {
                Some(FieldSource::Path(p)) => Some(p.clone()),
                Some(FieldSource::Topic(_)) => None,
                None => Some(c.name.to_string()),
            })
            .collect();
        // Like the flat reader: `fields.t` when mapped, else a field named `t`, else `log_time`.
        let t_path = Some(cm.and_then(|m| m.fields.get("t")).map_or_else(|| "t".to_string(), |f| f.path().to_string()));
        let array =
            (ch == Channel::Targets).then(|| cm.and_then(|m| m.array.clone()).unwrap_or_else(|| "targets".into()));
        Self { paths, time: cm.and_then(|m| m.time.clone()), t_path, array }
    }

    /// Whether the fast flat-JSON reader can do it (no stamp, no nested path, no column from elsewhere).
    pub fn is_flat(&self) -> bool {
        let dotted = |p: &Option<String>| p.as_ref().is_none_or(|p| p.contains('.'));
        self.time.is_none()
            && !self.paths.iter().skip(1).any(dotted)
            && !self.t_path.as_ref().is_some_and(|p| p.contains('.'))
            && !self.array.as_ref().is_some_and(|a| a.contains('.'))
    }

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
            for (c, p) in cells.iter_mut().zip(&self.paths).skip(1) {
                if let Some(x) = p.as_deref().and_then(|p| v.get(p)) {
                    *c = x.to_cell();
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
            for (c, p) in rows[start..].iter_mut().zip(&self.paths).skip(1) {
                if let Some(x) = p.as_deref().and_then(|p| item.get(p)) {
                    *c = x.to_cell();
                }
            }
        }
        Ok(true)
    }
}

/// Samples of one column taken from another topic.
#[derive(Debug, Clone)]
pub(crate) struct AuxSeries {
    /// Channel index into [`Channel::ALL`] and canonical column index.
    pub k: usize,
    pub col: usize,
    pub field: String,
    pub time: Option<String>,
    pub t: Vec<f64>,
    pub v: Vec<Cell>,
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
        let cell = v.get(&self.field).map_or(Cell::Absent, Value::to_cell);
        self.t.push(t);
        self.v.push(cell);
        Ok(())
    }

    /// The value for each time of `at`: the nearest sample within `tol` seconds, else `Absent`.
    pub fn align(&self, at: &[f64], tol: f64) -> Vec<Cell> {
        let mut order: Vec<usize> = (0..self.t.len()).collect();
        order.sort_by(|&a, &b| self.t[a].total_cmp(&self.t[b]));
        let ts: Vec<f64> = order.iter().map(|&i| self.t[i]).collect();
        at.iter()
            .map(|&t| {
                let j = ts.partition_point(|&x| x < t);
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
            if let (FieldSource::Topic(tf), Some(col)) = (f, ch.column_index(name)) {
                out.push((tf.topic.clone(), Role::Aux(aux.len())));
                aux.push(AuxSeries {
                    k,
                    col,
                    field: tf.field.clone(),
                    time: tf.time.clone(),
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

    #[test]
    fn aligns_to_nearest_within_tolerance() {
        let a = AuxSeries {
            k: 0,
            col: 2,
            field: "x".into(),
            time: None,
            t: vec![0.2, 0.0, 0.1],
            v: vec![Cell::F(2.0), Cell::F(0.0), Cell::F(1.0)],
        };
        let got = a.align(&[-0.01, 0.04, 0.05, 0.16, 0.5], 0.05);
        assert_eq!(got, vec![Cell::F(0.0), Cell::F(0.0), Cell::F(0.0), Cell::F(2.0), Cell::Absent]);
    }
}
