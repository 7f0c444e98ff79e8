//! CDR by a decode plan ([`crate::ingest::mcap::decode::slots`]): the walk of [`crate::ingest::mcap::decode::cdr`]'s tree decoder over the same fields (the
//! same [`Plan`] of needed fields, so the same reads, alignment, length checks and value budget), but the
//! needed leaves go straight into their slots and nothing else is kept: no tree, no names, no allocation
//! except for strings that are read. The object array's elements each get a row of slots. Consecutive fields
//! of a fixed size — nested structures of them included — are compiled into one [`Run`]: their bytes taken at
//! once, each needed leaf read at its offset (tests: `plan_cdr_tests.rs`, `src/ingest/mcap/foreign/plan_tests.rs`).

use super::ros2msg::{Arity, Elem, Field, MsgSet, Prim};
use crate::ingest::mcap::decode::cdr::{Plan, Reader, scalar, step};
use crate::ingest::mcap::decode::slots::{EMPTY_ARR, Rows, Slot, Trie, Want};
use crate::ingest::mcap::decode::value::{MAX_DEPTH, MAX_KEPT};

/// A message type's fields as read by a plan.
#[derive(Debug, Clone)]
struct TNode {
    k: usize,
    /// The slot of a path ending at this structure.
    obj: Option<usize>,
    /// `(field index, node)` in field order; consecutive fixed-size skips are merged into one.
    fields: Vec<(usize, FNode)>,
}

#[derive(Debug, Clone)]
enum ENode {
    Prim(Prim, Option<usize>),
    Str(Option<usize>),
    Msg(TNode),
}

#[derive(Debug, Clone)]
enum FNode {
    /// Not needed: read past.
    Skip,
    /// Not needed and of a fixed size: read past by `(alignment, size)` steps costing `cost` of the budget; the
    /// third field is their total length for each start position modulo 8 (filled by [`merge`]).
    SkipFixed(Vec<(usize, usize)>, usize, [usize; 8]),
    One(ENode),
    /// An array; `leaf`: the slot of a path ending at it; `objects`: the elements are the object array's.
    Many {
        each: ENode,
        leaf: Option<usize>,
        objects: bool,
    },
    /// Consecutive fields of a fixed size, nested structures included (see [`Run`]).
    Run(Box<Run>),
}

/// Consecutive fields whose reads all have a fixed size — needed primitives, fixed byte arrays (a UUID),
/// structures of such fields, fixed-size skips — as one read: their bytes are taken at once (their length
/// depends only on the start position modulo 8) and every needed leaf read at its offset for that start,
/// instead of one call per structure and field (a third of an Autoware bag's decoding was that walk,
/// callgrind 2026-12-20). The same bytes, values, budget and errors as the walk.
#[derive(Debug, Clone, Default)]
struct Run {
    /// The `(alignment, size)` steps of the fields, in order.
    ops: Vec<(usize, usize)>,
    /// Their cost in the value budget.
    cost: usize,
    /// The needed leaves: the index of their step in `ops`, and what goes to which slot.
    reads: Vec<(usize, RunRead)>,
    /// The slots of paths ending at a structure inside.
    objs: Vec<usize>,
    /// The run's length for each start position modulo 8.
    len: [usize; 8],
    /// For each start position modulo 8: the leaves' byte offsets from the start.
    at: [Vec<(usize, RunRead)>; 8],
}

#[derive(Debug, Clone, Copy)]
enum RunRead {
    /// A primitive into slot `.1`.
    Prim(Prim, usize),
    /// `.0` bytes into slot `.1`, as an array of bytes.
    Bytes(usize, usize),
}

/// At most this many steps in one [`Run`] (a bound on the plan's size for a hostile schema).
const MAX_RUN_STEPS: usize = 4096;

