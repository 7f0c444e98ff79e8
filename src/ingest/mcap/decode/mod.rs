//! Message decoders of foreign MCAP channels, chosen by the channel's `message_encoding` and its schema's
//! `encoding` (never guessed): `json` + `jsonschema`, `cdr` + `ros2msg` or `ros2idl`, `protobuf` + `protobuf`. Anything else, or a channel without a
//! schema, is an [`UnsupportedEncoding`] naming the encodings. A message decodes into a small [`Value`] tree
//! (`value.rs`) that the mapping's dotted field paths address.

pub(crate) mod cdr;
pub(crate) mod json;
pub(crate) mod protobuf;
pub(crate) mod slots;
pub(crate) mod value;

pub(crate) use value::{Need, Value, from_json};

use std::sync::Arc;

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

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::ingest::columns::Cell;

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
