#!/usr/bin/env bash
# Sharded extraction on one machine (issue 14; results in docs/scale.md "Measured").
#
#   scripts/bench_scale.sh [TRIPS] [WORKDIR] [REPEATS]     defaults: 64 /tmp/ndrisk-bench-scale 3
#
# Uses NDRISK (default target/debug/ndrisk: no release build). Generates TRIPS synth CSV trips (seed 14), then for
# every configuration at equal total cores (2), REPEATS times, with --force so nothing is resumed:
#   N=1: one `extract --jobs 2`;
#   N=2: shards 0/2 and 1/2 at the same time, --jobs 1 each;
#   N=4: shards 0/4..3/4, two at a time (what a 2-CPU Slurm node does with --cpus-per-task=1), --jobs 1 each;
# then `merge` of the N folders. Prints wall times (median), samples/s, MB/s, merge s per million series rows,
# peak RSS (/usr/bin/time), sharding overhead = (extract + merge wall) / (N=1 wall) - 1, and the load average.
set -euo pipefail
trips=${1:-64}
work=${2:-/tmp/ndrisk-bench-scale}
reps=${3:-3}
repo=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath "${NDRISK:-$repo/target/debug/ndrisk}")
export CI=1
logs="$work/synth/csv"
if [ "$(cat "$work/.trips" 2>/dev/null)" != "$trips" ]; then
    rm -rf "$work"
    mkdir -p "$work"
    "$bin" --jobs 2 synth --out "$work/synth" --trips "$trips" --seed 14 --format csv >/dev/null
    echo "$trips" >"$work/.trips"
fi
bytes=$(du -sb "$logs" | cut -f1)
echo "data: $trips trips, $bytes bytes; binary $bin; $(nproc) cores; load before: $(cut -d' ' -f1-3 /proc/loadavg)"
"$bin" validate "$logs" >/dev/null 2>&1 || true # page cache warm
now() { date +%s.%N; }
median() { sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
shard() { # N I OUT
    /usr/bin/time -f "%M %U %S" -o "$3.rss" "$bin" extract "$logs" --out "$3" --shard "$2/$1" --jobs "$4" --force \
        >"$3.log" 2>&1 || [ $? -eq 3 ]
}
declare -A wall merge_s cpu
for n in 1 2 4; do
    for r in $(seq "$reps"); do
        rm -rf "$work/n$n"
        mkdir -p "$work/n$n"
        t0=$(now)
        if [ "$n" -eq 1 ]; then
            shard 1 0 "$work/n$n/0" 2
        else
            export -f shard
            export bin logs
            seq 0 $((n - 1)) | xargs -P 2 -I{} bash -c "shard $n {} $work/n$n/{} 1"
        fi
        t1=$(now)
        if [ "$n" -gt 1 ]; then
            dirs=()
            for ((i = 0; i < n; i++)); do dirs+=("$work/n$n/$i"); done
            /usr/bin/time -f "%M %U %S" -o "$work/n$n/merge.rss" "$bin" merge "${dirs[@]}" --out "$work/n$n/merged" \
                --jobs 2 >"$work/n$n/merge.log" 2>&1 || [ $? -eq 3 ]
        fi
        t2=$(now)
        echo "N=$n run $r: extract $(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.2f", b-a}') s, merge $(awk -v a="$t1" -v b="$t2" 'BEGIN{printf "%.2f", b-a}') s, load $(cut -d' ' -f1 /proc/loadavg)"
        wall[$n]+="$(awk -v a="$t0" -v b="$t2" 'BEGIN{printf "%.3f", b-a}') "
        merge_s[$n]+="$(awk -v a="$t1" -v b="$t2" 'BEGIN{printf "%.3f", b-a}') "
        cpu[$n]+="$(cat "$work"/n$n/*.rss | awk '{c += $2 + $3} END {printf "%.3f", c}') "
    done
done
samples=$(grep -o '"samples": [0-9]*' "$work/n1/0/summary.json" | grep -o '[0-9]*$')
rows=$(grep -o '[0-9]* series rows' "$work/n4/merge.log" | grep -o '^[0-9]*')
cmp "$work/n1/0/series.parquet" "$work/n4/merged/series.parquet" && cmp "$work/n1/0/events.parquet" "$work/n2/merged/events.parquet"
w1=$(echo "${wall[1]}" | tr ' ' '\n' | grep . | median)
c1=$(echo "${cpu[1]}" | tr ' ' '\n' | grep . | median)
echo
echo "| N | extract + merge wall (median of $reps) | samples/s | MB/s | merge wall | peak RSS per task | wall vs N=1 | CPU s (user+sys, all processes) | CPU vs N=1 |"
echo "|---|---|---|---|---|---|---|---|---|"
for n in 1 2 4; do
    w=$(echo "${wall[$n]}" | tr ' ' '\n' | grep . | median)
    m=$(echo "${merge_s[$n]}" | tr ' ' '\n' | grep . | median)
    c=$(echo "${cpu[$n]}" | tr ' ' '\n' | grep . | median)
    rss=$(cat "$work"/n$n/[0-9]*.rss | cut -d' ' -f1 | sort -n | tail -1)
    mrss=$([ "$n" -gt 1 ] && cut -d' ' -f1 "$work/n$n/merge.rss" || echo "-")
    mcpu=$([ "$n" -gt 1 ] && awk '{printf "%.2f", $2 + $3}' "$work/n$n/merge.rss" || echo "-")
    awk -v n="$n" -v w="$w" -v m="$m" -v s="$samples" -v b="$bytes" -v w1="$w1" -v rss="$rss" -v mrss="$mrss" \
        -v rows="$rows" -v c="$c" -v c1="$c1" -v mcpu="$mcpu" 'BEGIN {
        printf "| %d | %.2f s | %.0f | %.2f | %s | %.0f MB (merge %s) | %+.1f %% | %.2f (merge %s) | %+.1f %% |\n", n, w,
            s / w, b / 1e6 / w, (n > 1 ? sprintf("%.2f s (%.2f s per M rows)", m, m / (rows / 1e6)) : "-"),
            rss / 1024, (mrss == "-" ? "-" : sprintf("%.0f MB", mrss / 1024)), (w / w1 - 1) * 100, c, mcpu,
            (c / c1 - 1) * 100 }'
done
t0=$(now)
"$bin" extract "$logs" --out "$work/n1/0" --jobs 2 >"$work/resume.log" 2>&1 || [ $? -eq 3 ]
grep -q "up to date" "$work/resume.log"
echo "resume check of the N=1 folder (up to date, nothing redone): $(awk -v a="$t0" -v b="$(now)" 'BEGIN{printf "%.2f", b-a}') s"
echo "series rows: $rows; trips per shard (N=4): $(for i in 0 1 2 3; do grep -c '"path"' "$work/n4/$i/manifest.json"; done | tr '\n' ' ')"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
