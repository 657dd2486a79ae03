"""Reads an .rrd with Rerun's own reader and prints the last logged position of every object as JSON.

Used by tests/integration/episode.rs; needs tests/requirements.txt.
"""

import json
import sys

from rerun.experimental import RrdReader

frame = RrdReader(sys.argv[1]).store().stream().collect().reader(index="sim_time").to_pandas()
prefix = "/world/objects/"
suffix = ":Transform3D:translation"
positions = {}
for column in frame.columns:
    if column.startswith(prefix) and column.endswith(suffix):
        name = column[len(prefix) : -len(suffix)]
        last = frame[column].dropna().iloc[-1]
        positions[name] = [float(v) for v in last[0]]
print(json.dumps(positions))
