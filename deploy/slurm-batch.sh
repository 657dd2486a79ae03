#!/usr/bin/env bash
# A Monte Carlo batch as a Slurm job array: each array task runs one shard, on all its cores.
#   sbatch --array=0-15 deploy/slurm-batch.sh          # 16 shards
#   ltl-twin batch merge runs/task2-shard-* --out runs/task2   # afterwards, on any machine (TASK=specs/task1.toml for Task 1)
#SBATCH --job-name=ltl-twin-batch
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
EPISODES=${EPISODES:-1000}
SEED=${SEED:-0}
TASK=${TASK:-specs/task2.toml}
NAME=$(basename "$TASK" .toml)
ltl-twin batch "$TASK" --episodes "$EPISODES" --seed "$SEED" \
  --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
  --threads "${SLURM_CPUS_PER_TASK:-2}" \
  --out "runs/$NAME-shard-$SLURM_ARRAY_TASK_ID" || [ $? -eq 1 ]   # exit 1 = some episode failed: keep going
