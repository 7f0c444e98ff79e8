//! Warnings: what a command that finished reports about the inputs it skipped or found problems in, in a
//! structured form ([`Warning`]: file, channel, row, kind, message), how a command finished ([`Outcome`]: exit 0
//! or 3) or failed with warnings ([`Failure`]), and the two forms they are shown in: grouped by kind on the
//! terminal ([`grouped_warnings`]) and one row each in `warnings.csv` ([`warnings_csv`]).
//!
//! A warning is built directly from an ingest [`Problem`] (`Warning::from(&problem)`) or from the one-line text
//! the stages write today (`Warning::from(text)`, parsed by [`Warning::parse`]).

use crate::format::thousands;
use crate::ingest::Problem;
use std::fmt;

/// One warning: the file it is about, the channel, the 1-based data row (not the file line: headers and comment
/// lines are not counted), its kind (for grouping) and the message; [`Warning::text`] is the line as printed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// File (or trip folder); empty when the warning names none.
    pub file: String,
    /// `ego`, `targets`, `lanes`, `trip`, or empty.
    pub channel: String,
    /// Data row, when the warning is at one row.
    pub row: Option<usize>,
    /// The kind of message, the key of its group on the terminal: a stable id ([`KINDS`]: `csv.truncated_row`,
    /// `commonroad.obstacles_enter`, …) for the messages whose text holds names or lists (a model name such as
    /// `TOYOTA_RAV4`, a list of obstacle ids), else the channel and the message with every word that holds a
    /// digit masked as a whole (`ego: speed # m/s is negative`).
    pub kind: String,
    /// How the group of [`Warning::kind`] is titled on the terminal.
    pub title: String,
    /// What is wrong, with the values; a stage prefix (`extract: `, `skipped: `) stays in front.
    pub message: String,
    /// The whole line, as printed on the terminal.
    text: String,
}

/// The channels that have a column of their own in `warnings.csv`.
const CHANNELS: [&str; 4] = ["ego", "targets", "lanes", "trip"];

impl Warning {
    /// A warning from its parts; its text is `file: channel row N: message` (or `file: channel: message`), the form
    /// of [`Problem`].
    pub fn new(file: &str, channel: &str, row: Option<usize>, message: &str) -> Warning {
        let text = match row {
            Some(r) => format!("{file}: {channel} row {r}: {message}"),
            None => format!("{file}: {channel}: {message}"),
        };
        Self::with_text(file.to_string(), channel.to_string(), row, message.to_string(), text)
    }

    fn with_text(file: String, channel: String, row: Option<usize>, message: String, text: String) -> Warning {
        let (kind, title) = kind_of(&channel, &message);
        Warning { file, channel, row, kind, title, message, text }
    }

    /// Splits the text of a warning of the form `[prefix: ]FILE: CHANNEL row N: MESSAGE` or
    /// `[prefix: ]FILE: CHANNEL: MESSAGE` (the form of [`Problem`]); other forms keep their text as the message,
    /// with the first part as the file when it looks like a path (`FILE: row N: MESSAGE`, `FILE: MESSAGE`).
    pub fn parse(text: &str) -> Warning {
        let w = |file: &str, channel: &str, row, message: String| {
            Self::with_text(file.to_string(), channel.to_string(), row, message, text.to_string())
        };
        let parts: Vec<&str> = text.split(": ").collect();
        for i in 0..parts.len().saturating_sub(2) {
            let (file, ch) = (parts[i], parts[i + 1]);
            let (channel, row) = match ch.split_once(" row ") {
                Some((c, r)) => (c, r.parse::<usize>().ok()),
                None => (ch, None),
            };
            if CHANNELS.contains(&channel) && (row.is_some() || !ch.contains(' ')) {
                let mut message = parts[..i].iter().map(|p| format!("{p}: ")).collect::<String>();
                message.push_str(&parts[i + 2..].join(": "));
                return w(file, channel, row, message);
            }
        }
        match parts.as_slice() {
            [first, second, rest @ ..]
                if !rest.is_empty() && second.strip_prefix("row ").is_some_and(|r| r.parse::<usize>().is_ok()) =>
            {
                let row = second.strip_prefix("row ").and_then(|r| r.parse().ok());
                w(first, "", row, rest.join(": "))
            }
            [first, rest @ ..] if !rest.is_empty() && (first.contains('/') || first.contains('.')) => {
                w(first, "", None, rest.join(": "))
            }
            _ => w("", "", None, text.to_string()),
        }
    }

