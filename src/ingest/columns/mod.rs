//! Column builders shared by the CSV and MCAP readers: typed vectors per canonical column, parsing of one
//! cell with file/channel/row/column in the error, unit scaling, and assembly into the [`Trip`] channels.
//!
//! [`Trip`]: super::Trip

use super::channels::{Channel, Kind};
use super::error::{IngestError, snippet};
use super::mapping::ChannelMapping;
use super::trip::{EgoChannel, LaneChannel, TargetChannel, TargetClass};
use std::collections::BTreeMap;

/// Values of one column.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum ColData {
    F64(Vec<f64>),
    Bool(Vec<bool>),
    I64(Vec<i64>),
    Class(Vec<TargetClass>),
}

impl ColData {
    fn new(kind: Kind, cap: usize) -> Self {
        match kind {
            Kind::F64 => Self::F64(Vec::with_capacity(cap)),
            Kind::Bool => Self::Bool(Vec::with_capacity(cap)),
            Kind::I64 => Self::I64(Vec::with_capacity(cap)),
            Kind::Class => Self::Class(Vec::with_capacity(cap)),
        }
    }
}

/// A JSON value of one field (MCAP reader).
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) enum Cell {
    /// Field not in the message.
    #[default]
    Absent,
    Null,
    F(f64),
    I(i64),
    U(u64),
    B(bool),
    /// A string that is a canonical class name (no allocation).
    Class(TargetClass),
    /// Any other string, boxed: a rare value, and the box keeps a cell at 16 bytes (two words, returned in
    /// registers) instead of the 32 of an inline `String`.
    #[allow(clippy::box_collection)]
    S(Box<String>),
}

impl Cell {
    /// A string value: its canonical class when it names one (no allocation), else the text.
    pub fn of_text(s: &str) -> Cell {
        class_fast(s).map_or_else(|| Cell::S(Box::new(s.to_string())), Cell::Class)
    }

    /// The number in this cell (flags as 0/1), `None` for anything else.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Cell::F(x) => Some(*x),
            Cell::I(x) => Some(*x as f64),
            Cell::U(x) => Some(*x as f64),
            Cell::B(b) => Some(f64::from(u8::from(*b))),
            _ => None,
        }
    }
}

const CLASS_EXPECTED: &str = "a class (car, truck, motorcycle, bicycle, pedestrian, unknown)";

/// Builds one channel row by row.
#[derive(Debug)]
pub(crate) struct Builder<'m> {
    pub ch: Channel,
    pub file: String,
    pub cols: Vec<Option<ColData>>,
    pub rows: usize,
    map: Option<&'m ChannelMapping>,
    classes: Option<&'m BTreeMap<String, TargetClass>>,
    /// Integer class codes looked up so far (at most [`MAX_CODES`]) and their class.
    codes: Vec<(i128, Option<TargetClass>)>,
}

/// Integer class codes a builder remembers.
const MAX_CODES: usize = 64;

impl<'m> Builder<'m> {
    pub fn new(
        ch: Channel,
        file: String,
        map: Option<&'m ChannelMapping>,
        classes: Option<&'m BTreeMap<String, TargetClass>>,
    ) -> Self {
        Self { ch, file, cols: vec![None; ch.columns().len()], rows: 0, map, classes, codes: Vec::new() }
    }

