//! CDR (XCDR1, as ROS 2 writes it) into a [`Value`] tree by a [`MsgSet`]: a 4-byte encapsulation header
//! (`00 00` big-endian, `00 01` little-endian, then two option bytes), each primitive aligned to its size
//! relative to the end of the header, strings as a `uint32` length (with the NUL) and the bytes, sequences as a
//! `uint32` count and the elements. A length larger than the bytes left is an error before any allocation;
//! nesting deeper than [`MAX_DEPTH`] is an error.

pub(crate) mod plan;
#[cfg(test)]
mod plan_tests;
pub(crate) mod ros2idl;
pub(crate) mod ros2msg;

use self::ros2msg::{Arity, Elem, MsgSet, Prim};
use crate::ingest::mcap::decode::value::{MAX_DEPTH, MAX_KEPT, Need, Value};

pub(crate) struct Reader<'a> {
    b: &'a [u8],
    /// Values still allowed: a type of only `T[0]` fields takes no bytes, so the bytes alone do not bound the
    /// work of a hostile schema (`A[1000000]` of such a type).
    budget: usize,
    /// Position relative to the end of the encapsulation header.
    pos: usize,
    le: bool,
}

/// The unsigned integer in `b` (1, 2, 4 or 8 bytes) in the message's byte order, read at its width: copying a
/// variable number of bytes into a zeroed word and loading that word stalls store forwarding (measured at a fifth
/// of the Autoware profile).
#[inline]
fn word(b: &[u8], le: bool) -> u64 {
    match *b {
        [x] => u64::from(x),
        [a, b] => u64::from(if le { u16::from_le_bytes([a, b]) } else { u16::from_be_bytes([a, b]) }),
        [a, b, c, d] => u64::from(if le { u32::from_le_bytes([a, b, c, d]) } else { u32::from_be_bytes([a, b, c, d]) }),
        // Eight bytes (no primitive has another size).
        _ => match <[u8; 8]>::try_from(b) {
            Ok(w) if le => u64::from_le_bytes(w),
            Ok(w) => u64::from_be_bytes(w),
            Err(_) => 0,
        },
    }
}

/// The primitive `p` in its bytes `b` (its size) as a slot's scalar.
#[inline]
pub(crate) fn scalar(p: Prim, b: &[u8], le: bool) -> super::slots::Scalar {
    use super::slots::Scalar;
    let x = word(b, le);
    match p {
        Prim::Bool => Scalar::Bool(x != 0),
        Prim::U8 | Prim::U16 | Prim::U32 | Prim::U64 => Scalar::U(x),
        Prim::I8 => Scalar::I(i64::from(x as u8 as i8)),
        Prim::I16 => Scalar::I(i64::from(x as u16 as i16)),
        Prim::I32 => Scalar::I(i64::from(x as u32 as i32)),
        Prim::I64 => Scalar::I(x as i64),
        Prim::F32 => Scalar::F(f64::from(f32::from_bits(x as u32))),
        Prim::F64 => Scalar::F(f64::from_bits(x)),
    }
}

/// `pos` rounded up to a multiple of `align`. CDR alignments are 1, 2, 4 or 8: a mask, where `next_multiple_of`
/// divides (a division per read is a sixth of the skipping, by a profile of the Autoware read). `pos` is at most the message
/// length, so adding `align - 1` does not overflow.
#[inline]
fn align_up(pos: usize, align: usize) -> usize {
    if align.is_power_of_two() { (pos + (align - 1)) & !(align - 1) } else { pos.next_multiple_of(align.max(1)) }
}

/// `pos` aligned to `align` (a power of two) and advanced by `n`; `None` on overflow.
#[inline]
pub(crate) fn step(pos: usize, align: usize, n: usize) -> Option<usize> {
    let m = align.max(1) - 1;
    pos.checked_add(m).map(|p| p & !m).and_then(|p| p.checked_add(n))
}

