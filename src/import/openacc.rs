//! JRC OpenACC platoon files → one [`Trip`] per leader → follower pair, seen from the follower.
//!
//! Source: European Commission Joint Research Centre, OpenACC database (Makridis et al., "OpenACC. An open
//! database of car-following experiments to study the properties of commercial ACC systems", Transportation
//! Research Part C 125 (2021) 103047).
//!
//! Layout: key-value header lines (`Date,D,M,YYYY`, `Vehicle_order,<veh1>,…`, `Number_of_vehicles,N`,
//! `ACC,0|1|2`, `Distance_setting,S|M|L|SL|`), then a table with `Time` (s), per vehicle index i `Speed<i>` (m/s),
//! `E<i>`, `N<i>`, `Lon<i>`, `Lat<i>`, `Alt<i>`, and `IVS<i>` (m) = bumper-to-bumper gap from vehicle i (ahead) to
//! vehicle i+1 (behind).
//!
//! Mapping of pair (i, i+1), trip id `<file stem>/<i>-<i+1>`, times as in `Time`:
//! - ego: `t` = Time, `speed` = Speed<i+1>, `accel` = [`derive_accel`] of that speed, `adas` from the ACC header
//!   (1 → all 1, 0 → all 0, 2 mixed → [`MixedAcc`], default: column left out, because the file does not say which
//!   vehicles drove on ACC).
//! - targets (one track, id = i, class car): `dx` = IVS<i>, `dy` = 0, `vx_rel` = Speed<i> − Speed<i+1>.
//! - no lanes (the tool then assumes a 3.5 m lane centred on the ego).
//!
//! Nothing is invented. A row whose `Time` is unreadable or not increasing is dropped for all pairs. An ego row
//! needs Speed<i+1> (a number ≥ 0) and a derivable acceleration; a target row additionally needs Speed<i> and
//! IVS<i> > `min_gap_m` (gaps ≤ 0 are GNSS errors at standstill). A target row that fails is dropped while its
//! ego row is kept (the extractor sees a target dropout). Every drop is reported as a [`Problem`], grouped into
//! runs of consecutive rows.

use super::{AccelFilter, ImportError, Problem, derive_accel, file_problem, number, run_problem, runs};
use crate::ingest::{EgoChannel, TargetChannel, TargetClass, Trip, TripMeta};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The attribution written into every trip's notes.
pub const ATTRIBUTION: &str = "JRC OpenACC database (European Commission Joint Research Centre), Makridis et al., \
\"OpenACC. An open database of car-following experiments to study the properties of commercial ACC systems\", \
Transportation Research Part C 125 (2021) 103047";

/// What `adas` becomes for a file with `ACC,2` (mixed platoon; the file does not say which vehicle used ACC).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MixedAcc {
    /// Leave the `adas` column out (unknown) and warn.
    #[default]
    Omit,
    /// Mark every sample as ADAS-controlled (conservative: no event is extracted).
    On,
    /// Mark every sample as manual.
    Off,
}

/// Settings of the OpenACC importer (`[import.openacc]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OpenaccSettings {
    /// Speed-derivative filter for the follower's acceleration.
    pub accel: AccelFilter,
    /// Gaps at or below this (m) are not real (GNSS error at standstill): those target rows are dropped.
    pub min_gap_m: f64,
    /// `adas` for files with `ACC,2`.
    pub acc_mixed: MixedAcc,
    /// Write `adas` from the `ACC` header (default). `false` leaves the column out, so that the braking of ACC
    /// followers can be extracted as events (the extractor never takes events from ADAS-active samples).
    pub use_acc_header: bool,
}

impl Default for OpenaccSettings {
    fn default() -> Self {
        Self { accel: AccelFilter::default(), min_gap_m: 0.0, acc_mixed: MixedAcc::Omit, use_acc_header: true }
    }
}

/// The header lines of an OpenACC file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OpenaccHeader {
    /// `D.M.YYYY` as in the file.
    pub date: String,
    /// Vehicle names, index 1 first.
    pub vehicles: Vec<String>,
    /// `Number_of_vehicles`.
    pub number_of_vehicles: Option<usize>,
    /// `ACC`: 0 all manual, 1 all ACC, 2 mixed.
    pub acc: Option<u8>,
    /// `Distance_setting` (ACC time-gap setting), empty for manual driving.
    pub distance_setting: String,
}

