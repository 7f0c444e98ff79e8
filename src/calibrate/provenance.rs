//! Provenance of a calibration: a SHA-256 digest over the canonical bytes of the event tables, and the
//! creation time (RFC 3339 UTC; `SOURCE_DATE_EPOCH` fixes it for reproducible output).
//!
//! Canonical bytes: the tables sorted by (trip, event_id[, onset_t]); every record is its fields in the model's
//! declaration order, strings as UTF-8 followed by 0x00, integers and f64 bit patterns little-endian, options as a
//! tag byte (0 none, 1 some) then the value; each table is prefixed by its name and row count. The digest so
//! does not depend on file format (CSV or Parquet) or row order on disk.

use crate::events::{Event, EventSeries, EventTables, Onset};
use sha2::{Digest, Sha256};

fn put_str(h: &mut Sha256, s: &str) {
    h.update(s.as_bytes());
    h.update([0u8]);
}
fn put_f(h: &mut Sha256, x: f64) {
    // One bit pattern for every NaN, so that a NaN payload does not change the digest.
    let bits = if x.is_nan() { f64::NAN.to_bits() } else { x.to_bits() };
    h.update(bits.to_le_bytes());
}
fn put_opt_f(h: &mut Sha256, x: Option<f64>) {
    match x {
        None => h.update([0u8]),
        Some(v) => {
            h.update([1u8]);
            put_f(h, v);
        }
    }
}
fn put_vec(h: &mut Sha256, v: &[f64]) {
    h.update((v.len() as u64).to_le_bytes());
    for &x in v {
        put_f(h, x);
    }
}

/// Hex SHA-256 of the canonical bytes of `tables` (see module docs).
pub fn input_digest(tables: &EventTables) -> String {
    let mut h = Sha256::new();
    let mut events: Vec<&Event> = tables.events.iter().collect();
    events.sort_by(|a, b| a.trip.cmp(&b.trip).then(a.event_id.cmp(&b.event_id)));
    put_str(&mut h, "events");
    h.update((events.len() as u64).to_le_bytes());
    for e in events {
        put_str(&mut h, &e.trip);
        h.update(e.event_id.to_le_bytes());
        put_str(&mut h, e.kind.as_str());
        put_str(&mut h, e.label.as_str());
        put_f(&mut h, e.t_start);
        put_f(&mut h, e.t_end);
        h.update(e.lead_id.to_le_bytes());
        put_opt_f(&mut h, e.onset_t);
        put_f(&mut h, e.peak_decel);
        put_f(&mut h, e.min_ttc);
        put_f(&mut h, e.min_tm);
        put_f(&mut h, e.min_thw);
        put_opt_f(&mut h, e.crossing_t);
        match &e.section_at_onset {
            None => h.update([0u8]),
            Some(s) => {
                h.update([1u8]);
                put_str(&mut h, s);
            }
        }
    }
    let mut onsets: Vec<&Onset> = tables.onsets.iter().collect();
    onsets.sort_by(|a, b| a.trip.cmp(&b.trip).then(a.event_id.cmp(&b.event_id)).then(a.onset_t.total_cmp(&b.onset_t)));
    put_str(&mut h, "onsets");
    h.update((onsets.len() as u64).to_le_bytes());
    for o in onsets {
        put_str(&mut h, &o.trip);
        h.update(o.event_id.to_le_bytes());
        put_str(&mut h, o.label.as_str());
        for x in [o.onset_t, o.v_host, o.v_target, o.gap, o.ittc, o.tm, o.thw] {
            put_f(&mut h, x);
        }
    }
    let mut series: Vec<&EventSeries> = tables.series.iter().collect();
    series.sort_by(|a, b| a.trip.cmp(&b.trip).then(a.event_id.cmp(&b.event_id)));
    put_str(&mut h, "series");
    h.update((series.len() as u64).to_le_bytes());
    for s in series {
        put_str(&mut h, &s.trip);
        h.update(s.event_id.to_le_bytes());
        for v in [&s.t, &s.v_host, &s.a_host, &s.v_target, &s.gap, &s.ittc, &s.tm, &s.thw, &s.dy] {
            put_vec(&mut h, v);
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// RFC 3339 UTC text (`YYYY-MM-DDTHH:MM:SSZ`) of Unix seconds (proleptic Gregorian; days-from-civil inverse
/// after H. Hinnant).
pub fn rfc3339_utc(unix_seconds: i64) -> String {
    let days = unix_seconds.div_euclid(86_400);
    let secs = unix_seconds.rem_euclid(86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", secs / 3600, secs % 3600 / 60, secs % 60)
}

/// Creation time: `SOURCE_DATE_EPOCH` (integer seconds) when set and valid, else the system clock.
pub fn creation_time() -> String {
    let from_env = std::env::var("SOURCE_DATE_EPOCH").ok().and_then(|s| s.trim().parse::<i64>().ok());
    let secs = from_env.unwrap_or_else(|| {
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs() as i64).unwrap_or(0)
    });
    rfc3339_utc(secs)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_known_dates() {
        assert_eq!(rfc3339_utc(0), "1970-01-01T00:00:00Z");
        // `date -u -d @1700000000` → Tue Nov 14 22:13:20 UTC 2023.
        assert_eq!(rfc3339_utc(1_700_000_000), "2023-11-14T22:13:20Z");
        // Leap day: `date -u -d @951782400` → Tue Feb 29 00:00:00 UTC 2000.
        assert_eq!(rfc3339_utc(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(rfc3339_utc(-1), "1969-12-31T23:59:59Z");
    }

    #[test]
    fn digest_ignores_row_order_but_not_values() {
        use crate::events::{EventKind, Label};
        let ev = |id: u32| Event {
            trip: "a".into(),
            event_id: id,
            kind: EventKind::CarFollowing,
            label: Label::Normal,
            t_start: 0.0,
            t_end: 5.0,
            lead_id: 1,
            onset_t: None,
            peak_decel: 0.1,
            min_ttc: f64::INFINITY,
            min_tm: 2.0,
            min_thw: 1.5,
            crossing_t: None,
            section_at_onset: None,
            entry_t: None,
            truncated: None,
            alarm_start_t: 0.0,
            exposure_s: 15.0,
            driver: None,
        };
        let a = EventTables { events: vec![ev(1), ev(2)], ..Default::default() };
        let b = EventTables { events: vec![ev(2), ev(1)], ..Default::default() };
        assert_eq!(input_digest(&a), input_digest(&b));
        assert_eq!(input_digest(&a).len(), 64);
        let mut c = a.clone();
        c.events[0].min_tm = 2.0000001;
        assert_ne!(input_digest(&a), input_digest(&c));
    }
}
