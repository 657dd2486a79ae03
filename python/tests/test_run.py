"""ltl_twin.run: the object of `ltl-twin run --json`, its recording, its interference and its refusals."""

import json
import subprocess
import sys

import pytest

import ltl_twin
from conftest import ROOT, TASK1, TASK2, cli_error, partial_files, without

# What differs between two runs of one episode: wall-clock time and what is measured with it.
TIMINGS = ("wall_time_s", "real_time_factor", "planning_time_s", "qp.mean_solver_time_us", "qp.max_solver_time_us")


def timeless(report):
    report = without(report, *(k for k in TIMINGS if k.split(".")[0] in report))
    for replan in report["replans"]:
        replan.pop("planning_ms", None)
    return report


@pytest.fixture(scope="module")
def task1_run():
    return ltl_twin.run(TASK1)


def test_a_run_of_task1_is_the_object_of_run_json_timings_aside(cli_json, task1_run):
    cli = cli_json("run", TASK1, "--no-record", "--json")
    assert list(task1_run) == list(cli)
    assert timeless(task1_run) == timeless(cli)
    assert task1_run["success"] and task1_run["recording"] is None
    assert set(task1_run["final_objects"]) == {"book", "meat", "pen", "salad"}


def test_a_recording_is_written_whole_where_record_says(tmp_path):
    out = tmp_path / "runs" / "t1.rrd"
    report = ltl_twin.run(TASK1, record=out)
    assert report["recording"] == str(out)
    assert out.stat().st_size == report["recording_bytes"] > 100_000
    assert partial_files(tmp_path) == []


def test_a_person_moving_the_salad_and_a_drop_are_replanned_around(cli_json):
    report = ltl_twin.run(TASK2, move="salad@4:cool", drop=7)
    assert [i["text"] for i in report["interferences"]] == ["salad moved to cool", "the held cuboid slips"]
    assert report["replans"]
    cli = cli_json("run", TASK2, "--move", "salad@4:cool", "--drop", "7", "--no-record", "--json")
    assert timeless(report) == timeless(cli)


def test_a_nudge_in_its_text_form_and_the_open_loop(cli):
    report = ltl_twin.run(TASK1, nudge=["salad@2:0.04,0,0"], replan=False)
    code, out, _ = cli("run", TASK1, "--nudge", "salad@2:0.04,0,0", "--no-replan", "--no-record", "--json")
    assert timeless(report) == timeless(json.loads(out))
    assert code == (0 if report["success"] else 1)


@pytest.mark.parametrize(
    "keywords, flags",
    [
        ({"move": "salad@0:cool"}, ["--move", "salad@0:cool"]),
        ({"move": ["salad@4:attic"]}, ["--move", "salad@4:attic"]),
        ({"nudge": "salad@5:0.03,0"}, ["--nudge", "salad@5:0.03,0"]),
        ({"nudge": "soup@5:0.03,0,0"}, ["--nudge", "soup@5:0.03,0,0"]),
        ({"drop": [1]}, ["--drop", "1"]),
        ({"drop": "99"}, ["--drop", "99"]),
        ({"knock_limit": -1.0}, ["--knock-limit=-1"]),
        ({"knock_limit": float("nan")}, ["--knock-limit", "nan"]),
    ],
)
def test_interference_and_values_that_cannot_apply_raise_the_clis_words(cli, keywords, flags):
    code, _, stderr = cli("run", TASK2, "--no-record", *flags)
    assert code == 2
    with pytest.raises(ltl_twin.InputError) as raised:
        ltl_twin.run(TASK2, **keywords)
    assert str(raised.value) == cli_error(stderr)


def test_a_recording_that_cannot_be_written_is_refused_before_the_run(cli, tmp_path):
    code, _, stderr = cli("run", TASK1, "--out", tmp_path)
    assert code == 2
    with pytest.raises(ltl_twin.OutputError) as raised:
        ltl_twin.run(TASK1, record=tmp_path)
    assert str(raised.value) == cli_error(stderr)
    assert isinstance(raised.value, OSError)
    with pytest.raises(ltl_twin.InputError, match="that is the task file"):
        ltl_twin.run(TASK1, record=TASK1)
    with pytest.raises(TypeError, match="record"):
        ltl_twin.run(TASK1, record=3)
    with pytest.raises(TypeError, match="move"):
        ltl_twin.run(TASK1, move=[1.5])


# Ctrl-C as a user at a terminal sends it: the child takes SIGINT as Python does by default, even when the tests run
# where it is ignored (a background job of a non-interactive shell, `(cmd &)`, starts with SIGINT ignored, and
# Python then leaves it so).
CHILD = """
import signal
signal.signal(signal.SIGINT, signal.default_int_handler)
import sys, time, ltl_twin
print("ready", flush=True)
try:
    ltl_twin.run(sys.argv[1], record=sys.argv[2])
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(7)
"""


def interrupt_when_started(args, folder, started):
    """Runs CHILD with `args`, sends SIGINT once `started(folder)` holds, and returns (exit code, stdout)."""
    import signal
    import time

    child = subprocess.Popen([sys.executable, "-c", CHILD, *map(str, args)], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "ready"
    deadline = time.monotonic() + 60
    while not started(folder) and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert started(folder), "the run never started writing"
    time.sleep(0.2)
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=60)
    return child.returncode, out


def test_ctrl_c_stops_a_run_raises_keyboard_interrupt_and_leaves_no_file(tmp_path):
    out = tmp_path / "new" / "x.rrd"
    code, printed = interrupt_when_started([TASK1, out], tmp_path, lambda d: partial_files(d) != [])
    assert (code, printed.strip()) == (7, "interrupted")
    assert partial_files(tmp_path) == []
    # The folder the run made is gone again, and no recording is left.
    assert not out.parent.exists()


def test_ctrl_c_leaves_an_earlier_recording_at_the_path_as_it_was(tmp_path):
    out = tmp_path / "x.rrd"
    out.write_bytes(b"an earlier recording")
    code, printed = interrupt_when_started([TASK1, out], tmp_path, lambda d: partial_files(d) != [])
    assert (code, printed.strip()) == (7, "interrupted")
    assert out.read_bytes() == b"an earlier recording"
    assert partial_files(tmp_path) == []
