"""The README's "Python" example: the same code as examples/batch_placement.py (which made the committed
docs/batch-placement.png), and it runs as written (with 3 episodes instead of 50, to keep CI short)."""

import os
import re
import subprocess
import sys

from conftest import ROOT


def readme_example():
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    [example] = [b for b in blocks if "docs/batch-placement.png" in b]
    return example


def test_the_readme_example_is_the_script_that_made_the_committed_plot():
    script = (ROOT / "examples/batch_placement.py").read_text()
    between = script.split("# --- the README's example ---\n")[1].split("# --- end ---\n")[0]
    assert between == readme_example()
    assert (ROOT / "docs/batch-placement.png").stat().st_size > 10_000


def test_the_readme_example_runs_as_written_in_a_checkout(tmp_path):
    for folder in ["specs", "scenes", "assets"]:
        os.symlink(ROOT / folder, tmp_path / folder)
    (tmp_path / "docs").mkdir()
    code = readme_example()
    assert "episodes=50" in code
    code = code.replace("episodes=50", "episodes=3")
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"}
    )
    assert done.returncode == 0, done.stderr
    assert "book" in done.stdout and "salad" in done.stdout
    png = (tmp_path / "docs/batch-placement.png").read_bytes()
    assert png.startswith(b"\x89PNG")
