"""Reads an .rrd with Rerun's own reader and prints, as JSON, the last logged position of every object
(`positions`) and every text-log entry in time order (`log`, each `[level, text]`).

Used by tests/integration/episode.rs; needs tests/requirements.txt.
"""

import json
import sys

from rerun.experimental import RrdReader

store = RrdReader(sys.argv[1]).store()
frame = store.stream().collect().reader(index="sim_time").to_pandas()
# Several entries can share a simulated instant; the `event` sequence numbers them.
events = store.stream().collect().reader(index="event").to_pandas()
prefix = "/world/objects/"
suffix = ":Transform3D:translation"
positions = {}
for column in frame.columns:
    if column.startswith(prefix) and column.endswith(suffix):
        name = column[len(prefix) : -len(suffix)]
        last = frame[column].dropna().iloc[-1]
        positions[name] = [float(v) for v in last[0]]
log = []
if "/log:TextLog:text" in events.columns:
    for _, row in events[["/log:TextLog:text", "/log:TextLog:level"]].dropna().iterrows():
        for text, level in zip(row["/log:TextLog:text"], row["/log:TextLog:level"]):
            log.append([str(level), str(text)])
print(json.dumps({"positions": positions, "log": log}))
