//! The fast cases of [`Builder::push_one`] against the general rules, and remembered class codes against a
//! lookup per row: the same columns, or the same first error.

#![allow(clippy::unwrap_used)]

use crate::ingest::columns::*;

#[test]
fn integer_class_codes_are_looked_up_once_with_the_same_result() {
    let classes: BTreeMap<String, TargetClass> =
        (0..100).map(|k| (k.to_string(), if k % 2 == 0 { TargetClass::Car } else { TargetClass::Truck })).collect();
    let ch = Channel::Targets;
    let class = ch.column_index("class").unwrap();
    let mut b = Builder::new(ch, "f".into(), None, Some(&classes));
    b.declare(class, 0);
    // More distinct codes than are remembered, each several times, signed and unsigned.
    for round in 0..3 {
        for k in 0..100i64 {
            let cell = if (k + round) % 2 == 0 { Cell::I(k) } else { Cell::U(k as u64) };
            b.push_cell(class, cell, 1).unwrap();
        }
    }
    let Some(ColData::Class(v)) = &b.cols[class] else { panic!("no class column") };
    let want: Vec<TargetClass> = (0..300).map(|k| classes[&(k % 100).to_string()]).collect();
    assert_eq!(v, &want);
    let bad = |b: &mut Builder<'_>, c: Cell| b.push_cell(class, c, 7).unwrap_err().to_string();
    let e = bad(&mut b, Cell::I(-3));
    assert_eq!(e, bad(&mut b, Cell::I(-3)), "remembered code, same error");
    assert!(e.contains("-3") && e.contains("row 7"), "{e}");
    assert_eq!(bad(&mut b, Cell::U(100)), bad(&mut b, Cell::I(100)));
}

#[test]
fn fast_cells_equal_the_general_rules() {
    let cells = [
        Cell::Absent,
        Cell::Null,
        Cell::F(0.0),
        Cell::F(1.0),
        Cell::F(2.5),
        Cell::I(0),
        Cell::I(1),
        Cell::I(-7),
        Cell::U(0),
        Cell::U(1),
        Cell::U(u64::MAX),
        Cell::B(true),
        Cell::Class(TargetClass::Truck),
        Cell::S(Box::new("car".into())),
        Cell::S(Box::new("x".into())),
    ];
    let mut rng = crate::ingest::test_util::xorshift(0x9E37_79B9_7F4A_7C15);
    let mut next = |n: usize| (rng() % n as u64) as usize;
    // Random rows of cells into every targets column (f64, i64, class) and the ego flags: push_one, and the
    // general rules alone, give the same columns or the same first error.
    for ch in [Channel::Targets, Channel::Ego] {
        let classes: BTreeMap<String, TargetClass> =
            [("0".to_string(), TargetClass::Car), ("1".to_string(), TargetClass::Pedestrian)].into();
        for k in 0..400 {
            // With and without integer class codes.
            let classes = (k % 2 == 0).then_some(&classes);
            let (mut fast, mut slow) =
                (Builder::new(ch, "f".into(), None, classes), Builder::new(ch, "f".into(), None, classes));
            let declared: Vec<bool> = (0..ch.columns().len()).map(|_| next(2) == 0).collect();
            for (i, d) in declared.iter().enumerate() {
                if *d {
                    fast.declare(i, 0);
                    slow.declare(i, 0);
                }
            }
            let run = |b: &mut Builder<'_>, fast: bool, rows: &[Vec<Cell>]| -> Result<(), String> {
                for (r, row) in rows.iter().enumerate() {
                    for (i, c) in row.iter().enumerate() {
                        let res =
                            if fast { b.push_one(i, c.clone(), r + 1) } else { b.push_declared(i, c.clone(), r + 1) };
                        res.map_err(|e| e.to_string())?;
                    }
                    b.end_row();
                }
                Ok(())
            };
            let rows: Vec<Vec<Cell>> = (0..1 + next(4))
                .map(|_| (0..ch.columns().len()).map(|_| cells[next(cells.len())].clone()).collect())
                .collect();
            assert_eq!(run(&mut fast, true, &rows), run(&mut slow, false, &rows));
            assert_eq!(format!("{:?}", fast.cols), format!("{:?}", slow.cols));
        }
    }
}