    /// Source name of canonical column `i`.
    pub fn source_name(&self, i: usize) -> std::borrow::Cow<'_, str> {
        let name = self.ch.columns()[i].name;
        self.map.map_or(std::borrow::Cow::Borrowed(name), |m| m.source_name(name))
    }

    /// Declares canonical column `i` present (CSV header).
    pub fn declare(&mut self, i: usize, cap: usize) {
        self.cols[i] = Some(ColData::new(self.ch.columns()[i].kind, cap));
    }

    fn bad_value(&self, i: usize, row: usize, value: &str, expected: &'static str) -> IngestError {
        IngestError::BadValue {
            file: self.file.clone(),
            channel: self.ch.name().into(),
            row,
            column: self.source_name(i).to_string(),
            value: snippet(value),
            expected,
        }
    }

    fn class_of(&self, s: &str) -> Option<TargetClass> {
        class_fast(s).or_else(|| self.classes.and_then(|c| c.get(s).or_else(|| c.get(s.trim())).copied()))
    }

    /// [`Self::class_of`] an integer code's decimal text, remembered per code.
    fn class_of_code(&mut self, x: i128) -> Option<TargetClass> {
        if let Some((_, c)) = self.codes.iter().find(|(k, _)| *k == x) {
            return *c;
        }
        let c = self.class_of(&x.to_string());
        if self.codes.len() < MAX_CODES {
            self.codes.push((x, c));
        }
        c
    }

    /// Parses one CSV cell of column `i` at 1-based data `row`.
    pub fn push_text(&mut self, i: usize, text: &[u8], row: usize) -> Result<(), IngestError> {
        let Some(col) = self.cols[i].as_mut() else { return Ok(()) };
        if let ColData::Class(v) = col {
            if let Some(c) = class_bytes(text) {
                v.push(c);
                return Ok(());
            }
        }
        let ok = match col {
            ColData::F64(v) => match parse_f64(text) {
                Some(x) => {
                    v.push(x);
                    true
                }
                None => false,
            },
            ColData::Bool(v) => match parse_bool(text) {
                Some(b) => {
                    v.push(b);
                    true
                }
                None => false,
            },
            ColData::I64(v) => match parse_i64(text) {
                Some(x) => {
                    v.push(x);
                    true
                }
                None => false,
            },
            ColData::Class(_) => {
                let s = String::from_utf8_lossy(text);
                match self.class_of(s.as_ref()) {
                    Some(c) => {
                        if let Some(ColData::Class(v)) = self.cols[i].as_mut() {
                            v.push(c);
                        }
                        true
                    }
                    None => return Err(self.bad_value(i, row, &s, CLASS_EXPECTED)),
                }
            }
        };
        if ok {
            return Ok(());
        }
        let s = String::from_utf8_lossy(text);
        Err(self.bad_value(i, row, &s, expected(self.ch.columns()[i].kind)))
    }

    /// Appends one JSON row (`cells` indexed by canonical column; `Absent` where the message lacks the field).
    pub fn push_cells(&mut self, cells: &mut [Cell], row: usize) -> Result<(), IngestError> {
        for (i, slot) in cells.iter_mut().enumerate().take(self.cols.len()) {
            self.push_one(i, std::mem::take(slot), row)?;
        }
        self.end_row();
        Ok(())
    }

    /// Cell `i` of the row being appended, by [`Self::push_cells`]' rules (a column absent so far is declared by
    /// its first cell, an `f64` one back-filled with NaN); the caller gives every column `0..cols.len()` in
    /// order, then calls [`Self::end_row`]. A decode plan's rows go straight to the columns this way.
    #[inline(always)]
    pub fn push_one(&mut self, i: usize, cell: Cell, row: usize) -> Result<(), IngestError> {
        // The commonest case inline (a number into a declared `f64` column), the others in one call.
        if let (Some(Some(ColData::F64(v))), Cell::F(x)) = (self.cols.get_mut(i), &cell) {
            v.push(*x);
            return Ok(());
        }
        self.push_other(i, cell, row)
    }

    /// [`Self::push_one`] past its inline case.
    #[inline(never)]
    fn push_other(&mut self, i: usize, cell: Cell, row: usize) -> Result<(), IngestError> {
        // The common cases first (as `push_cell` takes them): a number or a missing value into a declared
        // `f64` column, a flag, an integer, a class name into theirs.
        match (self.cols.get_mut(i), &cell) {
            (Some(Some(ColData::F64(v))), Cell::F(x)) => v.push(*x),
            (Some(Some(ColData::F64(v))), Cell::Absent | Cell::Null) => v.push(f64::NAN),
            (Some(Some(ColData::Bool(v))), Cell::B(b)) => v.push(*b),
            (Some(Some(ColData::Bool(v))), Cell::I(0) | Cell::U(0)) => v.push(false),
            (Some(Some(ColData::Bool(v))), Cell::I(1) | Cell::U(1)) => v.push(true),
            (Some(Some(ColData::I64(v))), Cell::I(x)) => v.push(*x),
            (Some(Some(ColData::I64(v))), Cell::U(x)) if i64::try_from(*x).is_ok() => v.push(*x as i64),
            (Some(Some(ColData::Class(v))), Cell::Class(c)) => v.push(*c),
            // A column no cell has declared yet, and none now.
            (Some(None), Cell::Absent) => {}
            (Some(Some(ColData::Class(_))), Cell::I(_) | Cell::U(_)) => return self.push_code(i, cell, row),
            _ => return self.push_declared(i, cell, row),
        }
        Ok(())
    }

    /// An integer class code into a declared class column: its remembered class, else the general rules.
    fn push_code(&mut self, i: usize, cell: Cell, row: usize) -> Result<(), IngestError> {
        let x = match cell {
            Cell::I(x) => i128::from(x),
            Cell::U(x) => i128::from(x),
            _ => return self.push_declared(i, cell, row),
        };
        let known = self.codes.iter().find(|(k, _)| *k == x).and_then(|(_, c)| *c);
        match (known, self.cols.get_mut(i)) {
            (Some(c), Some(Some(ColData::Class(v)))) => {
                v.push(c);
                Ok(())
            }
            _ => self.push_declared(i, cell, row),
        }
    }

    /// [`Self::push_one`] past its fast case.
    fn push_declared(&mut self, i: usize, cell: Cell, row: usize) -> Result<(), IngestError> {
        let kind = self.ch.columns()[i].kind;
        if self.cols[i].is_none() {
            if matches!(cell, Cell::Absent) {
                return Ok(());
            }
            if self.rows > 0 && kind != Kind::F64 {
                return Err(self.bad_value(i, 1, "<absent>", expected(kind)));
            }
            let mut data = ColData::new(kind, self.rows + 1);
            if let ColData::F64(v) = &mut data {
                v.resize(self.rows, f64::NAN);
            }
            self.cols[i] = Some(data);
        }
        self.push_cell(i, cell, row)
    }

    /// Ends the row [`Self::push_one`] appended.
    #[inline]
    pub fn end_row(&mut self) {
        self.rows += 1;
    }

    fn push_cell(&mut self, i: usize, cell: Cell, row: usize) -> Result<(), IngestError> {
        let kind = self.ch.columns()[i].kind;
        let class = match &cell {
            Cell::Class(c) => Some(*c),
            Cell::S(s) => self.class_of(s),
            // Integer class codes (`[classes] "1" = "car"`).
            Cell::I(x) if kind == Kind::Class => self.class_of_code(i128::from(*x)),
            Cell::U(x) if kind == Kind::Class => self.class_of_code(i128::from(*x)),
            _ => None,
        };
        let describe = |c: &Cell| match c {
            Cell::Absent => "<absent>".to_string(),
            Cell::Null => "null".to_string(),
            Cell::F(x) => x.to_string(),
            Cell::I(x) => x.to_string(),
            Cell::U(x) => x.to_string(),
            Cell::B(b) => b.to_string(),
            Cell::Class(c) => c.as_str().to_string(),
            Cell::S(s) => s.to_string(),
        };
        match (self.cols[i].as_mut(), &cell) {
            (Some(ColData::F64(v)), c) => match c {
                Cell::Absent | Cell::Null => v.push(f64::NAN),
                Cell::F(x) => v.push(*x),
                Cell::I(x) => v.push(*x as f64),
                Cell::U(x) => v.push(*x as f64),
                _ => return Err(self.bad_value(i, row, &describe(&cell), expected(kind))),
            },
            (Some(ColData::Bool(v)), c) => match c {
                Cell::B(b) => v.push(*b),
                Cell::I(0) | Cell::U(0) => v.push(false),
                Cell::I(1) | Cell::U(1) => v.push(true),
                Cell::F(x) if *x == 0.0 || *x == 1.0 => v.push(*x == 1.0),
                _ => return Err(self.bad_value(i, row, &describe(&cell), expected(kind))),
            },
            (Some(ColData::I64(v)), c) => match c {
                Cell::I(x) => v.push(*x),
                Cell::U(x) if i64::try_from(*x).is_ok() => v.push(*x as i64),
                Cell::F(x) if x.fract() == 0.0 && x.abs() < 9.0e15 => v.push(*x as i64),
                _ => return Err(self.bad_value(i, row, &describe(&cell), expected(kind))),
            },
            (Some(ColData::Class(v)), _) => match class {
                Some(c) => v.push(c),
                None => return Err(self.bad_value(i, row, &describe(&cell), CLASS_EXPECTED)),
            },
            (None, _) => {}
        }
        Ok(())
    }

    /// The values of an `f64` column as read (before unit scaling).
    pub fn raw_f64(&self, i: usize) -> Option<&[f64]> {
        match self.cols.get(i)? {
            Some(ColData::F64(v)) => Some(v),
            _ => None,
        }
    }

    /// Sets column `i` from one cell per row (a column taken from another topic); rows are 1-based in errors.
    pub fn set_column(&mut self, i: usize, cells: Vec<Cell>) -> Result<(), IngestError> {
        self.declare(i, cells.len());
        for (r, c) in cells.into_iter().enumerate() {
            self.push_cell(i, c, r + 1)?;
        }
        Ok(())
    }

    /// Error for the first required column that is not present.
    pub fn check_required(&self) -> Result<(), IngestError> {
        for (i, c) in self.ch.columns().iter().enumerate() {
            if c.required && self.cols[i].is_none() {
                let src = self.source_name(i);
                let column =
                    if src == c.name { c.name.to_string() } else { format!("{} (mapped from `{src}`)", c.name) };
                return Err(IngestError::MissingColumn {
                    file: self.file.clone(),
                    channel: self.ch.name().into(),
                    column,
                });
            }
        }
        Ok(())
    }

    fn take_f64(&mut self, name: &str) -> Option<Vec<f64>> {
        let i = self.ch.column_index(name)?;
        let factor = self.map.map_or(1.0, |m| m.factor(name));
        match self.cols[i].take() {
            Some(ColData::F64(mut v)) => {
                if factor != 1.0 {
                    v.iter_mut().for_each(|x| *x *= factor);
                }
                Some(v)
            }
            _ => None,
        }
    }
    fn take_bool(&mut self, name: &str) -> Option<Vec<bool>> {
        let i = self.ch.column_index(name)?;
        match self.cols[i].take() {
            Some(ColData::Bool(v)) => Some(v),
            _ => None,
        }
    }

    /// The ego channel (required columns checked).
    pub fn into_ego(mut self) -> Result<EgoChannel, IngestError> {
        self.check_required()?;
        Ok(EgoChannel {
            t: self.take_f64("t").unwrap_or_default(),
            speed: self.take_f64("speed").unwrap_or_default(),
            accel: self.take_f64("accel"),
            brake: self.take_bool("brake"),
            brake_pressure: self.take_f64("brake_pressure"),
            yaw_rate: self.take_f64("yaw_rate"),
            steer: self.take_f64("steer"),
            adas: self.take_bool("adas"),
        })
    }

    /// The targets channel.
    pub fn into_targets(mut self) -> Result<TargetChannel, IngestError> {
        self.check_required()?;
        let id = match self.ch.column_index("id").and_then(|i| self.cols[i].take()) {
            Some(ColData::I64(v)) => v,
            _ => Vec::new(),
        };
        let class = match self.ch.column_index("class").and_then(|i| self.cols[i].take()) {
            Some(ColData::Class(v)) => v,
            _ => Vec::new(),
        };
        Ok(TargetChannel {
            t: self.take_f64("t").unwrap_or_default(),
            id,
            class,
            dx: self.take_f64("dx").unwrap_or_default(),
            dy: self.take_f64("dy").unwrap_or_default(),
            vx_rel: self.take_f64("vx_rel").unwrap_or_default(),
            ax_rel: self.take_f64("ax_rel"),
            width: self.take_f64("width"),
            length: self.take_f64("length"),
        })
    }

    /// The lanes channel.
    pub fn into_lanes(mut self) -> Result<LaneChannel, IngestError> {
        self.check_required()?;
        Ok(LaneChannel {
            t: self.take_f64("t").unwrap_or_default(),
            left: self.take_f64("left").unwrap_or_default(),
            right: self.take_f64("right").unwrap_or_default(),
            quality: self.take_f64("quality"),
        })
    }
}

