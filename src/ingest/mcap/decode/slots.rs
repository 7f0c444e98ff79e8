//! Decode plans: the fields a channel's mapping reads, compiled once per channel against its schema, so the CDR
//! and protobuf decoders write the needed leaves straight into a flat row of [`Slot`]s (one per dotted path)
//! instead of building a [`Value`] tree for the mapping to walk. The tree decoders stay the reference: a plan
//! reproduces exactly what a path lookup into the tree gives (a value, nothing, a structure, an array), and any
//! message a plan cannot decode (an error, an array past the kept length) is decoded again through the tree,
//! so errors are the tree's own.

use super::value::Value;

/// What a dotted path of a message holds, as a lookup into its decoded tree would give it. `Copy`, so a row
/// of slots starts from its defaults by one copy; strings live beside the rows ([`Rows::strs`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Slot {
    /// The path is not in the message (`Value::get` gives `None`).
    Missing,
    /// A scalar other than a string (or `Null`: an array longer than the kept length).
    V(Scalar),
    /// A string: its index in [`Rows::strs`] ([`NO_TEXT`]: the empty string of a protobuf default).
    S(u32),
    /// A structure (its fields have their own slots).
    Obj,
    /// An array of `n` items; `bytes`: every item so far is an integer 0..=255, `h` their FNV-1a hash.
    Arr { n: usize, h: u64, bytes: bool },
}

/// A scalar [`Value`] other than a string.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Scalar {
    Null,
    Bool(bool),
    I(i64),
    U(u64),
    F(f64),
}

impl Scalar {
    /// The number (flags as 0/1), as `foreign::number` of the value.
    pub(crate) fn number(self) -> Option<f64> {
        match self {
            Scalar::F(x) => Some(x),
            Scalar::I(x) => Some(x as f64),
            Scalar::U(x) => Some(x as f64),
            Scalar::Bool(b) => Some(f64::from(u8::from(b))),
            Scalar::Null => None,
        }
    }
}

/// The string index of the empty string no message gave (a protobuf default).
pub(crate) const NO_TEXT: u32 = u32::MAX;

/// The text of string slot `i`.
pub(crate) fn text(strs: &[String], i: u32) -> &str {
    strs.get(i as usize).map_or("", String::as_str)
}

/// FNV-1a offset basis: the hash of no bytes.
pub(crate) const FNV0: u64 = 0xcbf2_9ce4_8422_2325;

