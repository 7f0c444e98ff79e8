#!/usr/bin/env bash
# Two ndrisk binaries, the same work, every output compared: the fixture run (`run` on the bundled fixture
# dataset) and `synth --trips 20` taken through extract, calibrate, roc, simulate, replay and run. Every file of
# every output set is compared byte for byte (the work folder's path masked), and each command's stdout, stderr and exit code, with run times
# and rates masked (`12.3 s`, `0.04 s`, `in 3 ms`, `772183 samples/s`, `31.3 MB/s`; SOURCE_DATE_EPOCH fixes the
# calibration's `created`) and the work folder's absolute path replaced by `WORK`.
#
#   scripts/same_outputs.sh BEFORE AFTER [WORK]     BEFORE/AFTER: two ndrisk binaries; WORK kept when given
#
# Used by refactors that must not change what the tool does (docs/architecture.md "Moves"). Exit 0 when
# everything is identical, 1 with the differing files listed otherwise.
set -euo pipefail
before=$(readlink -f "$1") after=$(readlink -f "$2")
if [ $# -gt 2 ]; then work=$3; mkdir -p "$work"; else work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; fi
work=$(readlink -f "$work")
repo=$(cd "$(dirname "$0")/.." && pwd)
export SOURCE_DATE_EPOCH=${SOURCE_DATE_EPOCH:-1700000000} # the calibration's `created`, the one clock in the outputs

steps() { # BIN: the commands, run from inside the side's folder with relative paths
  local bin=$1 n=0
  step() {
    n=$((n + 1))
    local rc=0
    "$bin" --jobs 2 "$@" >"log/$n.out" 2>"log/$n.err" || rc=$?
    echo "$rc $*" >>log/rc
  }
  mkdir -p log
  (cd "$repo" && "$bin" --jobs 2 run --out "$PWD_SIDE/fixture-run" >"$PWD_SIDE/log/0.out" 2>"$PWD_SIDE/log/0.err"; echo "$? run (fixture)" >>"$PWD_SIDE/log/rc") || true
  step synth --out synth --trips 20 --seed 1
  step extract synth --out ev
  step calibrate ev --out cal.toml
  step roc ev --calibration cal.toml --out roc
  step simulate --scenario all --calibration cal.toml --out sim
  step replay ev --calibration cal.toml --out replay
  step run synth --out run
}

for side in before after; do
  bin=$before; [ "$side" = after ] && bin=$after
  rm -rf "${work:?}/$side"; mkdir -p "$work/$side"
  echo "== $side: $bin" >&2
  (cd "$work/$side" && PWD_SIDE="$work/$side" steps "$bin")
done

paths() { # FILE -> stdout: the work folder masked (the fixture run's --out is absolute: summaries name its files)
  sed -E -e "s#$work/(before|after)#WORK#g" "$1"
}
mask() { # FILE -> stdout: timings and the work folder masked
  sed -E -e "s#$work/(before|after)#WORK#g" -e "s#$repo#REPO#g" \
    -e 's/[0-9]+(\.[0-9]+)? ?(s|ms|µs|min)\b/T/g' -e 's/[0-9]+(\.[0-9]+)? ?(samples\/s|MB\/s|trips\/s|events\/s)/R/g' "$1"
}
status=0
cd "$work/before"
while IFS= read -r -d '' f; do
  other="$work/after/$f"
  if [ ! -e "$other" ]; then echo "only before: $f"; status=1; continue; fi
  case "$f" in
    ./log/*) cmp -s <(mask "$f") <(mask "$other") || { echo "differs (masked): $f"; diff <(mask "$f") <(mask "$other") | head -20; status=1; } ;;
    *) cmp -s "$f" "$other" || cmp -s <(paths "$f") <(paths "$other") || { echo "differs: $f"; status=1; } ;;
  esac
done < <(find . -type f -print0 | sort -z)
(cd "$work/after" && find . -type f | sort) | while read -r f; do [ -e "$work/before/$f" ] || { echo "only after: $f"; }; done | tee "$work/only_after" 
[ -s "$work/only_after" ] && status=1
count=$(find . -type f | wc -l)
if [ "$status" = 0 ]; then echo "identical: $count files (tables, summaries, reports, figures, logs with timings masked)"; fi
exit "$status"
