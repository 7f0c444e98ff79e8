#!/usr/bin/env bash
# Two ndrisk binaries side by side on the same logs: `validate` and `extract` on a CSV and an MCAP copy of the
# same synth set, ROUNDS rounds interleaved (before, after, before, …), one job each, CPU seconds (user + sys)
# and peak RSS per run from /usr/bin/time, the median per binary and their ratio; and the event tables of the
# two binaries compared byte for byte.
#
#   scripts/bench_ab.sh BEFORE AFTER DATA [ROUNDS]     DATA: the --out of `ndrisk synth --format both`
#
# Used for docs/performance.md "Ingest before and after the move".
set -euo pipefail
before=$1 after=$2 data=$3 rounds=${4:-5}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run() { # BIN NAME CMD... -> appends "name cmd cpu rss" to $work/times
  local bin=$1 name=$2; shift 2
  /usr/bin/time -f "%U %S %M" -o "$work/t" "$bin" --jobs 1 "$@" >/dev/null 2>"$work/err" || {
    rc=$?; [ "$rc" = 3 ] || { cat "$work/err" >&2; exit 1; }; }
  read -r u s m <"$work/t"
  echo "$name $* $(echo "$u + $s" | bc) $m" >>"$work/times"
}
for r in $(seq "$rounds"); do
  for fmt in csv mcap; do
    for who in before after; do
      bin=$before; [ "$who" = after ] && bin=$after
      run "$bin" "$who" validate "$data/$fmt"
      rm -rf "$work/ev-$who-$fmt"
      /usr/bin/time -f "%U %S %M" -o "$work/t" "$bin" --jobs 1 extract "$data/$fmt" --out "$work/ev-$who-$fmt" >/dev/null 2>"$work/err" || {
        rc=$?; [ "$rc" = 3 ] || { cat "$work/err" >&2; exit 1; }; }
      read -r u s m <"$work/t"
      echo "$who extract $data/$fmt $(echo "$u + $s" | bc) $m" >>"$work/times"
    done
  done
done
python3 - "$work/times" <<'PY'
import statistics, sys, collections
rows = collections.defaultdict(list)
rss = collections.defaultdict(list)
for line in open(sys.argv[1]):
    who, cmd, path, cpu, m = line.split()
    rows[(cmd, path.rsplit('/', 1)[-1], who)].append(float(cpu))
    rss[(cmd, path.rsplit('/', 1)[-1], who)].append(int(m) / 1024)
print("| command | input | rounds | before CPU-s (median, range) | after CPU-s (median, range) | after / before | peak RSS before / after |")
print("|---|---|---|---|---|---|---|")
for cmd in ("validate", "extract"):
    for fmt in ("csv", "mcap"):
        b, a = rows[(cmd, fmt, "before")], rows[(cmd, fmt, "after")]
        mb, ma = statistics.median(b), statistics.median(a)
        print(f"| {cmd} | {fmt} | {len(b)} | {mb:.3f} ({min(b):.3f}–{max(b):.3f}) | {ma:.3f} ({min(a):.3f}–{max(a):.3f}) | {ma/mb:.3f} | "
              f"{statistics.median(rss[(cmd, fmt, 'before')]):.0f} / {statistics.median(rss[(cmd, fmt, 'after')]):.0f} MiB |")
PY
for fmt in csv mcap; do
  for f in events.parquet events.csv onsets.csv series.parquet; do
    cmp "$work/ev-before-$fmt/$f" "$work/ev-after-$fmt/$f" && echo "identical: $fmt $f"
  done
done
