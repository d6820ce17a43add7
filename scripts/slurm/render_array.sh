#!/usr/bin/env bash
# Render a PAW4D plan on a Slurm cluster: one array task per shard, then one finalize step that
# writes DATASET/manifest.json once every job is finished (docs/generator.md, "Scaling out").
#
#   scripts/slurm/render_array.sh PLAN.json DATASET [SHARDS] [extra sbatch args...]
#
# Every task runs `paw4d-gen render --jobs $SLURM_ARRAY_TASK_ID/SHARDS`, i.e. the jobs i of the
# plan with i % SHARDS == task id. Jobs are independent (one fresh Blender process each) and
# resumable: resubmitting the same command re-renders only unfinished jobs, so a preempted or
# failed task can simply be requeued. Environment: PAW4D_GEN (path to paw4d-gen, default: on
# PATH), PAW4D_BLENDER (Blender executable), CPUS (cores per task, default 8), TIME (default
# 04:00:00), PARTITION (optional).
set -euo pipefail
if [[ $# -lt 2 ]]; then
  sed -n '2,13p' "$0" >&2
  exit 2
fi
PLAN=$(realpath "$1")
DATASET=$(realpath -m "$2")
SHARDS=${3:-32}
shift $(( $# >= 3 ? 3 : 2 ))
GEN=${PAW4D_GEN:-$(command -v paw4d-gen || true)}
if [[ -z "$GEN" ]]; then
  echo "render_array.sh: paw4d-gen not found: set PAW4D_GEN or add it to PATH" >&2
  exit 1
fi
CPUS=${CPUS:-8}
TIME=${TIME:-04:00:00}
PART_ARGS=()
if [[ -n "${PARTITION:-}" ]]; then PART_ARGS=(--partition "$PARTITION"); fi
mkdir -p "$DATASET/.slurm"

ARRAY_ID=$(sbatch --parsable "${PART_ARGS[@]}" --job-name paw4d-render --array "0-$((SHARDS - 1))" \
  --cpus-per-task "$CPUS" --time "$TIME" --output "$DATASET/.slurm/render-%A_%a.log" "$@" \
  --wrap "'$GEN' render --plan '$PLAN' --out '$DATASET' --jobs \$SLURM_ARRAY_TASK_ID/$SHARDS --threads $CPUS")
FINAL_ID=$(sbatch --parsable "${PART_ARGS[@]}" --job-name paw4d-finalize --dependency "afterany:$ARRAY_ID" \
  --cpus-per-task 2 --time 01:00:00 --output "$DATASET/.slurm/finalize-%j.log" "$@" \
  --wrap "'$GEN' render --plan '$PLAN' --out '$DATASET' --finalize && '$GEN' validate '$DATASET' --report '$DATASET/.slurm/validate.json'")
echo "submitted render array $ARRAY_ID ($SHARDS tasks) and finalize/validate job $FINAL_ID"
echo "logs: $DATASET/.slurm/; rerun this script to resume unfinished jobs"
