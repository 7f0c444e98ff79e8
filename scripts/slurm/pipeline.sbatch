#!/usr/bin/env bash
# ndrisk on a Slurm cluster (docs/scale.md, README "On a cluster"). One file, two roles:
#
#   bash scripts/slurm/pipeline.sbatch LOGS WORK [N]     # launcher: submits the two jobs below, prints their ids
#
#   1. an array job of N tasks: task I runs `ndrisk extract LOGS --out WORK/shards/I --shard I/N`;
#   2. a job that starts only when every task succeeded (--dependency=afterok): `ndrisk merge` of the N folders
#      into WORK/events, then calibrate, roc and replay on it, then `ndrisk run` for the HTML report
#      (WORK/report; its extraction is skipped because WORK/report/events is a copy of the merged set and its
#      manifest matches).
#
# WORK must be on a file system every node sees (LOGS too). Outputs are written with relative paths from WORK,
# so every file is the same as a one-machine run started in another folder with the same relative layout.
#
# Environment: NDRISK (the binary; default `ndrisk` on PATH), NDRISK_SBATCH_ARGS (extra sbatch options for both
# jobs, e.g. "--partition=batch --account=fot"), NDRISK_MEM (memory per task, default 2G: the measured peak of an
# extract task is far below; docs/scale.md), NDRISK_CPUS (CPUs per task, default 2), NDRISK_RUN_ARGS (extra
# `ndrisk run` options, e.g. --no-simulate). Each task uses --jobs $SLURM_CPUS_PER_TASK.
#
#SBATCH --job-name=ndrisk
#SBATCH --time=04:00:00
set -euo pipefail

NDRISK=${NDRISK:-ndrisk}

# `ndrisk` exits 3 when it finished with warnings (skipped trips, validation findings; all listed in the
# outputs): that is a finished task for Slurm, so the dependency still holds. 1 and 2 are failures.
nd() {
    local rc=0
    "$NDRISK" "$@" || rc=$?
    if [ "$rc" -eq 3 ]; then
        echo "ndrisk $1: finished with warnings (exit 3)"
        return 0
    fi
    return "$rc"
}

stamp() { echo "[$(date -u +%Y-%m-%dT%H:%M:%S.%3NZ) $(date +%s.%N)] $*"; }

case "${NDRISK_STAGE:-launch}" in
launch)
    if [ $# -lt 2 ]; then
        echo "usage: bash $0 LOGS WORK [N]" >&2
        exit 2
    fi
    LOGS=$(realpath "$1")
    mkdir -p "$2"
    WORK=$(realpath "$2")
    N=${3:-4}
    SELF=$(realpath "$0")
    mkdir -p "$WORK/logs"
    export NDRISK NDRISK_LOGS="$LOGS" NDRISK_WORK="$WORK" NDRISK_SHARDS="$N"
    CPUS=${NDRISK_CPUS:-2}
    MEM=${NDRISK_MEM:-2G}
    # shellcheck disable=SC2086
    ARRAY=$(NDRISK_STAGE=extract sbatch --parsable ${NDRISK_SBATCH_ARGS:-} --export=ALL --array=0-$((N - 1)) \
        --cpus-per-task="$CPUS" --mem="$MEM" --job-name=ndrisk-extract \
        --output="$WORK/logs/extract-%A_%a.out" "$SELF")
    ARRAY=${ARRAY%%;*}
    # shellcheck disable=SC2086
    REPORT=$(NDRISK_STAGE=report sbatch --parsable ${NDRISK_SBATCH_ARGS:-} --export=ALL \
        --dependency=afterok:"$ARRAY" --kill-on-invalid-dep=yes \
        --cpus-per-task="$CPUS" --mem="$MEM" --job-name=ndrisk-report \
        --output="$WORK/logs/report-%j.out" "$SELF")
    REPORT=${REPORT%%;*}
    echo "extract array job $ARRAY (tasks 0-$((N - 1))), report job $REPORT (afterok:$ARRAY)"
    echo "ARRAY_JOB=$ARRAY REPORT_JOB=$REPORT"
    ;;
extract)
    : "${SLURM_ARRAY_TASK_ID:?not an array task}" "${NDRISK_LOGS:?}" "${NDRISK_WORK:?}" "${NDRISK_SHARDS:?}"
    I=$SLURM_ARRAY_TASK_ID
    stamp "start extract shard $I/$NDRISK_SHARDS: SLURM_JOB_ID=$SLURM_JOB_ID SLURM_ARRAY_JOB_ID=$SLURM_ARRAY_JOB_ID" \
        "SLURM_ARRAY_TASK_ID=$I host=$(hostname) cpus=$SLURM_CPUS_PER_TASK"
    cd "$NDRISK_WORK"
    mkdir -p shards
    nd extract "$NDRISK_LOGS" --out "shards/$I" --shard "$I/$NDRISK_SHARDS" --jobs "$SLURM_CPUS_PER_TASK"
    stamp "end extract shard $I/$NDRISK_SHARDS: SLURM_JOB_ID=$SLURM_JOB_ID"
    ;;
report)
    : "${NDRISK_LOGS:?}" "${NDRISK_WORK:?}" "${NDRISK_SHARDS:?}"
    stamp "start report: SLURM_JOB_ID=$SLURM_JOB_ID host=$(hostname) cpus=$SLURM_CPUS_PER_TASK"
    cd "$NDRISK_WORK"
    J=$SLURM_CPUS_PER_TASK
    SHARDS=()
    for ((i = 0; i < NDRISK_SHARDS; i++)); do SHARDS+=("shards/$i"); done
    nd merge "${SHARDS[@]}" --out events --jobs "$J"
    nd calibrate events --out calibration.toml --jobs "$J"
    nd roc events --calibration calibration.toml --out roc --jobs "$J"
    nd replay events --calibration calibration.toml --out replay --jobs "$J"
    rm -rf report/events
    mkdir -p report
    cp -a events report/events
    # --replace: report/ holds the seeded copy of the merged events (no .ndrisk-set marker of `run` yet); the run
    # reuses it and publishes the whole report set in its place.
    # shellcheck disable=SC2086
    nd run "$NDRISK_LOGS" --out report --replace --jobs "$J" ${NDRISK_RUN_ARGS:-}
    stamp "end report: SLURM_JOB_ID=$SLURM_JOB_ID"
    ;;
*)
    echo "unknown NDRISK_STAGE=$NDRISK_STAGE" >&2
    exit 2
    ;;
esac