/// The length of a run of `(alignment, size)` steps for each start position modulo 8 (every alignment divides
/// 8, so the padding depends on that alone); a length that overflows is `usize::MAX`, which no message holds.
pub(crate) fn run_lengths(ops: &[(usize, usize)]) -> [usize; 8] {
    std::array::from_fn(|r| {
        let mut pos = Some(r);
        for &(a, n) in ops {
            pos = pos.and_then(|p| step(p, a, n));
        }
        pos.map_or(usize::MAX, |p| p - r)
    })
}

impl<'a> Reader<'a> {
    pub(crate) fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], String> {
        let start = align_up(self.pos, align);
        let end = start
            .checked_add(n)
            .filter(|&e| e <= self.b.len())
            .ok_or_else(|| format!("message too short: needs {} bytes at offset {start}, has {}", n, self.b.len()))?;
        self.pos = end;
        Ok(&self.b[start..end])
    }

    fn left(&self) -> usize {
        self.b.len().saturating_sub(self.pos)
    }

    fn arr<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let s = self.take(N, N)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        if !self.le {
            a.reverse();
        }
        Ok(a)
    }

    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.arr::<4>()?))
    }

    pub(crate) fn prim(&mut self, p: Prim) -> Result<Value, String> {
        Ok(match p {
            Prim::Bool => Value::Bool(self.arr::<1>()?[0] != 0),
            Prim::U8 => Value::U(u64::from(self.arr::<1>()?[0])),
            Prim::I8 => Value::I(i64::from(i8::from_le_bytes(self.arr::<1>()?))),
            Prim::I16 => Value::I(i64::from(i16::from_le_bytes(self.arr::<2>()?))),
            Prim::U16 => Value::U(u64::from(u16::from_le_bytes(self.arr::<2>()?))),
            Prim::I32 => Value::I(i64::from(i32::from_le_bytes(self.arr::<4>()?))),
            Prim::U32 => Value::U(u64::from(u32::from_le_bytes(self.arr::<4>()?))),
            Prim::I64 => Value::I(i64::from_le_bytes(self.arr::<8>()?)),
            Prim::U64 => Value::U(u64::from_le_bytes(self.arr::<8>()?)),
            Prim::F32 => Value::F(f64::from(f32::from_le_bytes(self.arr::<4>()?))),
            Prim::F64 => Value::F(f64::from_le_bytes(self.arr::<8>()?)),
        })
    }

    pub(crate) fn string(&mut self) -> Result<Value, String> {
        let n = self.u32()? as usize;
        let s = self.take(n, 1)?;
        let s = s.strip_suffix(&[0]).unwrap_or(s);
        Ok(Value::Str(String::from_utf8_lossy(s).into_owned()))
    }

    /// One element; `need = None` reads past it (checked, no value).
    pub(crate) fn elem(&mut self, set: &MsgSet, e: &Elem, depth: usize, need: Option<&Plan>) -> Result<Value, String> {
        self.spend()?;
        match (e, need) {
            (Elem::Prim(p), Some(_)) => self.prim(*p),
            (Elem::Prim(p), None) => self.take(p.size(), p.size()).map(|_| Value::Null),
            (Elem::Str, Some(_)) => self.string(),
            (Elem::Str, None) => {
                let n = self.u32()? as usize;
                self.take(n, 1).map(|_| Value::Null)
            }
            (Elem::Msg(k), _) => self.msg(set, *k, depth + 1, need),
        }
    }

    /// `n` elements; more than [`MAX_KEPT`], or not needed, are read past (checked, not kept) and give `Null`.
    pub(crate) fn array(
        &mut self,
        set: &MsgSet,
        e: &Elem,
        n: usize,
        depth: usize,
        need: Option<&Plan>,
    ) -> Result<Value, String> {
        if n <= MAX_KEPT && need.is_some() {
            let mut items = Vec::with_capacity(n);
            for _ in 0..n {
                items.push(self.elem(set, e, depth, need)?);
            }
            return Ok(Value::Arr(items));
        }
        if let Elem::Prim(p) = e {
            self.take(n.saturating_mul(p.size()), p.size())?;
        } else {
            for _ in 0..n {
                self.elem(set, e, depth, None)?;
            }
        }
        Ok(Value::Null)
    }

    /// The element count of an array field: its fixed size, or a sequence's `uint32` length (checked against the
    /// bytes left).
    pub(crate) fn count(&mut self, f: &self::ros2msg::Field) -> Result<usize, String> {
        if let Arity::Fixed(n) = f.arity {
            return Ok(n);
        }
        let n = self.u32()? as usize;
        let min = match f.elem {
            Elem::Prim(p) => p.size(),
            Elem::Str => 4,
            Elem::Msg(_) => 1,
        };
        if n.saturating_mul(min) > self.left() {
            return Err(format!(
                "field `{}`: sequence of {n} elements is longer than the {} bytes left",
                f.name,
                self.left()
            ));
        }
        Ok(n)
    }

    /// Reads past a run of fixed-size items: `(alignment, size)` each, costing `cost` of the budget. The same
    /// positions as taking them one by one; fails exactly when one of those takes (or the budget) would.
    pub(crate) fn skip_fixed(&mut self, ops: &[(usize, usize)], cost: usize) -> Result<(), String> {
        self.budget = self.budget.checked_sub(cost).ok_or("message has more values than its bytes can hold")?;
        let mut pos = self.pos;
        for &(a, n) in ops {
            pos = step(pos, a, n).ok_or("message too short")?;
        }
        if pos > self.b.len() {
            return Err("message too short".into());
        }
        self.pos = pos;
        Ok(())
    }

    /// [`Self::skip_fixed`] of a run whose total length for each start position modulo 8 is `len`
    /// ([`run_lengths`]): one addition instead of a step per item. The same position, fails exactly when
    /// `skip_fixed` would (too short, or the budget).
    #[inline]
    pub(crate) fn skip_run(&mut self, len: &[usize; 8], cost: usize) -> Result<(), String> {
        self.budget = self.budget.checked_sub(cost).ok_or("message has more values than its bytes can hold")?;
        let pos = self.pos.checked_add(len[self.pos % 8]).filter(|&p| p <= self.b.len()).ok_or("message too short")?;
        self.pos = pos;
        Ok(())
    }

    /// Reads past a string (its `uint32` length, then the bytes), as the tree decoder reads past one.
    pub(crate) fn skip_string(&mut self) -> Result<(), String> {
        self.spend()?;
        self.skip_string_unspent()
    }

    /// [`Self::skip_string`] without its unit of the budget (the caller spent it).
    pub(crate) fn skip_string_unspent(&mut self) -> Result<(), String> {
        let n = self.u32()? as usize;
        self.take(n, 1).map(drop)
    }

    /// `n` bytes as `n` one-byte elements, each costing one of the budget.
    pub(crate) fn bytes_n(&mut self, n: usize) -> Result<&'a [u8], String> {
        self.budget = self.budget.checked_sub(n).ok_or("message has more values than its bytes can hold")?;
        self.take(n, 1)
    }

    /// Reads one needed primitive into `out` (no intermediate value).
    #[inline]
    pub(crate) fn prim_into(&mut self, p: Prim, out: &mut super::slots::Slot) -> Result<(), String> {
        use super::slots::Slot;
        let n = p.size();
        let start = align_up(self.pos, n);
        let b = self.b.get(start..start + n).ok_or("message too short")?;
        self.pos = start + n;
        *out = Slot::V(scalar(p, b, self.le));
        Ok(())
    }

    /// The bytes of a run of fixed-size reads whose length from each start position modulo 8 is `len`,
    /// costing `cost` of the value budget, and the start position modulo 8 (the run's offsets depend on it);
    /// the cursor moves past them. The same checks as the reads one by one: the budget only decreases and the
    /// position only grows, so they fail one by one exactly when they fail together.
    pub(crate) fn run(&mut self, len: &[usize; 8], cost: usize) -> Result<(&'a [u8], usize), String> {
        self.budget = self.budget.checked_sub(cost).ok_or("message has more values than its bytes can hold")?;
        let phase = self.pos % 8;
        let end = self.pos.checked_add(len[phase]).filter(|&p| p <= self.b.len()).ok_or("message too short")?;
        let b = &self.b[self.pos..end];
        self.pos = end;
        Ok((b, phase))
    }

    /// Whether the message is little-endian.
    pub(crate) fn little_endian(&self) -> bool {
        self.le
    }

    /// Consumes one unit of the value budget.
    #[inline]
    pub(crate) fn spend(&mut self) -> Result<(), String> {
        self.budget = self.budget.checked_sub(1).ok_or("message has more values than its bytes can hold")?;
        Ok(())
    }

    /// Message type `k`; with `need = None` it is read past and gives `Null`.
    pub(crate) fn msg(&mut self, set: &MsgSet, k: usize, depth: usize, need: Option<&Plan>) -> Result<Value, String> {
        if depth > MAX_DEPTH {
            return Err(format!("message types nested deeper than {MAX_DEPTH}"));
        }
        let t = set.types.get(k).ok_or("unknown message type")?;
        if t.fields.is_empty() {
            // An empty ROS 2 message is serialized as one byte (`structure_needs_at_least_one_member`).
            self.take(1, 1)?;
            return Ok(Value::Obj(Vec::new()));
        }
        let mut fields = Vec::with_capacity(if need.is_some() { t.fields.len() } else { 0 });
        for (i, f) in t.fields.iter().enumerate() {
            let sub = need.and_then(|p| p.field(i));
            let v = match f.arity {
                Arity::One => self.elem(set, &f.elem, depth, sub)?,
                Arity::Fixed(_) | Arity::Seq => {
                    let n = self.count(f)?;
                    self.array(set, &f.elem, n, depth, sub)?
                }
            };
            if sub.is_some() {
                fields.push((f.name.clone(), v));
            }
        }
        Ok(if need.is_some() { Value::Obj(fields) } else { Value::Null })
    }
}

