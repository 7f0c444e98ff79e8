#!/usr/bin/env bash
# End-to-end proof of scripts/slurm/pipeline.sbatch on a real (single-node) Slurm: installs slurm-wlm and munge
# with apt-get when missing, writes munge and slurm configs into a temp folder, starts munged, slurmctld and
# slurmd, generates a small synth dataset, submits the pipeline with N shards, waits, shows that the array tasks
# ran as separate jobs and that the dependent job started after all of them, compares every table and the
# calibration with a one-machine run (`cmp`), stops the daemons. Exit 0 only when everything matched.
#
#   scripts/slurm/e2e.sh            # NDRISK=target/debug/ndrisk, N=4, 8 trips
#   NDRISK_E2E_TRIPS=64 NDRISK_E2E_SHARDS=4 scripts/slurm/e2e.sh
#
# Needs root (apt-get, daemons). Ports: NDRISK_E2E_PORT (slurmctld, default 16817) and +1 (slurmd).
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
NDRISK=$(realpath "${NDRISK:-target/debug/ndrisk}")
N=${NDRISK_E2E_SHARDS:-4}
TRIPS=${NDRISK_E2E_TRIPS:-8}
PORT=${NDRISK_E2E_PORT:-16817}
TIMEOUT=${NDRISK_E2E_TIMEOUT:-900}
export CI=1 SOURCE_DATE_EPOCH=1700000000

say() { echo "== e2e: $*"; }
fail() {
    echo "== e2e: FAILED: $*" >&2
    exit 1
}
[ -x "$NDRISK" ] || fail "no ndrisk binary at $NDRISK (cargo build first)"

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null ||
    ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi

TMP=$(mktemp -d /tmp/ndrisk-slurm-e2e.XXXXXX)
chmod 755 "$TMP"
PIDS=()
cleanup() {
    local rc=$?
    say "stopping daemons"
    for f in slurmd slurmctld munged; do
        if [ -f "$TMP/$f.pid" ]; then
            local p
            p=$(cat "$TMP/$f.pid")
            kill "$p" 2>/dev/null || true
            for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$p" 2>/dev/null || true
        fi
    done
    if [ "$rc" -ne 0 ]; then
        for f in slurmctld.log slurmd.log munged.log; do
            [ -f "$TMP/$f" ] && { echo "---- tail $f"; tail -n 30 "$TMP/$f"; }
        done
        echo "== e2e: work folder kept: $TMP"
    elif [ -z "${NDRISK_E2E_KEEP:-}" ]; then
        rm -rf "$TMP"
    else
        echo "== e2e: work folder kept: $TMP"
    fi
    exit "$rc"
}
trap cleanup EXIT

# --- munge, with its own key and socket in TMP.
mkdir -p "$TMP/munge"
chmod 700 "$TMP/munge"
dd if=/dev/urandom of="$TMP/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$TMP/munge/munge.key"
munged --force --key-file="$TMP/munge/munge.key" --socket="$TMP/munge/munge.socket" \
    --pid-file="$TMP/munged.pid" --log-file="$TMP/munged.log" --seed-file="$TMP/munge/munge.seed"
for _ in $(seq 50); do [ -S "$TMP/munge/munge.socket" ] && break; sleep 0.1; done
munge -n --socket="$TMP/munge/munge.socket" | unmunge --socket="$TMP/munge/munge.socket" >/dev/null ||
    fail "munge does not work"

# --- slurm.conf for one node: this machine, as `slurmd -C` describes it.
HOST=$(hostname -s)
NODE=$(slurmd -C | head -1)
mkdir -p "$TMP/state" "$TMP/spool"
cat >"$TMP/slurm.conf" <<CONF
ClusterName=ndrisk-e2e
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$TMP/munge/munge.socket
StateSaveLocation=$TMP/state
SlurmdSpoolDir=$TMP/spool
SlurmctldPidFile=$TMP/slurmctld.pid
SlurmdPidFile=$TMP/slurmd.pid
SlurmctldLogFile=$TMP/slurmctld.log
SlurmdLogFile=$TMP/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=1
JobCompType=jobcomp/filetxt
JobCompLoc=$TMP/jobcomp.log
MinJobAge=600
$NODE NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=e2e Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$TMP/slurm.conf"
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 100); do
    sinfo -h -o '%t' 2>/dev/null | grep -qE '^(idle|mix)' && break
    sleep 0.2
done
sinfo -h -o '%t' | grep -qE '^(idle|mix)' || { sinfo || true; fail "the node did not come up"; }
say "slurm up ($(sinfo --version), $(munged --version 2>&1 | head -1)): $(sinfo -h -o 'partition %P, %D node %t, %c CPUs, %m MB')"

# --- data and the one-machine reference, with the same relative layout as the cluster run.
"$NDRISK" synth --trips "$TRIPS" --format csv --seed 14 --out "$TMP/synth" >/dev/null
LOGS="$TMP/synth/csv"
say "dataset: $TRIPS trips, $(du -sh "$LOGS" | cut -f1)"
mkdir -p "$TMP/local"
(
    cd "$TMP/local"
    t0=$(date +%s.%N)
    rc=0; "$NDRISK" extract "$LOGS" --out events --jobs 2 >extract.log || rc=$?; [ $rc -eq 0 ] || [ $rc -eq 3 ]
    rc=0; "$NDRISK" calibrate events --out calibration.toml --jobs 2 2>calibrate.log || rc=$?; [ $rc -eq 0 ] || [ $rc -eq 3 ]
    rc=0; "$NDRISK" roc events --calibration calibration.toml --out roc --jobs 2 2>roc.log || rc=$?; [ $rc -eq 0 ] || [ $rc -eq 3 ]
    rc=0; "$NDRISK" replay events --calibration calibration.toml --out replay --jobs 2 >replay.log 2>&1 || rc=$?
    [ $rc -eq 0 ] || [ $rc -eq 3 ]
    echo "one machine (extract, calibrate, roc, replay; --jobs 2): $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }') s"
) || fail "one-machine run"
tail -n 1 "$TMP/local/extract.log"