impl Run {
    /// Appends field node `node` (of type field `tf`, in a structure at `depth`) when its reads have a fixed
    /// size; `false` when they do not (the run is then incomplete and not used).
    fn piece(&mut self, set: &MsgSet, tf: &Field, node: &FNode, depth: usize) -> bool {
        let ok = match node {
            FNode::SkipFixed(ops, cost, _) => {
                self.ops.extend_from_slice(ops);
                self.spend(*cost)
            }
            FNode::Run(r) => {
                let base = self.ops.len();
                self.ops.extend_from_slice(&r.ops);
                self.reads.extend(r.reads.iter().map(|&(j, rd)| (base + j, rd)));
                self.objs.extend_from_slice(&r.objs);
                self.spend(r.cost)
            }
            // As the walk: one unit of the budget for the field, then the element.
            FNode::One(ENode::Prim(p, slot)) => {
                if let Some(s) = slot {
                    self.reads.push((self.ops.len(), RunRead::Prim(*p, *s)));
                }
                self.ops.push((p.size(), p.size()));
                self.spend(1)
            }
            FNode::One(ENode::Msg(m)) => self.spend(1) && self.msg(set, m, depth + 1),
            FNode::Many { each: ENode::Prim(Prim::U8, None), leaf, objects: false } => match tf.arity {
                Arity::Fixed(n) if n <= MAX_KEPT => {
                    if let Some(s) = leaf {
                        self.reads.push((self.ops.len(), RunRead::Bytes(n, *s)));
                    }
                    self.ops.push((1, n));
                    self.spend(n)
                }
                _ => false,
            },
            _ => false,
        };
        ok && self.ops.len() <= MAX_RUN_STEPS
    }

    /// A structure read by the walk's [`Walk::msg`] at `depth`: its slot, then its fields (an empty type is
    /// one byte).
    fn msg(&mut self, set: &MsgSet, m: &TNode, depth: usize) -> bool {
        let Some(t) = set.types.get(m.k).filter(|_| depth <= MAX_DEPTH) else { return false };
        if let Some(s) = m.obj {
            self.objs.push(s);
        }
        if t.fields.is_empty() {
            self.ops.push((1, 1));
            return true;
        }
        m.fields.iter().all(|(i, f)| t.fields.get(*i).is_some_and(|tf| self.piece(set, tf, f, depth)))
    }

    fn spend(&mut self, cost: usize) -> bool {
        self.cost.checked_add(cost).map(|c| self.cost = c).is_some()
    }

    /// The lengths and offsets for each start position modulo 8; `None` if a length overflows.
    fn finish(mut self) -> Option<Self> {
        for r in 0..8 {
            let mut pos = r;
            let mut starts = Vec::with_capacity(self.ops.len());
            for &(a, n) in &self.ops {
                let end = step(pos, a, n)?;
                starts.push(end - n - r);
                pos = end;
            }
            self.len[r] = pos - r;
            self.at[r] = self.reads.iter().map(|&(j, rd)| (starts[j], rd)).collect();
        }
        Some(self)
    }
}

/// The field nodes of type `k` at `depth` with each stretch of consecutive fixed-size fields as one [`Run`]
/// (a lone fixed-size skip stays as it is: it is one step already).
fn runs(set: &MsgSet, k: usize, fields: Vec<(usize, FNode)>, depth: usize) -> Vec<(usize, FNode)> {
    let Some(t) = set.types.get(k) else { return fields };
    let fixed = |i: usize, f: &FNode| t.fields.get(i).is_some_and(|tf| Run::default().piece(set, tf, f, depth));
    let mut out = Vec::with_capacity(fields.len());
    let mut stretch: Vec<(usize, FNode)> = Vec::new();
    let flush = |stretch: &mut Vec<(usize, FNode)>, out: &mut Vec<(usize, FNode)>| {
        let worth = stretch.len() > 1 || stretch.iter().any(|(_, f)| !matches!(f, FNode::SkipFixed(..)));
        let mut run = Run::default();
        let built =
            worth && stretch.iter().all(|(i, f)| t.fields.get(*i).is_some_and(|tf| run.piece(set, tf, f, depth)));
        match (built, stretch.first()) {
            (true, Some(&(i, _))) => match run.finish() {
                Some(run) => {
                    out.push((i, FNode::Run(Box::new(run))));
                    stretch.clear();
                }
                None => out.append(stretch),
            },
            _ => out.append(stretch),
        }
    };
    for (i, f) in fields {
        if fixed(i, &f) {
            stretch.push((i, f));
        } else {
            flush(&mut stretch, &mut out);
            out.push((i, f));
        }
    }
    flush(&mut stretch, &mut out);
    out
}

/// The decode plan of one CDR channel.
#[derive(Debug, Clone)]
pub(crate) struct CdrPlan {
    root: TNode,
    n_root: usize,
    width: usize,
    has_array: bool,
}

/// Why a plan cannot be made (the channel then decodes through the tree).
type Unplanned = ();

struct Compile<'a> {
    set: &'a MsgSet,
    elem: &'a Trie,
    has_array: bool,
}

