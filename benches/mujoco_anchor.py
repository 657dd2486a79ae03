#!/usr/bin/env python3
"""MuJoCo's cost of one physics step of the paper scene: the anchor of issue 30's "within 3x of MuJoCo".

The project's JACO URDF through MuJoCo's own URDF importer, mounted on the table top as scenes/assistive_table.toml
places it, the table, the two walls and the four cuboids resting at their start regions; every joint driven by a
position-velocity servo (kp 200, kv 20) clamped at the URDF's effort (the twin's motors are acceleration-based;
the gains change little of a step's cost), armature 0.05 on the arm joints and 0.01 on the fingers, the arm's
targets moving at 0.2 rad/s on average and turning back every 0.8 s (as benches/physics.rs moves the arm); 8 ms
steps, implicitfast integrator, Newton solver, pyramidal cones, gravity compensation on the arm, one thread.

    python3 -m venv target/mujoco && target/mujoco/bin/pip install mujoco==4.1.0
    target/mujoco/bin/python benches/mujoco_anchor.py

Prints the median of five timings of 5000 steps each, with and without contacts, and the contacts at the end
(16 when the four cuboids rest on the table and the arm touches nothing). Compare it with `cargo bench -p
ltl-twin-benches --bench physics` run right before or after: a machine's speed can vary more than the difference.
"""
import os
import statistics
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

import mujoco

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TABLE_TOP = 0.75
HOME = [2.954, 3.5, 0.902, 6.121, 0.631, 1.221]  # the scene's robot.home (rad), joints 1-6
OBJECTS = {  # name: (size x, y, z in m, mass kg, start region centre x, y), from scenes/assistive_table.toml
    "meat": ((0.06, 0.06, 0.04), 0.15, (0.35, -0.40)),
    "salad": ((0.07, 0.07, 0.05), 0.20, (0.35, 0.40)),
    "book": ((0.09, 0.06, 0.025), 0.30, (0.58, -0.12)),
    "pen": ((0.09, 0.02, 0.02), 0.02, (-0.10, -0.40)),
}


def scene_xml() -> str:
    urdf = ET.parse(os.path.join(ROOT, "assets/jaco/jaco.urdf")).getroot()
    # MuJoCo's importer fuses bodies joined by fixed joints unless asked not to; the robot hangs from the world.
    ET.SubElement(urdf, "mujoco").append(ET.Element("compiler", {"discardvisual": "true", "fusestatic": "false"}))
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "jaco.urdf")
        ET.ElementTree(urdf).write(path)
        model = mujoco.MjModel.from_xml_path(path)
        mjcf = os.path.join(tmp, "jaco.xml")
        mujoco.mj_saveLastXML(mjcf, model)
        root = ET.parse(mjcf).getroot()
    world = root.find("worldbody")
    # The arm on the table top: wrap the URDF's bodies in a mount body.
    mount = ET.Element("body", {"name": "mount", "pos": f"0 0 {TABLE_TOP}", "gravcomp": "1"})
    for child in list(world):
        world.remove(child)
        mount.append(child)
    world.append(mount)
    for body in mount.iter("body"):
        body.set("gravcomp", "1")
    efforts = {}
    for joint in urdf.iter("joint"):
        limit = joint.find("limit")
        if joint.get("type") != "fixed" and limit is not None:
            efforts[joint.get("name")] = float(limit.get("effort"))
    for joint in mount.iter("joint"):
        joint.set("armature", "0.01" if "finger" in joint.get("name") else "0.05")
    # The arm's links touch the table, the walls and the cuboids, not each other (as in the twin).
    for geom in mount.iter("geom"):
        geom.attrib.update({"contype": "2", "conaffinity": "1"})
    world.append(ET.Element("geom", {"name": "table", "contype": "1", "conaffinity": "3", "type": "box", "size": "0.55 0.70 0.02",
                                     "pos": f"0.25 0 {TABLE_TOP - 0.02}"}))
    world.append(ET.Element("geom", {"name": "back", "contype": "1", "conaffinity": "3", "type": "box", "size": "0.01 0.70 0.50", "pos": "-0.33 0 1.25"}))
    world.append(ET.Element("geom", {"name": "side", "contype": "1", "conaffinity": "3", "type": "box", "size": "0.55 0.01 0.50", "pos": "0.25 -0.73 1.25"}))
    for name, ((sx, sy, sz), mass, (x, y)) in OBJECTS.items():
        body = ET.SubElement(world, "body", {"name": name, "pos": f"{x} {y} {TABLE_TOP + sz / 2}"})
        ET.SubElement(body, "freejoint")
        ET.SubElement(body, "geom", {"type": "box", "size": f"{sx / 2} {sy / 2} {sz / 2}", "mass": str(mass),
                                     "contype": "1", "conaffinity": "3"})
    actuators = ET.SubElement(root, "actuator")
    for name, effort in efforts.items():
        ET.SubElement(actuators, "general", {"joint": name, "gainprm": "200", "biastype": "affine",
                                            "biasprm": "0 -200 -20", "forcerange": f"{-effort} {effort}",
                                            "forcelimited": "true"})
    option = root.find("option")
    if option is None:
        option = ET.SubElement(root, "option")
    option.attrib.update({"timestep": "0.008", "integrator": "implicitfast", "solver": "Newton", "cone": "pyramidal"})
    return ET.tostring(root, encoding="unicode")


def time_steps(model: mujoco.MjModel, steps: int) -> float:
    data = mujoco.MjData(model)
    arm = [a for a in range(model.nu) if "finger" not in model.joint(model.actuator_trnid[a, 0]).name]
    for a, q in zip(arm, HOME):
        data.qpos[model.jnt_qposadr[model.actuator_trnid[a, 0]]] = q
        data.ctrl[a] = q
    mujoco.mj_forward(model, data)
    block = 100  # steps between turns; the target moves to the block's end at its start (one call per block)
    start = time.perf_counter()
    for b in range(steps // block):
        data.ctrl[arm] += (1.0 if b % 2 == 0 else -1.0) * 0.2 * block * model.opt.timestep
        mujoco.mj_step(model, data, nstep=block)
    elapsed = (time.perf_counter() - start) / steps
    touching = sorted({model.body(model.geom_bodyid[data.contact[i].geom1]).name + "-"
                       + model.body(model.geom_bodyid[data.contact[i].geom2]).name for i in range(data.ncon)})
    return elapsed, data.ncon, touching


def main() -> int:
    xml = scene_xml()
    model = mujoco.MjModel.from_xml_string(xml)
    print(f"MuJoCo {mujoco.__version__}: {model.nbody} bodies, {model.njnt} joints, {model.nu} actuators, "
          f"{model.ngeom} geoms, dof {model.nv}")
    for label, disable in (("with contacts", 0), ("contacts off", mujoco.mjtDisableBit.mjDSBL_CONTACT)):
        model.opt.disableflags = disable
        results = [time_steps(model, 5000) for _ in range(5)]
        runs = [r[0] for r in results]
        print(f"{label}: {statistics.median(runs) * 1e6:.1f} µs a step (median of 5 x 5000; "
              f"{min(runs) * 1e6:.1f}-{max(runs) * 1e6:.1f}); at the end {results[-1][1]} contacts: "
              + ", ".join(results[-1][2]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