fn expected(kind: Kind) -> &'static str {
    match kind {
        Kind::F64 => "a number",
        Kind::Bool => "a 0/1 flag",
        Kind::I64 => "an integer",
        Kind::Class => CLASS_EXPECTED,
    }
}

fn trim(b: &[u8]) -> &[u8] {
    b.trim_ascii()
}

pub(crate) use crate::ingest::number::parse_f64;

/// The canonical classes, in the order names are tried.
const CLASSES: [TargetClass; 6] = [
    TargetClass::Car,
    TargetClass::Truck,
    TargetClass::Motorcycle,
    TargetClass::Bicycle,
    TargetClass::Pedestrian,
    TargetClass::Unknown,
];

/// A canonical class name in bytes, case-insensitive (what [`class_fast`] gives for UTF-8 text).
pub(crate) fn class_bytes(b: &[u8]) -> Option<TargetClass> {
    let b = b.trim_ascii();
    CLASSES.into_iter().find(|c| c.as_str().as_bytes().eq_ignore_ascii_case(b))
}

/// A canonical class name, case-insensitive, without allocating.
pub(crate) fn class_fast(s: &str) -> Option<TargetClass> {
    let s = s.trim();
    CLASSES.into_iter().find(|c| c.as_str().eq_ignore_ascii_case(s))
}

