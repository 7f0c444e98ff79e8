//! The report's "Everyday driving" section: what the logs say without a single hard braking — how often the
//! calibration(s) would warn over the car following (`alarms`, docs/statistics.md "False alarms per hour of
//! driving") and where the ordinary (non-dangerous) braking onsets lie (docs/events.md "Ordinary braking onsets",
//! descriptive, not Table 1).

use crate::alarms::AlarmsSummary;
use crate::event_set::Summary as EventSetSummary;
use crate::event_set::ordinary::Measure;
use crate::report::html::{Figure, FigureContent, Section, Table, num};
use std::path::Path;

fn opt(x: Option<f64>, d: usize) -> String {
    x.map_or_else(|| "—".into(), |v| num(v, d))
}

fn alarm_table(s: &AlarmsSummary) -> Table {
    let mut t = Table {
        caption: format!(
            "Alarms over the car following of {} trips outside dangerous events and ADAS (an RL ≥ k alarm = a run of \
             samples at RL ≥ k; 95 % cluster-bootstrap intervals over {} {}s{})",
            s.trips_read,
            s.clusters,
            s.cluster_by,
            s.interval_note.as_ref().map(|n| format!("; {n}")).unwrap_or_default()
        ),
        header: ["calibration", "hours", "km", "level", "alarms", "per hour", "95 % CI", "per 100 km"]
            .map(String::from)
            .to_vec(),
        ..Default::default()
    };
    for c in &s.calibrations {
        for l in &c.levels {
            let ci = l.per_hour_ci.map_or_else(|| "—".into(), |i| format!("{}–{}", num(i.lo, 2), num(i.hi, 2)));
            t.rows.push(vec![
                c.calibration.clone(),
                num(c.exposure_h, 2),
                num(c.distance_km, 1),
                format!("RL ≥ {}", l.level),
                l.alarms.to_string(),
                opt(l.per_hour, 2),
                ci,
                opt(l.per_100km, 2),
            ]);
        }
    }
    t
}

fn onset_row(name: &str, unit: &str, m: &Measure) -> Vec<String> {
    let p = m.percentiles;
    let line = m.against_speed.map_or_else(
        || "—".into(),
        |f| format!("{} + {}·v (R² {})", num(f.intercept, 3), num(f.slope, 4), num(f.r2, 2)),
    );
    vec![
        format!("{name} ({unit})"),
        m.n.to_string(),
        m.not_finite.to_string(),
        opt(p.map(|p| p[0]), 3),
        opt(p.map(|p| p[1]), 3),
        opt(p.map(|p| p[2]), 3),
        line,
    ]
}

/// The section, when there is anything to show.
pub fn everyday(alarms: Option<&AlarmsSummary>, events: &EventSetSummary, alarms_dir: &Path) -> Option<Section> {
    let ordinary = events.ordinary_braking_onsets.as_ref();
    if alarms.is_none() && ordinary.is_none() {
        return None;
    }
    let mut sec =
        Section { title: "Everyday driving: alarms and ordinary braking onsets".into(), ..Default::default() };
    sec.paragraphs.push(
        "What the logs say without a hard braking: how often the risk levels would warn over ordinary car \
         following (a deployment team's first question; the paper's RL1 needs PR1 and OR1 together to avoid \
         excessive false alarms), and where drivers start their everyday brakings."
            .into(),
    );
    if let Some(s) = alarms {
        sec.tables.push(alarm_table(s));
        if let Ok(svg) = std::fs::read_to_string(alarms_dir.join("alarms_rates.svg")) {
            sec.figures.push(Figure {
                caption: "Alarms per hour of car following by the ego's speed at the alarm's start (alarms/alarms.csv \
                          lists every alarm)."
                    .into(),
                content: FigureContent::Svg(svg),
            });
        }
    }
    if let Some(o) = ordinary {
        sec.paragraphs.push(format!(
            "Ordinary braking onsets, {}. The line's p-value would treat the onsets as independent, so none is shown.",
            o.note
        ));
        let mut t = Table {
            caption: format!("1/TTC and TM at the {} onsets of the non-dangerous car-following brakings", o.onsets),
            header: ["measure", "n", "not finite", "5th pct", "median", "95th pct", "least squares against v (m/s)"]
                .map(String::from)
                .to_vec(),
            ..Default::default()
        };
        t.rows.push(onset_row("1/TTC", "1/s", &o.ittc));
        t.rows.push(onset_row("TM", "s", &o.tm));
        sec.tables.push(t);
    }
    Some(sec)
}