    /// The line as printed on the terminal (for a warning of today's text: that text).
    pub fn text(&self) -> &str {
        &self.text
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

impl From<String> for Warning {
    fn from(text: String) -> Warning {
        Warning::parse(&text)
    }
}

impl From<&str> for Warning {
    fn from(text: &str) -> Warning {
        Warning::parse(text)
    }
}

impl From<&String> for Warning {
    fn from(text: &String) -> Warning {
        Warning::parse(text)
    }
}

/// A problem of a channel with a column of its own (`ego`, `targets`, `lanes`, `trip`) is taken field by field.
/// Any other (`file`, `mcap`, `mapping`: a trip that could not be read) keeps the columns its text has always
/// had in `warnings.csv` (the channel in front of the message), so the file does not change.
impl From<&Problem> for Warning {
    fn from(p: &Problem) -> Warning {
        if CHANNELS.contains(&p.channel.as_str()) && !p.file.contains(": ") {
            Warning::new(&p.file, &p.channel, p.row, &p.message)
        } else {
            Warning::parse(&p.to_string())
        }
    }
}

/// The message kinds with a stable id: (id, the fixed parts of the message in order, the group's title). A
/// message holding every part in order is of that kind, whatever the names, numbers and lists between them.
pub const KINDS: &[(&str, &[&str], &str)] = &[
    (
        "csv.truncated_row",
        &["the file ends inside this row (truncated?)"],
        "the file ends inside this row (truncated?): the row is dropped",
    ),
    (
        "csv.header_case",
        &["header field `", "` is not read: the optional column is `"],
        "a header field is an optional column but for case: not read",
    ),
    (
        "commonroad.obstacles_enter",
        &["obstacle(s) enter the scenario after its first time step"],
        "dynamicObstacle: obstacles enter the scenario after its first time step",
    ),
    (
        "commonroad.obstacles_leave",
        &["obstacle(s) leave it before its last time step"],
        "dynamicObstacle: obstacles leave the scenario before its last time step",
    ),
    (
        "commonroad.hole",
        &["no state at ", ": a hole, not interpolated"],
        "no state at some time steps: a hole, not interpolated",
    ),
    (
        "commonroad.states_dropped",
        &["state(s) with a time step not after the previous one or a negative velocity: dropped"],
        "states with a time step not after the previous one or a negative velocity: dropped",
    ),
    (
        "commonroad.inexact_states",
        &["state(s) without an exact position, orientation, time and velocity: not used"],
        "states without an exact position, orientation, time and velocity: not used",
    ),
    ("commonroad.obstacle_id_twice", &["id used twice: the later one is not used"], "dynamicObstacle: id used twice"),
    (
        "commonroad.obstacle_shape",
        &["no rectangle or circle shape with positive size: not used"],
        "dynamicObstacle: no rectangle or circle shape with positive size: not used",
    ),
];

/// The kind of a warning ([`Warning::kind`]) and its group's title.
fn kind_of(channel: &str, message: &str) -> (String, String) {
    for (id, parts, title) in KINDS {
        let mut rest = message;
        let all = parts.iter().all(|p| match rest.find(p) {
            Some(i) => {
                rest = &rest[i + p.len()..];
                true
            }
            None => false,
        });
        if all {
            return (id.to_string(), title.to_string());
        }
    }
    // Every word holding a digit is masked as a whole (`1.5`, `-3`, `(t=2`, `TOYOTA_RAV4`), so names with digits
    // do not split a kind and names without them stay.
    let masked: Vec<&str> =
        message.split(' ').map(|w| if w.chars().any(|c| c.is_ascii_digit()) { "#" } else { w }).collect();
    let out = masked.join(" ");
    let kind = if channel.is_empty() { out } else { format!("{channel}: {out}") };
    (kind.clone(), kind)
}

/// How a command finished when it did not fail (exit 0 or 3: `crate::cli::exit`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Everything was processed.
    Success,
    /// Finished, but some inputs were skipped or had problems; each names file, channel and row.
    Warnings(Vec<Warning>),
}

impl Outcome {
    /// Merge two outcomes, keeping every warning.
    pub fn merge(self, other: Outcome) -> Outcome {
        match (self, other) {
            (Outcome::Success, o) | (o, Outcome::Success) => o,
            (Outcome::Warnings(mut a), Outcome::Warnings(b)) => {
                a.extend(b);
                Outcome::Warnings(a)
            }
        }
    }

