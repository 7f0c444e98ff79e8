//! The CDR decode plan against the tree decoder on generated messages of a schema with nested fixed-size
//! structures (read as one [`super::plan`] run each), a fixed byte array, an empty type, a string and a
//! sequence that put the later runs at every start position modulo 8, in both byte orders, whole, cut short
//! or with a byte changed: every path's slot equal to what the tree gives at that path.

#![allow(clippy::unwrap_used)]

use super::plan::CdrPlan;
use super::ros2msg::MsgSet;
use crate::ingest::mcap::decode::cdr::{Plan, decode};
use crate::ingest::mcap::decode::slots::{Rows, Scalar, Slot, Want};
use crate::ingest::mcap::decode::value::Need;
use proptest::prelude::*;

const SCHEMA: &str = "uint8 a
t/Inner in1
string s
t/Inner in2
uint8[16] id
t/Inner[] seq
float32 f
t/Empty e
int16 h
t/Inner[2] pair
================================================================================
MSG: t/Inner
uint8 k
float64 x
t/Point p
int32 j
================================================================================
MSG: t/Point
float32 x
float64 y
================================================================================
MSG: t/Empty
";

const PATHS: &[&str] =
    &["a", "in1.k", "in1.x", "in1.p", "in1.p.y", "s", "in2.j", "in2.p.x", "in2", "id", "f", "e", "h", "in2.nope"];

/// A CDR writer: values aligned to their size from the end of the 4-byte header.
struct W {
    b: Vec<u8>,
    le: bool,
}

impl W {
    fn put(&mut self, bytes: &[u8]) {
        let n = bytes.len();
        while (self.b.len() - 4) % n != 0 {
            self.b.push(0);
        }
        if self.le {
            self.b.extend(bytes.iter().rev());
        } else {
            self.b.extend_from_slice(bytes);
        }
    }
    /// A `t/Inner` (its values from `x`); `put` takes its bytes big-endian.
    fn inner(&mut self, x: u64) {
        self.put(&[x as u8]);
        self.put(&(x as f64).to_be_bytes());
        self.put(&(x as f32 * 0.5).to_be_bytes());
        self.put(&((x as f64) * 0.25).to_be_bytes());
        self.put(&(x as i32).wrapping_neg().to_be_bytes());
    }
}

/// A message: `s` of `len` characters and `seq` of `n` elements move the fields after them.
fn message(le: bool, x: u64, len: usize, n: u32) -> Vec<u8> {
    let mut w = W { b: vec![0, u8::from(le), 0, 0], le };
    w.put(&[x as u8]);
    w.inner(x);
    w.put(&(len as u32 + 1).to_be_bytes());
    w.b.extend(std::iter::repeat_n(b'q', len));
    w.b.push(0);
    w.inner(x.rotate_left(7));
    w.b.extend((0..16).map(|i| (x >> (i % 8)) as u8));
    w.put(&n.to_be_bytes());
    for i in 0..n {
        w.inner(x ^ u64::from(i));
    }
    w.put(&(x as f32).to_be_bytes());
    w.b.push(1);
    w.put(&(x as i16).to_be_bytes());
    w.inner(x + 1);
    w.inner(x + 2);
    w.b
}

/// A slot comparable across two rows' strings; a float by its bits.
fn seen(s: &Slot, strs: &[String]) -> (Slot, Option<String>) {
    match s {
        Slot::S(i) => (Slot::S(0), Some(crate::ingest::mcap::decode::slots::text(strs, *i).to_string())),
        Slot::V(Scalar::F(x)) => (Slot::V(Scalar::U(x.to_bits())), Some("float bits".into())),
        s => (*s, None),
    }
}

fn plan() -> (MsgSet, CdrPlan, Plan) {
    let set = MsgSet::parse("t/F", SCHEMA).unwrap();
    let mut want = Want::default();
    let mut need = Need::default();
    for p in PATHS {
        want.root.add(p);
        need.add(p);
    }
    let tree_plan = Plan::new(&set, &need);
    let plan = CdrPlan::new(&set, &tree_plan, &want).unwrap();
    (set, plan, tree_plan)
}