impl Compile<'_> {
    /// The node of type `k` read by `plan`, with the slots of `trie`; `array`: the object array's path parts
    /// left below this type.
    fn node(
        &mut self,
        k: usize,
        plan: &Plan,
        trie: Option<&Trie>,
        array: Option<&[String]>,
        depth: usize,
    ) -> Result<TNode, Unplanned> {
        let t = self.set.types.get(k).ok_or(())?;
        let mut fields = Vec::with_capacity(t.fields.len());
        for (i, f) in t.fields.iter().enumerate() {
            if t.fields[..i].iter().any(|g| g.name == f.name) {
                return Err(());
            }
            let Some(sub) = plan.field(i) else {
                let mut ops = Vec::new();
                let node = match fixed_skip(self.set, &f.elem, f.arity, depth, &mut ops) {
                    Some(cost) if ops.len() <= 64 => FNode::SkipFixed(ops, cost, [0; 8]),
                    _ => FNode::Skip,
                };
                fields.push(node);
                continue;
            };
            let kid = trie.and_then(|t| t.kid(&f.name));
            let rest = array.and_then(|a| a.split_first()).filter(|(first, _)| **first == *f.name).map(|(_, r)| r);
            let node = match f.arity {
                Arity::One => {
                    let below = rest.filter(|r| !r.is_empty());
                    FNode::One(self.elem(&f.elem, sub, kid, below, depth)?)
                }
                Arity::Fixed(_) | Arity::Seq => {
                    if kid.is_some_and(|t| t.kids.iter().any(|(n, _)| n.parse::<usize>().is_ok())) {
                        return Err(());
                    }
                    if rest.is_some_and(|r| !r.is_empty()) {
                        return Err(());
                    }
                    let objects = rest.is_some() && matches!(f.elem, Elem::Msg(_));
                    if objects {
                        if kid.is_some() || self.elem.end.is_some() || self.has_array {
                            return Err(());
                        }
                        self.has_array = true;
                    }
                    let each = match (&f.elem, objects) {
                        (Elem::Msg(j), true) => {
                            let elem = self.elem;
                            ENode::Msg(self.node(*j, sub, Some(elem), None, depth + 1)?)
                        }
                        (e, _) => self.elem(e, sub, None, None, depth)?,
                    };
                    FNode::Many { each, leaf: kid.and_then(|t| t.end), objects }
                }
            };
            fields.push(node);
        }
        Ok(TNode { k, obj: trie.and_then(|t| t.end), fields: runs(self.set, k, merge(fields), depth) })
    }

    fn elem(
        &mut self,
        e: &Elem,
        plan: &Plan,
        trie: Option<&Trie>,
        array: Option<&[String]>,
        depth: usize,
    ) -> Result<ENode, Unplanned> {
        let end = trie.and_then(|t| t.end);
        Ok(match e {
            Elem::Prim(p) => ENode::Prim(*p, end),
            Elem::Str => ENode::Str(end),
            Elem::Msg(j) => ENode::Msg(self.node(*j, plan, trie, array, depth + 1)?),
        })
    }
}

/// The reads of an unneeded field of a fixed size (no strings, no sequences) as `(alignment, size)` steps
/// appended to `ops`, in the order the tree decoder takes them; returns their cost in the value budget, `None`
/// for a field of variable size (or nested deeper than the decoder allows from `depth`).
fn fixed_skip(set: &MsgSet, e: &Elem, arity: Arity, depth: usize, ops: &mut Vec<(usize, usize)>) -> Option<usize> {
    match (arity, e) {
        (Arity::Seq, _) | (_, Elem::Str) => None,
        (Arity::One, Elem::Prim(p)) => {
            ops.push((p.size(), p.size()));
            Some(1)
        }
        (Arity::Fixed(n), Elem::Prim(p)) => {
            ops.push((p.size(), n.checked_mul(p.size())?));
            Some(0)
        }
        (Arity::One, Elem::Msg(k)) => fixed_msg(set, *k, depth + 1, ops).map(|c| c + 1),
        (Arity::Fixed(n), Elem::Msg(k)) => {
            let mut cost = 0usize;
            for _ in 0..n {
                cost = cost.checked_add(fixed_msg(set, *k, depth + 1, ops)? + 1)?;
                if ops.len() > 64 {
                    return None;
                }
            }
            Some(cost)
        }
    }
}

