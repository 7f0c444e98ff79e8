//! ndrisk's own layout in CDR (`message_encoding = "cdr"`, `ros2msg` schemas `ndrisk/msg/Ego`,
//! `ndrisk/msg/TargetFrame`, `ndrisk/msg/Lanes`): the same channels, topics and messages as the JSON layout,
//! each column a field of its natural type (`float64`, `bool`, `int64`, `string` for the class), in column
//! order; a frame is `float64 t` and `ndrisk/Target[] targets`. The schema text lists only the columns the
//! trip has (like the channel metadata `columns`). Read back by the CDR decoder like any ROS 2 bag, and by
//! every ROS 2 / MCAP tool (the schemas are plain message definitions). Little-endian, XCDR1.

use crate::ingest::channels::Channel;
use crate::ingest::csv::Out;

fn type_of(c: &Out<'_>) -> &'static str {
    match c {
        Out::F(_) => "float64",
        Out::B(_) => "bool",
        Out::I(_) => "int64",
        Out::C(_) => "string",
    }
}

/// Schema name of a channel in the CDR layout.
pub(crate) fn schema_name(ch: Channel) -> &'static str {
    match ch {
        Channel::Ego => "ndrisk/msg/Ego",
        Channel::Targets => "ndrisk/msg/TargetFrame",
        Channel::Lanes => "ndrisk/msg/Lanes",
    }
}

/// The `ros2msg` text of a channel with these columns.
pub(crate) fn schema(ch: Channel, cols: &[(&'static str, Out<'_>)]) -> String {
    let fields = |skip_t: bool| -> String {
        cols.iter().filter(|(n, _)| !(skip_t && *n == "t")).map(|(n, c)| format!("{} {n}\n", type_of(c))).collect()
    };
    match ch {
        Channel::Targets => format!(
            "# ndrisk target frame (docs/data-format.md)\nfloat64 t\nndrisk/Target[] targets\n{}\nMSG: ndrisk/Target\n{}",
            "=".repeat(80),
            fields(true)
        ),
        _ => format!("# ndrisk {} sample (docs/data-format.md)\n{}", ch.name(), fields(false)),
    }
}

/// CDR writer: alignment counts from after the 4-byte encapsulation header.
struct W<'a>(&'a mut Vec<u8>);

impl W<'_> {
    fn pad(&mut self, n: usize) {
        let len = self.0.len() - 4;
        self.0.resize(4 + len.next_multiple_of(n), 0);
    }
    fn value(&mut self, c: &Out<'_>, i: usize) {
        match c {
            Out::F(v) => {
                self.pad(8);
                self.0.extend_from_slice(&v[i].to_le_bytes());
            }
            Out::B(v) => self.0.push(u8::from(v[i])),
            Out::I(v) => {
                self.pad(8);
                self.0.extend_from_slice(&v[i].to_le_bytes());
            }
            Out::C(v) => {
                let s = v[i].as_str().as_bytes();
                self.pad(4);
                self.0.extend_from_slice(&(s.len() as u32 + 1).to_le_bytes());
                self.0.extend_from_slice(s);
                self.0.push(0);
            }
        }
    }
}

/// One ego or lanes sample (row `i`).
pub(crate) fn sample(out: &mut Vec<u8>, cols: &[(&'static str, Out<'_>)], i: usize) {
    out.extend_from_slice(&[0, 1, 0, 0]);
    let mut w = W(out);
    for (_, c) in cols {
        w.value(c, i);
    }
}

/// One target frame: rows `a..b`, all with time `t`.
pub(crate) fn frame(out: &mut Vec<u8>, cols: &[(&'static str, Out<'_>)], t: f64, a: usize, b: usize) {
    out.extend_from_slice(&[0, 1, 0, 0]);
    let mut w = W(out);
    w.0.extend_from_slice(&t.to_le_bytes());
    w.0.extend_from_slice(&((b - a) as u32).to_le_bytes());
    for r in a..b {
        for (name, c) in cols {
            if *name != "t" {
                w.value(c, r);
            }
        }
    }
}
