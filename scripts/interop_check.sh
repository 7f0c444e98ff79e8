#!/usr/bin/env bash
# Interop check: every table the fixture run and a small synth set write, read with Python polars, pyarrow and
# DuckDB, checked against data-schema/tables.schema.json (scripts/interop_check.py). .ci/run runs it.
#
#   scripts/interop_check.sh [NDRISK]      default NDRISK: target/debug/ndrisk (built by `cargo test`)
#
# Installs polars, pyarrow and duckdb with pip when missing.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
ndrisk=${1:-$repo/target/debug/ndrisk}
[ -x "$ndrisk" ] || { echo "no ndrisk binary at $ndrisk (run cargo build first)" >&2; exit 2; }
python3 -c "import polars, pyarrow, duckdb" 2>/dev/null || python3 -m pip install -q polars pyarrow duckdb
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export SOURCE_DATE_EPOCH=1700000000
"$ndrisk" run --out "$work/run" >"$work/run.log" 2>&1 || { cat "$work/run.log" >&2; exit 1; }
"$ndrisk" synth --out "$work/synth" --trips 2 --seed 7 >/dev/null
python3 "$repo/scripts/interop_check.py" "$work"
