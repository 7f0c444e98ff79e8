#!/usr/bin/env bash
# Fuzz the readers and loaders (issue 12; results in docs/reliability.md "Fuzzing").
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]        default: 1800 s each, all targets (see fuzz/Cargo.toml)
#
# Needs nightly Rust (rustup toolchain) and cargo-fuzz (`cargo install cargo-fuzz`, done here when missing).
# Seed corpora come from the fixtures (small excerpts: the first lines of each CSV, the whole small MCAP and
# TOML files) and are written to target/fuzz-corpus/TARGET, which grows as libFuzzer finds new inputs. Each
# target runs for SECONDS (or until a crash) on one core; a crash input is kept under fuzz/artifacts/TARGET/ and
# the script exits 1. The last line per target is libFuzzer's "Done N runs in S second(s)". Run two at a time on
# a 2-core machine with `FUZZ_PARALLEL=2`.
set -euo pipefail
secs=${1:-1800}
shift || true
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(csv_trip mcap_trip mapping config import_openacc import_comma2k19 import_commonroad import_highd)
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
corpus=target/fuzz-corpus
seed() { # TARGET FILE...
    mkdir -p "$corpus/$1"
    local t=$1
    shift
    for f in "$@"; do cp "$f" "$corpus/$t/seed-$(basename "$(dirname "$f")")-$(basename "$f")"; done
}
head_lines() { head -n 40 "$1"; }
mkdir -p "$corpus/csv_trip" "$corpus/import_openacc" "$corpus/import_comma2k19" "$corpus/import_commonroad" "$corpus/import_highd"
i=0
for d in fixtures/synth/csv/* fixtures/foreign/csv/*; do
    [ -f "$d/ego.csv" ] || continue
    i=$((i + 1))
    { head_lines "$d/ego.csv"; printf '\0'; head_lines "$d/targets.csv"; printf '\0'
      [ -f "$d/lanes.csv" ] && head_lines "$d/lanes.csv"; } >"$corpus/csv_trip/seed-$i"
done
# The MCAP fixtures whole, and small uncompressed copies of them (fixtures/fuzz/seeds, scripts/fuzz_seeds.py).
seed mcap_trip fixtures/foreign/*.mcap fixtures/presets/*.mcap fixtures/fuzz/seeds/*.mcap
seed mapping fixtures/foreign/*.toml $(ls mappings/*.toml 2>/dev/null || true)
seed config fixtures/synth.toml fixtures/synth/synth_settings.toml
for f in fixtures/real/openacc/*.csv; do head -n 60 "$f" >"$corpus/import_openacc/seed-$(basename "$f")"; done
{ head -n 60 fixtures/real/comma2k19/*_ego_can.csv; printf '\0'; head -n 60 fixtures/real/comma2k19/*_radar_tracks.csv; } \
    >"$corpus/import_comma2k19/seed-1"
# CommonRoad: the whole synthetic scenario (its lanelet network comes first) and its first 64 KiB.
cp fixtures/commonroad/*.xml "$corpus/import_commonroad/"
for f in fixtures/commonroad/*.xml; do head -c 65536 "$f" >"$corpus/import_commonroad/seed-head-$(basename "$f")"; done
{ head -n 120 fixtures/highd/01_tracks.csv; printf '\0'; cat fixtures/highd/01_tracksMeta.csv; printf '\0'
  cat fixtures/highd/01_recordingMeta.csv; } >"$corpus/import_highd/seed-1"

run() {
    local t=$1
    echo "== $t: ${secs} s, corpus $(ls "$corpus/$t" | wc -l) files"
    local max_len=65536
    [ "$t" = import_commonroad ] && max_len=524288 # a scenario is a few hundred kB of XML
    [ "$t" = mcap_trip ] && max_len=262144         # the OSI seed's descriptor set alone is ~100 kB
    cargo +nightly fuzz run "$t" "$corpus/$t" -- -max_total_time="$secs" -max_len="$max_len" -rss_limit_mb=2048 \
        -timeout=10 -print_final_stats=1 2>&1 | tee "target/fuzz-$t.log" | grep -E "^(Done|stat::|==|SUMMARY|.*panicked)" || true
    if grep -q "SUMMARY\|panicked\|deadly signal" "target/fuzz-$t.log"; then
        echo "CRASH in $t: see target/fuzz-$t.log and fuzz/artifacts/$t/" >&2
        return 1
    fi
}
cargo +nightly fuzz build 2>&1 | tail -2
status=0
if [ "${FUZZ_PARALLEL:-1}" -gt 1 ]; then
    export -f run
    export secs corpus
    printf '%s\n' "${targets[@]}" | xargs -P "$FUZZ_PARALLEL" -I{} bash -c 'run {}' || status=1
else
    for t in "${targets[@]}"; do run "$t" || status=1; done
fi
exit $status
