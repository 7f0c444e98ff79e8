//! Protobuf channels (`protobuf` messages, schema = a serialized `google.protobuf.FileDescriptorSet`, the
//! schema's name = the full message name), decoded dynamically with `prost-reflect` into a [`Value`] tree:
//! every field of the descriptor by its name (absent scalars take their protobuf default), enums as their
//! number (so `[classes] "1" = "car"` maps enum codes), `bytes` as an array of bytes, maps as structures;
//! `bytes` and repeated fields longer than 65536 elements are not kept (`Null`).

pub(crate) mod plan;
#[cfg(test)]
mod plan_tests;
pub(crate) mod wire;

use crate::ingest::mcap::decode::value::{Need, Value};
use prost_reflect::{DescriptorPool, DynamicMessage, MapKey, MessageDescriptor, ReflectMessage};

/// Deepest nesting of messages converted.
const MAX_DEPTH: usize = 32;

/// The message type of a channel.
#[derive(Debug, Clone)]
pub(crate) struct ProtoType(MessageDescriptor);

impl ProtoType {
    /// Reads the descriptor set and finds the message `name` in it.
    pub fn parse(name: &str, descriptor_set: &[u8]) -> Result<Self, String> {
        use prost_reflect::prost::Message as _;
        let set = prost_reflect::prost_types::FileDescriptorSet::decode(descriptor_set)
            .map_err(|e| format!("schema is not a valid FileDescriptorSet: {e}"))?;
        // prost-reflect 0.16 panics (an index into its file list before the file is added) on a `syntax` other
        // than proto2/proto3; found by fuzzing (fixtures/fuzz/README.md). Refuse it first.
        if let Some(f) = set.file.iter().find(|f| !matches!(f.syntax.as_deref(), None | Some("proto2" | "proto3"))) {
            return Err(format!(
                "schema file `{}` declares protobuf syntax `{}`; only proto2 and proto3 descriptors are supported",
                f.name().chars().take(80).collect::<String>(),
                f.syntax().chars().take(80).collect::<String>()
            ));
        }
        let pool = DescriptorPool::from_file_descriptor_set(set)
            .map_err(|e| format!("schema is not a valid FileDescriptorSet: {e}"))?;
        let name = name.trim_start_matches('.');
        pool.get_message_by_name(name)
            .map(Self)
            .ok_or_else(|| format!("message type `{name}` is not in the schema's FileDescriptorSet"))
    }
}

fn key(k: &MapKey) -> String {
    match k {
        MapKey::Bool(b) => b.to_string(),
        MapKey::I32(x) => x.to_string(),
        MapKey::I64(x) => x.to_string(),
        MapKey::U32(x) => x.to_string(),
        MapKey::U64(x) => x.to_string(),
        MapKey::String(s) => s.clone(),
    }
}

fn convert(v: &prost_reflect::Value, depth: usize, need: &Need) -> Result<Value, String> {
    use prost_reflect::Value as P;
    Ok(match v {
        P::Bool(b) => Value::Bool(*b),
        P::I32(x) => Value::I(i64::from(*x)),
        P::I64(x) => Value::I(*x),
        P::U32(x) => Value::U(u64::from(*x)),
        P::U64(x) => Value::U(*x),
        P::F32(x) => Value::F(f64::from(*x)),
        P::F64(x) => Value::F(*x),
        P::String(s) => Value::Str(s.clone()),
        // Like CDR: longer arrays (images, point clouds) are not kept.
        P::Bytes(b) if b.len() > super::value::MAX_KEPT => Value::Null,
        P::List(items) if items.len() > super::value::MAX_KEPT => Value::Null,
        P::Bytes(b) => Value::Arr(b.iter().map(|&x| Value::U(u64::from(x))).collect()),
        P::EnumNumber(n) => Value::I(i64::from(*n)),
        P::Message(m) => message(m, depth + 1, need)?,
        P::List(items) => Value::Arr(items.iter().map(|x| convert(x, depth, need)).collect::<Result<_, _>>()?),
        P::Map(m) => {
            let mut fields: Vec<(super::value::Name, Value)> =
                m.iter().map(|(k, x)| Ok((key(k).into(), convert(x, depth, need)?))).collect::<Result<_, String>>()?;
            fields.sort_by(|a, b| a.0.cmp(&b.0));
            Value::Obj(fields)
        }
    })
}

/// The fields of `m` that `need` names (an absent one as its default); the others are left out, so a large
/// descriptor (OSI's) costs the fields read, not a tree of every default.
fn message(m: &DynamicMessage, depth: usize, need: &Need) -> Result<Value, String> {
    if depth > MAX_DEPTH {
        return Err(format!("messages nested deeper than {MAX_DEPTH}"));
    }
    let desc = m.descriptor();
    let mut fields = Vec::new();
    for f in desc.fields() {
        if let Some(sub) = need.child(f.name()) {
            fields.push((f.name().into(), convert(&m.get_field(&f), depth, sub)?));
        }
    }
    Ok(Value::Obj(fields))
}

