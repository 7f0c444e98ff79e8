//! Event labels (docs/events.md §6), from the ego's deceleration and ADAS flag only:
//!
//! - **dangerous**: a braking phase whose onset lies inside the event (the driver was following the lead or the
//!   cutting-in target) with peak deceleration ≥ `dangerous_decel_g` (0.4 g, the paper's VDR trigger, 2.2);
//! - **normal**: no deceleration beyond `normal_max_decel_g` (0.25 g) anywhere in the event and no ADAS;
//! - **ambiguous**: anything else (excluded from the ROC).
//!
//! Labels never look at TTC or TM: the ROC (Fig. 13) evaluates detectors *built on* TTC and TM against these
//! labels, so a label derived from them would make the detectors look better than they are.
//!
//! A `labels.csv` (`trip,event_id,label`) overrides computed labels, as the paper's manual screening does.

use super::EventSettings;
use super::model::{EventTables, Label};
use super::onset::BrakingPhase;
use std::collections::BTreeMap;

/// The label of an event with these braking phases (onset inside the event), peak deceleration over the event
/// (m/s², positive) and ADAS flag.
pub fn label(phases: &[BrakingPhase], event_peak_decel: f64, adas: bool, s: &EventSettings) -> Label {
    if phases.iter().any(|p| p.peak_decel >= s.dangerous_decel_mps2()) {
        Label::Dangerous
    } else if !adas && event_peak_decel <= s.normal_max_decel_mps2() {
        Label::Normal
    } else {
        Label::Ambiguous
    }
}

/// A problem in `labels.csv`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("labels file {file}, row {row}: {message}")]
pub struct LabelFileError {
    /// File name.
    pub file: String,
    /// 1-based data row (header = row 0).
    pub row: usize,
    /// What is wrong.
    pub message: String,
}

/// Label overrides keyed by (trip, event_id).
pub type Overrides = BTreeMap<(String, u32), Label>;

/// Parse `labels.csv` text (header `trip,event_id,label`; columns found by name).
pub fn parse_overrides(text: &str, file: &str) -> Result<Overrides, LabelFileError> {
    let err = |row: usize, message: String| LabelFileError { file: file.to_string(), row, message };
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(text.as_bytes());
    let headers = rdr.headers().map_err(|e| err(0, format!("cannot read header: {e}")))?.clone();
    let col =
        |name: &str| headers.iter().position(|h| h == name).ok_or_else(|| err(0, format!("missing column `{name}`")));
    let (ct, ce, cl) = (col("trip")?, col("event_id")?, col("label")?);
    let mut out = Overrides::new();
    for (k, rec) in rdr.records().enumerate() {
        let row = k + 1;
        let rec = rec.map_err(|e| err(row, format!("cannot read row: {e}")))?;
        let get = |c: usize| rec.get(c).unwrap_or("");
        let id: u32 =
            get(ce).parse().map_err(|_| err(row, format!("event_id `{}` is not a non-negative integer", get(ce))))?;
        let label = Label::parse(get(cl))
            .ok_or_else(|| err(row, format!("label `{}` is not one of dangerous, normal, ambiguous", get(cl))))?;
        out.insert((get(ct).to_string(), id), label);
    }
    Ok(out)
}

/// Apply overrides to events and onsets; returns one warning per override that matched no event.
pub fn apply_overrides(tables: &mut EventTables, overrides: &Overrides, file: &str) -> Vec<String> {
    let mut used = std::collections::BTreeSet::new();
    for e in &mut tables.events {
        if let Some(&l) = overrides.get(&(e.trip.clone(), e.event_id)) {
            e.label = l;
            used.insert((e.trip.clone(), e.event_id));
        }
    }
    for o in &mut tables.onsets {
        if let Some(&l) = overrides.get(&(o.trip.clone(), o.event_id)) {
            o.label = l;
        }
    }
    overrides
        .keys()
        .filter(|k| !used.contains(*k))
        .map(|(trip, id)| format!("labels file {file}: trip `{trip}` event {id} does not exist; override ignored"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::model::{Event, EventKind};

    fn phase(peak: f64) -> BrakingPhase {
        BrakingPhase { onset_t: 1.0, onset_idx: 10, end_idx: 20, peak_decel: peak }
    }

    #[test]
    fn thresholds_in_g() {
        let s = EventSettings::default();
        // 0.4 g = 3.92 m/s², 0.25 g = 2.45 m/s² (standard gravity 9.80665).
        assert_eq!(label(&[phase(3.93)], 3.93, false, &s), Label::Dangerous);
        assert_eq!(label(&[phase(3.9)], 3.9, false, &s), Label::Ambiguous);
        assert_eq!(label(&[phase(2.4)], 2.4, false, &s), Label::Normal);
        assert_eq!(label(&[], 1.0, true, &s), Label::Ambiguous); // ADAS never normal
        assert_eq!(label(&[phase(5.0)], 5.0, true, &s), Label::Dangerous);
    }

    #[test]
    fn overrides_parse_apply_and_report() {
        let text = "trip,event_id,label\nt1,1,normal\nt9,4,dangerous\n";
        let o = parse_overrides(text, "labels.csv").unwrap_or_default();
        assert_eq!(o.len(), 2);
        let ev = Event {
            trip: "t1".into(),
            event_id: 1,
            kind: EventKind::CarFollowing,
            label: Label::Dangerous,
            t_start: 0.0,
            t_end: 6.0,
            lead_id: 3,
            onset_t: None,
            peak_decel: 4.0,
            min_ttc: 3.0,
            min_tm: 1.0,
            min_thw: 1.0,
            crossing_t: None,
            section_at_onset: None,
            entry_t: None,
            truncated: None,
            alarm_start_t: 0.0,
            exposure_s: 15.0,
            driver: None,
        };
        let mut tables = EventTables { events: vec![ev], ..Default::default() };
        let w = apply_overrides(&mut tables, &o, "labels.csv");
        assert_eq!(tables.events[0].label, Label::Normal);
        assert_eq!(w.len(), 1);
        assert!(w[0].contains("t9") && w[0].contains('4'));
        let bad = parse_overrides("trip,event_id,label\nt1,x,normal\n", "l.csv");
        assert_eq!(bad.map_err(|e| e.row), Err(1));
        let bad = parse_overrides("trip,event_id,label\nt1,2,scary\n", "l.csv");
        assert!(bad.is_err_and(|e| e.message.contains("scary")));
    }
}