/// Result of importing one file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OpenaccImport {
    /// The header.
    pub header: OpenaccHeader,
    /// One trip per imported pair, in leader-index order.
    pub trips: Vec<Trip>,
    /// Everything dropped or skipped.
    pub warnings: Vec<Problem>,
}

/// One table cell.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Cell {
    Num(f64),
    Empty,
    /// Not a finite number; the text is in the record.
    Bad,
}

fn cell(text: Option<&str>) -> Cell {
    match text.map(str::trim) {
        None | Some("") => Cell::Empty,
        t => number(t).map_or(Cell::Bad, Cell::Num),
    }
}

/// The file stem used in trip ids (`short_setting__dynamic_part1.csv` → `short_setting__dynamic_part1`).
pub fn file_stem(file_name: &str) -> String {
    let base = file_name.rsplit(['/', '\\']).next().unwrap_or(file_name);
    base.strip_suffix(".csv").or_else(|| base.strip_suffix(".CSV")).unwrap_or(base).to_string()
}

/// Most vehicles (`Number_of_vehicles`, and the index `i` of `Speed<i>` / `IVS<i>` columns) accepted; the
/// OpenACC campaigns have at most 11. A larger count is an error, not an allocation.
pub const MAX_VEHICLES: usize = 1000;

/// `Number_of_vehicles`: a whole number in `[1, MAX_VEHICLES]`.
fn vehicle_count(value: Option<&str>, file: &str, line_no: usize) -> Result<Option<usize>, ImportError> {
    let Some(v) = value else { return Ok(None) };
    match v.parse::<usize>() {
        Ok(n) if (1..=MAX_VEHICLES).contains(&n) => Ok(Some(n)),
        _ => Err(ImportError::Format {
            file: file.to_string(),
            message: format!(
                "line {line_no}: Number_of_vehicles = {}: must be a whole number in [1, {MAX_VEHICLES}]",
                crate::ingest::error::snippet(v)
            ),
        }),
    }
}

/// Parse the header lines; returns the header and the byte offset of the table header line (`Time,…`).
fn parse_header(text: &str, file: &str) -> Result<(OpenaccHeader, usize), ImportError> {
    let mut header = OpenaccHeader::default();
    let mut offset = 0usize;
    let (mut saw_order, mut saw_acc) = (false, false);
    for (line_no, line) in text.split_inclusive('\n').enumerate() {
        let fields: Vec<&str> = line.trim_end_matches(['\r', '\n']).split(',').map(str::trim).collect();
        let key = fields.first().copied().unwrap_or("").trim_start_matches('\u{feff}');
        let rest = || fields.iter().skip(1).copied().filter(|s| !s.is_empty());
        match key {
            "Time" => {
                if !saw_order || !saw_acc {
                    return Err(ImportError::Format {
                        file: file.to_string(),
                        message: "not an OpenACC file: the header lines `Vehicle_order` and `ACC` must come \
                                  before the `Time` table header"
                            .into(),
                    });
                }
                return Ok((header, offset));
            }
            "Date" => header.date = rest().collect::<Vec<_>>().join("."),
            "Vehicle_order" => {
                saw_order = true;
                header.vehicles = rest().map(str::to_string).collect();
            }
            "Number_of_vehicles" => header.number_of_vehicles = vehicle_count(rest().next(), file, line_no + 1)?,
            "ACC" => {
                saw_acc = true;
                header.acc = rest().next().and_then(|s| s.parse().ok());
            }
            "Distance_setting" => header.distance_setting = rest().next().unwrap_or("").to_string(),
            "" if line.trim().is_empty() => {}
            other => {
                return Err(ImportError::Format {
                    file: file.to_string(),
                    message: format!(
                        "not an OpenACC file: line {} starts with {other:?}, expected a header line \
                                      (Date, Vehicle_order, Number_of_vehicles, ACC, Distance_setting) or the \
                                      `Time` table header",
                        line_no + 1
                    ),
                });
            }
        }
        offset += line.len();
        if line_no > 50 {
            break;
        }
    }
    Err(ImportError::Format { file: file.to_string(), message: "not an OpenACC file: no `Time` table header".into() })
}

