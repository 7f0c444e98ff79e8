//! Protobuf by a decode plan ([`crate::ingest::mcap::decode::slots`]): the wire walk of [`super::wire`] over the same needed
//! fields (the same wire-type checks, packed and unpacked repeated scalars, nested messages by length, the
//! others skipped by wire type), but the needed leaves go straight into their slots. Protobuf's rules are kept:
//! an absent field has its default, a singular field given twice keeps the last (a message given again starts
//! from its defaults), `path.N` is the N-th element of a repeated message; the object array's elements each get
//! a row of slots.

use super::wire::{Plan, Wire, bad, packed_wire, scalar};
use crate::ingest::mcap::decode::slots::{EMPTY_ARR, NO_TEXT, Rows, Scalar, Slot, Trie, Want};
use crate::ingest::mcap::decode::value::MAX_KEPT;
use crate::ingest::mcap::decode::value::Value;
use prost_reflect::Kind;

#[derive(Debug, Clone)]
struct PNode {
    fields: Vec<PField>,
    /// Per field (same index), what a singular scalar leaf does, decided with the plan: the walk reads these
    /// eight bytes instead of the field's description for the common fields.
    acts: Vec<Act>,
    /// Field number → 1 + index into `fields` (0: not needed), for the numbers below its length.
    by_number: Vec<u8>,
    /// The value of every slot below when the message is absent (or starts again).
    resets: Vec<(usize, Slot)>,
}

#[derive(Debug, Clone)]
struct PField {
    number: u32,
    kind: Kind,
    repeated: bool,
    /// The slot of a path ending at this field.
    leaf: Option<usize>,
    /// A singular message: its fields; a repeated one: the plan of the elements no path indexes.
    sub: Option<PNode>,
    /// A repeated message: the plans of the elements paths index, with the slot counting the elements.
    idx: Vec<(usize, PNode)>,
    counter: Option<usize>,
    /// The elements are the object array's.
    objects: bool,
}

/// A field's action in [`ProtoPlan::msg`]'s fast case: a singular `double` or varint scalar with a slot (the
/// kinds [`scalar_into`] converts without an intermediate value), else the general branches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Act {
    /// The slot of a `double` (wire type 1).
    Double(u32),
    /// The slot and the conversion of the varint.
    Varint(u32, Var),
    General,
}

/// How a varint converts, as in [`scalar_into`]: `int32` and enums sign-extend their low 32 bits, `uint32` keeps
/// them, `bool` is any non-zero value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Var {
    Int64,
    Uint64,
    Int32,
    Uint32,
    Bool,
}

impl Act {
    fn of(f: &PField) -> Self {
        let Some(slot) = f.leaf.and_then(|s| u32::try_from(s).ok()).filter(|_| !f.repeated && f.sub.is_none()) else {
            return Self::General;
        };
        match f.kind {
            Kind::Double => Self::Double(slot),
            Kind::Int64 => Self::Varint(slot, Var::Int64),
            Kind::Uint64 => Self::Varint(slot, Var::Uint64),
            Kind::Int32 | Kind::Enum(_) => Self::Varint(slot, Var::Int32),
            Kind::Uint32 => Self::Varint(slot, Var::Uint32),
            Kind::Bool => Self::Varint(slot, Var::Bool),
            _ => Self::General,
        }
    }
}

/// The decode plan of one protobuf channel.
#[derive(Debug, Clone)]
pub(crate) struct ProtoPlan {
    root: PNode,
    root_init: Vec<Slot>,
    elem_init: Vec<Slot>,
    has_array: bool,
}

struct Compile<'a> {
    elem: &'a Trie,
    /// Slots in use in the message scope and in the object scope (paths, then element counters).
    n_root: usize,
    n_elem: usize,
    has_array: bool,
}