    /// `Warnings` when the list is not empty.
    pub fn from_warnings<W: Into<Warning>>(w: impl IntoIterator<Item = W>) -> Outcome {
        let w: Vec<Warning> = w.into_iter().map(Into::into).collect();
        if w.is_empty() { Outcome::Success } else { Outcome::Warnings(w) }
    }

    /// The warnings (none for `Success`).
    pub fn warnings(&self) -> &[Warning] {
        match self {
            Outcome::Success => &[],
            Outcome::Warnings(w) => w,
        }
    }

    /// The warnings, taken.
    pub fn into_warnings(self) -> Vec<Warning> {
        match self {
            Outcome::Success => Vec::new(),
            Outcome::Warnings(w) => w,
        }
    }
}

/// A failure that comes with the warnings of the work that was done (`run` with a failed stage: the report is
/// written, the run exits 1).
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct Failure {
    /// What failed.
    pub message: String,
    /// The warnings collected.
    pub warnings: Vec<Warning>,
}

/// The terminal form of `warnings`: one group per kind (count, how many files, the first three examples), in
/// the order each kind first appears; `full_list` names the file holding every warning.
pub fn grouped_warnings(warnings: &[Warning], full_list: Option<&str>) -> Vec<String> {
    let mut order: Vec<&str> = Vec::new();
    let mut groups: std::collections::HashMap<&str, Vec<usize>> = std::collections::HashMap::new();
    for (i, w) in warnings.iter().enumerate() {
        let g = groups.entry(w.kind.as_str()).or_default();
        if g.is_empty() {
            order.push(&w.kind);
        }
        g.push(i);
    }
    let mut lines = vec![match full_list {
        Some(f) => format!("finished with {} warning(s) (every one in {f}):", thousands(warnings.len())),
        None => format!("finished with {} warning(s):", thousands(warnings.len())),
    }];
    for k in &order {
        let members = &groups[k];
        if members.len() == 1 {
            lines.push(format!("  warning: {}", warnings[members[0]]));
            continue;
        }
        let files: std::collections::HashSet<&str> = members.iter().map(|&i| warnings[i].file.as_str()).collect();
        let unit = if members.iter().any(|&i| warnings[i].row.is_some()) { "rows" } else { "warnings" };
        let head = if files.len() > 1 {
            format!("{} {unit} in {} files: ", thousands(members.len()), thousands(files.len()))
        } else {
            format!("{} {unit}: ", thousands(members.len()))
        };
        lines.push(format!("  {head}{}", warnings[members[0]].title));
        for &i in members.iter().take(3) {
            lines.push(format!("    {}", warnings[i]));
        }
        if members.len() > 3 {
            lines.push(format!("    … and {} more", thousands(members.len() - 3)));
        }
    }
    if warnings.iter().any(|w| w.row.is_some()) {
        lines.push(
            "  (rows are data rows counted from 1, not file lines: header and comment lines are not counted)".into(),
        );
    }
    lines
}

/// `warnings.csv`: `file,channel,row,message`, one line per warning, RFC 4180 quoting.
pub fn warnings_csv(warnings: &[Warning]) -> String {
    fn q(s: &str) -> String {
        if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
    }
    let mut out = String::from("file,channel,row,message\n");
    for w in warnings {
        let row = w.row.map(|n| n.to_string()).unwrap_or_default();
        out.push_str(&format!("{},{},{row},{}\n", q(&w.file), q(&w.channel), q(&w.message)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parts(w: &Warning) -> (&str, &str, Option<usize>, &str) {
        (w.file.as_str(), w.channel.as_str(), w.row, w.message.as_str())
    }

    #[test]
    fn warnings_split_into_file_channel_row_message() {
        let text = "extract: a/t1/targets.csv: targets row 12: gap dx = -1.88 m is <= 0 m";
        let w = Warning::parse(text);
        assert_eq!(parts(&w), ("a/t1/targets.csv", "targets", Some(12), "extract: gap dx = -1.88 m is <= 0 m"));
        assert_eq!((w.text(), w.kind.as_str()), (text, "targets: extract: gap dx = # m is <= # m"));
        let w = Warning::parse("a/t1: trip: no lanes.csv: default lane used");
        assert_eq!(parts(&w), ("a/t1", "trip", None, "no lanes.csv: default lane used"));
        assert_eq!(Warning::parse("calibration unavailable").message, "calibration unavailable");
        let w = Warning::parse("ev/onsets.csv: row 45: 2 fields; row skipped");
        assert_eq!(parts(&w), ("ev/onsets.csv", "", Some(45), "2 fields; row skipped"));
    }

    #[test]
    fn a_problem_converts_field_by_field_as_its_text_would() {
        let p = |channel: &str, row| Problem {
            file: "a/t1/ego.csv".into(),
            channel: channel.into(),
            row,
            message: "column `speed`: cannot read \"x\" as a number".into(),
        };
        for problem in [p("ego", Some(7)), p("lanes", None), p("trip", None), p("mcap", None), p("file", None)] {
            let direct = Warning::from(&problem);
            assert_eq!(direct, Warning::parse(&problem.to_string()), "{problem}");
            assert_eq!(direct.text(), problem.to_string());
        }
        let w = Warning::from(&p("targets", Some(3)));
        assert_eq!(parts(&w), ("a/t1/ego.csv", "targets", Some(3), "column `speed`: cannot read \"x\" as a number"));
    }

    #[test]
    fn kinds_are_not_split_by_names_or_lists() {
        let a = Warning::parse("c/TOYOTA_RAV4/ego.csv: ego row 3: vehicle TOYOTA_RAV4 has no radar");
        let b = Warning::parse("c/HONDA_CIVIC/ego.csv: ego row 9: vehicle TOYOTA_RAV5 has no radar");
        assert_eq!(a.kind, b.kind);
        assert_eq!(a.kind, "ego: vehicle # has no radar");
        let list = |ids: &str| {
            Warning::parse(&format!(
                "s/DEU_A-1.xml: dynamicObstacle: 2 obstacle(s) enter the scenario after its first time step (first/last \
                 state): {ids}"
            ))
        };
        let (x, y) = (list("31 (t = 0.4 s), 40 (t = 1 s)"), list("7 (t = 2 s)"));
        assert_eq!((x.kind.as_str(), y.kind.as_str()), ("commonroad.obstacles_enter", "commonroad.obstacles_enter"));
        let lines = grouped_warnings(&[x, y], None);
        assert_eq!(lines[1], "  2 warnings: dynamicObstacle: obstacles enter the scenario after its first time step");
    }

    #[test]
    fn warnings_group_by_kind_with_three_examples() {
        let mut w: Vec<Warning> = (1..=5)
            .map(|i| Warning::from(format!("t{}/ego.csv: ego row {i}: speed {i}.5 m/s is negative", i % 2)))
            .collect();
        w.push("lonely warning".into());
        let lines = grouped_warnings(&w, Some("out/warnings.csv"));
        assert_eq!(
            lines,
            [
                "finished with 6 warning(s) (every one in out/warnings.csv):",
                "  5 rows in 2 files: ego: speed # m/s is negative",
                "    t1/ego.csv: ego row 1: speed 1.5 m/s is negative",
                "    t0/ego.csv: ego row 2: speed 2.5 m/s is negative",
                "    t1/ego.csv: ego row 3: speed 3.5 m/s is negative",
                "    … and 2 more",
                "  warning: lonely warning",
                "  (rows are data rows counted from 1, not file lines: header and comment lines are not counted)",
            ]
        );
        let csv = warnings_csv(&w[..1]);
        assert_eq!(csv, "file,channel,row,message\nt1/ego.csv,ego,1,speed 1.5 m/s is negative\n");
    }
}
