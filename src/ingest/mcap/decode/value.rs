//! The decoded message tree every decoder writes ([`Value`], field names shared with their schema), what of a
//! message is read ([`Need`]), and the bounds of decoding both decoders keep ([`MAX_DEPTH`], [`MAX_KEPT`]).

#[cfg(test)]
use crate::ingest::columns::Cell;
use std::sync::Arc;

/// Deepest nesting of message types decoded (CDR; protobuf's wire reader).
pub(crate) const MAX_DEPTH: usize = 32;

/// Longest array kept as values: a longer one (an image, a point cloud) is read past and becomes `Null`, so a
/// large message on a mapped topic costs its bytes, not 32 bytes of tree per element.
pub(crate) const MAX_KEPT: usize = 65_536;

/// A field name, shared with the schema it comes from (no allocation per message).
pub(crate) type Name = Arc<str>;

/// A decoded message (or part of one).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Value {
    Null,
    Bool(bool),
    I(i64),
    U(u64),
    F(f64),
    Str(String),
    Arr(Vec<Value>),
    /// Fields in definition order.
    Obj(Vec<(Name, Value)>),
}

impl Value {
    /// The value at a dotted path (`header.stamp.sec`; a numeric part indexes an array).
    pub fn get(&self, path: &str) -> Option<&Value> {
        self.get_parts(path.split('.').filter(|p| !p.is_empty()))
    }

    /// The value at a path given as its parts (a path split once, not per message).
    pub fn get_parts<'p>(&self, parts: impl IntoIterator<Item = &'p str>) -> Option<&Value> {
        let mut v = self;
        for part in parts {
            v = match v {
                Value::Obj(fields) => &fields.iter().find(|(n, _)| &**n == part)?.1,
                Value::Arr(items) => items.get(part.parse::<usize>().ok()?)?,
                _ => return None,
            };
        }
        Some(v)
    }

    /// This value as one cell of a column (`Absent` for arrays and structures; the tree reader's, tests only).
    #[cfg(test)]
    pub fn to_cell(&self) -> Cell {
        match self {
            Value::Null => Cell::Null,
            Value::Bool(b) => Cell::B(*b),
            Value::I(x) => Cell::I(*x),
            Value::U(x) => Cell::U(*x),
            Value::F(x) => Cell::F(*x),
            Value::Str(s) => Cell::of_text(s),
            Value::Arr(_) | Value::Obj(_) => Cell::Absent,
        }
    }

    /// A time in seconds: a `{sec, nanosec}` (ROS 2) or `{seconds, nanos}` (protobuf) structure, or a number
    /// of seconds (the tree reader's, tests only).
    #[cfg(test)]
    pub fn seconds(&self) -> Option<f64> {
        let num = |v: &Value| match v {
            Value::I(x) => Some(*x as f64),
            Value::U(x) => Some(*x as f64),
            Value::F(x) => Some(*x),
            _ => None,
        };
        match self {
            Value::Obj(_) => {
                let s = self.get("sec").or_else(|| self.get("seconds")).and_then(num)?;
                let n = self.get("nanosec").or_else(|| self.get("nanos")).and_then(num).unwrap_or(0.0);
                Some(s + n * 1e-9)
            }
            v => num(v),
        }
    }
}

/// Which fields of a message are read (the mapping's paths as a tree): the CDR and protobuf decoders build
/// values only for these and skip the rest by their framing, so a large message costs its bytes, not a tree of
/// every field. A numeric path part indexes an array and passes through to the elements.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Need {
    /// Every field below (a path ends here: the whole value is read).
    all: bool,
    fields: Vec<(String, Need)>,
}

/// A [`Need`] that reads everything.
static ALL: Need = Need { all: true, fields: Vec::new() };

impl Need {
    /// Everything (JSON trees, tests).
    pub fn everything() -> Self {
        Self { all: true, fields: Vec::new() }
    }

    /// Adds one dotted path.
    pub fn add(&mut self, path: &str) {
        let mut node = self;
        for part in path.split('.').filter(|p| !p.is_empty() && p.parse::<usize>().is_err()) {
            if node.all {
                return;
            }
            let i = match node.fields.iter().position(|(n, _)| n == part) {
                Some(i) => i,
                None => {
                    node.fields.push((part.to_string(), Need::default()));
                    node.fields.len() - 1
                }
            };
            node = &mut node.fields[i].1;
        }
        *node = Need::everything();
    }

    /// Whether everything below is read.
    pub fn is_all(&self) -> bool {
        self.all
    }

    /// What is read of field `name`, `None` when nothing.
    pub fn child(&self, name: &str) -> Option<&Need> {
        if self.all {
            return Some(&ALL);
        }
        self.fields.iter().find(|(n, _)| n == name).map(|(_, c)| c)
    }
}

/// Converts a serde_json value into a [`Value`].
pub(crate) fn from_json(v: serde_json::Value) -> Value {
    match v {
        serde_json::Value::Null => Value::Null,
        serde_json::Value::Bool(b) => Value::Bool(b),
        serde_json::Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => Value::U(u),
            (None, Some(i)) => Value::I(i),
            _ => Value::F(n.as_f64().unwrap_or(f64::NAN)),
        },
        serde_json::Value::String(s) => Value::Str(s),
        serde_json::Value::Array(a) => Value::Arr(a.into_iter().map(from_json).collect()),
        serde_json::Value::Object(o) => Value::Obj(o.into_iter().map(|(k, v)| (Name::from(k), from_json(v))).collect()),
    }
}