/// Decodes one protobuf message of type `t`.
/// How one channel's protobuf messages are decoded: by the compiled wire [`Plan`](self::wire::Plan) of
/// the fields it reads, or (when those reach a map or group field) through a whole `DynamicMessage`.
#[derive(Debug, Clone)]
pub(crate) enum Reading {
    Wire(self::wire::Plan),
    Full(ProtoType, Need),
}

impl Reading {
    /// The reading of type `t` for the fields `need` names.
    pub fn new(t: &ProtoType, need: &Need) -> Result<Self, String> {
        if self::wire::needs_full(&t.0, need, 0) {
            return Ok(Self::Full(t.clone(), need.clone()));
        }
        self::wire::Plan::new(&t.0, need, 0).map(Self::Wire)
    }

    /// Decodes one message.
    pub fn decode(&self, data: &[u8]) -> Result<Value, String> {
        match self {
            Self::Wire(p) => p.decode(data).map_err(|e| {
                let name = p.full_name();
                if let Some(rest) = e.strip_prefix("does not match: ") {
                    format!("message does not match its descriptor `{name}`: {rest}")
                } else {
                    e
                }
            }),
            Self::Full(t, need) => decode(t, data, need),
        }
    }
}

/// Decodes one message through a whole `DynamicMessage`, keeping the fields `need` names.
pub(crate) fn decode(t: &ProtoType, data: &[u8], need: &Need) -> Result<Value, String> {
    let m = DynamicMessage::decode(t.0.clone(), data)
        .map_err(|e| format!("message does not match its descriptor `{}`: {e}", t.0.full_name()))?;
    message(&m, 0, need)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
pub(crate) mod tests {
    use super::*;
    use prost_reflect::prost::Message;
    use prost_reflect::prost_types::{
        DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet, field_descriptor_proto,
    };

    /// A descriptor set of `t.Frame { double speed = 1; repeated Obj objs = 2; }`, `t.Obj { int32 kind = 1; }`.
    pub(crate) fn set() -> Vec<u8> {
        let field = |name: &str, n: i32, ty: field_descriptor_proto::Type, repeated: bool, type_name: &str| {
            FieldDescriptorProto {
                name: Some(name.into()),
                number: Some(n),
                r#type: Some(ty as i32),
                label: Some(if repeated { 3 } else { 1 }),
                type_name: (!type_name.is_empty()).then(|| type_name.into()),
                ..Default::default()
            }
        };
        use field_descriptor_proto::Type;
        let frame = DescriptorProto {
            name: Some("Frame".into()),
            field: vec![field("speed", 1, Type::Double, false, ""), field("objs", 2, Type::Message, true, ".t.Obj")],
            ..Default::default()
        };
        let obj = DescriptorProto {
            name: Some("Obj".into()),
            field: vec![field("kind", 1, Type::Int32, false, "")],
            ..Default::default()
        };
        let file = FileDescriptorProto {
            name: Some("t.proto".into()),
            package: Some("t".into()),
            message_type: vec![frame, obj],
            syntax: Some("proto3".into()),
            ..Default::default()
        };
        FileDescriptorSet { file: vec![file] }.encode_to_vec()
    }

    #[test]
    fn decodes_dynamically_and_rejects_mismatches() {
        let t = ProtoType::parse("t.Frame", &set()).unwrap();
        // speed = 2.5 (field 1, fixed64), objs = [{kind: 7}] (field 2, length-delimited).
        let mut msg = vec![0x09];
        msg.extend_from_slice(&2.5f64.to_le_bytes());
        msg.extend_from_slice(&[0x12, 2, 0x08, 7]);
        for full in [false, true] {
            let read = |need: &Need| {
                if full { Reading::Full(t.clone(), need.clone()) } else { Reading::new(&t, need).unwrap() }
            };
            let all = read(&Need::everything());
            let v = all.decode(&msg).unwrap();
            assert_eq!(v.get("speed"), Some(&Value::F(2.5)));
            assert_eq!(v.get("objs.0.kind"), Some(&Value::I(7)));
            let e = all.decode(&[0x12, 9, 1]).unwrap_err();
            assert!(e.contains("does not match its descriptor `t.Frame`"), "{e}");
            // Only the needed fields become values.
            let mut need = Need::default();
            need.add("objs.0.kind");
            let v = read(&need).decode(&msg).unwrap();
            assert_eq!((v.get("speed"), v.get("objs.0.kind")), (None, Some(&Value::I(7))));
            // Absent fields take their defaults; a wrong wire type is an error.
            let v = all.decode(&[]).unwrap();
            assert_eq!((v.get("speed"), v.get("objs")), (Some(&Value::F(0.0)), Some(&Value::Arr(vec![]))));
            assert!(all.decode(&[0x08, 1]).unwrap_err().contains("does not match"));
        }
        assert!(ProtoType::parse("t.Nope", &set()).unwrap_err().contains("not in the schema"));
        assert!(ProtoType::parse("t.Frame", b"\xff\xff").unwrap_err().contains("FileDescriptorSet"));
    }
}
