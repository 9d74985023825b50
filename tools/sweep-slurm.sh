#!/usr/bin/env bash
# The trade-off study as a Slurm array job: task K of N runs `hess sweep --shard K/N` (the runs
# whose grid index % N == K-1) and writes its partial result file; a dependent job merges them
# into exactly the table a single `hess sweep` gives (merge refuses mismatched configurations and
# missing or duplicate runs).
#
# Submit from the repository root, after `cargo build --release -p orchestrator` and
# `cargo xtask package-fmu` (the shards must all run the same FMU: its bytes are part of the
# configuration hash):
#
#     N=8 CONFIG=presets/sweep-paper.toml OUT=out/sweep tools/sweep-slurm.sh submit
#
# which is
#
#     sbatch --array=1-$N --cpus-per-task=$CPUS tools/sweep-slurm.sh shard
#     sbatch --dependency=afterok:<array job id> --kill-on-invalid-dep=yes \
#            --job-name=hess-sweep-merge --output=slurm-%x-%j.out tools/sweep-slurm.sh merge
#
# `submit` prints both job ids (the array's, for the shard logs slurm-hess-sweep-<id>_<K>.out and
# for `scancel`; the merge job's, log slurm-hess-sweep-merge-<id>.out) and writes them to
# $OUT/slurm-job-ids. If any shard fails, Slurm cancels the merge job (instead of leaving it
# pending forever); `OUT=... tools/sweep-slurm.sh status` says which shards failed, or how far the
# sweep is (exit status 0: merged, 1: failed or cancelled, 3: still running).
#
# Each task uses all the CPUs Slurm gives it (`--threads $SLURM_CPUS_PER_TASK`). Environment:
# N (tasks, default 8), CPUS (per task, default 4), CONFIG, OUT, HESS (the binary, default
# target/release/hess), FMU (optional --fmu override). tools/slurm_check.sh runs all of this on a
# throwaway single-node Slurm.
#SBATCH --job-name=hess-sweep
#SBATCH --time=02:00:00
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail

N="${N:-8}"
CPUS="${CPUS:-4}"
CONFIG="${CONFIG:-presets/sweep-paper.toml}"
OUT="${OUT:-out/sweep}"
HESS="${HESS:-${CARGO_TARGET_DIR:-target}/release/hess}"
FMU_ARGS=()
if [[ -n "${FMU:-}" ]]; then FMU_ARGS=(--fmu "$FMU"); fi
export N CPUS CONFIG OUT HESS
JOB_IDS="$OUT/slurm-job-ids"

submit() {
  local array merge
  array=$(sbatch --parsable --array="1-$N" --cpus-per-task="$CPUS" "$0" shard)
  array="${array%%;*}"
  # --kill-on-invalid-dep: without it a failed shard leaves the merge job pending forever
  # (Reason=DependencyNeverSatisfied) and nothing tells the user.
  if ! merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes \
    --job-name=hess-sweep-merge --output=slurm-%x-%j.out "$0" merge); then
    echo "submit: the merge job was refused; the shard array job $array is queued (scancel $array)" >&2
    return 1
  fi
  merge="${merge%%;*}"
  mkdir -p "$OUT"
  echo "$array $merge" >"$JOB_IDS"
  echo "shard array job: $array (tasks 1-$N, logs slurm-hess-sweep-${array}_<K>.out)"
  echo "merge job:       $merge (runs after every shard succeeded, log slurm-hess-sweep-merge-$merge.out;"
  echo "                 cancelled by Slurm if a shard fails)"
  echo "progress:        OUT=$OUT $0 status"
  echo "cancel:          scancel $array $merge"
}

# "<job id>|<state>|<reason>" for every array task and the merge job, from the controller (the
# jobs it still remembers, see MinJobAge) or else from the accounting database.
job_states() {
  squeue --noheader --array --states=all --jobs="$1,$2" --format='%i|%T|%r' 2>/dev/null ||
    sacct --noheader --parsable2 --allocations --jobs="$1,$2" --format=JobID,State,Reason
}