/// A field's default as its slot; `None` for a default string that is not empty (such a channel reads through
/// the tree: a row of slots holds no text of its own).
fn default_slot(v: &Value) -> Option<Slot> {
    match v {
        Value::Str(s) if s.is_empty() => Some(Slot::S(NO_TEXT)),
        Value::Str(_) => None,
        v => Some(Slot::of_value(v.clone(), &mut Vec::new())),
    }
}

/// A singular scalar straight into its slot: doubles, floats and varints without an intermediate value (the
/// same wire-type checks and conversions as [`scalar`], which does the other kinds; their strings go to `strs`).
fn scalar_into(kind: &Kind, wire: u64, w: &mut Wire<'_>, out: &mut Slot, strs: &mut Vec<String>) -> Result<(), String> {
    let v = match (kind, wire) {
        (Kind::Double, 1) => {
            let b = w.bytes(8)?;
            let mut a = [0u8; 8];
            a.copy_from_slice(b);
            Scalar::F(f64::from_le_bytes(a))
        }
        (Kind::Float, 5) => {
            let b = w.bytes(4)?;
            let mut a = [0u8; 4];
            a.copy_from_slice(b);
            Scalar::F(f64::from(f32::from_le_bytes(a)))
        }
        (Kind::Int64, 0) => Scalar::I(w.varint()? as i64),
        (Kind::Uint64, 0) => Scalar::U(w.varint()?),
        (Kind::Int32 | Kind::Enum(_), 0) => Scalar::I(i64::from(w.varint()? as i32)),
        (Kind::Uint32, 0) => Scalar::U(w.varint()? & 0xffff_ffff),
        (Kind::Bool, 0) => Scalar::Bool(w.varint()? != 0),
        _ => {
            *out = Slot::of_value(scalar(kind, wire, w)?, strs);
            return Ok(());
        }
    };
    *out = Slot::V(v);
    Ok(())
}

/// The table of [`PNode::by_number`]: numbers up to 255, the first field of a number (as a search finds it);
/// only used with at most 255 fields.
fn by_number(fields: &[PField]) -> Vec<u8> {
    let top = fields.iter().map(|f| f.number).filter(|&n| n < 256).max().map_or(0, |n| n as usize + 1);
    let mut t = vec![0u8; top];
    for (k, f) in fields.iter().enumerate().take(255) {
        if let Some(e) = t.get_mut(f.number as usize).filter(|e| **e == 0) {
            *e = k as u8 + 1;
        }
    }
    t
}

impl PNode {
    /// The index of field `number` among the needed fields.
    #[inline]
    fn field(&self, number: u32) -> Option<usize> {
        match self.by_number.get(number as usize) {
            // With at most 255 fields, every field numbered below the table's length is in it.
            Some(&k) if self.fields.len() <= 255 => usize::from(k).checked_sub(1),
            _ => self.fields.iter().position(|f| f.number == number),
        }
    }
}

