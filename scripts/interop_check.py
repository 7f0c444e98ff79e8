#!/usr/bin/env python3
"""Reads every table an ndrisk output folder holds with the tools users analyse results in — polars, pyarrow and
DuckDB — and checks each against data-schema/tables.schema.json: the columns (names and order), their types, and
that the three readers (and a CSV beside its Parquet twin) count the same rows.

    python3 scripts/interop_check.py OUT_DIR [SCHEMA]

OUT_DIR is the folder of `ndrisk run --out OUT_DIR` (scripts/interop_check.sh makes one from the fixture and runs
this). Exit 0 when every table passes, 1 with one line per failure otherwise, 2 on a usage error (no tables found).
"""

import json
import pathlib
import sys

import duckdb
import polars as pl
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pyarrow.types as pat

# File name -> the schema definition of its rows (data-schema/tables.schema.json "$defs").
TABLES = {
    "events.csv": "event_row",
    "events.parquet": "event_row",
    "onsets.csv": "onset_row",
    "series.parquet": "series_row",
    "roc.csv": "roc_row",
    "replay.csv": "replay_row",
    "alarms.csv": "alarm_row",
    "trace.csv": "trace_row",
    "trace_online.csv": "trace_row",
    "truth.csv": "truth_row",
}


def kind(prop):
    """The schema kind of a column: 'string', 'integer', 'number' or 'flag'."""
    ref = prop.get("$ref", "")
    if ref.endswith("/flag"):
        return "flag"
    if ref.endswith("/number") or ref.endswith("/number_or_empty"):
        return "number"
    if ref.endswith("/string_or_empty") or "enum" in prop and all(isinstance(v, str) for v in prop["enum"]):
        return "string"
    return prop.get("type", "string")


def nullable(prop):
    return prop.get("$ref", "").endswith("_or_empty")


def polars_ok(k, dtype):
    if k == "string":
        return dtype in (pl.Utf8, pl.String, pl.Null, pl.Categorical)
    if k in ("integer", "flag"):
        return dtype.is_integer()
    # A CSV column of numbers may be read as integers when every value is whole, or as null when all are empty.
    return dtype.is_float() or dtype.is_integer() or dtype == pl.Null


def arrow_ok(k, t):
    if k == "string":
        return pat.is_string(t) or pat.is_large_string(t) or pat.is_null(t)
    if k in ("integer", "flag"):
        return pat.is_integer(t)
    return pat.is_floating(t) or pat.is_integer(t) or pat.is_null(t)


def duck_ok(k, t):
    t = t.upper()
    ints = ("TINYINT", "SMALLINT", "INTEGER", "BIGINT", "UTINYINT", "USMALLINT", "UINTEGER", "UBIGINT", "HUGEINT")
    if k == "string":
        return t in ("VARCHAR", '"NULL"', "NULL")
    if k in ("integer", "flag"):
        return t in ints
    return t in ("DOUBLE", "FLOAT") or t in ints or t in ('"NULL"', "NULL")


def read_polars(path):
    if path.suffix == ".parquet":
        return pl.read_parquet(path)
    # NaN / inf / -inf are numbers in ndrisk's CSV (data-schema: "any text Rust's f64 parser reads").
    return pl.read_csv(path, infer_schema_length=None, null_values=[""])


def read_arrow(path):
    if path.suffix == ".parquet":
        return pq.read_table(path)
    return pacsv.read_csv(path)


def read_duck(con, path):
    fn = "read_parquet" if path.suffix == ".parquet" else "read_csv_auto"
    lit = "'" + str(path).replace("'", "''") + "'"
    rel = con.sql(f"SELECT * FROM {fn}({lit})")
    n = con.execute(f"SELECT count(*) FROM {fn}({lit})").fetchall()[0][0]
    return rel.columns, [str(t) for t in rel.types], n


def check(path, defn, con):
    props, cols = defn["properties"], defn["required"]
    errs = []
    df = read_polars(path)
    if df.columns != cols:
        errs.append(f"polars columns {df.columns} != schema {cols}")
    tab = read_arrow(path)
    if tab.column_names != cols:
        errs.append(f"pyarrow columns {tab.column_names} != schema {cols}")
    dcols, dtypes, dn = read_duck(con, path)
    if dcols != cols:
        errs.append(f"duckdb columns {dcols} != schema {cols}")
    for c in cols:
        k = kind(props[c])
        if c in df.columns and not polars_ok(k, df.schema[c]):
            errs.append(f"column {c}: polars type {df.schema[c]} is not a {k}")
        if c in tab.column_names and not arrow_ok(k, tab.schema.field(c).type):
            errs.append(f"column {c}: pyarrow type {tab.schema.field(c).type} is not a {k}")
        if c in dcols and not duck_ok(k, dtypes[dcols.index(c)]):
            errs.append(f"column {c}: duckdb type {dtypes[dcols.index(c)]} is not a {k}")
        if c in df.columns and not nullable(props[c]) and k == "string" and df[c].null_count() > 0:
            errs.append(f"column {c}: {df[c].null_count()} nulls in a column the schema does not allow empty")
    counts = {"polars": df.height, "pyarrow": tab.num_rows, "duckdb": dn}
    if path.suffix == ".parquet":
        counts["parquet metadata"] = pq.ParquetFile(path).metadata.num_rows
    else:
        with open(path, "rb") as f:
            counts["csv lines"] = sum(1 for _ in f) - 1
    if len(set(counts.values())) != 1:
        errs.append(f"row counts differ: {counts}")
    return errs, df.height


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    root = pathlib.Path(argv[1])
    repo = pathlib.Path(__file__).resolve().parent.parent
    schema_path = pathlib.Path(argv[2]) if len(argv) > 2 else repo / "data-schema" / "tables.schema.json"
    defs = json.loads(schema_path.read_text())["$defs"]
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.name in TABLES)
    if not files:
        print(f"no tables under {root}", file=sys.stderr)
        return 2
    con = duckdb.connect()
    failed = 0
    rows = {}
    for p in files:
        try:
            errs, n = check(p, defs[TABLES[p.name]], con)
        except Exception as e:  # a reader that refuses the file is a failure of the file, not of this script
            errs, n = [f"{type(e).__name__}: {e}"], None
        rows[p] = n
        rel = p.relative_to(root)
        for e in errs:
            print(f"FAIL {rel}: {e}")
        failed += bool(errs)
        if not errs:
            print(f"ok   {rel}: {n} rows, {len(defs[TABLES[p.name]]['required'])} columns (polars, pyarrow, duckdb)")
    # A CSV and its Parquet twin hold the same rows.
    for p in files:
        twin = p.with_suffix(".parquet")
        if p.suffix == ".csv" and twin in rows and rows[p] != rows[twin]:
            print(f"FAIL {p.relative_to(root)}: {rows[p]} rows but {twin.name} has {rows[twin]}")
            failed += 1
    print(f"interop check: {len(files) - failed} of {len(files)} tables read alike by polars, pyarrow and duckdb")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
