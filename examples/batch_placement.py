"""The figure docs/batch-placement.png: how far from its region's centre each object of Task 1 ends up, over a
Monte Carlo batch of 50 randomised episodes, through the Python package. Between the markers is the README's
"Python" example, verbatim (python/tests/test_readme.py checks that they agree and runs it).

    . .venv/bin/activate                           # the README test command's venv, which has all it needs
    python3 examples/batch_placement.py            # about a minute on 2 cores
"""

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed
os.chdir(Path(__file__).resolve().parents[1])  # the example runs in the checkout

# --- the README's example ---
import ltl_twin
import pandas as pd

result = ltl_twin.batch("specs/task1.toml", episodes=50, seed=1, progress=True)
episodes = pd.DataFrame(result["episodes"])
# One row per episode, one column per placed object: the distance from its region's centre, in mm.
errors = pd.DataFrame(episodes["placement_errors_m"].tolist()) * 1000
print(errors.describe().round(1))

ax = errors.plot.box(figsize=(7, 4.2), widths=0.5)
for i, name in enumerate(errors.columns, start=1):
    ax.plot([i + 0.38] * len(errors), errors[name], "o", markersize=3, alpha=0.3)  # every episode
ok = f"{result['summary']['successes']}/{len(errors)}"
ax.set(xlabel="object", ylabel="distance from region centre (mm)", ylim=(0, None),
       title=f"Task 1: placement error per object, {ok} randomised episodes succeeded")
ax.grid(axis="y", alpha=0.3)
ax.figure.tight_layout()
ax.figure.savefig("docs/batch-placement.png", dpi=150)
# --- end ---
