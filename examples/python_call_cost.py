"""The cost of a call through the Python package against the Rust call it wraps (the README's "Python" section):
`ltl_twin.dfa` of φ2 against `api::translate`, `ltl_twin.run` of Task 1 against loading, preparing and executing
it through `api` (examples/api_call_cost.rs). Runs are measured in pairs, one of each back to back, so that a
machine's load falls on both alike.

    cargo build --release --example api_call_cost
    python3 examples/python_call_cost.py [PAIRS]       # default 5 pairs of runs
"""

import os
import statistics
import subprocess
import sys
import time
import timeit
from pathlib import Path

import ltl_twin

ROOT = Path(__file__).resolve().parents[1]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
RUST = TARGET / "release" / "examples" / "api_call_cost"
PHI2 = "F(p_ob & !p_sp & !p_mh & X F(p_ob & F p_sp & F p_mh & X F(p_ob & p_sp & X F(p_sp & p_mp))))"
PAIRS = int(sys.argv[1]) if len(sys.argv) > 1 else 5


def rust(what):
    return float(subprocess.run([RUST, what], check=True, capture_output=True, text=True).stdout)


# dfa: the median of 20 000 calls each side.
python_dfa = statistics.median(t * 1e6 for t in timeit.repeat(lambda: ltl_twin.dfa(PHI2), number=1, repeat=20_000))
rust_dfa = rust("dfa")
print(f"dfa(φ2):      python {python_dfa:.1f} µs, rust {rust_dfa:.1f} µs: {python_dfa / rust_dfa:.2f}×")

# run: pairs of runs, the median of each side.
python_runs, rust_runs = [], []
for _ in range(PAIRS):
    started = time.perf_counter()
    assert ltl_twin.run(ROOT / "specs/task1.toml")["success"]
    python_runs.append(time.perf_counter() - started)
    rust_runs.append(rust("run"))
p, r = statistics.median(python_runs), statistics.median(rust_runs)
print(f"run(task1):   python {p:.3f} s, rust {r:.3f} s: {100 * (p / r - 1):+.1f} % (medians of {PAIRS} pairs)")