impl Compile<'_> {
    fn node(&mut self, plan: &Plan, trie: Option<&Trie>, array: Option<&str>, in_elem: bool) -> Result<PNode, ()> {
        let mut fields = Vec::with_capacity(plan.fields.len());
        let mut resets = Vec::new();
        if let Some(s) = trie.and_then(|t| t.end) {
            resets.push((s, Slot::Obj));
        }
        for f in &plan.fields {
            let kid = trie.and_then(|t| t.kid(&f.name));
            let indexed: Vec<(usize, &Trie)> =
                kid.iter().flat_map(|t| &t.kids).filter_map(|(n, t)| Some((n.parse::<usize>().ok()?, t))).collect();
            let objects = array == Some(&*f.name);
            let is_msg = f.sub.is_some();
            let bad_array = objects && !(f.repeated && is_msg && kid.is_none());
            let bad_index = !(indexed.is_empty() || (f.repeated && is_msg));
            if bad_array || bad_index {
                return Err(());
            }
            let leaf = kid.and_then(|t| t.end);
            let mut pf = PField {
                number: f.number,
                kind: f.kind.clone(),
                repeated: f.repeated,
                leaf,
                sub: None,
                idx: Vec::new(),
                counter: None,
                objects,
            };
            if let Some(p) = &f.sub {
                if objects {
                    if self.has_array || self.elem.end.is_some() || in_elem {
                        return Err(());
                    }
                    self.has_array = true;
                    let elem = self.elem;
                    pf.sub = Some(self.node(p, Some(elem), None, true)?);
                } else if f.repeated {
                    pf.sub = Some(self.node(p, None, None, in_elem)?);
                    for (k, t) in indexed {
                        let n = self.node(p, Some(t), None, in_elem)?;
                        resets.extend(n.resets.iter().map(|(s, _)| (*s, Slot::Missing)));
                        pf.idx.push((k, n));
                    }
                    if !pf.idx.is_empty() {
                        let n = if in_elem { &mut self.n_elem } else { &mut self.n_root };
                        pf.counter = Some(*n);
                        resets.push((*n, EMPTY_ARR));
                        *n += 1;
                    }
                } else {
                    let n = self.node(p, kid, None, in_elem)?;
                    resets.extend(n.resets.iter().cloned());
                    pf.sub = Some(n);
                }
            }
            if let Some(s) = leaf {
                match (f.repeated, is_msg) {
                    (true, _) => resets.push((s, EMPTY_ARR)),
                    (false, false) => resets.push((s, default_slot(&f.default).ok_or(())?)),
                    (false, true) => {}
                }
            }
            fields.push(pf);
        }
        let acts = fields.iter().map(Act::of).collect();
        Ok(PNode { by_number: by_number(&fields), fields, acts, resets })
    }
}

impl ProtoPlan {
    /// The plan of `plan`'s message type (the tree decoder's needed fields) for `want`.
    pub(crate) fn new(plan: &Plan, want: &Want) -> Option<Self> {
        let array = want.array.as_deref();
        if want.root.trie.end.is_some() || array.is_some_and(|a| a.contains('.')) {
            return None;
        }
        let mut c =
            Compile { elem: &want.elem.trie, n_root: want.root.len(), n_elem: want.elem.len(), has_array: false };
        let root = c.node(plan, Some(&want.root.trie), array, false).ok()?;
        let init = |n: usize, resets: &[(usize, Slot)]| {
            let mut v = vec![Slot::Missing; n];
            resets.iter().for_each(|(s, x)| v[*s] = *x);
            v
        };
        let root_init = init(c.n_root, &root.resets);
        let elem_node = root.fields.iter().find(|f| f.objects).and_then(|f| f.sub.as_ref());
        let elem_init = init(c.n_elem, elem_node.map_or(&[][..], |n| &n.resets));
        Some(Self { root, root_init, elem_init, has_array: c.has_array })
    }

    /// Decodes one message into `rows`; any error (or an array past the kept length that a path indexes) is an
    /// `Err`, and the message is then decoded through the tree.
    pub(crate) fn decode(&self, data: &[u8], rows: &mut Rows) -> Result<(), String> {
        rows.root.clear();
        rows.root.extend_from_slice(&self.root_init);
        rows.start(self.elem_init.len(), self.has_array);
        self.msg(&self.root, data, &mut rows.root, Some(&mut rows.elems), &mut rows.strs)
    }