#[test]
fn fixed_size_stretches_are_read_as_runs() {
    let (_, plan, _) = plan();
    let text = format!("{plan:?}");
    // [a, in1], [in2, id], [f, e, h, pair]: three runs, between the string and the sequence.
    assert_eq!(text.matches("Run(").count(), 3, "{text}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]
    #[test]
    fn cdr_plan_equals_the_tree(
        le in any::<bool>(),
        x in any::<u64>(),
        len in 0usize..12,
        n in 0u32..3,
        change in prop::option::of((any::<prop::sample::Index>(), any::<u8>())),
        cut in prop::option::of(any::<prop::sample::Index>()),
    ) {
        let (set, plan, tree_plan) = plan();
        let mut msg = message(le, x, len, n);
        if let Some((i, b)) = change {
            let i = i.index(msg.len());
            msg[i] = b;
        }
        if let Some(i) = cut {
            msg.truncate(i.index(msg.len() + 1));
        }
        let mut rows = Rows::default();
        let planned = plan.decode(&set, &msg, &mut rows);
        let tree = decode(&set, &msg, &tree_plan);
        match (&planned, &tree) {
            (Ok(()), Ok(v)) => {
                let mut strs = Vec::new();
                for (i, p) in PATHS.iter().enumerate() {
                    let t = v.get(p).map_or(Slot::Missing, |x| Slot::of_value(x.clone(), &mut strs));
                    prop_assert_eq!(seen(&rows.root[i], &rows.strs), seen(&t, &strs), "{} in {:?}", p, msg);
                }
            }
            (Err(_), Err(_)) => {}
            _ => prop_assert!(false, "plan {:?} vs tree {:?} on {:?}", planned, tree.map(drop), msg),
        }
    }
}

/// Fixed-size structures nested deeper than the decoder allows: not folded into a run past that depth, so the
/// plan fails where the tree fails (and reads what the tree reads above it).
#[test]
fn runs_stop_at_the_nesting_limit() {
    for levels in [20usize, 40] {
        let mut text = String::from("float64 x\nt/L1 n\n");
        for k in 1..levels {
            text.push_str(&format!("====\nMSG: t/L{k}\nfloat64 x\nt/L{} n\n", k + 1));
        }
        text.push_str(&format!("====\nMSG: t/L{levels}\nfloat64 x\n"));
        let set = MsgSet::parse("t/F", &text).unwrap();
        let deep = format!("{}x", "n.".repeat(levels));
        let paths = ["x".to_string(), "n.x".to_string(), deep];
        let mut want = Want::default();
        let mut need = Need::default();
        for p in &paths {
            want.root.add(p);
            need.add(p);
        }
        let tree_plan = Plan::new(&set, &need);
        let plan = CdrPlan::new(&set, &tree_plan, &want).unwrap();
        let mut msg = vec![0, 1, 0, 0];
        for k in 0..=levels {
            msg.extend_from_slice(&(k as f64).to_le_bytes());
        }
        let mut rows = Rows::default();
        let planned = plan.decode(&set, &msg, &mut rows);
        let tree = decode(&set, &msg, &tree_plan);
        assert_eq!(tree.is_err(), levels > super::MAX_DEPTH, "{levels} levels");
        assert_eq!(planned.is_ok(), tree.is_ok(), "{levels} levels: plan {planned:?}");
        if let Ok(v) = tree {
            for (i, p) in paths.iter().enumerate() {
                let t = v.get(p).map_or(Slot::Missing, |x| Slot::of_value(x.clone(), &mut Vec::new()));
                assert_eq!(rows.root[i], t, "{p}");
            }
            assert_eq!(rows.root[2], Slot::V(Scalar::F(levels as f64)));
        }
    }
}