pub(crate) fn parse_bool(b: &[u8]) -> Option<bool> {
    match trim(b) {
        b"0" | b"false" | b"False" | b"FALSE" | b"0.0" => Some(false),
        b"1" | b"true" | b"True" | b"TRUE" | b"1.0" => Some(true),
        _ => None,
    }
}

pub(crate) fn parse_i64(b: &[u8]) -> Option<i64> {
    let s = std::str::from_utf8(trim(b)).ok()?;
    s.parse::<i64>().ok().or_else(|| {
        let x = s.parse::<f64>().ok()?;
        (x.fract() == 0.0 && x.abs() < 9.0e15).then_some(x as i64)
    })
}

/// Appends `x` so that parsing the text gives back the same bits (shortest round-trip form).
/// NaN and infinities are written as `NaN`, `inf`, `-inf` (`json = false`) or `null` (`json = true`).
pub(crate) fn push_f64(out: &mut Vec<u8>, x: f64, json: bool) {
    if x.is_finite() {
        // serde_json formats floats with ryu: the shortest text that reads back bit-exactly, "-0.0" included.
        let _ = serde_json::to_writer(&mut *out, &x);
    } else if json {
        out.extend_from_slice(b"null");
    } else if x.is_nan() {
        out.extend_from_slice(b"NaN");
    } else if x > 0.0 {
        out.extend_from_slice(b"inf");
    } else {
        out.extend_from_slice(b"-inf");
    }
}

