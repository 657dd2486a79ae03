#!/usr/bin/env bash
# A Monte Carlo batch as a Slurm job array: each array task runs one shard, on all its cores.
#   sbatch --array=0-15 deploy/slurm-batch.sh                  # 16 shards: task K runs --shard K/16
#   ltl-twin batch merge runs/task2-shard-* --out runs/task2    # afterwards, on any machine
#   SHARDS=16 sbatch --array=2 deploy/slurm-batch.sh           # run shard 2 of the 16 again (its folder is replaced)
# Settings, from the environment of sbatch (it passes its environment on):
#   TASK (specs/task2.toml), EPISODES (1000), SEED (0): the batch; every shard must be given the same ones;
#   SHARDS: how many shards the batch has (M). Default: the array's size, for an array 0..M-1 only; a
#           resubmission of some of the tasks (--array=2, where SLURM_ARRAY_TASK_COUNT is 1) must set it;
#   RUNS (runs): the folder for the shards' folders, <RUNS>/<task>-shard-<K>;
#   LTL_TWIN: the binary. Default: `ltl-twin` from PATH (`cargo install --path . --locked` puts it there), else
#           target/release/ltl-twin under the folder sbatch ran in (a checkout after `cargo build --release`);
#   EXTRA_ARGS: more `ltl-twin batch` flags, split at spaces (e.g. "--interference-rate 0.05"); the same for
#           every shard, or the merge refuses them.
# Relative paths are relative to the folder sbatch ran in (or --chdir).
# Exit: 0 when the shard's results are written, some of its episodes failing or not (ltl-twin's exit 1: they are
# in the results, so the array goes on); otherwise ltl-twin's code (2: bad input or an unwritable output).
#SBATCH --job-name=ltl-twin-batch
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
EPISODES=${EPISODES:-1000}
SEED=${SEED:-0}
TASK=${TASK:-specs/task2.toml}
RUNS=${RUNS:-runs}
if [ -z "${LTL_TWIN:-}" ]; then
  if command -v ltl-twin >/dev/null 2>&1; then
    LTL_TWIN=ltl-twin
  elif [ -x target/release/ltl-twin ]; then
    LTL_TWIN=$PWD/target/release/ltl-twin
  else
    echo "slurm-batch: no ltl-twin binary: none on PATH and no target/release/ltl-twin in $PWD; install it (cargo install --path . --locked, in the checkout), submit from the checkout after cargo build --release, or set LTL_TWIN=/path/to/ltl-twin" >&2
    exit 2
  fi
elif ! command -v "$LTL_TWIN" >/dev/null 2>&1; then
  echo "slurm-batch: LTL_TWIN=$LTL_TWIN is not an executable (relative paths are relative to $PWD): set it to the ltl-twin binary, e.g. LTL_TWIN=\$PWD/target/release/ltl-twin" >&2
  exit 2
fi
NAME=$(basename "$TASK" .toml)
: "${SLURM_ARRAY_TASK_ID:?not set: submit this script as a job array, sbatch --array=0-15 deploy/slurm-batch.sh}"
K=$SLURM_ARRAY_TASK_ID
if [ -z "${SHARDS:-}" ]; then
  # SLURM_ARRAY_TASK_COUNT is the size of this submission, which is the shard count only for an array 0..M-1.
  if [ "${SLURM_ARRAY_TASK_MIN:-}" = 0 ] && [ "${SLURM_ARRAY_TASK_MAX:-}" = $((SLURM_ARRAY_TASK_COUNT - 1)) ]; then
    SHARDS=$SLURM_ARRAY_TASK_COUNT
  else
    echo "slurm-batch: this array (tasks ${SLURM_ARRAY_TASK_MIN:-?}-${SLURM_ARRAY_TASK_MAX:-?}, ${SLURM_ARRAY_TASK_COUNT:-?} of them) is not 0..M-1: set SHARDS=M, the batch's shard count (SHARDS=16 sbatch --array=$K deploy/slurm-batch.sh)" >&2
    exit 2
  fi
fi
read -r -a extra <<<"${EXTRA_ARGS:-}"
echo "slurm-batch: shard $K/$SHARDS of $TASK ($EPISODES episodes, seed $SEED) on $(hostname), into $RUNS/$NAME-shard-$K"
rc=0
"$LTL_TWIN" batch "$TASK" --episodes "$EPISODES" --seed "$SEED" \
  --shard "$K/$SHARDS" \
  --threads "${SLURM_CPUS_PER_TASK:-2}" \
  --out "$RUNS/$NAME-shard-$K" "${extra[@]}" || rc=$?
if [ "$rc" -eq 1 ] && [ -f "$RUNS/$NAME-shard-$K/summary.json" ]; then
  echo "slurm-batch: shard $K/$SHARDS: some episodes failed (exit 1); its results are written: the array goes on"
  exit 0
fi
[ "$rc" -eq 0 ] || echo "slurm-batch: shard $K/$SHARDS: ltl-twin exited $rc" >&2
exit "$rc"