    fn msg(
        &self,
        node: &PNode,
        data: &[u8],
        out: &mut [Slot],
        mut rows: Option<&mut Vec<Slot>>,
        strs: &mut Vec<String>,
    ) -> Result<(), String> {
        let mut w = Wire { b: data, i: 0 };
        // Singular message fields seen in this message: given again, one starts from its defaults (the
        // message's own start set every slot below to its default already).
        let mut seen = 0u64;
        while w.i < data.len() {
            let tag = w.varint()?;
            let (number, wire) = (u32::try_from(tag >> 3).map_err(|_| bad("field number"))?, tag & 7);
            let Some(k) = node.field(number) else {
                w.skip(wire)?;
                continue;
            };
            // The fast case: the same values and wire-type checks as `scalar_into` (a wrong wire type goes
            // on to the general branches, which report it).
            match (node.acts[k], wire) {
                (Act::Double(s), 1) => {
                    let b = w.bytes(8)?;
                    let x = f64::from_le_bytes(b.try_into().map_err(|_| bad("double"))?);
                    out[s as usize] = Slot::V(Scalar::F(x));
                    continue;
                }
                (Act::Varint(s, var), 0) => {
                    let x = w.varint()?;
                    out[s as usize] = Slot::V(match var {
                        Var::Int64 => Scalar::I(x as i64),
                        Var::Uint64 => Scalar::U(x),
                        Var::Int32 => Scalar::I(i64::from(x as i32)),
                        Var::Uint32 => Scalar::U(x & 0xffff_ffff),
                        Var::Bool => Scalar::Bool(x != 0),
                    });
                    continue;
                }
                _ => {}
            }
            let f = &node.fields[k];
            if let Some(sub) = &f.sub {
                if wire != 2 {
                    return Err(bad("wire type of a message field"));
                }
                let bytes = w.len_delimited()?;
                let again = k >= 64 || seen & (1 << k) != 0;
                if k < 64 {
                    seen |= 1 << k;
                }
                self.message_field(f, sub, bytes, (out, rows.as_deref_mut(), strs), again)?;
            } else if f.repeated && wire == 2 && !matches!(f.kind, Kind::String | Kind::Bytes) {
                let mut p = Wire { b: w.len_delimited()?, i: 0 };
                let wire_of = packed_wire(&f.kind);
                while p.i < p.b.len() {
                    let v = scalar(&f.kind, wire_of, &mut p)?;
                    if let Some(s) = f.leaf {
                        out[s].push_item(&v);
                    }
                }
            } else if let (Some(s), false) = (f.leaf, f.repeated) {
                scalar_into(&f.kind, wire, &mut w, &mut out[s], strs)?;
            } else {
                let v = scalar(&f.kind, wire, &mut w)?;
                match (f.leaf, f.repeated) {
                    (Some(s), true) => out[s].push_item(&v),
                    (Some(s), false) => out[s] = Slot::of_value(v, strs),
                    (None, _) => {}
                }
            }
        }
        Ok(())
    }

    /// A message field: `to` holds the slots, the object rows (message scope) and the strings.
    fn message_field(
        &self,
        f: &PField,
        sub: &PNode,
        bytes: &[u8],
        to: (&mut [Slot], Option<&mut Vec<Slot>>, &mut Vec<String>),
        again: bool,
    ) -> Result<(), String> {
        let (out, rows, strs) = to;
        if f.objects {
            let rows = rows.ok_or("object array outside the message scope")?;
            let start = rows.len();
            if start / self.elem_init.len().max(1) >= MAX_KEPT {
                return Err("object array longer than the kept length".into());
            }
            rows.extend_from_slice(&self.elem_init);
            return self.msg(sub, bytes, &mut rows[start..], None, strs);
        }
        if !f.repeated {
            if again {
                sub.resets.iter().for_each(|(s, x)| out[*s] = *x);
            }
            return self.msg(sub, bytes, out, None, strs);
        }
        if let Some(s) = f.leaf {
            out[s].push_item(&Value::Null);
        }
        let Some(c) = f.counter else { return self.msg(sub, bytes, out, None, strs) };
        let k = match &out[c] {
            Slot::Arr { n, .. } => *n,
            _ => 0,
        };
        out[c].push_item(&Value::Null);
        if k >= MAX_KEPT {
            return Err("indexed array longer than the kept length".into());
        }
        match f.idx.iter().find(|(i, _)| *i == k) {
            Some((_, n)) => {
                n.resets.iter().for_each(|(s, x)| out[*s] = *x);
                self.msg(n, bytes, out, None, strs)
            }
            None => self.msg(sub, bytes, out, None, strs),
        }
    }
}