#[cfg(test)]
mod push_tests;

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_is_two_words() {
        // A string boxed (`Cell::S`), so that the cells every message fills and the optional cells the
        // decoders return stay at two words.
        assert_eq!(std::mem::size_of::<Cell>(), 16);
        assert_eq!(std::mem::size_of::<Option<Cell>>(), 16);
    }

    #[test]
    fn floats_round_trip_bit_exact_through_text() {
        for x in [0.1, -0.0, 1e-300, 5e-324, 1.7976931348623157e308, 123456.789, -2.5e-7, 1.0] {
            let mut b = Vec::new();
            push_f64(&mut b, x, false);
            assert_eq!(parse_f64(&b).unwrap().to_bits(), x.to_bits(), "{}", String::from_utf8_lossy(&b));
        }
        let mut b = Vec::new();
        push_f64(&mut b, f64::NAN, false);
        assert!(parse_f64(&b).unwrap().is_nan());
        assert!(parse_f64(b"").unwrap().is_nan());
        assert_eq!(parse_f64(b" 2.5 "), Some(2.5));
        assert_eq!(parse_f64(b"abc"), None);
    }

    #[test]
    fn ints_and_flags() {
        assert_eq!(parse_i64(b"12"), Some(12));
        assert_eq!(parse_i64(b"12.0"), Some(12));
        assert_eq!(parse_i64(b"1.5"), None);
        assert_eq!(parse_bool(b"1"), Some(true));
        assert_eq!(parse_bool(b"yes"), None);
    }
}
