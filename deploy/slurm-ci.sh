#!/usr/bin/env bash
# CI: the cluster path, run for real on a one-node Slurm (deploy/slurm-local.sh), in a temporary folder.
#   1. a 4-task array of deploy/slurm-batch.sh (Task 1, 8 episodes), merged with `ltl-twin batch merge`, equals the
#      unsharded batch: episodes.jsonl line for line and summary.json, timings aside;
#   2. a lost shard is run again by itself (sbatch --array=2 with SHARDS=4) and the merge completes; without SHARDS
#      the resubmission is refused (and its exit 2 fails the job, as any error but 1 does);
#   3. shards whose episodes fail (ltl-twin's exit 1, here from a tiny --knock-limit) do not fail the array, and
#      their merge (with the failed episodes' recordings) equals that batch unsharded;
#   4. deploy/k8s-batch.yaml validates against the Kubernetes schema (kubernetes-validate --strict, offline) and
#      runs the batch deploy/slurm-batch.sh runs by default.
# It uses the binary `cargo test --release` built (target/release/ltl-twin; LTL_TWIN=… for another), starts and
# always stops its own Slurm (also on failure or interrupt), and leaves nothing behind.
# Settings: SLURM_CI_TIMEOUT (600 s) bounds each `sbatch --wait` and each direct batch; SLURM_CI_KEEP=1 keeps the
# temporary folder (outputs, logs, Slurm's state) for a look, and says where it is.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$PWD
T0=$SECONDS
TASK=specs/task1.toml
NAME=task1
EPISODES=8
SEED=0
SHARD_COUNT=4
KNOCK_FAIL=0.000001   # 1 µm: in every episode of Task 1 a cuboid settles farther, so every episode fails (exit 1)
LIMIT=${SLURM_CI_TIMEOUT:-600}
LTL_TWIN=${LTL_TWIN:-$REPO/target/release/ltl-twin}

