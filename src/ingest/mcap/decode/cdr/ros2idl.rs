//! ROS 2 IDL definitions (`ros2idl` schemas): the root type's IDL, then each dependency's after a line of `=`
//! and a line `IDL: pkg/msg/Type`. The subset ROS 2 generates is read: `module` nesting, `struct` members
//! `T name;`, fixed arrays `T name[N];` (several dimensions multiply), `sequence<T>` and `sequence<T, N>`,
//! `string`, `string<N>`, `typedef T name[N];`, the IDL integer, float, `boolean`, `octet`, `char` types and
//! ROS's `int8 … uint64`; annotations (`@verbatim(…)`, `@default(…)`, `@key`), `const` declarations,
//! `#include` lines and comments are ignored. `wstring`, `wchar`, `enum`, `union`, sequences of sequences and
//! arrays of typedef'd arrays are errors. The result is the same [`MsgSet`] the `ros2msg` parser builds.

use super::ros2msg::{Arity, Elem, Field, MsgSet, MsgType, Prim};
use std::collections::HashMap;

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Id(String),
    Num(usize),
    Str,
    P(char),
}

fn tokens(text: &str) -> Result<Vec<Tok>, String> {
    let mut out = Vec::new();
    let b: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c.is_whitespace() {
            i += 1;
        } else if c == '#' || (c == '/' && b.get(i + 1) == Some(&'/')) {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && b.get(i + 1) == Some(&'*') {
            i += 2;
            while i + 1 < b.len() && !(b[i] == '*' && b[i + 1] == '/') {
                i += 1;
            }
            i += 2;
        } else if c == '"' {
            i += 1;
            while i < b.len() && b[i] != '"' {
                i += if b[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push(Tok::Str);
        } else if c.is_ascii_alphabetic() || c == '_' {
            let s = i;
            while i < b.len()
                && (b[i].is_ascii_alphanumeric() || b[i] == '_' || (b[i] == ':' && b.get(i + 1) == Some(&':')))
            {
                i += if b[i] == ':' { 2 } else { 1 };
            }
            out.push(Tok::Id(b[s..i].iter().collect()));
        } else if c.is_ascii_digit() {
            let s = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == '.') {
                i += 1;
            }
            let t: String = b[s..i].iter().collect();
            out.push(t.parse::<usize>().map_or(Tok::P('0'), Tok::Num));
        } else {
            out.push(Tok::P(c));
            i += 1;
        }
    }
    Ok(out)
}

/// A member type before names are resolved.
#[derive(Debug, Clone)]
enum Ty {
    Elem(Elem),
    Named(String),
}

struct Raw {
    name: String,
    ty: Ty,
    arity: Arity,
    /// Modules the member is declared in (names resolve from the innermost outward).
    scope: Vec<String>,
}

#[derive(Default)]
struct Parser {
    t: Vec<Tok>,
    i: usize,
    scope: Vec<String>,
    structs: Vec<(String, Vec<Raw>)>,
    /// Qualified name → (type, arity, scope of the typedef).
    typedefs: HashMap<String, (Ty, Arity, Vec<String>)>,
}

fn prim(words: &[&str]) -> Option<Elem> {
    Some(Elem::Prim(match words {
        ["boolean"] | ["bool"] => Prim::Bool,
        ["octet"] | ["char"] | ["uint8"] | ["byte"] => Prim::U8,
        ["int8"] => Prim::I8,
        ["short"] | ["int16"] => Prim::I16,
        ["unsigned", "short"] | ["uint16"] => Prim::U16,
        ["long"] | ["int32"] => Prim::I32,
        ["unsigned", "long"] | ["uint32"] => Prim::U32,
        ["long", "long"] | ["int64"] => Prim::I64,
        ["unsigned", "long", "long"] | ["uint64"] => Prim::U64,
        ["float"] => Prim::F32,
        ["double"] => Prim::F64,
        ["string"] => return Some(Elem::Str),
        _ => return None,
    }))
}

impl Parser {
    fn peek(&self) -> Option<&Tok> {
        self.t.get(self.i)
    }
    fn next(&mut self) -> Result<Tok, String> {
        let t = self.t.get(self.i).cloned().ok_or("unexpected end of the IDL text")?;
        self.i += 1;
        Ok(t)
    }
    fn expect(&mut self, c: char) -> Result<(), String> {
        match self.next()? {
            Tok::P(x) if x == c => Ok(()),
            t => Err(format!("expected `{c}`, found {t:?}")),
        }
    }
    fn id(&mut self) -> Result<String, String> {
        match self.next()? {
            Tok::Id(s) => Ok(s),
            t => Err(format!("expected a name, found {t:?}")),
        }
    }
    /// Skips `@name` or `@name(...)`.
    fn annotations(&mut self) -> Result<(), String> {
        while self.peek() == Some(&Tok::P('@')) {
            self.i += 1;
            self.id()?;
            if self.peek() == Some(&Tok::P('(')) {
                let mut depth = 0usize;
                loop {
                    match self.next()? {
                        Tok::P('(') => depth += 1,
                        Tok::P(')') => {
                            depth -= 1;
                            if depth == 0 {
                                break;
                            }
                        }
                        _ => {}
                    }
                }
            }
        }
        Ok(())
    }
    fn skip_to_semicolon(&mut self) -> Result<(), String> {
        while self.next()? != Tok::P(';') {}
        Ok(())
    }
    /// A type: primitive words, `string<N>`, `sequence<T[, N]>` or a scoped name.
    fn ty(&mut self) -> Result<(Ty, Arity), String> {
        let first = self.id()?;
        if first == "sequence" {
            self.expect('<')?;
            let (inner, a) = self.ty()?;
            if a != Arity::One {
                return Err("a sequence of sequences or arrays is not supported".into());
            }
            if self.peek() == Some(&Tok::P(',')) {
                self.i += 1;
                self.next()?;
            }
            self.expect('>')?;
            return Ok((inner, Arity::Seq));
        }
        let mut words = vec![first];
        while matches!(words.last().map(String::as_str), Some("unsigned" | "long"))
            && matches!(self.peek(), Some(Tok::Id(w)) if w == "long" || w == "short")
        {
            words.push(self.id()?);
        }
        if matches!(words[0].as_str(), "wstring" | "wchar") {
            return Err(format!("`{}` is not supported", words[0]));
        }
        if words[0] == "string" && self.peek() == Some(&Tok::P('<')) {
            self.i += 1;
            self.next()?;
            self.expect('>')?;
        }
        let w: Vec<&str> = words.iter().map(String::as_str).collect();
        Ok((prim(&w).map_or_else(|| Ty::Named(words.join(" ")), Ty::Elem), Arity::One))
    }
    /// `name` then any `[N]` dimensions.
    fn declarator(&mut self, arity: Arity) -> Result<(String, Arity), String> {
        let name = self.id()?;
        let mut n: Option<usize> = None;
        while self.peek() == Some(&Tok::P('[')) {
            self.i += 1;
            let Tok::Num(k) = self.next()? else { return Err(format!("`{name}`: array size is not a number")) };
            self.expect(']')?;
            n = Some(n.unwrap_or(1).saturating_mul(k));
        }
        match (n, arity) {
            (None, a) => Ok((name, a)),
            (Some(k), Arity::One) => Ok((name, Arity::Fixed(k))),
            _ => Err(format!("`{name}`: an array of sequences is not supported")),
        }
    }
    fn definitions(&mut self, until_brace: bool) -> Result<(), String> {
        loop {
            self.annotations()?;
            match self.peek() {
                None if !until_brace => return Ok(()),
                Some(Tok::P('}')) if until_brace => {
                    self.i += 1;
                    if self.peek() == Some(&Tok::P(';')) {
                        self.i += 1;
                    }
                    return Ok(());
                }
                Some(Tok::P(';')) => self.i += 1,
                _ => self.definition()?,
            }
        }
    }
    fn definition(&mut self) -> Result<(), String> {
        match self.id()?.as_str() {
            "module" => {
                let name = self.id()?;
                self.expect('{')?;
                self.scope.push(name);
                self.definitions(true)?;
                self.scope.pop();
            }
            "const" => self.skip_to_semicolon()?,
            "typedef" => {
                let (ty, a) = self.ty()?;
                let (name, arity) = self.declarator(a)?;
                self.expect(';')?;
                self.typedefs.insert(self.qualify(&name), (ty, arity, self.scope.clone()));
            }
            "struct" => {
                let short = self.id()?;
                let name = self.qualify(&short);
                self.expect('{')?;
                let mut members = Vec::new();
                loop {
                    self.annotations()?;
                    if self.peek() == Some(&Tok::P('}')) {
                        self.i += 1;
                        self.expect(';')?;
                        break;
                    }
                    let (ty, a) = self.ty()?;
                    let (field, arity) = self.declarator(a)?;
                    self.expect(';')?;
                    members.push(Raw { name: field, ty, arity, scope: self.scope.clone() });
                }
                self.structs.push((name, members));
            }
            other => return Err(format!("`{other}` definitions are not supported")),
        }
        Ok(())
    }
    fn qualify(&self, name: &str) -> String {
        let mut parts = self.scope.clone();
        parts.push(name.to_string());
        parts.join("::")
    }
}

/// `pkg::msg::Type` → `pkg/Type`.
fn normalize(name: &str) -> String {
    let parts: Vec<&str> = name.trim().trim_start_matches("::").split("::").collect();
    match parts.as_slice() {
        [pkg, "msg", t] => format!("{pkg}/{t}"),
        _ => parts.join("/"),
    }
}

/// Parses a `ros2idl` schema whose root type is `root` (`pkg/msg/Type`).
pub(crate) fn parse(root: &str, text: &str) -> Result<MsgSet, String> {
    let mut p = Parser::default();
    let body: String = text
        .lines()
        .filter(|l| {
            let t = l.trim();
            !(t.starts_with("IDL:") || t.len() >= 3 && t.bytes().all(|b| b == b'='))
        })
        .map(|l| format!("{l}\n"))
        .collect();
    p.t = tokens(&body)?;
    p.definitions(false)?;
    let root = super::ros2msg::normalize_name(root);
    let mut names: Vec<String> = p.structs.iter().map(|s| normalize(&s.0)).collect();
    let r = names.iter().position(|n| *n == root).ok_or(format!("root type `{root}` is not defined"))?;
    p.structs.swap(0, r);
    names.swap(0, r);
    let index: HashMap<&str, usize> = names.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
    let typedefs: HashMap<String, &(Ty, Arity, Vec<String>)> =
        p.typedefs.iter().map(|(k, v)| (normalize(k), v)).collect();
    // Candidates for a name used in `scope`: innermost module first, then outward, then as written.
    let candidates = |n: &str, scope: &[String]| -> Vec<String> {
        let mut c: Vec<String> =
            (0..=scope.len()).rev().map(|k| normalize(&[&scope[..k], &[n.to_string()]].concat().join("::"))).collect();
        c.push(normalize(n));
        c
    };
    let resolve = |t: &Ty, scope: &[String]| -> Result<(Elem, Arity), String> {
        let n = match t {
            Ty::Elem(e) => return Ok((e.clone(), Arity::One)),
            Ty::Named(n) => n,
        };
        for c in candidates(n, scope) {
            if let Some(&k) = index.get(c.as_str()) {
                return Ok((Elem::Msg(k), Arity::One));
            }
            if let Some((t, a, s)) = typedefs.get(&c).copied() {
                let elem = match t {
                    Ty::Elem(e) => e.clone(),
                    Ty::Named(inner) => {
                        let found = candidates(inner, s).into_iter().find_map(|c| index.get(c.as_str()).copied());
                        Elem::Msg(found.ok_or(format!("type `{inner}` is not defined"))?)
                    }
                };
                return Ok((elem, *a));
            }
        }
        Err(format!("type `{n}` is not defined"))
    };
    let mut types = Vec::with_capacity(p.structs.len());
    for ((_, members), name) in p.structs.iter().zip(&names) {
        let mut fields = Vec::with_capacity(members.len());
        for m in members {
            let (elem, a) = resolve(&m.ty, &m.scope)?;
            let arity = match (a, m.arity) {
                (Arity::One, x) => x,
                (x, Arity::One) => x,
                _ => return Err(format!("`{}`: an array of a typedef'd array is not supported", m.name)),
            };
            fields.push(Field { name: m.name.as_str().into(), elem, arity });
        }
        types.push(MsgType { name: name.clone(), fields });
    }
    Ok(MsgSet { types })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const IMU: &str = r#"// generated from rosidl_adapter/resource/msg.idl.em
#include "std_msgs/msg/Header.idl"
module sensor_msgs {
  module msg {
    typedef double double__9[9];
    module Imu_Constants { const uint8 X = 1; };
    @verbatim (language="comment", text="IMU, with a \"quote\"")
    struct Imu {
      std_msgs::msg::Header header;
      @default (value=0.0)
      double__9 orientation_covariance;
      sequence<float, 4> bounded;
      unsigned long long big;
      string<8> s[2];
    };
  };
};
================================================================================
IDL: std_msgs/msg/Header
module std_msgs { module msg { struct Header { builtin_interfaces::msg::Time stamp; string frame_id; }; }; };
================================================================================
IDL: builtin_interfaces/msg/Time
module builtin_interfaces { module msg { struct Time { int32 sec; uint32 nanosec; }; }; };
"#;

    #[test]
    fn parses_ros_generated_idl() {
        let s = parse("sensor_msgs/msg/Imu", IMU).unwrap();
        assert_eq!(s.types[0].name, "sensor_msgs/Imu");
        let f = &s.types[0].fields;
        assert_eq!(
            f.iter().map(|f| &*f.name).collect::<Vec<_>>(),
            ["header", "orientation_covariance", "bounded", "big", "s"]
        );
        assert_eq!((f[1].elem.clone(), f[1].arity), (Elem::Prim(Prim::F64), Arity::Fixed(9)));
        assert_eq!((f[2].elem.clone(), f[2].arity), (Elem::Prim(Prim::F32), Arity::Seq));
        assert_eq!(f[3].elem, Elem::Prim(Prim::U64));
        assert_eq!((f[4].elem.clone(), f[4].arity), (Elem::Str, Arity::Fixed(2)));
        let Elem::Msg(h) = f[0].elem else { panic!() };
        assert_eq!(s.types[h].name, "std_msgs/Header");
    }

    #[test]
    fn unsupported_idl_is_an_error() {
        for (text, needle) in [
            ("module p { module msg { struct A { wstring w; }; }; };", "wstring"),
            ("module p { module msg { enum E { X }; }; };", "enum"),
            ("module p { module msg { struct A { q::R r; }; }; };", "not defined"),
            ("module p { module msg { struct B { long x; }; }; };", "root type"),
        ] {
            let e = parse("p/msg/A", text).unwrap_err();
            assert!(e.contains(needle), "{e}");
        }
    }
}