# Slurm job states that may still end in COMPLETED.
unfinished() {
  case "$1" in
    PENDING | CONFIGURING | RUNNING | COMPLETING | REQUEUED | REQUEUE_HOLD | REQUEUE_FED | \
      RESIZING | SUSPENDED | STOPPED | SIGNALING | STAGE_OUT | RESV_DEL_HOLD) return 0 ;;
    *) return 1 ;;
  esac
}

# Exit status 0: merged; 1: a shard or the merge failed or was cancelled; 3: still running.
status() {
  local array merge states id state reason merge_state="" merge_reason="" failed=() running=0
  local done=0 f
  if [[ $# -ge 2 ]]; then
    array=$1 merge=$2
  elif [[ -r "$JOB_IDS" ]]; then
    read -r array merge <"$JOB_IDS"
  else
    echo "status: no $JOB_IDS (give OUT=<the folder of submit> or: status ARRAY_ID MERGE_ID)" >&2
    return 2
  fi
  if ! states=$(job_states "$array" "$merge") || [[ -z "$states" ]]; then
    echo "status: Slurm knows neither job $array nor job $merge any more" >&2
    return 2
  fi
  while IFS='|' read -r id state reason; do
    state="${state%% *}" # sacct: "CANCELLED by 0"
    if [[ "$id" == "$merge" ]]; then
      merge_state=$state merge_reason=$reason
    elif [[ "$id" == "${array}_"* ]]; then
      if [[ "$state" == COMPLETED ]]; then
        done=$((done + 1))
      elif unfinished "$state"; then
        running=$((running + 1))
      else
        failed+=("${id#"${array}"_}:$state")
      fi
    fi
  done <<<"$states"
  echo "shards of job $array: $done completed, $running pending or running, ${#failed[@]} failed"
  for f in ${failed[@]+"${failed[@]}"}; do
    echo "  shard ${f%%:*} ${f#*:}: see slurm-hess-sweep-${array}_${f%%:*}.out"
  done
  if [[ "$merge_state" == COMPLETED ]]; then
    echo "merge job $merge completed: results in $OUT"
    return 0
  fi
  if unfinished "$merge_state" && [[ ${#failed[@]} -eq 0 &&
    "$merge_reason" != DependencyNeverSatisfied ]]; then
    echo "merge job $merge $merge_state ($merge_reason)"
    return 3
  fi
  if [[ ${#failed[@]} -gt 0 ]]; then
    echo "merge job $merge ${merge_state:-unknown} ($merge_reason): NOT merged because" \
      "${#failed[@]} shard(s) failed;"
    echo "  fix the cause, then submit again"
  else
    echo "merge job $merge ${merge_state:-unknown} ($merge_reason): NOT merged;" \
      "see slurm-hess-sweep-merge-$merge.out"
  fi
  return 1
}

case "${1:-}" in
  submit) submit ;;
  status) shift; status "$@" ;;
  shard)
    : "${SLURM_ARRAY_TASK_ID:?run as an array task (sbatch --array=1-N)}"
    # ${a[@]+"${a[@]}"}: an empty array under set -u aborts bash < 4.4 otherwise.
    "$HESS" sweep --config "$CONFIG" --out "$OUT/parts" --quiet \
      --threads "${SLURM_CPUS_PER_TASK:-$CPUS}" \
      --shard "$SLURM_ARRAY_TASK_ID/$N" ${FMU_ARGS[@]+"${FMU_ARGS[@]}"}
    ;;
  merge)
    parts=()
    for k in $(seq 1 "$N"); do parts+=("$OUT/parts/sweep.part-$k-of-$N.json"); done
    "$HESS" sweep merge "${parts[@]}" --out "$OUT"
    ;;
  *)
    echo "usage: $0 submit | status [ARRAY_ID MERGE_ID] | shard | merge   (see the comments at the top)" >&2
    exit 2
    ;;
esac
