//! The protobuf decode plan against the wire tree decoder on generated messages: random sequences of fields
//! (some with the wrong wire type, singular messages given twice, repeated messages indexed by the paths,
//! packed and unpacked repeated scalars, bytes), every path's slot equal to what the tree gives at that path.

#![allow(clippy::unwrap_used)]

use super::plan::ProtoPlan;
use crate::ingest::mcap::decode::protobuf::{ProtoType, Reading};
use crate::ingest::mcap::decode::slots::{Rows, Scalar, Slot, Want};
use crate::ingest::mcap::decode::value::{Need, Value};
use proptest::prelude::*;
use prost_reflect::prost::Message;
use prost_reflect::prost_types::{
    DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet, field_descriptor_proto::Type,
};

/// `t.F { double a = 1; repeated O os = 2; O m = 3; repeated uint32 c = 4; bytes b = 5; sint32 z = 6; }`,
/// `t.O { int32 k = 1; float w = 2; O in = 3; }`.
fn descriptors() -> Vec<u8> {
    let field = |name: &str, n: i32, ty: Type, repeated: bool, msg: bool| FieldDescriptorProto {
        name: Some(name.into()),
        number: Some(n),
        r#type: Some(ty as i32),
        label: Some(if repeated { 3 } else { 1 }),
        type_name: msg.then(|| ".t.O".into()),
        ..Default::default()
    };
    let f = DescriptorProto {
        name: Some("F".into()),
        field: vec![
            field("a", 1, Type::Double, false, false),
            field("os", 2, Type::Message, true, true),
            field("m", 3, Type::Message, false, true),
            field("c", 4, Type::Uint32, true, false),
            field("b", 5, Type::Bytes, false, false),
            field("z", 6, Type::Sint32, false, false),
        ],
        ..Default::default()
    };
    let o = DescriptorProto {
        name: Some("O".into()),
        field: vec![
            field("k", 1, Type::Int32, false, false),
            field("w", 2, Type::Float, false, false),
            field("in", 3, Type::Message, false, true),
        ],
        ..Default::default()
    };
    let file = FileDescriptorProto {
        name: Some("t.proto".into()),
        package: Some("t".into()),
        message_type: vec![f, o],
        syntax: Some("proto3".into()),
        ..Default::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

const PATHS: &[&str] =
    &["a", "os.0.k", "os.1.w", "os.0.in.k", "m.k", "m.w", "m.in.w", "c", "b", "z", "os.2.k", "nope", "a.x"];

/// One field of `t.O` or `t.F` as bytes: `(number, wire type, payload)`.
fn field(depth: u32) -> BoxedStrategy<Vec<u8>> {
    let scalar = prop_oneof![(1u8..=6, prop::sample::select(vec![0u8, 0, 1, 1, 2, 5, 5, 3]), any::<u64>()).prop_map(
        |(n, wire, x)| {
            let mut v = vec![(n << 3) | wire];
            match wire {
                0 => v.push((x & 0x7f) as u8),
                1 => v.extend_from_slice(&x.to_le_bytes()),
                5 => v.extend_from_slice(&(x as u32).to_le_bytes()),
                2 => v.extend_from_slice(&[2, (x & 0x7f) as u8, 1]),
                _ => {}
            }
            v
        }
    ),];
    if depth == 0 {
        return scalar.boxed();
    }
    prop_oneof![
        3 => scalar,
        1 => (prop::sample::select(vec![2u8, 3]), prop::collection::vec(field(depth - 1), 0..4)).prop_map(|(n, fs)| {
            let body: Vec<u8> = fs.concat();
            let mut v = vec![(n << 3) | 2, body.len() as u8];
            v.extend_from_slice(&body);
            v
        }),
    ]
    .boxed()
}

/// What the tree gives at `path`, as a slot (its strings in `strs`).
fn tree_slot(v: &Value, path: &str, strs: &mut Vec<String>) -> Slot {
    v.get(path).map_or(Slot::Missing, |x| Slot::of_value(x.clone(), strs))
}

/// A slot with its text, comparable across two rows' strings; a float by its bits, so that the same NaN (a
/// `float` field's bytes can be one) compares equal.
fn seen(s: &Slot, strs: &[String]) -> (Slot, Option<String>) {
    match s {
        Slot::S(i) => (Slot::S(0), Some(crate::ingest::mcap::decode::slots::text(strs, *i).to_string())),
        Slot::V(Scalar::F(x)) => (Slot::V(Scalar::U(x.to_bits())), Some("float bits".into())),
        s => (*s, None),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]
    #[test]
    fn proto_plan_equals_the_tree(fields in prop::collection::vec(field(2), 0..8)) {
        let msg: Vec<u8> = fields.concat();
        let t = ProtoType::parse("t.F", &descriptors()).unwrap();
        let mut want = Want::default();
        let mut need = Need::default();
        for p in PATHS {
            want.root.add(p);
            need.add(p);
        }
        let Reading::Wire(wire) = Reading::new(&t, &need).unwrap() else { panic!("no wire plan") };
        let plan = ProtoPlan::new(&wire, &want).unwrap();
        let mut rows = Rows::default();
        let planned = plan.decode(&msg, &mut rows);
        let tree = wire.decode(&msg);
        match (&planned, &tree) {
            (Ok(()), Ok(v)) => {
                let mut strs = Vec::new();
                for (i, p) in PATHS.iter().enumerate() {
                    let t = tree_slot(v, p, &mut strs);
                    prop_assert_eq!(seen(&rows.root[i], &rows.strs), seen(&t, &strs), "{} in {:?}", p, msg);
                }
            }
            // A plan may give up on a message the tree reads (it then goes to the tree), never the reverse.
            (Err(_), _) => {}
            (Ok(()), Err(e)) => prop_assert!(false, "plan read a message the tree rejects ({}): {:?}", e, msg),
        }
    }
}

#[test]
fn proto_plan_keeps_protobuf_rules() {
    let t = ProtoType::parse("t.F", &descriptors()).unwrap();
    let mut want = Want::default();
    let mut need = Need::default();
    for p in ["m.k", "m.w", "os.2.k", "c", "a"] {
        want.root.add(p);
        need.add(p);
    }
    let Reading::Wire(wire) = Reading::new(&t, &need).unwrap() else { panic!("no wire plan") };
    let plan = ProtoPlan::new(&wire, &want).unwrap();
    let mut msg = vec![0x1a, 7, 0x08, 5, 0x15];
    msg.extend_from_slice(&2.5f32.to_le_bytes()); // m = {k: 5, w: 2.5}
    msg.extend_from_slice(&[0x1a, 2, 0x08, 6]); // m again = {k: 6}: w back to its default
    for k in [1u8, 2, 3] {
        msg.extend_from_slice(&[0x12, 2, 0x08, k]); // os[0..3].k
    }
    msg.extend_from_slice(&[0x22, 2, 7, 8, 0x20, 9]); // c: packed [7, 8], then 9 unpacked
    let mut rows = Rows::default();
    plan.decode(&msg, &mut rows).unwrap();
    let fnv = |bytes: &[u8]| {
        let h = bytes
            .iter()
            .fold(crate::ingest::mcap::decode::slots::FNV0, |h, &b| crate::ingest::mcap::decode::slots::fnv(h, b));
        Some((h & (i64::MAX as u64)) as i64)
    };
    assert_eq!(rows.root[0], Slot::V(Scalar::I(6)));
    assert_eq!(rows.root[1], Slot::V(Scalar::F(0.0)));
    assert_eq!(rows.root[2], Slot::V(Scalar::I(3)));
    assert_eq!(rows.root[3].bytes_id(), fnv(&[7, 8, 9]));
    assert_eq!(rows.root[4], Slot::V(Scalar::F(0.0)), "absent double: its default");
    let v = wire.decode(&msg).unwrap();
    let mut strs = Vec::new();
    for (i, p) in ["m.k", "m.w", "os.2.k", "c", "a"].iter().enumerate() {
        assert_eq!(rows.root[i], tree_slot(&v, p, &mut strs), "{p}");
    }
}
