#!/usr/bin/env bash
# The outcome checks too long for `cargo test` (about 10 minutes on 2 cores), run by CI after it: what a change to
# the physics or the controller must keep (issue 30).
#   - the 24-case interference table (examples/interference): all 24 succeed with replanning;
#   - 200-episode batches of both paper tasks (seed 1): every episode succeeds, deepest penetration ≤ 2 mm,
#     largest knock of an untouched cuboid ≤ 0.5 mm.
# Uses the binaries `cargo test --release` builds (target/release/ltl-twin, target/release/examples/interference).
# Usage: bash tests/outcomes.sh [EPISODES]   (default 200)
set -euo pipefail
cd "$(dirname "$0")/.."
episodes=${1:-200}
bin=target/release/ltl-twin
table=target/release/examples/interference
for f in "$bin" "$table"; do
  [ -x "$f" ] || { echo "outcomes: $f is missing: run \`cargo test --release\` (or \`cargo build --release --examples\`) first" >&2; exit 2; }
done
work=$(mktemp -d "${TMPDIR:-/tmp}/ltl-twin-outcomes.XXXXXX")
trap 'rm -rf "$work"' EXIT

started=$SECONDS
"$table" > "$work/table.txt"
successes=$(sed -n 's/^cases: [0-9]*; success with replanning \([0-9]*\),.*/\1/p' "$work/table.txt")
if [ -z "$successes" ] || [ "$successes" -lt 24 ]; then
  cat "$work/table.txt" >&2
  echo "outcomes: the interference table has ${successes:-no} successes with replanning; expected 24" >&2
  exit 1
fi
echo "outcomes: interference table: $successes of 24 succeed with replanning ($((SECONDS - started)) s)"

for task in task1 task2; do
  started=$SECONDS
  status=0
  "$bin" batch "specs/$task.toml" --episodes "$episodes" --seed 1 --out "$work/$task" --json > "$work/$task.json" || status=$?
  python3 - "$work/$task.json" "$task" "$status" <<'PY'
import json, sys
path, task, status = sys.argv[1], sys.argv[2], int(sys.argv[3])
s = json.load(open(path))
problems = []
if status != 0 or s["successes"] != s["episodes"]:
    problems.append(f"{s['successes']}/{s['episodes']} succeeded ({s['failures_by_kind']}), exit {status}")
if s["max_penetration_m"] > 0.002:
    problems.append(f"deepest penetration {s['max_penetration_m'] * 1e3:.2f} mm > 2 mm")
if s["max_knock_m"] > 0.0005:
    problems.append(f"largest knock {s['max_knock_m'] * 1e3:.2f} mm > 0.5 mm")
if problems:
    sys.exit(f"outcomes: {task} batch: " + "; ".join(problems))
print(f"outcomes: {task}: {s['successes']}/{s['episodes']} succeed, deepest penetration "
      f"{s['max_penetration_m'] * 1e3:.2f} mm, largest knock {s['max_knock_m'] * 1e3:.3f} mm, "
      f"{s['episodes_per_minute']:.1f} episodes per minute", end="")
PY
  echo " ($((SECONDS - started)) s)"
done
