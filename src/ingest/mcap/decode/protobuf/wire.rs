//! Protobuf wire format into a [`Value`] tree, reading only the fields a [`Need`] names: each field's tag is
//! looked up by number in the descriptor; a field not needed (or unknown) is skipped by its wire type (a
//! length-delimited one in O(1), its length checked against the bytes), a needed one is checked against its
//! declared type and decoded (packed or unpacked repeated scalars, nested messages, strings as UTF-8). Absent
//! needed fields take their default (proto2 explicit defaults included; an absent message its fields' defaults).
//! A singular field given twice keeps the last occurrence (for a message field too, where protobuf would merge
//! the two). Maps and groups are left to the full `DynamicMessage` decoder ([`needs_full`]). Fields not needed
//! are checked only for their framing, not decoded.

use crate::ingest::mcap::decode::value::{Need, Value};
use prost_reflect::{Cardinality, FieldDescriptor, Kind, MessageDescriptor};

pub(crate) struct Wire<'a> {
    pub(crate) b: &'a [u8],
    pub(crate) i: usize,
}

pub(crate) fn bad(what: &str) -> String {
    format!("does not match: {what}")
}

impl<'a> Wire<'a> {
    /// One varint; a one-byte varint (a tag, a small number, a short length) without the loop.
    #[inline]
    pub(crate) fn varint(&mut self) -> Result<u64, String> {
        if let Some(&b) = self.b.get(self.i)
            && b < 0x80
        {
            self.i += 1;
            return Ok(u64::from(b));
        }
        self.varint_long()
    }

    fn varint_long(&mut self) -> Result<u64, String> {
        let mut x = 0u64;
        for k in 0..10 {
            let byte = *self.b.get(self.i).ok_or_else(|| bad("truncated varint"))?;
            self.i += 1;
            x |= u64::from(byte & 0x7f) << (7 * k);
            if byte < 0x80 {
                return Ok(x);
            }
        }
        Err(bad("varint longer than 10 bytes"))
    }

    pub(crate) fn bytes(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.i.checked_add(n).filter(|&e| e <= self.b.len()).ok_or_else(|| bad("field runs past the end"))?;
        let s = &self.b[self.i..end];
        self.i = end;
        Ok(s)
    }

    pub(crate) fn len_delimited(&mut self) -> Result<&'a [u8], String> {
        let n = usize::try_from(self.varint()?).map_err(|_| bad("length"))?;
        self.bytes(n)
    }

    pub(crate) fn skip(&mut self, wire: u64) -> Result<(), String> {
        match wire {
            0 => self.varint().map(drop),
            1 => self.bytes(8).map(drop),
            2 => self.len_delimited().map(drop),
            5 => self.bytes(4).map(drop),
            _ => Err(bad(&format!("wire type {wire}"))),
        }
    }
}

/// Whether `need` reaches a map or group field of `desc` (those go to the full decoder).
pub(crate) fn needs_full(desc: &MessageDescriptor, need: &Need, depth: usize) -> bool {
    depth <= crate::ingest::mcap::decode::value::MAX_DEPTH
        && desc.fields().any(|f| match need.child(f.name()) {
            None => false,
            Some(_) if f.is_map() || f.is_group() => true,
            Some(sub) => f.kind().as_message().is_some_and(|m| needs_full(m, sub, depth + 1)),
        })
}