/// Which fields of a message type are read, by field index, compiled once per channel from a [`Need`] (no
/// name lookups per message).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Plan {
    /// Everything below.
    All,
    /// Per field of the type: read with this plan, or read past (`None`).
    Fields(Vec<Option<Plan>>),
}

/// The plan that reads everything.
static ALL: Plan = Plan::All;

impl Plan {
    /// The plan of the root type of `set` for `need`.
    pub(crate) fn new(set: &MsgSet, need: &Need) -> Self {
        Self::of(set, 0, need, 0)
    }

    fn of(set: &MsgSet, k: usize, need: &Need, depth: usize) -> Self {
        let Some(t) = set.types.get(k).filter(|_| !need.is_all() && depth <= MAX_DEPTH) else { return Plan::All };
        let fields = t
            .fields
            .iter()
            .map(|f| {
                need.child(&f.name).map(|sub| match f.elem {
                    Elem::Msg(j) => Self::of(set, j, sub, depth + 1),
                    _ => Plan::All,
                })
            })
            .collect();
        Plan::Fields(fields)
    }

    pub(crate) fn field(&self, i: usize) -> Option<&Plan> {
        match self {
            Plan::All => Some(&ALL),
            Plan::Fields(f) => f.get(i).and_then(Option::as_ref),
        }
    }
}

