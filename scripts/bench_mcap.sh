#!/usr/bin/env bash
# MCAP ingest benchmark by encoding (issue 11; results in docs/performance.md "MCAP ingest by encoding").
#
#   scripts/bench_mcap.sh [TRIPS] [MINUTES] [WORKDIR]      defaults: 8 30 /tmp/ndrisk-bench-mcap
#
# Builds the release binary and examples/bench_mcap (CARGO_TARGET_DIR, default target/), which writes TRIPS
# drives of MINUTES each four times — ndrisk's own MCAP layout with JSON and with CDR messages, an Autoware ROS 2 bag (CDR,
# preset:autoware) and an ASAM OSI trace (protobuf, preset:osi) — and reads them back in-process on one thread.
# Then, for each encoding, `ndrisk validate` (read + check every trip: the ingest) at --jobs 1 and 2, and at
# --jobs 1 on half the files, each under /usr/bin/time -v: wall time, MB/s (bytes on disk), samples/s, CPU
# seconds (user + system) and MB per CPU-second, peak RSS, and the host-speed probe of bench_mcap
# (`--probe-only`, a fixed libzstd workload, MB per CPU-second) run just before and just after each validate
# run: a low MB/CPU-s beside a low probe is a slow moment of the host, not slow code.
# Files are read right after being written (page cache warm): CPU figures, not disk figures.
set -euo pipefail
trips=${1:-8}
minutes=${2:-30}
work=${3:-/tmp/ndrisk-bench-mcap}
repo=$(cd "$(dirname "$0")/.." && pwd)
target=${CARGO_TARGET_DIR:-$repo/target}
profile=${PROFILE:-release} # PROFILE=debug: a quick check of this script, not a benchmark
if [ "$profile" = release ]; then
    cargo build --release --bin ndrisk --example bench_mcap --manifest-path "$repo/Cargo.toml" >&2
else
    cargo build --bin ndrisk --example bench_mcap --manifest-path "$repo/Cargo.toml" >&2
fi
bin="$target/$profile/ndrisk"
rm -rf "$work"
mkdir -p "$work"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load before: $(cut -d' ' -f1-3 /proc/loadavg)"
"$target/$profile/examples/bench_mcap" --trips "$trips" --minutes "$minutes" --dir "$work/data" 2>"$work/sets.txt"
declare -A mapping=([json]="" [ndrisk-cdr]="" [cdr]="preset:autoware" [protobuf]="preset:osi")
bench="$target/$profile/examples/bench_mcap"
probe() { "$bench" --dir "$work/data" --probe-only --jobs "$1" | sed -n 's/^probe //p'; }
printf '%-10s %-6s %5s %6s %9s %8s %9s %12s %7s %9s %9s %13s\n' encoding files jobs MB wall_s MB/s samples/s "per core" CPU_s MB/CPU-s RSS_MiB probe_before/after
for set in json ndrisk-cdr cdr protobuf; do
    line=$(grep "^SET $set " "$work/sets.txt")
    bytes=$(sed 's/.*bytes=\([0-9]*\).*/\1/' <<<"$line")
    samples=$(sed 's/.*samples=\([0-9]*\).*/\1/' <<<"$line")
    half="$work/data/$set-half"
    mkdir -p "$half"
    ls "$work/data/$set" | head -n $((trips / 2)) | while read -r f; do ln -f "$work/data/$set/$f" "$half/$f"; done
    for run in "1 $work/data/$set" "2 $work/data/$set" "1 $half"; do
        read -r jobs dir <<<"$run"
        args=(--jobs "$jobs" validate "$dir")
        [ -n "${mapping[$set]}" ] && args+=(--mapping "${mapping[$set]}")
        "$bin" "${args[@]}" >/dev/null 2>&1 || true # page cache warm
        p1=$(probe "$jobs")
        /usr/bin/time -v -o "$work/time.txt" "$bin" "${args[@]}" >"$work/validate.log" 2>&1 || {
            cat "$work/validate.log" >&2
            exit 1
        }
        p2=$(probe "$jobs")
        wall=$(grep 'Elapsed (wall clock)' "$work/time.txt" | awk '{print $NF}' |
            awk -F: '{ if (NF==3) print $1*3600+$2*60+$3; else print $1*60+$2 }')
        rss=$(grep 'Maximum resident set size' "$work/time.txt" | awk '{print $NF}')
        # user + system time of the whole process: MB per CPU-second is the per-core figure on a shared machine
        cpu=$(awk -F: '/User time|System time/ { s += $2 } END { print s }' "$work/time.txt")
        files=$(ls "$dir" | wc -l)
        # the half set: bytes and samples in proportion to its files (all drives have the same length)
        b=$(awk -v b="$bytes" -v f="$files" -v t="$trips" 'BEGIN { print b * f / t }')
        n=$(awk -v s="$samples" -v f="$files" -v t="$trips" 'BEGIN { print s * f / t }')
        awk -v set="$set" -v files="$files" -v jobs="$jobs" -v b="$b" -v n="$n" -v w="$wall" -v r="$rss" -v c="$cpu" \
            -v p="$p1/$p2" 'BEGIN {
            printf "%-10s %-6d %5d %6.0f %9.2f %8.1f %9.3g %12.1f %7.2f %9.1f %9.1f %13s\n",
                set, files, jobs, b / 1e6, w, b / 1e6 / w, n / w, b / 1e6 / w / jobs, c, b / 1e6 / c, r / 1024, p }'
    done
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