fn fixed_msg(set: &MsgSet, k: usize, depth: usize, ops: &mut Vec<(usize, usize)>) -> Option<usize> {
    let t = set.types.get(k).filter(|_| depth <= MAX_DEPTH)?;
    if t.fields.is_empty() {
        ops.push((1, 1));
        return Some(0);
    }
    let mut cost = 0usize;
    for f in &t.fields {
        cost = cost.checked_add(fixed_skip(set, &f.elem, f.arity, depth, ops)?)?;
    }
    Some(cost)
}

/// The field nodes with their indexes, runs of fixed-size skips as one (the same steps in the same order), each
/// run with its length by start phase.
fn merge(fields: Vec<FNode>) -> Vec<(usize, FNode)> {
    let mut out: Vec<(usize, FNode)> = Vec::with_capacity(fields.len());
    for (i, node) in fields.into_iter().enumerate() {
        if let (Some((_, FNode::SkipFixed(ops, cost, _))), FNode::SkipFixed(more, c, _)) = (out.last_mut(), &node) {
            ops.extend_from_slice(more);
            *cost += c;
            continue;
        }
        out.push((i, node));
    }
    for (_, node) in &mut out {
        if let FNode::SkipFixed(ops, _, len) = node {
            *len = super::run_lengths(ops);
        }
    }
    out
}

impl CdrPlan {
    /// The plan of the root type of `set` for `want`, reading the fields of `plan` (the tree decoder's).
    pub(crate) fn new(set: &MsgSet, plan: &Plan, want: &Want) -> Option<Self> {
        if want.root.trie.end.is_some() {
            return None;
        }
        let array: Option<Vec<String>> =
            want.array.as_ref().map(|a| a.split('.').filter(|p| !p.is_empty()).map(String::from).collect());
        let mut c = Compile { set, elem: &want.elem.trie, has_array: false };
        let root = c.node(0, plan, Some(&want.root.trie), array.as_deref(), 0).ok()?;
        Some(Self { root, n_root: want.root.len(), width: want.elem.len(), has_array: c.has_array })
    }

    /// Decodes one message into `rows`; any error (or an object array longer than the kept length) is an
    /// `Err`, and the message is then decoded through the tree.
    pub(crate) fn decode(&self, set: &MsgSet, data: &[u8], rows: &mut Rows) -> Result<(), String> {
        let mut r = super::reader(data)?;
        rows.root.clear();
        rows.root.resize(self.n_root, Slot::Missing);
        rows.start(self.width, self.has_array);
        let mut w = Walk { set, r: &mut r, width: self.width, strs: &mut rows.strs };
        w.msg(&self.root, 0, &mut rows.root, Some(&mut rows.elems))
    }
}

struct Walk<'s, 'r, 'b> {
    set: &'s MsgSet,
    r: &'r mut Reader<'b>,
    width: usize,
    /// The strings read into slots.
    strs: &'r mut Vec<String>,
}