/// Decodes one CDR message of the root type of `set`: the fields `plan` reads as values, the others read past
/// (their lengths still checked against the bytes).
pub(crate) fn decode(set: &MsgSet, data: &[u8], plan: &Plan) -> Result<Value, String> {
    reader(data)?.msg(set, 0, 0, Some(plan))
}

/// A reader after the encapsulation header of `data` (its byte order, the value budget of its size).
pub(crate) fn reader(data: &[u8]) -> Result<Reader<'_>, String> {
    let (head, body) = data.split_at_checked(4).ok_or("message shorter than the 4-byte CDR header")?;
    let le = match head[..2] {
        [0, 0] => false,
        [0, 1] => true,
        [a, b] => return Err(format!("CDR encapsulation {a:02x} {b:02x} is not supported (00 00 or 00 01)")),
        _ => return Err("bad CDR header".into()),
    };
    let budget = body.len().saturating_add(1).saturating_mul(8);
    Ok(Reader { b: body, budget, pos: 0, le })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn decode_all(set: &MsgSet, data: &[u8]) -> Result<Value, String> {
        decode(set, data, &Plan::new(set, &Need::everything()))
    }

    #[test]
    fn reads_only_the_needed_fields_and_still_checks_the_rest() {
        let mut need = Need::default();
        need.add("d.0.x");
        need.add("a");
        let need = Plan::new(&set(), &need);
        assert!(matches!(&need, Plan::Fields(f) if f.len() == 5 && f[1].is_none()), "{need:?}");
        let v = decode(&set(), &bytes(true), &need).unwrap();
        assert_eq!(
            v,
            Value::Obj(vec![("a".into(), Value::U(7)), ("d".into(), Value::Arr(vec![v.get("d.0").unwrap().clone()]))])
        );
        assert_eq!(v.get("d.0.x"), Some(&Value::I(9)));
        assert_eq!((v.get("b"), v.get("s")), (None, None));
        let b = bytes(true);
        // A string length past the end is still an error when the string is not needed.
        let mut bad = b.clone();
        bad[20..24].copy_from_slice(&1000u32.to_le_bytes());
        assert!(decode(&set(), &bad, &need).unwrap_err().contains("too short"));
        assert!(decode(&set(), &b[..b.len() - 1], &need).is_err());
    }

    fn set() -> MsgSet {
        MsgSet::parse("p/A", "uint8 a\nfloat64 b\nstring s\nint16[2] c\nB[] d\n===\nMSG: p/B\nint32 x\n").unwrap()
    }

    /// Little- or big-endian bytes of the message {a: 7, b: 1.5, s: "hi", c: [-1, 2], d: [{x: 9}]}.
    fn bytes(le: bool) -> Vec<u8> {
        let mut v = vec![0, u8::from(le), 0, 0];
        let w = |v: &mut Vec<u8>, b: &[u8]| {
            let mut b = b.to_vec();
            if !le {
                b.reverse();
            }
            v.extend_from_slice(&b);
        };
        v.push(7);
        v.extend_from_slice(&[0; 7]); // align 8 (relative to after the header)
        w(&mut v, &1.5f64.to_le_bytes());
        w(&mut v, &3u32.to_le_bytes());
        v.extend_from_slice(b"hi\0");
        v.push(0); // align 2
        w(&mut v, &(-1i16).to_le_bytes());
        w(&mut v, &2i16.to_le_bytes());
        // Offset 28: already aligned for the sequence length.
        w(&mut v, &1u32.to_le_bytes());
        w(&mut v, &9i32.to_le_bytes());
        v
    }

    #[test]
    fn decodes_both_endiannesses() {
        for le in [true, false] {
            let v = decode_all(&set(), &bytes(le)).unwrap();
            assert_eq!(v.get("a"), Some(&Value::U(7)));
            assert_eq!(v.get("b"), Some(&Value::F(1.5)));
            assert_eq!(v.get("s"), Some(&Value::Str("hi".into())));
            assert_eq!(v.get("c.0"), Some(&Value::I(-1)));
            assert_eq!(v.get("d.0.x"), Some(&Value::I(9)));
        }
    }

    #[test]
    fn runs_by_phase_and_masked_alignment_equal_the_steps_one_by_one() {
        // Random runs of (alignment, size) steps from every start: the phase table, the masked skip and
        // `next_multiple_of` one step at a time land on the same position and fail together.
        let mut rng = crate::ingest::test_util::xorshift(0x2545_f491_4f6c_dd1d);
        let mut next = |m: u64| rng() % m;
        let body = vec![0u8; 200];
        for _ in 0..500 {
            let ops: Vec<(usize, usize)> = (0..1 + next(12))
                .map(|_| {
                    let a = 1usize << next(4);
                    (a, a * next(5) as usize)
                })
                .collect();
            let len = run_lengths(&ops);
            for start in 0..body.len() {
                let mut want = Some(start);
                for &(a, n) in &ops {
                    want = want.map(|p| p.next_multiple_of(a) + n).filter(|&p| p <= body.len());
                }
                let mut r = Reader { b: &body, budget: 1000, pos: start, le: true };
                let got = r.skip_run(&len, 0).ok().map(|()| r.pos);
                let mut r2 = Reader { b: &body, budget: 1000, pos: start, le: true };
                let stepped = r2.skip_fixed(&ops, 0).ok().map(|()| r2.pos);
                assert_eq!(got, want, "{ops:?} from {start}");
                assert_eq!(stepped, want, "{ops:?} from {start}");
            }
        }
        assert_eq!(run_lengths(&[(8, usize::MAX)])[1], usize::MAX);
        for (pos, a) in [(0, 1), (5, 1), (5, 2), (5, 4), (5, 8), (8, 8), (9, 8), (3, 0)] {
            assert_eq!(align_up(pos, a), pos.next_multiple_of(a.max(1)), "{pos} {a}");
        }
    }

    #[test]
    fn words_of_each_width_in_both_byte_orders() {
        let b = [0x01u8, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08];
        for n in [1usize, 2, 4, 8] {
            let mut le = [0u8; 8];
            le[..n].copy_from_slice(&b[..n]);
            let mut be = [0u8; 8];
            be[..n].copy_from_slice(&b[..n]);
            be[..n].reverse();
            assert_eq!(word(&b[..n], true), u64::from_le_bytes(le), "{n} le");
            assert_eq!(word(&b[..n], false), u64::from_le_bytes(be), "{n} be");
        }
    }

    #[test]
    fn short_hostile_and_foreign_messages_are_errors() {
        let b = bytes(true);
        for cut in [0, 3, 5, 12, b.len() - 1] {
            assert!(decode_all(&set(), &b[..cut]).is_err(), "cut {cut}");
        }
        let mut huge = b.clone();
        let at = huge.len() - 8;
        huge[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = decode_all(&set(), &huge).unwrap_err();
        assert!(e.contains("longer than"), "{e}");
        let mut pl = b;
        pl[1] = 3;
        assert!(decode_all(&set(), &pl).unwrap_err().contains("not supported"));
        let img = MsgSet::parse("p/I", "uint8[] data\nfloat64 x\n").unwrap();
        let mut msg = vec![0, 1, 0, 0];
        msg.extend_from_slice(&100_000u32.to_le_bytes());
        msg.resize(msg.len() + 100_000, 7);
        msg.resize(msg.len().next_multiple_of(8) + 4, 0); // align the f64 (offsets count from after the header)
        msg.extend_from_slice(&2.5f64.to_le_bytes());
        let v = decode_all(&img, &msg).unwrap();
        assert_eq!((v.get("data"), v.get("x")), (Some(&Value::Null), Some(&Value::F(2.5))));
        let deep = MsgSet::parse("p/R", "R[] r\n").unwrap();
        let mut msg = vec![0, 1, 0, 0];
        for _ in 0..40 {
            msg.extend_from_slice(&1u32.to_le_bytes());
        }
        assert!(decode_all(&deep, &msg).unwrap_err().contains("deeper"));
        let empty =
            MsgSet::parse("p/R", "B[1000000] b\n===\nMSG: p/B\nC[1000000] c\n===\nMSG: p/C\nfloat64[0] x\n").unwrap();
        assert!(decode_all(&empty, &[0, 1, 0, 0]).unwrap_err().contains("more values"));
    }
}
