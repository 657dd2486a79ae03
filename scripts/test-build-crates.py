"""What `cargo test --release` compiles after `cargo run --release` (issue 34): the units of the test build that the
main build lacks, counted from cargo's unit graphs without building anything. A unit is the same in both when its
package, target, mode, features and profile are, and so are its dependencies' (recursively): a feature one
dev-dependency turns on in a shared crate rebuilds that crate and all above it.

    python3 scripts/test-build-crates.py [LIMIT]     # default 10; .ci/run runs it

Prints the packages the test step compiles and any shared package whose features differ between the builds; exits
1 when there are more than LIMIT packages or any such difference, 2 when cargo fails. The unit graph is unstable
cargo output (`-Z unstable-options`, enabled here with RUSTC_BOOTSTRAP=1 for these two commands only).
"""

import collections
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def unit_graph(*command):
    env = {**os.environ, "RUSTC_BOOTSTRAP": "1"}
    args = ["cargo", *command, "--release", "--locked", "--unit-graph", "-Z", "unstable-options"]
    done = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        print(f"test-build-crates: `{' '.join(args)}` failed:\n{done.stderr}", file=sys.stderr)
        sys.exit(2)
    return json.loads(done.stdout)["units"]


def package(unit):
    return unit["pkg_id"].split("#")[-1]


def keyed(units):
    """Each unit under a hash of what it is and of what its dependencies are."""
    memo = {}

    def key(i):
        if i not in memo:
            u = units[i]
            own = (package(u), u["target"]["name"], u["target"]["kind"], u["mode"], sorted(u["features"]), u["profile"])
            deps = sorted(key(d["index"]) for d in u["dependencies"])
            memo[i] = hashlib.sha1(json.dumps([own, deps], sort_keys=True).encode()).hexdigest()
        return memo[i]

    return {key(i): units[i] for i in range(len(units))}


def features(units):
    found = collections.defaultdict(set)
    for u in units:
        if u["mode"] == "build" and not set(u["target"]["kind"]) & {"bin", "test", "bench", "example", "custom-build"}:
            found[(package(u), u["profile"]["opt_level"])].add(tuple(sorted(u["features"])))
    return found


def main():
    limit = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    built = unit_graph("build")
    tested = unit_graph("test", "--no-run")
    main_units = keyed(built)
    new = [u for k, u in keyed(tested).items() if k not in main_units and u["mode"] != "run-custom-build"]
    packages = sorted({package(u) for u in new})
    print(f"test-build-crates: after `cargo run --release`, `cargo test --release` compiles {len(packages)} packages:")
    print("  " + ", ".join(packages))
    a, b = features(built), features(tested)
    differ = [(k, a[k], b[k]) for k in sorted(b) if k in a and a[k] != b[k]]
    for (name, _), main_features, test_features in differ:
        print(f"  {name}: features {sorted(main_features)} in the main build, {sorted(test_features)} in the tests'")
    if differ:
        print("test-build-crates: a dev-dependency turns on features of a shared crate: turn them on in [dependencies]")
    if len(packages) > limit:
        print(f"test-build-crates: more than {limit} packages")
    sys.exit(1 if differ or len(packages) > limit else 0)


main()