pub(crate) fn scalar(kind: &Kind, wire: u64, w: &mut Wire<'_>) -> Result<Value, String> {
    let fixed = |w: &mut Wire<'_>, n: usize| -> Result<u64, String> {
        let s = w.bytes(n)?;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(s);
        Ok(u64::from_le_bytes(a))
    };
    let expect = |want: u64| if wire == want { Ok(()) } else { Err(bad(&format!("wire type {wire} for {kind:?}"))) };
    Ok(match kind {
        Kind::Double => {
            expect(1)?;
            Value::F(f64::from_bits(fixed(w, 8)?))
        }
        Kind::Float => {
            expect(5)?;
            Value::F(f64::from(f32::from_bits(fixed(w, 4)? as u32)))
        }
        Kind::Fixed64 => expect(1).and_then(|()| fixed(w, 8)).map(Value::U)?,
        Kind::Sfixed64 => expect(1).and_then(|()| fixed(w, 8)).map(|x| Value::I(x as i64))?,
        Kind::Fixed32 => expect(5).and_then(|()| fixed(w, 4)).map(Value::U)?,
        Kind::Sfixed32 => expect(5).and_then(|()| fixed(w, 4)).map(|x| Value::I(i64::from(x as u32 as i32)))?,
        Kind::Int64 => expect(0).and_then(|()| w.varint()).map(|x| Value::I(x as i64))?,
        Kind::Uint64 => expect(0).and_then(|()| w.varint()).map(Value::U)?,
        Kind::Int32 | Kind::Enum(_) => expect(0).and_then(|()| w.varint()).map(|x| Value::I(i64::from(x as i32)))?,
        Kind::Uint32 => expect(0).and_then(|()| w.varint()).map(|x| Value::U(x & 0xffff_ffff))?,
        Kind::Bool => expect(0).and_then(|()| w.varint()).map(|x| Value::Bool(x != 0))?,
        Kind::Sint64 => expect(0).and_then(|()| w.varint()).map(|x| Value::I((x >> 1) as i64 ^ -((x & 1) as i64)))?,
        Kind::Sint32 => expect(0).and_then(|()| w.varint()).map(|x| {
            let x = x as u32;
            Value::I(i64::from((x >> 1) as i32 ^ -((x & 1) as i32)))
        })?,
        Kind::String => {
            expect(2)?;
            let s = w.len_delimited()?;
            Value::Str(std::str::from_utf8(s).map_err(|_| bad("string is not UTF-8"))?.to_string())
        }
        Kind::Bytes => {
            expect(2)?;
            let s = w.len_delimited()?;
            if s.len() > crate::ingest::mcap::decode::value::MAX_KEPT {
                Value::Null
            } else {
                Value::Arr(s.iter().map(|&x| Value::U(u64::from(x))).collect())
            }
        }
        Kind::Message(_) => return Err(bad("message as a scalar")),
    })
}

/// The wire type of one element of a packed repeated field of `kind`.
pub(crate) fn packed_wire(kind: &Kind) -> u64 {
    match kind {
        Kind::Double | Kind::Fixed64 | Kind::Sfixed64 => 1,
        Kind::Float | Kind::Fixed32 | Kind::Sfixed32 => 5,
        _ => 0,
    }
}

/// The default of an absent scalar field, as a value (proto2 explicit defaults included).
fn default(f: &FieldDescriptor) -> Value {
    match f.default_value() {
        prost_reflect::Value::Bool(b) => Value::Bool(b),
        prost_reflect::Value::I32(x) | prost_reflect::Value::EnumNumber(x) => Value::I(i64::from(x)),
        prost_reflect::Value::I64(x) => Value::I(x),
        prost_reflect::Value::U32(x) => Value::U(u64::from(x)),
        prost_reflect::Value::U64(x) => Value::U(x),
        prost_reflect::Value::F32(x) => Value::F(f64::from(x)),
        prost_reflect::Value::F64(x) => Value::F(x),
        prost_reflect::Value::String(s) => Value::Str(s),
        prost_reflect::Value::Bytes(b) => Value::Arr(b.iter().map(|&x| Value::U(u64::from(x))).collect()),
        _ => Value::Null,
    }
}

/// The needed fields of one message type, compiled once per channel: no name lookups per message.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    desc: MessageDescriptor,
    pub(crate) fields: Vec<PlanField>,
}

