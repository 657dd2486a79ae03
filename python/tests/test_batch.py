"""ltl_twin.batch: the summary and the episode lines of `ltl-twin batch`, its folder, its options, Ctrl-C."""

import json
import signal
import subprocess
import sys
import time

import pytest

import ltl_twin
from conftest import TASK1, cli_error, without

SUMMARY_TIMINGS = ("wall_time_s", "episodes_per_minute", "threads")


def lines_of(folder):
    return [json.loads(line) for line in (folder / "episodes.jsonl").read_text().splitlines()]


def test_a_batch_returns_what_it_writes_and_what_the_cli_writes(cli, tmp_path):
    ours = ltl_twin.batch(TASK1, episodes=2, seed=5, out=tmp_path / "py")
    assert list(ours) == ["episodes", "recordings", "summary"]
    assert ours["summary"] == json.loads((tmp_path / "py" / "summary.json").read_text())
    assert ours["episodes"] == lines_of(tmp_path / "py")
    assert ours["recordings"] == []
    code, _, stderr = cli("batch", TASK1, "--episodes", 2, "--seed", 5, "--out", tmp_path / "cli")
    assert code == 0, stderr
    theirs = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert without(ours["summary"], *SUMMARY_TIMINGS) == without(theirs, *SUMMARY_TIMINGS)
    assert [without(l, "wall_time_s") for l in ours["episodes"]] == [
        without(l, "wall_time_s") for l in lines_of(tmp_path / "cli")
    ]
    assert [l["seed"] for l in ours["episodes"]] == [5, 6]
    assert all(set(l["placement_errors_m"]) == {"book", "meat", "salad"} for l in ours["episodes"])
    # run(seed=S) replays the episode of seed S: the same draw and placements as its line.
    replay = ltl_twin.run(TASK1, seed=6)
    assert (replay["seed"], replay["randomization"]) == (6, ours["episodes"][1]["randomization"])
    assert replay["final_objects"] == ours["episodes"][1]["final_objects"]


def test_randomize_overrides_shards_and_threads_reach_the_batch():
    result = ltl_twin.batch(
        TASK1,
        episodes=3,
        shard="1/3",
        threads=1,
        start_offset=0,
        start_yaw=0.0,
        mass_scale=(1, 1),
        friction_scale="1,1",
        interference_rate=0,
    )
    config = result["summary"]["config"]
    assert config["randomize"]["mass_scale"] == [1.0, 1.0] and config["randomize"]["start_offset"] == 0
    assert (config["shard"], result["summary"]["threads"]) == ({"index": 1, "count": 3}, 1)
    assert [l["index"] for l in result["episodes"]] == [1]
    drawn = result["episodes"][0]["randomization"]["objects"].values()
    assert all((d["offset"], d["yaw"], d["mass_scale"], d["friction_scale"]) == ([0, 0], 0, 1, 1) for d in drawn)
    assert ltl_twin.batch(TASK1, episodes=2, shard=(0, 2), threads=1)["summary"]["episodes"] == 1


def test_progress_is_shown_only_when_asked(capfd):
    seen = []
    ltl_twin.batch(TASK1, episodes=2, progress=seen.append)
    assert sorted(l["index"] for l in seen) == [0, 1]
    assert capfd.readouterr().err == ""
    ltl_twin.batch(TASK1, episodes=1, progress=True)
    assert capfd.readouterr().err == "\rbatch: 1/1 episodes, 1 succeeded\n"


def test_an_exception_from_the_progress_callable_stops_the_batch_and_is_raised(tmp_path):
    def fail(line):
        raise RuntimeError(f"stop at {line['index']}")

    with pytest.raises(RuntimeError, match="stop at"):
        ltl_twin.batch(TASK1, episodes=4, threads=1, progress=fail, out=tmp_path / "b")
    assert not (tmp_path / "b").exists()


@pytest.mark.parametrize(
    "keywords, flags",
    [
        ({"episodes": 0}, ["--episodes", "0"]),
        ({"episodes": 2, "threads": 100000}, ["--episodes", "2", "--threads", "100000"]),
        ({"episodes": 2, "seed": 2**64 - 1}, ["--episodes", "2", "--seed", str(2**64 - 1)]),
        ({"episodes": 1, "start_yaw": -0.5}, ["--episodes", "1", "--start-yaw=-0.5"]),
        ({"episodes": 1, "mass_scale": "-1,2"}, ["--episodes", "1", "--mass-scale=-1,2"]),
        ({"episodes": 1, "mass_scale": "1"}, ["--episodes", "1", "--mass-scale", "1"]),
        ({"episodes": 1, "shard": "2/2"}, ["--episodes", "1", "--shard", "2/2"]),
        ({"episodes": 1, "shard": (0, 0)}, ["--episodes", "1", "--shard", "0/0"]),
    ],
)
def test_bad_values_raise_the_clis_words_and_write_nothing(cli, tmp_path, keywords, flags):
    code, _, stderr = cli("batch", TASK1, "--out", tmp_path / "b", *flags)
    assert code == 2
    with pytest.raises(ltl_twin.InputError) as raised:
        ltl_twin.batch(TASK1, out=tmp_path / "b", **keywords)
    message = cli_error(stderr)
    if message.startswith("invalid value"):
        # Refused by the CLI's argument parser (clap), in its own words: the library's are the same value's.
        assert str(raised.value).startswith("--episodes 0: expected 1 to")
    else:
        assert str(raised.value) == message
    assert not (tmp_path / "b").exists()


def test_unknown_randomize_keys_and_wrong_types_are_type_errors():
    with pytest.raises(TypeError, match="unexpected keyword argument 'mass'"):
        ltl_twin.batch(TASK1, episodes=1, mass=2)
    with pytest.raises(TypeError, match="mass_scale"):
        ltl_twin.batch(TASK1, episodes=1, mass_scale=[1, 2, 3])
    with pytest.raises(TypeError, match="shard"):
        ltl_twin.batch(TASK1, episodes=1, shard=1.5)
    with pytest.raises(TypeError):
        ltl_twin.batch(TASK1)


# Ctrl-C as a user at a terminal sends it: the child takes SIGINT as Python does by default, even when the tests run
# where it is ignored (a background job of a non-interactive shell, `(cmd &)`, starts with SIGINT ignored, and
# Python then leaves it so).
CHILD = """
import signal
signal.signal(signal.SIGINT, signal.default_int_handler)
import sys, ltl_twin
print("ready", flush=True)
try:
    ltl_twin.batch(sys.argv[1], episodes=6, out=sys.argv[2], progress=lambda line: print("episode", flush=True))
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(7)
"""


def test_ctrl_c_stops_a_batch_raises_keyboard_interrupt_and_writes_nothing(tmp_path):
    out = tmp_path / "b"
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(TASK1), str(out)], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "ready"
    # Once the first episodes are done, the others are running.
    assert child.stdout.readline().strip() == "episode"
    time.sleep(0.2)
    child.send_signal(signal.SIGINT)
    printed, _ = child.communicate(timeout=60)
    assert child.returncode == 7
    assert printed.strip().splitlines()[-1] == "interrupted"
    assert not out.exists()
