//! ROS 2 message definitions (`ros2msg` schemas, as rosbag2 writes them into MCAP): the root definition, then
//! each dependency as a `MSG: pkg/Type` section after a line of `=`. Field lines `type name [default]`;
//! constants (`type NAME=value`), default values and comments are ignored. Types: `bool byte char int8 uint8
//! int16 uint16 int32 uint32 int64 uint64 float32 float64 string string<=N`, other messages (`pkg/Type`,
//! `pkg/msg/Type`, or `Type` of the same package; `Header` = `std_msgs/Header`), each as one value, a fixed
//! array `T[N]`, a bounded sequence `T[<=N]` or a sequence `T[]`. `builtin_interfaces/Time` and `Duration` are
//! known without a section. `wstring` is not supported (an error, not a guess).

use std::collections::HashMap;

/// A primitive type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Prim {
    Bool,
    U8,
    I8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Prim {
    /// Size in bytes (also the CDR alignment).
    pub fn size(self) -> usize {
        match self {
            Prim::Bool | Prim::U8 | Prim::I8 => 1,
            Prim::I16 | Prim::U16 => 2,
            Prim::I32 | Prim::U32 | Prim::F32 => 4,
            Prim::I64 | Prim::U64 | Prim::F64 => 8,
        }
    }
}

/// The element type of a field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Elem {
    Prim(Prim),
    /// `string` or `string<=N` (the bound is not enforced when reading).
    Str,
    /// Index of a message type in [`MsgSet::types`].
    Msg(usize),
}

/// Array kind of a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Arity {
    One,
    /// `T[N]`: exactly N, no length on the wire.
    Fixed(usize),
    /// `T[]` or `T[<=N]`: a `uint32` length, then the elements.
    Seq,
}

/// One field of a message type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Field {
    pub name: crate::ingest::mcap::decode::value::Name,
    pub elem: Elem,
    pub arity: Arity,
}

/// One message type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct MsgType {
    /// `pkg/Type`.
    pub name: String,
    pub fields: Vec<Field>,
}

/// A root message type with all the types it uses; the root is `types[0]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct MsgSet {
    pub types: Vec<MsgType>,
}

/// `pkg/msg/Type` → `pkg/Type`.
fn normalize(name: &str) -> String {
    let parts: Vec<&str> = name.trim().split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", t] => format!("{pkg}/{t}"),
        _ => name.trim().to_string(),
    }
}

/// `pkg/msg/Type` → `pkg/Type` (for the other schema parsers).
pub(crate) fn normalize_name(name: &str) -> String {
    normalize(name)
}

fn package(name: &str) -> &str {
    name.split('/').next().unwrap_or("")
}

fn prim(t: &str) -> Option<Elem> {
    Some(Elem::Prim(match t {
        "bool" => Prim::Bool,
        "byte" | "char" | "uint8" => Prim::U8,
        "int8" => Prim::I8,
        "int16" => Prim::I16,
        "uint16" => Prim::U16,
        "int32" => Prim::I32,
        "uint32" => Prim::U32,
        "int64" => Prim::I64,
        "uint64" => Prim::U64,
        "float32" => Prim::F32,
        "float64" => Prim::F64,
        _ => return None,
    }))
}

/// A parsed line before message names are resolved.
struct RawField {
    name: String,
    ty: String,
    arity: Arity,
    line: usize,
}

fn parse_line(line: &str, n: usize) -> Result<Option<RawField>, String> {
    let line = match line.find('#') {
        Some(i) => &line[..i],
        None => line,
    };
    let line = line.trim();
    if line.is_empty() {
        return Ok(None);
    }
    let (ty, rest) = line.split_once(char::is_whitespace).ok_or(format!("line {n}: `{line}` has no field name"))?;
    let rest = rest.trim_start();
    let name_len = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(rest.len());
    let (name, after) = rest.split_at(name_len);
    if name.is_empty() || !name.starts_with(|c: char| c.is_ascii_alphabetic()) {
        return Err(format!("line {n}: `{line}`: `{name}` is not a field name"));
    }
    if after.trim_start().starts_with('=') {
        return Ok(None); // a constant
    }
    let (base, arity) = match ty.split_once('[') {
        None => (ty, Arity::One),
        Some((b, a)) => {
            let inner = a.strip_suffix(']').ok_or(format!("line {n}: `{ty}` is not an array type"))?;
            let arity = if inner.is_empty() || inner.starts_with("<=") {
                if let Some(bound) = inner.strip_prefix("<=") {
                    bound.parse::<usize>().map_err(|_| format!("line {n}: bad bound in `{ty}`"))?;
                }
                Arity::Seq
            } else {
                Arity::Fixed(inner.parse::<usize>().map_err(|_| format!("line {n}: bad array size in `{ty}`"))?)
            };
            (b, arity)
        }
    };
    let base = base.split_once("<=").map_or(base, |(b, _)| b);
    Ok(Some(RawField { name: name.to_string(), ty: base.to_string(), arity, line: n }))
}

