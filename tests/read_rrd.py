"""Reads an .rrd with Rerun's own reader and prints, as JSON:

- `positions`: the last logged position of every object;
- `log`: every text-log entry in order, each `[level, text]`;
- `plan`: the last plan document (markdown);
- `dfa_states`: the monitor's DFA state series; `accepting`: its last "accepting" value;
- `properties`: the recording's properties (`RecordingInfo:name`, `run:task`, `run:outcome`, …);
- `entities`: every entity path with data, sorted; `region_labels`: each region's label text (`world/regions/<name>/label`);
- `contacts`: the largest value of each contact plot (`penetration_mm`, `knock_mm`, `grasp_slip_mm`);
- `application_id`, and `blueprints`: how many blueprints the file carries.

Used by tests/integration/episode.rs; needs tests/requirements.txt.
"""

import json
import sys

from rerun.experimental import RrdReader

rrd = RrdReader(sys.argv[1])
store = rrd.store()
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


def series(column):
    if column not in frame.columns:
        return []
    return [float(v[0]) for v in frame[column].dropna()]


plans = frame["/plan:TextDocument:text"].dropna() if "/plan:TextDocument:text" in frame.columns else []
properties = {}
props = store.stream().collect().reader(index=None, contents="/__properties/**").to_pandas()
for column in props.columns:
    if column.startswith("property:"):
        value = props[column].dropna()
        if len(value):
            properties[column[len("property:") :]] = str(value.iloc[-1][0])
accepting = series("/plots/dfa/accepting:Scalars:scalars")
entities = sorted({column.split(":")[0] for column in frame.columns if column.startswith("/")})
region_labels = {}
for column in frame.columns:
    if column.startswith("/world/regions/") and column.endswith("/label:Points3D:labels"):
        labels = frame[column].dropna()
        if len(labels):
            region_labels[column[len("/world/regions/") : -len("/label:Points3D:labels")]] = str(labels.iloc[-1][0])
contacts = {}
for plot in ["penetration_mm", "knock_mm", "grasp_slip_mm"]:
    values = series(f"/plots/contacts/{plot}:Scalars:scalars")
    contacts[plot] = max(values) if values else None
print(
    json.dumps(
        {
            "positions": positions,
            "log": log,
            "plan": str(plans.iloc[-1][0]) if len(plans) else None,
            "dfa_states": series("/plots/dfa/state:Scalars:scalars"),
            "accepting": accepting[-1] if accepting else None,
            "properties": properties,
            "contacts": contacts,
            "entities": entities,
            "region_labels": region_labels,
            "application_id": rrd.recordings()[0].application_id,
            "blueprints": len(rrd.blueprints()),
        }
    )
)
