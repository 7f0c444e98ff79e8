//! Cut-in statistics of section 3.3 (Fig. 16): the cutting target's lateral section y0…y4 at the driver's braking
//! onset, counted for normal and dangerous cut-ins. y2 is the lane line, y0/y1 outside the ego lane, y3/y4
//! inside (quarter-lane sections, docs/events.md §5). The paper finds most drivers brake once the target reaches the
//! lane line (y2 and beyond), which is why risk assessment of a cut-in starts at the crossing.

use crate::events::{Event, EventKind, Label};
use serde::{Deserialize, Serialize};

/// Section names in lateral order (outside → inside).
pub const SECTIONS: [&str; 5] = ["y0", "y1", "y2", "y3", "y4"];

/// Counts of one label.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SectionCounts {
    /// Cut-ins of this label.
    pub events: usize,
    /// Counts per section y0…y4.
    pub by_section: [usize; 5],
    /// Cut-ins without an onset or without a known section.
    pub no_section: usize,
    /// Share of the sectioned cut-ins whose target had reached the lane line (y2, y3, y4); `None` if none.
    pub share_at_or_past_lane_line: Option<f64>,
}

/// Fig. 16 data.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CutInStats {
    /// Section names, the order of `by_section`.
    pub sections: Vec<String>,
    /// Normal cut-ins.
    pub normal: SectionCounts,
    /// Dangerous cut-ins.
    pub dangerous: SectionCounts,
    /// Ambiguous cut-ins.
    pub ambiguous: SectionCounts,
    /// Section texts that were not y0…y4 (`trip event: text`), reported rather than guessed.
    pub unknown_sections: Vec<String>,
}

/// Counts the cut-in events.
pub fn cut_in_stats(events: &[Event]) -> CutInStats {
    let mut s = CutInStats { sections: SECTIONS.iter().map(|x| x.to_string()).collect(), ..Default::default() };
    for e in events.iter().filter(|e| e.kind == EventKind::CutIn) {
        let c = match e.label {
            Label::Normal => &mut s.normal,
            Label::Dangerous => &mut s.dangerous,
            Label::Ambiguous => &mut s.ambiguous,
        };
        c.events += 1;
        match e.section_at_onset.as_deref().filter(|_| e.onset_t.is_some()) {
            Some(sec) => match SECTIONS.iter().position(|&x| x == sec.trim()) {
                Some(i) => c.by_section[i] += 1,
                None => {
                    c.no_section += 1;
                    s.unknown_sections.push(format!("{} {}: {sec:?}", e.trip, e.event_id));
                }
            },
            None => c.no_section += 1,
        }
    }
    for c in [&mut s.normal, &mut s.dangerous, &mut s.ambiguous] {
        let total: usize = c.by_section.iter().sum();
        c.share_at_or_past_lane_line =
            (total > 0).then(|| c.by_section[2..].iter().sum::<usize>() as f64 / total as f64);
    }
    s
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn cut(id: u32, label: Label, sec: Option<&str>) -> Event {
        Event {
            trip: "t".into(),
            event_id: id,
            kind: EventKind::CutIn,
            label,
            t_start: 0.0,
            t_end: 10.0,
            lead_id: 3,
            onset_t: sec.map(|_| 5.0),
            peak_decel: 1.0,
            min_ttc: 3.0,
            min_tm: 0.5,
            min_thw: 1.0,
            crossing_t: Some(4.0),
            section_at_onset: sec.map(str::to_string),
            entry_t: None,
            truncated: None,
            alarm_start_t: 0.0,
            exposure_s: 15.0,
            driver: None,
        }
    }

    #[test]
    fn counts_sections_by_label() {
        let ev = vec![
            cut(1, Label::Normal, Some("y2")),
            cut(2, Label::Normal, Some("y3")),
            cut(3, Label::Normal, Some("y1")),
            cut(4, Label::Dangerous, Some("y2")),
            cut(5, Label::Dangerous, None),
            cut(6, Label::Dangerous, Some("middle")),
        ];
        let s = cut_in_stats(&ev);
        assert_eq!(s.normal.by_section, [0, 1, 1, 1, 0]);
        assert_eq!(s.normal.share_at_or_past_lane_line, Some(2.0 / 3.0));
        assert_eq!(s.dangerous.events, 3);
        assert_eq!(s.dangerous.by_section, [0, 0, 1, 0, 0]);
        assert_eq!(s.dangerous.no_section, 2);
        assert_eq!(s.unknown_sections, vec!["t 6: \"middle\"".to_string()]);
        assert_eq!(s.ambiguous.share_at_or_past_lane_line, None);
    }
}