say() { printf 'slurm-ci: %s\n' "$*"; }
fail() {
  printf 'slurm-ci: FAILED: %s\n' "$*" >&2
  if [ -n "${WORK:-}" ] && [ -d "$WORK/logs" ]; then
    for f in "$WORK"/logs/*; do
      [ -f "$f" ] || continue
      printf -- '--- %s (last 15 lines)\n' "$(basename "$f")" >&2
      tail -n 15 "$f" >&2
    done
  fi
  exit 1
}

[ -x "$LTL_TWIN" ] || fail "no binary at $LTL_TWIN: build it first (cargo build --release --locked, or the tests: cargo test --release --locked), or set LTL_TWIN"
LTL_TWIN=$(realpath "$LTL_TWIN")
# The tests' interpreter (README, "The test command's venv"): LTL_TWIN_PYTHON, else the checkout's .venv, else python3.
PYTHON=${LTL_TWIN_PYTHON:-}
if [ -z "$PYTHON" ]; then
  if [ -x .venv/bin/python ]; then PYTHON=$REPO/.venv/bin/python; else PYTHON=python3; fi
fi
"$PYTHON" -c 'import kubernetes_validate' 2>/dev/null \
  || fail "kubernetes-validate is missing from the Python $PYTHON: $PYTHON -m pip install kubernetes-validate==1.37.0 (as .ci/run does), or set LTL_TWIN_PYTHON to one that has it"

# The folder: munged wants every folder above its socket world-executable (mktemp makes 0700).
WORK=$(mktemp -d "${TMPDIR:-/tmp}/ltl-twin-slurm-ci.XXXXXX")
chmod 0755 "$WORK"
mkdir "$WORK/logs" "$WORK/runs"
export LTL_TWIN_SLURM_DIR=$WORK/slurm
# Two free ports side by side, so that a Slurm already running here (deploy/slurm-local.sh's 6817) is no matter.
LTL_TWIN_SLURM_PORT=$("$PYTHON" -c '
import socket
for p in range(16817, 17817, 2):
    try:
        for q in (p, p + 1):
            with socket.socket() as s:
                s.bind(("127.0.0.1", q))
        print(p)
        break
    except OSError:
        pass
')
[ -n "$LTL_TWIN_SLURM_PORT" ] || fail "no two free ports from 16817 to 17817"
export LTL_TWIN_SLURM_PORT
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  if [ "$rc" -eq 0 ]; then
    deploy/slurm-local.sh stop >/dev/null 2>&1 || true   # stopped already, at the end
  else
    deploy/slurm-local.sh stop >&2 || true
  fi
  if [ "${SLURM_CI_KEEP:-0}" = 1 ]; then
    printf 'slurm-ci: kept %s (SLURM_CI_KEEP=1)\n' "$WORK" >&2
  else
    rm -rf "$WORK"
  fi
  [ "$rc" -eq 0 ] || printf 'slurm-ci: failed after %d s (exit %d); Slurm stopped\n' $((SECONDS - T0)) "$rc" >&2
  exit "$rc"
}
# A long step runs in the background, so that a signal is acted on at once (bash holds a trap until a foreground
# command ends) and reaches the step too.
CHILD=
bounded() { # bounded CMD...: CMD under `timeout $LIMIT`; its exit code (124 when it timed out)
  local rc=0
  timeout "$LIMIT" "$@" &
  CHILD=$!
  wait "$CHILD" || rc=$?
  CHILD=
  return "$rc"
}
on_signal() {
  [ -z "$CHILD" ] || { kill -TERM "$CHILD" 2>/dev/null; wait "$CHILD" 2>/dev/null; } || true
  printf 'slurm-ci: interrupted\n' >&2
  exit "$1"
}
trap cleanup EXIT
trap 'on_signal 130' INT
trap 'on_signal 143' TERM

# --- 4. the Kubernetes manifest (first: it takes a second) ---
"$PYTHON" -m kubernetes_validate --strict --quiet deploy/k8s-batch.yaml || fail "deploy/k8s-batch.yaml does not validate"
"$PYTHON" - deploy/k8s-batch.yaml deploy/slurm-batch.sh <<'EOF' || fail "deploy/k8s-batch.yaml and deploy/slurm-batch.sh disagree"
# The manifest and the Slurm script run the same batch by default, so that either's shards merge the same way.
import re, shlex, sys, yaml
job = yaml.safe_load(open(sys.argv[1]))
spec = job["spec"]
args = shlex.split(" ".join(spec["template"]["spec"]["containers"][0]["args"]))
def flag(name):
    return args[args.index(name) + 1]
defaults = dict(re.findall(r"^(\w+)=\$\{\1:-([^}]*)\}$", open(sys.argv[2]).read(), re.M))
problems = []
if spec.get("completionMode") != "Indexed":
    problems.append("completionMode is not Indexed")
k, m = flag("--shard").split("/")
if k != "$JOB_COMPLETION_INDEX" or int(m) != spec["completions"]:
    problems.append(f"--shard {k}/{m} is not $JOB_COMPLETION_INDEX/{spec['completions']} (completions)")
if args[2] != defaults["TASK"]:
    problems.append(f"task {args[2]}, slurm-batch.sh's default {defaults['TASK']}")
for key, name in (("EPISODES", "--episodes"), ("SEED", "--seed")):
    if flag(name) != defaults[key]:
        problems.append(f"{name} {flag(name)}, slurm-batch.sh's default {defaults[key]}")
for p in problems:
    print("k8s-batch.yaml:", p, file=sys.stderr)
sys.exit(1 if problems else 0)
EOF
say "k8s manifest valid (kubernetes-validate $("$PYTHON" -m kubernetes_validate --version) --strict, Kubernetes 1.37 schema), same batch as slurm-batch.sh"

# --- Slurm ---
t=$SECONDS
env_line=$(deploy/slurm-local.sh start) || fail "deploy/slurm-local.sh start"
eval "$env_line"
say "slurm up in $((SECONDS - t)) s ($env_line)"

# sbatch_wait LABEL [VAR=VALUE ...] -- SBATCH-OPTIONS...: submits deploy/slurm-batch.sh with --wait for this batch,
# its tasks' output in logs/LABEL-<job>_<task>.out; sets RC (the highest exit code of the array's tasks).
sbatch_wait() {
  local label=$1 vars=()
  shift
  while [ "$1" != -- ]; do vars+=("$1"); shift; done
  shift
  RC=0
  bounded env -u SHARDS -u EXTRA_ARGS TASK="$TASK" EPISODES="$EPISODES" SEED="$SEED" RUNS="$WORK/runs" \
    LTL_TWIN="$LTL_TWIN" "${vars[@]}" sbatch --quiet --wait --chdir="$REPO" --output="$WORK/logs/$label-%A_%a.out" "$@" \
    deploy/slurm-batch.sh || RC=$?
  if [ "$RC" -eq 124 ]; then
    squeue >&2 || true
    fail "sbatch --wait $* did not finish within $LIMIT s"
  fi
}

# compare A B: A's episodes.jsonl and summary.json equal B's but for timings; failed/ holds the same recordings.
compare() {
  "$PYTHON" - "$1" "$2" <<'EOF'
import json, os, sys
# Timings, which differ from run to run (and threads, which a merge drops): the keys of episodes.jsonl and
# summary.json measured on the wall clock or by the machine.
TIMING = {"wall_time_s", "episodes_per_minute", "threads"}
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in TIMING}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
a, b = sys.argv[1], sys.argv[2]
def lines(d):
    with open(os.path.join(d, "episodes.jsonl")) as f:
        return [l for l in f.read().split("\n") if l]
la, lb = lines(a), lines(b)
if len(la) != len(lb):
    sys.exit(f"episodes.jsonl: {len(la)} lines in {a}, {len(lb)} in {b}")
for i, (x, y) in enumerate(zip(la, lb)):
    x, y = strip(json.loads(x)), strip(json.loads(y))
    if x != y:
        keys = sorted(k for k in set(x) | set(y) if x.get(k) != y.get(k))
        sys.exit(f"episodes.jsonl line {i + 1} differs in {keys}:\n  {a}: {[x.get(k) for k in keys]}\n  {b}: {[y.get(k) for k in keys]}")
sa, sb = (strip(json.load(open(os.path.join(d, "summary.json")))) for d in (a, b))
if sa != sb:
    keys = sorted(k for k in set(sa) | set(sb) if sa.get(k) != sb.get(k))
    sys.exit(f"summary.json differs in {keys}:\n  {a}: {[sa.get(k) for k in keys]}\n  {b}: {[sb.get(k) for k in keys]}")
fa, fb = (sorted(os.listdir(os.path.join(d, "failed"))) if os.path.isdir(os.path.join(d, "failed")) else [] for d in (a, b))
if fa != fb:
    sys.exit(f"failed/: {fa} in {a}, {fb} in {b}")
print(f"{len(la)} episodes, {sa['successes']} successes, {len(fa)} failed recordings")
EOF
}

# --- the unsharded batch, on this machine ---
t=$SECONDS
rc=0
bounded "$LTL_TWIN" batch "$TASK" --episodes "$EPISODES" --seed "$SEED" --threads 2 --out "$WORK/unsharded" \
  >"$WORK/logs/unsharded.txt" 2>&1 || rc=$?
[ "$rc" -ne 124 ] || fail "the unsharded batch did not finish within $LIMIT s"
if [ "$rc" -gt 1 ] || [ ! -f "$WORK/unsharded/summary.json" ]; then
  fail "the unsharded batch exited $rc (summary.json written: $([ -f "$WORK/unsharded/summary.json" ] && echo yes || echo no)): $(tail -n 5 "$WORK/logs/unsharded.txt")"
fi
UNSHARDED_RC=$rc
say "unsharded batch: $EPISODES episodes in $((SECONDS - t)) s (exit $rc)"

# --- 1. the array, merged ---
t=$SECONDS
sbatch_wait array -- --array=0-$((SHARD_COUNT - 1))
[ "$RC" -eq 0 ] || fail "sbatch --array=0-$((SHARD_COUNT - 1)) --wait exited $RC"
ARRAY_S=$((SECONDS - t))
for ((k = 0; k < SHARD_COUNT; k++)); do
  [ -f "$WORK/runs/$NAME-shard-$k/summary.json" ] || fail "shard $k wrote no summary.json"
done
say "array of $SHARD_COUNT shards: $ARRAY_S s"
merge() { # merge OUT: merges $WORK/runs/$NAME-shard-*; sets RC
  RC=0
  "$LTL_TWIN" batch merge "$WORK/runs/$NAME-shard-"* --out "$1" >"$WORK/logs/merge.txt" 2>&1 || RC=$?
}
merge "$WORK/merged"
[ "$RC" -eq "$UNSHARDED_RC" ] || fail "batch merge exited $RC, the unsharded batch $UNSHARDED_RC: $(tail -n 5 "$WORK/logs/merge.txt")"
same=$(compare "$WORK/merged" "$WORK/unsharded") || fail "the merged array differs from the unsharded batch"
say "merged equals unsharded: $same"

# --- 2. a lost shard, run again by itself ---
rm -rf "$WORK/runs/$NAME-shard-2"
merge "$WORK/merged-partial"
[ "$RC" -eq 2 ] || fail "merging without shard 2 exited $RC, not 2 (a merge must refuse a batch with episodes left out)"
sbatch_wait no-shards -- --array=2
RC_NO_SHARDS=$RC
[ "$RC" -ne 0 ] || fail "sbatch --array=2 without SHARDS succeeded: it would have run shard 2/1"
grep -qs 'set SHARDS=M' "$WORK"/logs/no-shards-*.out || fail "sbatch --array=2 without SHARDS failed (exit $RC) without saying to set SHARDS"
[ ! -e "$WORK/runs/$NAME-shard-2" ] || fail "sbatch --array=2 without SHARDS wrote $NAME-shard-2"
t=$SECONDS
sbatch_wait resubmit SHARDS=$SHARD_COUNT -- --array=2
[ "$RC" -eq 0 ] || fail "SHARDS=$SHARD_COUNT sbatch --array=2 --wait exited $RC"
RESUBMIT_S=$((SECONDS - t))
merge "$WORK/merged-again"
[ "$RC" -eq "$UNSHARDED_RC" ] || fail "batch merge after the resubmission exited $RC, the unsharded batch $UNSHARDED_RC: $(tail -n 5 "$WORK/logs/merge.txt")"
compare "$WORK/merged-again" "$WORK/unsharded" >/dev/null || fail "the merge with shard 2 run again differs from the unsharded batch"
say "shard 2 resubmitted alone (SHARDS=$SHARD_COUNT, $RESUBMIT_S s): merge complete, equals unsharded; without SHARDS refused (exit $RC_NO_SHARDS)"

# --- 3. shards whose episodes fail: every episode, with a 1 µm knock limit (the cuboids settle farther) ---
t=$SECONDS
rc=0
bounded "$LTL_TWIN" batch "$TASK" --episodes "$EPISODES" --seed "$SEED" --threads 2 --knock-limit "$KNOCK_FAIL" \
  --out "$WORK/failing-unsharded" >"$WORK/logs/failing-unsharded.txt" 2>&1 || rc=$?
[ "$rc" -eq 1 ] || fail "the unsharded batch with --knock-limit $KNOCK_FAIL exited $rc, not 1: $(tail -n 5 "$WORK/logs/failing-unsharded.txt")"
sbatch_wait failing RUNS="$WORK/failing" EXTRA_ARGS="--knock-limit $KNOCK_FAIL" -- --array=0-$((SHARD_COUNT - 1))
[ "$RC" -eq 0 ] || fail "shards whose episodes failed (exit 1) failed the array: sbatch --wait exited $RC"
n=$(grep -ls 'some episodes failed (exit 1)' "$WORK"/logs/failing-*.out | wc -l)
[ "$n" -eq "$SHARD_COUNT" ] || fail "$n of $SHARD_COUNT failing shards reported ltl-twin's exit 1"
RC=0
"$LTL_TWIN" batch merge "$WORK/failing/$NAME-shard-"* --out "$WORK/failing-merged" >"$WORK/logs/merge.txt" 2>&1 || RC=$?
[ "$RC" -eq 1 ] || fail "merging the failing shards exited $RC, not 1: $(tail -n 5 "$WORK/logs/merge.txt")"
same=$(compare "$WORK/failing-merged" "$WORK/failing-unsharded") || fail "the merged failing array differs from its unsharded batch"
case $same in *" 0 successes, $EPISODES failed recordings") ;; *) fail "the failing batch: $same, not all failed and recorded" ;; esac
say "failing episodes (--knock-limit $KNOCK_FAIL, $((SECONDS - t)) s): each shard's exit 1 mapped to success, the array succeeded; merged equals unsharded: $same"

deploy/slurm-local.sh stop 2>&1 | sed 's/^slurm-local: /slurm-ci: /'
say "took $((SECONDS - T0)) s in all (array $ARRAY_S s)"
echo "slurm: $SHARD_COUNT-shard array merged equals unsharded ($EPISODES episodes); resubmitted shard 2 ok; failing shards' exit 1 tolerated; k8s manifest valid"