/// One byte into an FNV-1a hash.
#[inline]
pub(crate) fn fnv(h: u64, b: u8) -> u64 {
    (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
}

/// An empty array.
pub(crate) const EMPTY_ARR: Slot = Slot::Arr { n: 0, h: FNV0, bytes: true };

impl Slot {
    /// A decoded value as its slot: a string goes to `strs`, an array counts its items, a structure is `Obj`.
    pub(crate) fn of_value(v: Value, strs: &mut Vec<String>) -> Slot {
        match v {
            Value::Null => Slot::V(Scalar::Null),
            Value::Bool(b) => Slot::V(Scalar::Bool(b)),
            Value::I(x) => Slot::V(Scalar::I(x)),
            Value::U(x) => Slot::V(Scalar::U(x)),
            Value::F(x) => Slot::V(Scalar::F(x)),
            Value::Str(s) => {
                let i = u32::try_from(strs.len()).unwrap_or(NO_TEXT);
                strs.push(s);
                Slot::S(i)
            }
            Value::Arr(items) => {
                let mut s = EMPTY_ARR;
                items.iter().for_each(|x| s.push_item(x));
                s
            }
            Value::Obj(_) => Slot::Obj,
        }
    }

    /// Appends one item to an array slot (other slots become an empty array first).
    pub(crate) fn push_item(&mut self, item: &Value) {
        let b = match item {
            Value::U(x) => u8::try_from(*x).ok(),
            Value::I(x) => u8::try_from(*x).ok(),
            _ => None,
        };
        self.push_maybe_byte(b);
    }

    /// Appends one item that is the byte `b` (`None`: not an integer 0..=255).
    pub(crate) fn push_maybe_byte(&mut self, b: Option<u8>) {
        if !matches!(self, Slot::Arr { .. }) {
            *self = EMPTY_ARR;
        }
        if let Slot::Arr { n, h, bytes } = self {
            *n += 1;
            match b {
                Some(b) if *bytes => *h = fnv(*h, b),
                _ => *bytes = false,
            }
        }
    }

    /// The value a tree lookup would give, for a scalar other than a string; arrays longer than the kept length
    /// are `Null` there.
    pub(crate) fn scalar(&self) -> Option<Scalar> {
        match self {
            Slot::V(v) => Some(*v),
            Slot::Arr { n, .. } if *n > super::value::MAX_KEPT => Some(Scalar::Null),
            _ => None,
        }
    }

    /// Appends the bytes `b`, each an item: [`Self::push_maybe_byte`] of each, in one pass (a UUID's 16 bytes
    /// one call at a time were nearly 5 % of the instructions of an Autoware bag's read, callgrind 2026-12-20).
    pub(crate) fn push_bytes(&mut self, b: &[u8]) {
        if b.is_empty() {
            return;
        }
        if !matches!(self, Slot::Arr { .. }) {
            *self = EMPTY_ARR;
        }
        if let Slot::Arr { n, h, bytes } = self {
            *n += b.len();
            if *bytes {
                *h = b.iter().fold(*h, |h, &x| fnv(h, x));
            }
        }
    }

    /// For the `id` column: the array's bytes as one integer (FNV-1a, 63 bits), `None` when not all bytes.
    pub(crate) fn bytes_id(&self) -> Option<i64> {
        match self {
            Slot::Arr { n, h, bytes: true } if *n <= super::value::MAX_KEPT => Some((h & (i64::MAX as u64)) as i64),
            _ => None,
        }
    }
}

/// The dotted paths of one scope (a message, or an element of its object array) as a tree of parts; each path
/// ends at a node holding its slot index.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Trie {
    pub end: Option<usize>,
    pub kids: Vec<(String, Trie)>,
}

impl Trie {
    /// The node of part `name`.
    pub(crate) fn kid(&self, name: &str) -> Option<&Trie> {
        self.kids.iter().find(|(n, _)| n == name).map(|(_, t)| t)
    }

    fn insert(&mut self, parts: &[&str], slot: usize) {
        let Some((first, rest)) = parts.split_first() else {
            self.end = Some(slot);
            return;
        };
        let i = match self.kids.iter().position(|(n, _)| n == first) {
            Some(i) => i,
            None => {
                self.kids.push(((*first).to_string(), Trie::default()));
                self.kids.len() - 1
            }
        };
        self.kids[i].1.insert(rest, slot);
    }
}

/// The paths of one scope with their slot indexes (a path given twice has one slot).
#[derive(Debug, Clone, Default)]
pub(crate) struct Scope {
    paths: Vec<String>,
    pub trie: Trie,
}

impl Scope {
    /// The slot of dotted path `path` (added when new).
    pub(crate) fn add(&mut self, path: &str) -> usize {
        if let Some(i) = self.paths.iter().position(|p| p == path) {
            return i;
        }
        let parts: Vec<&str> = path.split('.').filter(|p| !p.is_empty()).collect();
        let i = self.paths.len();
        self.paths.push(path.to_string());
        self.trie.insert(&parts, i);
        i
    }

    /// Number of slots.
    pub(crate) fn len(&self) -> usize {
        self.paths.len()
    }
}

/// What a channel reads: the message's paths, and (targets) the object array's path with its elements' paths.
#[derive(Debug, Clone, Default)]
pub(crate) struct Want {
    pub root: Scope,
    pub array: Option<String>,
    pub elem: Scope,
}

/// One message decoded by a plan: its slots and, when it has the object array, one row of slots per object.
#[derive(Debug, Clone, Default)]
pub(crate) struct Rows {
    pub root: Vec<Slot>,
    /// `width` slots per object, flat.
    pub elems: Vec<Slot>,
    /// The strings the slots of this message hold ([`Slot::S`]).
    pub strs: Vec<String>,
    pub width: usize,
    /// The message has the object array (a field of the schema: always, maybe empty).
    pub had_array: bool,
}

impl Rows {
    /// Empties the rows for the next message (`width` slots per object).
    pub(crate) fn start(&mut self, width: usize, had_array: bool) {
        self.elems.clear();
        self.strs.clear();
        self.width = width;
        self.had_array = had_array;
    }