impl Walk<'_, '_, '_> {
    fn msg(
        &mut self,
        node: &TNode,
        depth: usize,
        out: &mut [Slot],
        mut rows: Option<&mut Vec<Slot>>,
    ) -> Result<(), String> {
        if depth > MAX_DEPTH {
            return Err(format!("message types nested deeper than {MAX_DEPTH}"));
        }
        let set = self.set;
        let t = set.types.get(node.k).ok_or("unknown message type")?;
        if let Some(s) = node.obj {
            out[s] = Slot::Obj;
        }
        if t.fields.is_empty() {
            self.r.take(1, 1)?;
            return Ok(());
        }
        for (i, fnode) in &node.fields {
            let f = &t.fields[*i];
            match fnode {
                FNode::SkipFixed(_, cost, len) => self.r.skip_run(len, *cost)?,
                FNode::Run(run) => self.run(run, out)?,
                FNode::Skip => match (f.arity, &f.elem) {
                    (Arity::One, Elem::Str) => self.r.skip_string()?,
                    (Arity::Seq, Elem::Prim(p)) => {
                        let n = self.r.count(f)?;
                        self.r.skip_fixed(&[(p.size(), n.saturating_mul(p.size()))], 0)?;
                    }
                    (Arity::One, _) => {
                        self.r.elem(set, &f.elem, depth, None)?;
                    }
                    (Arity::Fixed(_) | Arity::Seq, _) => {
                        let n = self.r.count(f)?;
                        self.r.array(set, &f.elem, n, depth, None)?;
                    }
                },
                FNode::One(e) => {
                    self.r.spend()?;
                    self.elem_in(e, depth, out, rows.as_deref_mut())?;
                }
                FNode::Many { each, leaf, objects } => {
                    let n = self.r.count(f)?;
                    if n > MAX_KEPT {
                        if *objects {
                            return Err("object array longer than the kept length".into());
                        }
                        self.r.array(set, &f.elem, n, depth, None)?;
                        if let Some(s) = leaf {
                            out[*s] = Slot::Arr { n, h: 0, bytes: false };
                        }
                        continue;
                    }
                    if let Some(s) = leaf {
                        out[*s] = EMPTY_ARR;
                    }
                    if let ENode::Prim(Prim::U8, None) = each {
                        // Bytes (a UUID): one read, the same positions and budget as one by one.
                        let b = self.r.bytes_n(n)?;
                        if let Some(s) = leaf {
                            out[*s].push_bytes(b);
                        }
                        continue;
                    }
                    for _ in 0..n {
                        self.r.spend()?;
                        if *objects {
                            let (ENode::Msg(m), Some(rows)) = (each, rows.as_deref_mut()) else {
                                return Err("object array outside the message scope".into());
                            };
                            let start = rows.len();
                            rows.resize(start + self.width, Slot::Missing);
                            self.msg(m, depth + 1, &mut rows[start..], None)?;
                            continue;
                        }
                        let item = self.elem(each, depth, out, None)?;
                        if let Some(s) = leaf {
                            out[*s].push_item(&item);
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// A [`Run`]: its bytes at once, each needed leaf at its offset.
    #[inline]
    fn run(&mut self, run: &Run, out: &mut [Slot]) -> Result<(), String> {
        let (b, phase) = self.r.run(&run.len, run.cost)?;
        let le = self.r.little_endian();
        for &(off, rd) in &run.at[phase] {
            match rd {
                RunRead::Prim(p, s) => {
                    let v = b.get(off..off + p.size()).ok_or("message too short")?;
                    out[s] = Slot::V(scalar(p, v, le));
                }
                RunRead::Bytes(n, s) => {
                    out[s] = EMPTY_ARR;
                    out[s].push_bytes(b.get(off..off + n).ok_or("message too short")?);
                }
            }
        }
        for &s in &run.objs {
            out[s] = Slot::Obj;
        }
        Ok(())
    }

    /// One element into its slot, its value not wanted: [`Self::elem`] without building a value (a returned
    /// `Value` goes through the stack and stalls store forwarding). The same reads and checks:
    /// a primitive without a slot is taken at its size and alignment, a string read past.
    #[inline]
    fn elem_in(
        &mut self,
        e: &ENode,
        depth: usize,
        out: &mut [Slot],
        rows: Option<&mut Vec<Slot>>,
    ) -> Result<(), String> {
        match e {
            ENode::Prim(p, Some(s)) => self.r.prim_into(*p, &mut out[*s]),
            ENode::Prim(p, None) => self.r.take(p.size(), p.size()).map(drop),
            ENode::Str(Some(s)) => {
                let v = self.r.string()?;
                out[*s] = Slot::of_value(v, self.strs);
                Ok(())
            }
            ENode::Str(None) => self.r.skip_string_unspent(),
            ENode::Msg(m) => self.msg(m, depth + 1, out, rows),
        }
    }

    /// One element into its slot; returns its value when a scalar without a slot (else `Null`).
    fn elem(
        &mut self,
        e: &ENode,
        depth: usize,
        out: &mut [Slot],
        rows: Option<&mut Vec<Slot>>,
    ) -> Result<crate::ingest::mcap::decode::value::Value, String> {
        let (v, slot) = match e {
            ENode::Prim(p, Some(s)) => {
                self.r.prim_into(*p, &mut out[*s])?;
                return Ok(crate::ingest::mcap::decode::value::Value::Null);
            }
            ENode::Prim(p, slot) => (self.r.prim(*p)?, slot),
            ENode::Str(slot) => (self.r.string()?, slot),
            ENode::Msg(m) => {
                self.msg(m, depth + 1, out, rows)?;
                return Ok(crate::ingest::mcap::decode::value::Value::Null);
            }
        };
        match slot {
            Some(s) => {
                out[*s] = Slot::of_value(v, self.strs);
                Ok(crate::ingest::mcap::decode::value::Value::Null)
            }
            None => Ok(v),
        }
    }
}