/// Index `i` of a column named `<prefix><i>` (`None` when the name is not of that form); an index outside
/// `[1, MAX_VEHICLES]` (`Speed0`, `Speed18446744073709551615`, longer digit strings) is an error naming it.
fn indexed(name: &str, prefix: &str, file: &str) -> Result<Option<usize>, ImportError> {
    let Some(digits) = name.strip_prefix(prefix).filter(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    else {
        return Ok(None);
    };
    match digits.parse::<usize>() {
        Ok(i) if (1..=MAX_VEHICLES).contains(&i) => Ok(Some(i)),
        _ => Err(ImportError::Format {
            file: file.to_string(),
            message: format!(
                "column `{}`: vehicle index must be a whole number in [1, {MAX_VEHICLES}]",
                crate::ingest::error::snippet(name)
            ),
        }),
    }
}

/// The table of an OpenACC file (after the header lines): column names, rows, and where the columns are.
struct Table {
    names: Vec<String>,
    records: Vec<csv::StringRecord>,
    time_col: usize,
    /// Vehicle index → column of `Speed<i>`.
    speed_cols: BTreeMap<usize, usize>,
    /// Vehicle index → column of `IVS<i>`.
    ivs_cols: BTreeMap<usize, usize>,
    /// The file ended inside a row, which was dropped ([`super::truncated`]).
    truncated: bool,
}

impl Table {
    /// Reads the table text (from the `Time,…` header line on).
    fn read(table: &str, file: &str) -> Result<Self, ImportError> {
        let (table, truncated) = super::truncated::complete_rows(table);
        let mut reader = csv::ReaderBuilder::new().flexible(true).trim(csv::Trim::All).from_reader(table.as_bytes());
        let names: Vec<String> = reader
            .headers()
            .map_err(|e| ImportError::Csv { file: file.to_string(), row: 0, message: e.to_string() })?
            .iter()
            .map(str::to_string)
            .collect();
        let time_col = names
            .iter()
            .position(|h| h == "Time")
            .ok_or_else(|| ImportError::MissingColumn { file: file.to_string(), column: "Time".into() })?;
        let mut speed_cols = BTreeMap::new();
        let mut ivs_cols = BTreeMap::new();
        for (j, n) in names.iter().enumerate() {
            if let Some(i) = indexed(n, "Speed", file)? {
                speed_cols.insert(i, j);
            } else if let Some(i) = indexed(n, "IVS", file)? {
                ivs_cols.insert(i, j);
            }
        }
        let records: Vec<csv::StringRecord> = reader
            .records()
            .enumerate()
            .map(|(k, r)| {
                r.map_err(|e| ImportError::Csv { file: file.to_string(), row: k + 1, message: e.to_string() })
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { names, records, time_col, speed_cols, ivs_cols, truncated })
    }

    /// The cells of column `j`, one per row.
    fn column(&self, j: usize) -> Vec<Cell> {
        self.records.iter().map(|r| cell(r.get(j))).collect()
    }

    /// The text of row `k` (0-based), column `j`.
    fn raw(&self, k: usize, j: usize) -> String {
        self.records.get(k).and_then(|r| r.get(j)).unwrap_or("").to_string()
    }
}

/// Row times: `t[k]` and whether row `k` is kept for every pair (time readable and increasing); the dropped rows
/// are reported.
fn row_times(table: &Table, file: &str, warnings: &mut Vec<Problem>) -> (Vec<f64>, Vec<bool>) {
    let n = table.records.len();
    let mut t = vec![f64::NAN; n];
    let mut time_ok = vec![false; n];
    let (mut bad_time, mut back_time) = (Vec::new(), Vec::new());
    let mut last = f64::NEG_INFINITY;
    for (k, rec) in table.records.iter().enumerate() {
        match cell(rec.get(table.time_col)) {
            Cell::Num(x) if x > last => {
                t[k] = x;
                time_ok[k] = true;
                last = x;
            }
            Cell::Num(x) => back_time.push((k + 1, x)),
            _ => bad_time.push((k + 1, f64::NAN)),
        }
    }
    for r in runs(&bad_time) {
        warnings.push(run_problem(file, "Time", &r, "time empty or not a number: rows dropped"));
    }
    for r in runs(&back_time) {
        warnings.push(run_problem(file, "Time", &r, "time not after the previous row's: rows dropped"));
    }
    (t, time_ok)
}

/// The name of vehicle `i` (1-based) from `Vehicle_order`, or `vehicle<i>`.
fn vehicle_name(header: &OpenaccHeader, i: usize) -> String {
    header.vehicles.get(i.wrapping_sub(1)).cloned().unwrap_or_else(|| format!("vehicle{i}"))
}

/// Reports every vehicle that `Number_of_vehicles` declares but the table has no `Speed<i>` column for.
fn report_missing_vehicles(
    header: &OpenaccHeader,
    speed_cols: &BTreeMap<usize, usize>,
    file: &str,
    warnings: &mut Vec<Problem>,
) {
    for i in 1..=header.number_of_vehicles.unwrap_or(0) {
        if !speed_cols.contains_key(&i) {
            warnings.push(file_problem(
                file,
                &format!("Speed{i}"),
                format!(
                    "vehicle {i} ({}) has no columns: pairs {}-{i} and {i}-{} not imported",
                    vehicle_name(header, i),
                    i.saturating_sub(1),
                    i + 1
                ),
            ));
        }
    }
}

/// The `adas` value of every sample from the `ACC` header and the settings (`None`: column left out).
fn adas_value(
    header: &OpenaccHeader,
    settings: &OpenaccSettings,
    file: &str,
    warnings: &mut Vec<Problem>,
) -> Option<bool> {
    match (header.acc, settings.acc_mixed) {
        _ if !settings.use_acc_header => None,
        (Some(0), _) => Some(false),
        (Some(1), _) => Some(true),
        (Some(2), MixedAcc::On) => Some(true),
        (Some(2), MixedAcc::Off) => Some(false),
        (Some(2), MixedAcc::Omit) => {
            warnings.push(file_problem(
                file,
                "ACC",
                "ACC = 2 (mixed platoon): which vehicles used ACC is not in the \
                file, so `adas` is left out (setting import.openacc.acc_mixed)"
                    .into(),
            ));
            None
        }
        (other, _) => {
            warnings.push(file_problem(file, "ACC", format!("ACC header {other:?} is not 0, 1 or 2: `adas` left out")));
            None
        }
    }
}

/// What every pair of one file shares.
struct FileCtx<'a> {
    file: &'a str,
    header: &'a OpenaccHeader,
    table: &'a Table,
    settings: &'a OpenaccSettings,
    /// Row times ([`row_times`]).
    t: &'a [f64],
    /// Rows kept for every pair ([`row_times`]).
    time_ok: &'a [bool],
    /// `adas` of every sample ([`adas_value`]).
    adas: Option<bool>,
}

/// One leader → follower pair: leader `i`, follower `f = i + 1`, and the columns of their speeds and gap.
struct Pair {
    i: usize,
    f: usize,
    /// Column of the leader's speed.
    jl: usize,
    /// Column of the follower's speed.
    jf: usize,
    /// Column of the gap `IVS<i>`.
    jg: usize,
}

impl Pair {
    fn label(&self) -> String {
        format!("pair {}-{}", self.i, self.f)
    }
}

/// The follower's ego channel: rows with a time, a speed ≥ 0 and a derivable acceleration. Returns it with the
/// rows kept (`None`, reported, when no row is usable).
fn ego_channel(
    cx: &FileCtx<'_>,
    p: &Pair,
    vf: &[Cell],
    warnings: &mut Vec<Problem>,
) -> Option<(EgoChannel, Vec<usize>)> {
    let (file, t) = (cx.file, cx.t);
    let pair = p.label();
    let fname = &cx.table.names[p.jf];
    let (mut empty, mut bad, mut neg) = (Vec::new(), Vec::new(), Vec::new());
    let mut ego_rows = Vec::new();
    for k in 0..cx.table.records.len() {
        if !cx.time_ok[k] {
            continue;
        }
        match vf[k] {
            Cell::Num(x) if x >= 0.0 => ego_rows.push(k),
            Cell::Num(_) => neg.push((k + 1, t[k])),
            Cell::Empty => empty.push((k + 1, t[k])),
            Cell::Bad => bad.push((k + 1, t[k])),
        }
    }
    for r in runs(&empty) {
        warnings.push(run_problem(file, fname, &r, &format!("empty: ego rows of {pair} dropped")));
    }
    for r in runs(&bad) {
        let v = cx.table.raw(r.first_row - 1, p.jf);
        warnings.push(run_problem(file, fname, &r, &format!("not a number ({v:?}): ego rows of {pair} dropped")));
    }
    for r in runs(&neg) {
        let v = cx.table.raw(r.first_row - 1, p.jf);
        warnings.push(run_problem(file, fname, &r, &format!("negative speed ({v}): ego rows of {pair} dropped")));
    }
    let et: Vec<f64> = ego_rows.iter().map(|&k| t[k]).collect();
    let ev: Vec<f64> = ego_rows.iter().map(|&k| speed_at(vf, k)).collect();
    let acc = derive_accel(&et, &ev, &cx.settings.accel);
    let mut isolated = Vec::new();
    let mut ego = EgoChannel::default();
    let mut accel = Vec::new();
    let mut kept = Vec::new();
    for (n, &k) in ego_rows.iter().enumerate() {
        match acc[n] {
            Some(a) => {
                ego.t.push(et[n]);
                ego.speed.push(ev[n]);
                accel.push(a);
                kept.push(k);
            }
            None => isolated.push((k + 1, t[k])),
        }
    }
    for r in runs(&isolated) {
        warnings.push(run_problem(
            file,
            fname,
            &r,
            &format!(
                "fewer than {} speed samples within ±{} s: no acceleration derivable, ego rows of {pair} dropped",
                cx.settings.accel.min_points, cx.settings.accel.half_window_s
            ),
        ));
    }
    if kept.is_empty() {
        warnings.push(file_problem(file, fname, format!("no usable ego rows: {pair} not imported")));
        return None;
    }
    ego.accel = Some(accel);
    ego.adas = cx.adas.map(|a| vec![a; kept.len()]);
    Some((ego, kept))
}

/// The speed in a speed cell (NaN when it is not a number).
fn speed_at(v: &[Cell], k: usize) -> f64 {
    if let Cell::Num(x) = v[k] { x } else { f64::NAN }
}

/// The leader as one target track, on the ego rows `kept`: rows need a leader speed ≥ 0 and a gap above
/// `min_gap_m`; the others are dropped (reported), their ego rows stay.
fn target_channel(
    cx: &FileCtx<'_>,
    p: &Pair,
    vf: &[Cell],
    kept: &[usize],
    warnings: &mut Vec<Problem>,
) -> TargetChannel {
    let (file, t, min_gap) = (cx.file, cx.t, cx.settings.min_gap_m);
    let (vl, gap) = (cx.table.column(p.jl), cx.table.column(p.jg));
    let mut targets = TargetChannel::default();
    let (mut l_empty, mut l_bad, mut g_empty, mut g_bad, mut g_low) = (vec![], vec![], vec![], vec![], vec![]);
    for &k in kept {
        let row = (k + 1, t[k]);
        let lead = match vl[k] {
            Cell::Num(x) if x >= 0.0 => Some(x),
            Cell::Empty => {
                l_empty.push(row);
                None
            }
            _ => {
                l_bad.push(row);
                None
            }
        };
        let g = match gap[k] {
            Cell::Num(x) if x > min_gap => Some(x),
            Cell::Num(_) => {
                g_low.push(row);
                None
            }
            Cell::Empty => {
                g_empty.push(row);
                None
            }
            Cell::Bad => {
                g_bad.push(row);
                None
            }
        };
        if let (Some(vlead), Some(g)) = (lead, g) {
            targets.t.push(t[k]);
            targets.id.push(p.i as i64);
            targets.class.push(TargetClass::Car);
            targets.dx.push(g);
            targets.dy.push(0.0);
            targets.vx_rel.push(vlead - speed_at(vf, k));
        }
    }
    let (lname, gname) = (&cx.table.names[p.jl], &cx.table.names[p.jg]);
    let dropped = format!("target rows of {} dropped, ego rows kept", p.label());
    for r in runs(&l_empty) {
        warnings.push(run_problem(file, lname, &r, &format!("leader speed empty: {dropped}")));
    }
    for r in runs(&l_bad) {
        let v = cx.table.raw(r.first_row - 1, p.jl);
        warnings.push(run_problem(file, lname, &r, &format!("leader speed not a number ≥ 0 ({v:?}): {dropped}")));
    }
    for r in runs(&g_empty) {
        warnings.push(run_problem(file, gname, &r, &format!("gap empty: {dropped}")));
    }
    for r in runs(&g_bad) {
        let v = cx.table.raw(r.first_row - 1, p.jg);
        warnings.push(run_problem(file, gname, &r, &format!("gap not a number ({v:?}): {dropped}")));
    }
    for r in runs(&g_low) {
        let v = cx.table.raw(r.first_row - 1, p.jg);
        warnings.push(run_problem(
            file,
            gname,
            &r,
            &format!("gap ≤ {min_gap} m (first {v} m; GNSS error at standstill): {dropped}"),
        ));
    }
    targets
}

/// The trip of one pair (`None` when the follower has no usable row).
fn pair_trip(cx: &FileCtx<'_>, p: &Pair, stem: &str, warnings: &mut Vec<Problem>) -> Option<Trip> {
    let vf = cx.table.column(p.jf);
    let (ego, kept) = ego_channel(cx, p, &vf, warnings)?;
    let targets = target_channel(cx, p, &vf, &kept, warnings);
    let (i, f, header, file) = (p.i, p.f, cx.header, cx.file);
    let leader = vehicle_name(header, i);
    let follower = vehicle_name(header, f);
    let acc_text = header.acc.map_or_else(|| "unknown".to_string(), |a| a.to_string());
    let notes = format!(
        "{ATTRIBUTION}. File {base}, date {date}, ACC = {acc_text}, distance setting {ds}. Ego = follower vehicle \
         {f} ({follower}); target = leader vehicle {i} ({leader}), gap = IVS{i}. Imported by `ndrisk import \
         openacc`: accel = local least-squares slope of Speed{f} over ±{h} s.",
        base = file.rsplit(['/', '\\']).next().unwrap_or(file),
        date = header.date,
        ds = if header.distance_setting.is_empty() { "none" } else { &header.distance_setting },
        h = cx.settings.accel.half_window_s,
    );
    Some(Trip {
        // OpenACC names vehicles, not drivers (docs/import.md "Drivers"): the driver stays unknown.
        meta: TripMeta {
            id: format!("{stem}/{i}-{f}"),
            vehicle: follower,
            source: "openacc".into(),
            notes,
            driver: None,
        },
        ego,
        targets,
        lanes: None,
    })
}

/// Parse one OpenACC file (`file_name` is used in trip ids and messages). Phases: header lines
/// ([`parse_header`]), the table ([`Table::read`]), row times ([`row_times`]), header checks
/// ([`report_missing_vehicles`], [`adas_value`]), then per leader → follower pair the ego channel
/// ([`ego_channel`]) and the target track ([`target_channel`]).
pub fn parse_openacc(text: &str, file_name: &str, settings: &OpenaccSettings) -> Result<OpenaccImport, ImportError> {
    settings.accel.check()?;
    let file = file_name;
    let (header, offset) = parse_header(text, file)?;
    let table = Table::read(text.get(offset..).unwrap_or(""), file)?;
    let mut warnings = Vec::new();
    if table.truncated {
        let row = Some(table.records.len() + 1);
        warnings.push(Problem {
            file: file.to_string(),
            channel: "file".into(),
            row,
            message: super::truncated::message(),
        });
    }
    let (t, time_ok) = row_times(&table, file, &mut warnings);
    report_missing_vehicles(&header, &table.speed_cols, file, &mut warnings);
    let adas = adas_value(&header, settings, file, &mut warnings);
    let cx = FileCtx { file, header: &header, table: &table, settings, t: &t, time_ok: &time_ok, adas };
    let stem = file_stem(file);
    let mut trips = Vec::new();
    for (&i, &jl) in &table.speed_cols {
        let f = i + 1;
        let Some(&jf) = table.speed_cols.get(&f) else { continue };
        let Some(&jg) = table.ivs_cols.get(&i) else {
            warnings.push(file_problem(
                file,
                &format!("IVS{i}"),
                format!("no IVS{i} column: pair {i}-{f} not imported"),
            ));
            continue;
        };
        trips.extend(pair_trip(&cx, &Pair { i, f, jl, jf, jg }, &stem, &mut warnings));
    }
    if trips.is_empty() {
        warnings.push(file_problem(file, "file", "no leader → follower pair with data: nothing imported".into()));
    }
    Ok(OpenaccImport { header, trips, warnings })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small hand-made file: vehicles 1, 2, 4 (3 has no columns), vehicle 1 → 2 gap with an empty cell and a
    /// negative gap, one empty follower speed.
    fn sample() -> String {
        let mut s = String::from(
            "Date,8,10,2019\nVehicle_order,LEAD,CAR_A,CAR_B,CAR_C,\nNumber_of_vehicles,4\nACC,1\nDistance_setting,S\n\
             Time,Speed1,E1,Speed2,E2,Speed4,E4,IVS1,IVS2,IVS3\n",
        );
        for k in 0..20 {
            let t = 10.0 + k as f64 * 0.1;
            let v1 = 10.0 - 0.3 * k as f64; // leader brakes at 3 m/s²
            let v2 = if k == 7 { String::new() } else { format!("{}", 10.0 - 0.1 * k as f64) };
            let gap = match k {
                3 => String::new(),
                4 => "-0.2".into(),
                _ => format!("{}", 20.0 - 0.2 * k as f64),
            };
            s.push_str(&format!("{t:.1},{v1},0,{v2},0,5,0,{gap},,7\n"));
        }
        s
    }

    #[test]
    fn pairs_names_and_columns() {
        let imp = parse_openacc(&sample(), "data/some_file.csv", &OpenaccSettings::default()).unwrap_or_default();
        assert_eq!(imp.header.vehicles, ["LEAD", "CAR_A", "CAR_B", "CAR_C"]);
        assert_eq!(imp.header.acc, Some(1));
        // Only pair 1-2 has both speeds and a gap column (3 has no columns, so 2-3 and 3-4 do not exist).
        let ids: Vec<&str> = imp.trips.iter().map(|t| t.meta.id.as_str()).collect();
        assert_eq!(ids, ["some_file/1-2"]);
        let trip = &imp.trips[0];
        assert_eq!(trip.meta.vehicle, "CAR_A");
        assert_eq!(trip.meta.source, "openacc");
        assert!(trip.meta.notes.contains("Transportation Research Part C 125 (2021) 103047"));
        // 20 rows, row 8 (k = 7) has no follower speed: 19 ego rows, times kept as in the file.
        assert_eq!(trip.ego.t.len(), 19);
        assert!((trip.ego.t[0] - 10.0).abs() < 1e-12 && !trip.ego.t.iter().any(|&x| (x - 10.7).abs() < 1e-9));
        assert_eq!(trip.ego.adas.as_deref(), Some(&vec![true; 19][..]));
        // Follower decelerates at 1 m/s².
        for a in trip.ego.accel.as_deref().unwrap_or(&[]) {
            assert!((a + 1.0).abs() < 1e-9, "{a}");
        }
        // Targets: 19 ego rows minus the empty gap (k = 3) and the negative gap (k = 4).
        assert_eq!(trip.targets.len(), 17);
        assert!(trip.targets.id.iter().all(|&id| id == 1));
        assert!(trip.targets.dy.iter().all(|&y| y == 0.0));
        // k = 0: vx_rel = 10 − 10 = 0; k = 10 (index 7 after dropping k = 3, 4, 7): 7 − 9 = −2.
        assert!(trip.targets.vx_rel[0].abs() < 1e-12);
        assert!((trip.targets.t[7] - 11.0).abs() < 1e-9);
        assert!((trip.targets.vx_rel[7] + 2.0).abs() < 1e-9);
        assert!((trip.targets.dx[7] - 18.0).abs() < 1e-9);
    }

    #[test]
    fn a_file_cut_inside_a_number_of_its_last_row_loses_that_row_with_a_warning() {
        // The follower's speed is the last field; the copy stopped after "1" of "13.56": read whole, the follower
        // would jump from 13.5 to 1 m/s (−125 m/s² over 0.1 s) and be labelled a dangerous braking.
        let mut s = String::from(
            "Date,8,10,2019\nVehicle_order,LEAD,CAR_A\nNumber_of_vehicles,2\nACC,0\nTime,Speed1,IVS1,Speed2\n",
        );
        for k in 0..10 {
            s.push_str(&format!("{:.1},14,20,13.5\n", 10.0 + 0.1 * k as f64));
        }
        s.push_str("11.0,14,20,1");
        let imp = parse_openacc(&s, "cut.csv", &OpenaccSettings::default()).unwrap();
        assert_eq!(imp.trips.len(), 1, "{:#?}", imp.warnings);
        let trip = &imp.trips[0];
        assert_eq!(trip.ego.t.len(), 10, "the cut row 11 is dropped");
        assert!(trip.ego.speed.iter().all(|&v| (v - 13.5).abs() < 1e-12));
        let w: Vec<String> = imp.warnings.iter().map(|p| p.to_string()).collect();
        assert!(
            w.iter()
                .any(|x| x == "cut.csv: file row 11: the file ends inside this row (truncated?): the row is dropped"),
            "{w:#?}"
        );
        // The same file with its last line break is whole and says nothing of it.
        s.push('\n');
        let imp = parse_openacc(&s, "cut.csv", &OpenaccSettings::default()).unwrap_or_default();
        assert_eq!(imp.trips[0].ego.t.len(), 11);
        assert!(!imp.warnings.iter().any(|p| p.message.contains("truncated")));
    }

    #[test]
    fn problems_name_file_column_row() {
        let imp = parse_openacc(&sample(), "some_file.csv", &OpenaccSettings::default()).unwrap_or_default();
        let w: Vec<String> = imp.warnings.iter().map(|p| p.to_string()).collect();
        let has = |needle: &str| w.iter().any(|s| s.contains(needle));
        assert!(has("some_file.csv: Speed3: vehicle 3 (CAR_B) has no columns"), "{w:#?}");
        assert!(has("some_file.csv: Speed2 row 8: row 8 (t = 10.7 s): empty: ego rows of pair 1-2 dropped"), "{w:#?}");
        assert!(has("some_file.csv: IVS1 row 4: row 4 (t = 10.3 s): gap empty"), "{w:#?}");
        assert!(has("some_file.csv: IVS1 row 5: row 5 (t = 10.4 s): gap ≤ 0 m (first -0.2 m"), "{w:#?}");
    }

    #[test]
    fn acc_header_sets_adas() {
        let manual = sample().replace("ACC,1", "ACC,0");
        let imp = parse_openacc(&manual, "f.csv", &OpenaccSettings::default()).unwrap_or_default();
        assert!(imp.trips[0].ego.adas.as_deref().unwrap_or(&[true]).iter().all(|a| !a));
        let mixed = sample().replace("ACC,1", "ACC,2");
        let imp = parse_openacc(&mixed, "f.csv", &OpenaccSettings::default()).unwrap_or_default();
        assert_eq!(imp.trips[0].ego.adas, None);
        assert!(imp.warnings.iter().any(|p| p.channel == "ACC"));
        let on = OpenaccSettings { acc_mixed: MixedAcc::On, ..OpenaccSettings::default() };
        let imp = parse_openacc(&mixed, "f.csv", &on).unwrap_or_default();
        assert!(imp.trips[0].ego.adas.as_deref().unwrap_or(&[false]).iter().all(|&a| a));
        let off = OpenaccSettings { use_acc_header: false, ..OpenaccSettings::default() };
        let imp = parse_openacc(&sample(), "f.csv", &off).unwrap_or_default();
        assert_eq!(imp.trips[0].ego.adas, None);
        assert!(imp.warnings.iter().all(|p| p.channel != "ACC"));
    }

    #[test]
    fn time_going_backwards_drops_rows() {
        let s = sample().replace("\n10.5,", "\n10.2,");
        let imp = parse_openacc(&s, "f.csv", &OpenaccSettings::default()).unwrap_or_default();
        assert!(imp.warnings.iter().any(|p| p.channel == "Time" && p.row == Some(6)), "{:#?}", imp.warnings);
        assert_eq!(imp.trips[0].ego.t.len(), 18);
        assert!(imp.trips[0].ego.t.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn not_openacc_is_an_error_not_a_panic() {
        for text in ["", "a,b,c\n1,2,3\n", "Time,Speed1\n1,2\n", "Date,1,1,2019\nVehicle_order,A\nACC,1\n"] {
            assert!(parse_openacc(text, "x.csv", &OpenaccSettings::default()).is_err(), "{text:?}");
        }
        // A header and nothing else: no trips, a warning.
        let imp =
            parse_openacc("Vehicle_order,A,B\nACC,1\nTime,Speed1,Speed2,IVS1\n", "x.csv", &OpenaccSettings::default());
        let imp = imp.unwrap_or_default();
        assert!(imp.trips.is_empty() && !imp.warnings.is_empty());
    }

    #[test]
    fn stems() {
        assert_eq!(file_stem("a/b/short_setting__dynamic_part1.csv"), "short_setting__dynamic_part1");
        assert_eq!(file_stem("x"), "x");
    }

    #[test]
    fn absurd_vehicle_counts_and_indices_are_errors_not_panics() {
        let head = "Vehicle_order,A,B\nACC,1\n";
        for (extra, table, needle) in [
            ("Number_of_vehicles,-1\n", "Time,Speed1,Speed2,IVS1\n", "Number_of_vehicles = -1"),
            ("Number_of_vehicles,1000000000\n", "Time,Speed1,Speed2,IVS1\n", "Number_of_vehicles = 1000000000"),
            ("", "Time,Speed1,Speed18446744073709551615,IVS1\n", "column `Speed18446744073709551615`"),
            ("", "Time,Speed1,Speed99999999999999999999999,IVS1\n", "vehicle index"),
            ("", "Time,Speed0,Speed1,IVS0\n", "column `Speed0`"),
        ] {
            let text = format!("{head}{extra}{table}0,1,1,5\n");
            let e = parse_openacc(&text, "x.csv", &OpenaccSettings::default()).unwrap_err().to_string();
            assert!(e.starts_with("x.csv: ") && e.contains(needle), "{e}");
        }
    }
}