#[derive(Debug, Clone)]
pub(crate) struct PlanField {
    pub(crate) number: u32,
    pub(crate) name: crate::ingest::mcap::decode::value::Name,
    pub(crate) kind: Kind,
    pub(crate) repeated: bool,
    /// Message fields: the plan of the message type.
    pub(crate) sub: Option<Plan>,
    /// The value of the field when absent.
    pub(crate) default: Value,
}

impl Plan {
    /// The plan of `desc` for `need` (finite: it follows the need tree, not the type graph).
    pub(crate) fn new(desc: &MessageDescriptor, need: &Need, depth: usize) -> Result<Self, String> {
        if depth > crate::ingest::mcap::decode::value::MAX_DEPTH {
            return Err(format!("messages nested deeper than {}", crate::ingest::mcap::decode::value::MAX_DEPTH));
        }
        let mut fields = Vec::new();
        for f in desc.fields() {
            let Some(sub_need) = need.child(f.name()) else { continue };
            let repeated = f.cardinality() == Cardinality::Repeated;
            let sub = match f.kind().as_message() {
                Some(m) => Some(Plan::new(m, sub_need, depth + 1)?),
                None => None,
            };
            let default = match (&sub, repeated) {
                (_, true) => Value::Arr(Vec::new()),
                (Some(p), false) => p.decode(&[])?,
                (None, false) => default(&f),
            };
            fields.push(PlanField {
                number: f.number(),
                name: f.name().into(),
                kind: f.kind(),
                repeated,
                sub,
                default,
            });
        }
        Ok(Self { desc: desc.clone(), fields })
    }

    /// Full name of the message type.
    pub(crate) fn full_name(&self) -> &str {
        self.desc.full_name()
    }

    /// One message from `data`: the planned fields only.
    pub(crate) fn decode(&self, data: &[u8]) -> Result<Value, String> {
        let mut w = Wire { b: data, i: 0 };
        let mut out: Vec<(crate::ingest::mcap::decode::value::Name, Value)> =
            self.fields.iter().map(|f| (f.name.clone(), Value::Null)).collect();
        let mut seen = vec![false; self.fields.len()];
        while w.i < data.len() {
            let tag = w.varint()?;
            let (number, wire) = (u32::try_from(tag >> 3).map_err(|_| bad("field number"))?, tag & 7);
            let Some(k) = self.fields.iter().position(|f| f.number == number) else {
                w.skip(wire)?;
                continue;
            };
            let f = &self.fields[k];
            if f.repeated && !seen[k] {
                out[k].1 = Value::Arr(Vec::new());
            }
            seen[k] = true;
            let value = if let Some(p) = &f.sub {
                if wire != 2 {
                    return Err(bad(&format!("wire type {wire} for message field `{}`", f.name)));
                }
                Some(p.decode(w.len_delimited()?)?)
            } else if f.repeated && wire == 2 && !matches!(f.kind, Kind::String | Kind::Bytes) {
                // Packed scalars.
                let mut p = Wire { b: w.len_delimited()?, i: 0 };
                let wire_of = packed_wire(&f.kind);
                while p.i < p.b.len() {
                    let v = scalar(&f.kind, wire_of, &mut p)?;
                    push(&mut out[k].1, v);
                }
                None
            } else {
                Some(scalar(&f.kind, wire, &mut w)?)
            };
            if let Some(v) = value {
                if f.repeated {
                    push(&mut out[k].1, v);
                } else {
                    out[k].1 = v;
                }
            }
        }
        for (k, f) in self.fields.iter().enumerate() {
            if !seen[k] {
                out[k].1 = f.default.clone();
            }
        }
        Ok(Value::Obj(out))
    }
}

fn push(arr: &mut Value, v: Value) {
    if let Value::Arr(items) = arr {
        if items.len() < crate::ingest::mcap::decode::value::MAX_KEPT {
            items.push(v);
        } else {
            *arr = Value::Null;
        }
    }
}