impl MsgSet {
    /// Parses the schema text of the root type `root` (the schema's name, e.g. `geometry_msgs/msg/Twist`).
    pub fn parse(root: &str, text: &str) -> Result<Self, String> {
        let mut sections: Vec<(String, Vec<RawField>)> = vec![(normalize(root), Vec::new())];
        for (i, line) in text.lines().enumerate() {
            let n = i + 1;
            let t = line.trim();
            if t.len() >= 3 && t.bytes().all(|b| b == b'=') {
                continue;
            }
            if let Some(name) = t.strip_prefix("MSG:") {
                sections.push((normalize(name), Vec::new()));
                continue;
            }
            if let Some(f) = parse_line(line, n)?
                && let Some(s) = sections.last_mut()
            {
                s.1.push(f);
            }
        }
        for builtin in ["builtin_interfaces/Time", "builtin_interfaces/Duration"] {
            if !sections.iter().any(|s| s.0 == builtin) {
                let f =
                    |name: &str, ty: &str| RawField { name: name.into(), ty: ty.into(), arity: Arity::One, line: 0 };
                sections.push((builtin.into(), vec![f("sec", "int32"), f("nanosec", "uint32")]));
            }
        }
        let index: HashMap<String, usize> = sections.iter().enumerate().map(|(i, s)| (s.0.clone(), i)).collect();
        let mut types = Vec::with_capacity(sections.len());
        for (name, raw) in &sections {
            let mut fields = Vec::with_capacity(raw.len());
            for f in raw {
                let elem = if f.ty == "wstring" {
                    return Err(format!("{name} line {}: `wstring` is not supported", f.line));
                } else if f.ty == "string" {
                    Elem::Str
                } else if let Some(p) = prim(&f.ty) {
                    p
                } else {
                    let full = if f.ty == "Header" {
                        "std_msgs/Header".to_string()
                    } else if f.ty.contains('/') {
                        normalize(&f.ty)
                    } else {
                        format!("{}/{}", package(name), f.ty)
                    };
                    let k = index.get(&full).ok_or(format!(
                        "{name} line {}: type `{}` is neither a primitive nor defined in a MSG: section",
                        f.line, f.ty
                    ))?;
                    Elem::Msg(*k)
                };
                fields.push(Field { name: f.name.as_str().into(), elem, arity: f.arity });
            }
            types.push(MsgType { name: name.clone(), fields });
        }
        Ok(Self { types })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const TWIST_STAMPED: &str = "# a comment\nstd_msgs/Header header\nTwist twist\nint32 MAX=5 # constant\n\
        ================================================================================\n\
        MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
        ================================================================================\n\
        MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular\n\
        ================================================================================\n\
        MSG: geometry_msgs/Vector3\nfloat64 x 0.0\nfloat64 y\nfloat64 z\n";

    #[test]
    fn parses_sections_arrays_and_builtins() {
        let s = MsgSet::parse("geometry_msgs/msg/TwistStamped", TWIST_STAMPED).unwrap();
        assert_eq!(s.types[0].name, "geometry_msgs/TwistStamped");
        assert_eq!(s.types[0].fields.len(), 2);
        let Elem::Msg(h) = s.types[0].fields[0].elem else { panic!() };
        assert_eq!(s.types[h].name, "std_msgs/Header");
        let Elem::Msg(t) = s.types[h].fields[0].elem else { panic!() };
        assert_eq!(s.types[t].fields[1].elem, Elem::Prim(Prim::U32));
        let a = MsgSet::parse("p/A", "float32[3] a\nuint8[<=4] b\nstring<=8[] c\nbool d true\n").unwrap();
        let f = &a.types[0].fields;
        assert_eq!(
            (f[0].arity, f[1].arity, f[2].arity, &f[2].elem),
            (Arity::Fixed(3), Arity::Seq, Arity::Seq, &Elem::Str)
        );
    }

    #[test]
    fn bad_definitions_are_errors() {
        for (text, needle) in [
            ("Foo x\n", "`Foo` is neither"),
            ("float64\n", "no field name"),
            ("float64[x] a\n", "bad array size"),
            ("wstring w\n", "wstring"),
        ] {
            let e = MsgSet::parse("p/A", text).unwrap_err();
            assert!(e.contains(needle), "{e}");
        }
    }
}