# --- the pipeline.
WORK="$TMP/work"
say "submitting scripts/slurm/pipeline.sbatch with N=$N"
SUB=$(NDRISK="$NDRISK" NDRISK_CPUS=1 NDRISK_MEM=1G NDRISK_RUN_ARGS=--no-simulate \
    bash "$ROOT/scripts/slurm/pipeline.sbatch" "$LOGS" "$WORK" "$N")
echo "$SUB"
eval "$(echo "$SUB" | grep '^ARRAY_JOB=')"
say "queue right after submission (the report job waits on the array: Reason=Dependency)"
squeue -o '%.12i %.16j %.8T %.20r' | sed 's/^/    /'
DEP=$(scontrol show job "$REPORT_JOB" | grep -o 'Dependency=[^ ]*' || true)
echo "    report job $REPORT_JOB: $DEP"
[[ "$DEP" == *"afterok:${ARRAY_JOB}"* ]] || fail "report job has no afterok dependency on $ARRAY_JOB"

t0=$(date +%s)
while squeue -h -o '%i' | grep -q .; do
    if [ $(($(date +%s) - t0)) -gt "$TIMEOUT" ]; then
        squeue || true
        fail "jobs still queued after $TIMEOUT s"
    fi
    sleep 1
done
say "all jobs left the queue after $(($(date +%s) - t0)) s"

say "job completion log (jobcomp/filetxt): one record per job"
sed 's/^/    /' "$TMP/jobcomp.log"
say "per-task logs"
for f in "$WORK"/logs/*.out; do
    echo "    --- $(basename "$f")"
    grep -E '^\[|throughput|^merge:|up to date|wrote' "$f" | sed 's/^/    /'
done

# Checks: N array tasks, each its own job id, all COMPLETED; the report job COMPLETED and started after the
# last extract task ended.
mapfile -t TASKS < <(grep -o "JobId=[0-9]* .*Name=ndrisk-extract" "$TMP/jobcomp.log" | grep -o '^JobId=[0-9]*' | sort -u)
[ "${#TASKS[@]}" -eq "$N" ] || fail "expected $N extract jobs in the completion log, found ${#TASKS[@]}"
[ "$(grep 'Name=ndrisk-extract' "$TMP/jobcomp.log" | grep -c 'JobState=COMPLETED')" -eq "$N" ] ||
    fail "not every extract task COMPLETED"
grep 'Name=ndrisk-report' "$TMP/jobcomp.log" | grep -q 'JobState=COMPLETED' || fail "the report job did not complete"
for i in $(seq 0 $((N - 1))); do
    grep -q "SLURM_ARRAY_TASK_ID=$i " "$WORK"/logs/extract-"${ARRAY_JOB}"_"$i".out ||
        fail "no log of array task $i"
done
LAST_END=$(grep -h '^\[.*\] end extract' "$WORK"/logs/extract-*.out | sed 's/^\[[^ ]* \([0-9.]*\)\].*/\1/' | sort -n | tail -1)
REPORT_START=$(grep -h '^\[.*\] start report' "$WORK"/logs/report-*.out | sed 's/^\[[^ ]* \([0-9.]*\)\].*/\1/')
say "last extract task ended at $LAST_END, report job started at $REPORT_START"
awk -v a="$REPORT_START" -v b="$LAST_END" 'BEGIN { exit !(a >= b) }' || fail "the report job started before the extract tasks ended"
echo "    dependency held: report started $(awk -v a="$REPORT_START" -v b="$LAST_END" 'BEGIN { printf "%.2f", a - b }') s after the last extract task ended"
TASK_JOBS=$(grep -ho 'SLURM_JOB_ID=[0-9]*' "$WORK"/logs/extract-*.out | sort -u | wc -l)
[ "$TASK_JOBS" -eq "$N" ] || fail "array tasks did not run as $N separate jobs ($TASK_JOBS job ids)"
echo "    $N array tasks ran as $TASK_JOBS separate Slurm jobs: $(grep -ho 'SLURM_JOB_ID=[0-9]*' "$WORK"/logs/extract-*.out | sort -u | tr '\n' ' ')"

# --- same results as one machine, byte for byte.
say "comparing with the one-machine run"
bad=0
for f in events/events.parquet events/events.csv events/onsets.csv events/series.parquet events/summary.json \
    events/manifest.json calibration.toml calibration.report.json roc/roc.csv roc/roc_summary.json \
    replay/replay.csv replay/replay_summary.json; do
    if cmp "$TMP/local/$f" "$WORK/$f"; then
        echo "    same: $f"
    else
        echo "    DIFFERENT: $f"
        bad=1
    fi
done
cmp "$TMP/local/calibration.toml" "$WORK/report/calibration.toml" && echo "    same: report/calibration.toml" || bad=1
[ -s "$WORK/report/report.html" ] && echo "    report: report/report.html ($(wc -c <"$WORK/report/report.html") bytes)" ||
    { echo "    no report.html"; bad=1; }
grep -q "up to date" "$WORK"/logs/report-*.out && echo "    report job reused the merged events (extract up to date)" ||
    { echo "    the report job re-extracted"; bad=1; }
[ "$bad" -eq 0 ] || fail "the cluster run differs from the one-machine run"
say "PASSED (N=$N shards, $TRIPS trips)"
