//! Message decoders of foreign MCAP channels, chosen by the channel's `message_encoding` and its schema's
//! `encoding` (never guessed): `json` + `jsonschema`, `cdr` + `ros2msg` or `ros2idl`, `protobuf` + `protobuf`. Anything else, or a channel without a
//! schema, is an [`UnsupportedEncoding`] naming the encodings. A message decodes into a small [`Value`] tree
//! that the mapping's dotted field paths address.

pub(crate) mod cdr;
pub(crate) mod json;
pub(crate) mod protobuf;
pub(crate) mod slots;

use crate::ingest::columns::Cell;
use std::sync::Arc;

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

    /// This value as one cell of a column (`Absent` for arrays and structures).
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
    /// of seconds.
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

/// How the messages of one channel are decoded.
#[derive(Debug, Clone)]
pub(crate) enum Decoder {
    /// JSON objects (`json` + `jsonschema`).
    Json,
    /// CDR with a ROS 2 message definition (`cdr` + `ros2msg`).
    Cdr(Arc<cdr::ros2msg::MsgSet>),
    /// Protobuf with a `FileDescriptorSet` (`protobuf` + `protobuf`).
    Protobuf(Arc<protobuf::ProtoType>),
}

/// A channel whose encoding ndrisk cannot decode, or whose schema is missing or unreadable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub(crate) struct UnsupportedEncoding(pub String);

/// The schema record of a channel: name, encoding, data.
#[derive(Debug, Clone)]
pub(crate) struct SchemaInfo {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// Chooses the decoder of a channel from its message encoding and its schema (`None`: no schema record).
pub(crate) fn select(message_encoding: &str, schema: Option<&SchemaInfo>) -> Result<Decoder, UnsupportedEncoding> {
    let err = |m: String| Err(UnsupportedEncoding(m));
    let Some(s) = schema else {
        return err(format!("message encoding `{message_encoding}` without a schema (schema id 0 or unknown)"));
    };
    match (message_encoding, s.encoding.as_str()) {
        ("json", "jsonschema") => Ok(Decoder::Json),
        ("cdr", "ros2msg") => {
            let text = std::str::from_utf8(&s.data)
                .map_err(|_| UnsupportedEncoding(format!("ros2msg schema `{}` is not UTF-8 text", s.name)))?;
            let set = cdr::ros2msg::MsgSet::parse(&s.name, text)
                .map_err(|e| UnsupportedEncoding(format!("ros2msg schema `{}` does not parse: {e}", s.name)))?;
            Ok(Decoder::Cdr(Arc::new(set)))
        }
        ("cdr", "ros2idl") => {
            let text = std::str::from_utf8(&s.data)
                .map_err(|_| UnsupportedEncoding(format!("ros2idl schema `{}` is not UTF-8 text", s.name)))?;
            let set = cdr::ros2idl::parse(&s.name, text)
                .map_err(|e| UnsupportedEncoding(format!("ros2idl schema `{}` does not parse: {e}", s.name)))?;
            Ok(Decoder::Cdr(Arc::new(set)))
        }
        ("protobuf", "protobuf") => protobuf::ProtoType::parse(&s.name, &s.data)
            .map(|t| Decoder::Protobuf(Arc::new(t)))
            .map_err(|e| UnsupportedEncoding(format!("protobuf schema `{}`: {e}", s.name))),
        (m, e) => err(format!(
            "message encoding `{m}` with schema encoding `{e}` is not supported (supported: json + jsonschema, \
             cdr + ros2msg, cdr + ros2idl, protobuf + protobuf)"
        )),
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

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn schema(encoding: &str, data: &str) -> SchemaInfo {
        SchemaInfo { name: "pkg/msg/T".into(), encoding: encoding.into(), data: data.as_bytes().to_vec() }
    }

    #[test]
    fn decoder_is_chosen_never_guessed() {
        assert!(matches!(select("json", Some(&schema("jsonschema", "{}"))), Ok(Decoder::Json)));
        assert!(matches!(select("cdr", Some(&schema("ros2msg", "float64 x\n"))), Ok(Decoder::Cdr(_))));
        let idl = "module pkg { module msg { struct T { double x; }; }; };";
        assert!(matches!(select("cdr", Some(&schema("ros2idl", idl))), Ok(Decoder::Cdr(_))));
        let e = select("cbor", Some(&schema("jsonschema", "{}"))).unwrap_err().0;
        assert!(e.contains("`cbor`"), "{e}");
        let e = select("protobuf", Some(&schema("jsonschema", ""))).unwrap_err().0;
        assert!(e.contains("`protobuf`"), "{e}");
        let e = select("protobuf", Some(&schema("protobuf", "\u{ff}"))).unwrap_err().0;
        assert!(e.contains("FileDescriptorSet"), "{e}");
        let e = select("json", None).unwrap_err().0;
        assert!(e.contains("without a schema"), "{e}");
        let e = select("cdr", Some(&schema("ros2msg", "floot64 x y z\n"))).unwrap_err().0;
        assert!(e.contains("does not parse"), "{e}");
    }

    #[test]
    fn paths_and_stamps() {
        let v = from_json(
            serde_json::from_str(r#"{"h":{"stamp":{"sec":3,"nanosec":500000000}},"a":[{"x":1.5}]}"#).unwrap(),
        );
        assert_eq!(v.get("h.stamp").unwrap().seconds(), Some(3.5));
        assert_eq!(v.get("a.0.x").unwrap().to_cell(), Cell::F(1.5));
        assert_eq!(v.get("a.1.x"), None);
        assert_eq!(Value::F(2.25).seconds(), Some(2.25));
    }
}
