#!/bin/bash
# A sweep of `marie experiment` as a Slurm job array: each array task runs one
# shard (--shard auto reads SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT)
# and writes its records; `marie experiment merge` then gives the summary of
# the whole sweep (docs/experiment.md, "On a cluster").
#
#   sbatch examples/slurm/experiment.sbatch
#   marie experiment merge shards/shard-*.json --report report
#
# The variables below may be set at submission (sbatch --export=ALL,TRIALS=1000).
#SBATCH --job-name=marie-experiment
#SBATCH --array=0-3
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --output=marie-experiment-%A-%a.log
set -euo pipefail

MARIE=${MARIE:-marie}
PLAN=${PLAN:-examples/hallway/hallway.plan}
WORLD=${WORLD:-hallway}
TRIALS=${TRIALS:-200}
PLANNERS=${PLANNERS:-marie2001,regress}
SEED=${SEED:-1}
SHARDS=${SHARDS:-shards}

mkdir -p "$SHARDS"
"$MARIE" experiment "$PLAN" --world "$WORLD" --trials "$TRIALS" --planner "$PLANNERS" \
    --seed "$SEED" --set look_ahead=0.6,0.75,0.9 --set obstacle_growth=0.3,0.4 \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --shard auto \
    --output "$SHARDS/shard-$SLURM_ARRAY_TASK_ID.json" >/dev/null