    /// Number of objects.
    pub(crate) fn n_objects(&self) -> usize {
        self.elems.len().checked_div(self.width).unwrap_or(0)
    }

    /// The slots of object `i`.
    pub(crate) fn object(&self, i: usize) -> &[Slot] {
        &self.elems[i * self.width..(i + 1) * self.width]
    }

    /// The slots of `want` looked up in a decoded tree, as the plans would have written them: each path by the
    /// lookup of `Value::get` (a structure's first field of the name, a numeric part indexing an array), the
    /// object array's elements one row each. So a message decoded by a tree decoder is read by the same
    /// mapping reader as a planned one (`foreign/slots.rs`). An array is counted up to [`super::value::MAX_KEPT`]
    /// items (longer ones read as an array of that length, their bytes all hashed): a tree lookup gives such an
    /// array as it is, where the tree decoders have already made it `Null`.
    pub(crate) fn fill_from_tree(&mut self, want: &Want, v: &Value) {
        let items = want.array.as_deref().and_then(|a| match v.get(a) {
            Some(Value::Arr(items)) => Some(items),
            _ => None,
        });
        self.start(want.elem.len(), items.is_some());
        self.root.clear();
        self.root.resize(want.root.len(), Slot::Missing);
        walk(&want.root.trie, v, &mut self.root, &mut self.strs);
        for item in items.into_iter().flatten() {
            let start = self.elems.len();
            self.elems.resize(start + self.width, Slot::Missing);
            walk(&want.elem.trie, item, &mut self.elems[start..], &mut self.strs);
        }
    }
}

/// Fills the slots of `trie`'s paths below `v` (paths not in the tree stay [`Slot::Missing`]).
fn walk(trie: &Trie, v: &Value, out: &mut [Slot], strs: &mut Vec<String>) {
    if let Some(i) = trie.end {
        out[i] = slot_of(v, strs);
    }
    for (name, kid) in &trie.kids {
        let child = match v {
            Value::Obj(fields) => fields.iter().find(|(n, _)| &**n == name.as_str()).map(|(_, x)| x),
            Value::Arr(items) => name.parse::<usize>().ok().and_then(|i| items.get(i)),
            _ => None,
        };
        if let Some(c) = child {
            walk(kid, c, out, strs);
        }
    }
}

/// The slot of a tree value ([`Slot::of_value`] without taking it apart).
fn slot_of(v: &Value, strs: &mut Vec<String>) -> Slot {
    match v {
        Value::Str(s) => {
            let i = u32::try_from(strs.len()).unwrap_or(NO_TEXT);
            strs.push(s.clone());
            Slot::S(i)
        }
        Value::Arr(items) => {
            let mut s = EMPTY_ARR;
            items.iter().for_each(|x| s.push_item(x));
            if let Slot::Arr { n, .. } = &mut s {
                *n = (*n).min(super::value::MAX_KEPT);
            }
            s
        }
        Value::Obj(_) => Slot::Obj,
        Value::Null => Slot::V(Scalar::Null),
        Value::Bool(b) => Slot::V(Scalar::Bool(*b)),
        Value::I(x) => Slot::V(Scalar::I(*x)),
        Value::U(x) => Slot::V(Scalar::U(*x)),
        Value::F(x) => Slot::V(Scalar::F(*x)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The bytes in one pass are the bytes one at a time, after any slot and any earlier items.
        #[test]
        fn push_bytes_equals_one_byte_at_a_time(
            before in prop::collection::vec(prop::option::of(any::<u8>()), 0..4),
            bytes in prop::collection::vec(any::<u8>(), 0..40),
            scalar_first in any::<bool>(),
        ) {
            let start = if scalar_first { Slot::V(Scalar::F(1.5)) } else { Slot::Missing };
            let (mut one, mut all) = (start, start);
            for b in &before {
                one.push_maybe_byte(*b);
                all.push_maybe_byte(*b);
            }
            bytes.iter().for_each(|&x| one.push_maybe_byte(Some(x)));
            all.push_bytes(&bytes);
            prop_assert_eq!(&all, &one);
            prop_assert_eq!(all.bytes_id(), one.bytes_id());
        }
    }
}
