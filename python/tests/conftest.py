"""What the tests share: the checkout's root, the CLI built from it (to compare with), and the timing keys that
differ between two runs of the same thing."""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TASK1 = ROOT / "specs" / "task1.toml"
TASK2 = ROOT / "specs" / "task2.toml"
SCENE = ROOT / "scenes" / "assistive_table.toml"


def pytest_configure(config):
    """The packages the tests need, else a message that says how to get them; `tmp_path` folders under
    target/pytest-tmp rather than the system's temporary folder, which the tests leave
    as they found it (issue 34): pytest empties the folder as a session starts, and keeps the last session's for a
    look. `--basetemp DIR` still chooses another."""
    for module in ("ltl_twin", "pandas", "matplotlib"):
        if importlib.util.find_spec(module) is None:
            pytest.exit(
                f"the Python {sys.executable} has no module {module!r}: install the package and tests/requirements.txt "
                "into a venv, in the checkout: python3 -m venv .venv && . .venv/bin/activate && "
                "pip install -r tests/requirements.txt ./python (the README's test command)",
                returncode=4,
            )
    if config.option.basetemp is None:
        target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
        config.option.basetemp = str(target / "pytest-tmp")


def binary() -> Path:
    """The ltl-twin binary the README's test command built (`cargo test --release`), or $LTL_TWIN."""
    if "LTL_TWIN" in os.environ:
        return Path(os.environ["LTL_TWIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "ltl-twin"


@pytest.fixture(scope="session")
def cli():
    """Runs `ltl-twin ARGS` in the checkout's root: (exit code, stdout, stderr)."""
    path = binary()
    if not path.exists():
        pytest.fail(f"{path} is missing: build it with `cargo build --release` (or set LTL_TWIN)")

    def run(*args, cwd=ROOT):
        done = subprocess.run([str(path), *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=600)
        return done.returncode, done.stdout, done.stderr

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    """The JSON object `ltl-twin ARGS` prints (the command must succeed)."""

    def run(*args):
        code, out, err = cli(*args)
        assert code == 0, err
        return json.loads(out)

    return run


def cli_error(stderr: str) -> str:
    """The CLI's error message without its `error: ` prefix (what the Python exception says)."""
    assert stderr.startswith("error: "), stderr
    return stderr[len("error: ") :].rstrip("\n")


def without(obj, *paths):
    """`obj` (nested dicts) without the keys at `paths` ("stats.dfa_us"): the timings two runs do not share."""
    obj = json.loads(json.dumps(obj))
    for path in paths:
        *parents, key = path.split(".")
        node = obj
        for p in parents:
            node = node[p]
        node.pop(key)
    return obj


def partial_files(folder: Path):
    return sorted(p.name for p in folder.rglob("*.partial"))
