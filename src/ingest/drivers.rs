//! The `--drivers` file of `ndrisk extract` (docs/ingest.md "Drivers"): CSV with the header `trip,driver`, one
//! row per trip — the trip id (as in `trip.toml` / the MCAP trip metadata, or the folder / file name when the
//! trip has none) and a pseudonymous driver id. It sets the trip's `driver`, or overrides the one the trip names.
//! Driver ids are pseudonyms: keep the table from names to ids outside the logs and this file.

use std::collections::BTreeMap;

/// Longest driver id accepted, bytes.
pub const MAX_DRIVER_ID_BYTES: usize = 256;

/// Why a drivers file was refused; every message names the file and, where it applies, the row (row 1 = the
/// first data row).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("drivers file {file}: {why}")]
pub struct DriversError {
    /// The file as named by the user.
    pub file: String,
    /// What is wrong.
    pub why: String,
}

/// Checks one driver id: not empty, no control characters, at most [`MAX_DRIVER_ID_BYTES`].
pub fn check_driver_id(id: &str) -> Result<(), String> {
    if id.is_empty() {
        return Err("the driver id is empty".into());
    }
    if id.len() > MAX_DRIVER_ID_BYTES {
        return Err(format!("the driver id is longer than {MAX_DRIVER_ID_BYTES} bytes"));
    }
    if id.chars().any(char::is_control) {
        return Err(format!("the driver id {id:?} holds a control character"));
    }
    Ok(())
}

/// Parses a drivers file: trip id → driver id. A trip listed twice is refused, even with the same driver.
pub fn parse_drivers(text: &str, file: &str) -> Result<BTreeMap<String, String>, DriversError> {
    let err = |why: String| DriversError { file: file.to_string(), why };
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).flexible(false).from_reader(text.as_bytes());
    let header: Vec<String> = rdr.headers().map_err(|e| err(e.to_string()))?.iter().map(str::to_string).collect();
    if header != ["trip", "driver"] {
        return Err(err(format!("the header is `{}`, expected `trip,driver`", header.join(","))));
    }
    let mut map = BTreeMap::new();
    for (i, rec) in rdr.records().enumerate() {
        let row = i + 1;
        let rec = rec.map_err(|e| err(format!("row {row}: {e}")))?;
        let (trip, driver) = (&rec[0], &rec[1]);
        if trip.is_empty() {
            return Err(err(format!("row {row}: the trip id is empty")));
        }
        check_driver_id(driver).map_err(|why| err(format!("row {row} (trip `{trip}`): {why}")))?;
        if map.insert(trip.to_string(), driver.to_string()).is_some() {
            return Err(err(format!("row {row}: trip `{trip}` is listed twice")));
        }
    }
    Ok(map)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn rows_map_trips_to_drivers() {
        let m = parse_drivers("trip,driver\ntrip_0001, d01\npart1/2-3,d02\n", "d.csv").unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!(m["trip_0001"], "d01");
        assert_eq!(m["part1/2-3"], "d02");
        assert!(parse_drivers("trip,driver\n", "d.csv").unwrap().is_empty());
    }

    #[test]
    fn bad_files_name_the_file_and_row() {
        let e = |text: &str| parse_drivers(text, "d.csv").unwrap_err().to_string();
        assert_eq!(e("trip,name\nt,d\n"), "drivers file d.csv: the header is `trip,name`, expected `trip,driver`");
        assert_eq!(e("trip,driver\nt,d1\nt,d1\n"), "drivers file d.csv: row 2: trip `t` is listed twice");
        assert_eq!(e("trip,driver\nt,\n"), "drivers file d.csv: row 1 (trip `t`): the driver id is empty");
        assert!(
            e("trip,driver\nt,d1,x\n").starts_with("drivers file d.csv: row 1: "),
            "{}",
            e("trip,driver\nt,d1,x\n")
        );
        assert!(e("trip,driver\n,d1\n").contains("row 1: the trip id is empty"));
        assert!(e("trip,driver\nt,a\u{7}b\n").contains("control character"));
    }
}
