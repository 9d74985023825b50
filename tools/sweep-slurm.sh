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
#     sbatch --dependency=afterok:<array job id> tools/sweep-slurm.sh merge
#
# Each task uses all the CPUs Slurm gives it (`--threads $SLURM_CPUS_PER_TASK`). Environment:
# N (tasks, default 8), CPUS (per task, default 4), CONFIG, OUT, HESS (the binary, default
# target/release/hess), FMU (optional --fmu override).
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

case "${1:-}" in
  submit)
    array=$(sbatch --parsable --array="1-$N" --cpus-per-task="$CPUS" "$0" shard)
    sbatch --dependency="afterok:${array%%;*}" "$0" merge
    ;;
  shard)
    : "${SLURM_ARRAY_TASK_ID:?run as an array task (sbatch --array=1-N)}"
    "$HESS" sweep --config "$CONFIG" --out "$OUT/parts" --quiet \
      --threads "${SLURM_CPUS_PER_TASK:-$CPUS}" \
      --shard "$SLURM_ARRAY_TASK_ID/$N" "${FMU_ARGS[@]}"
    ;;
  merge)
    parts=()
    for k in $(seq 1 "$N"); do parts+=("$OUT/parts/sweep.part-$k-of-$N.json"); done
    "$HESS" sweep merge "${parts[@]}" --out "$OUT"
    ;;
  *)
    echo "usage: $0 submit | shard | merge   (see the comments at the top)" >&2
    exit 2
    ;;
esac
