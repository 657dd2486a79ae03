"""The exception classes, panics, and the hostile corpus of the CLI (tests/data/hostile/cases.toml) replayed
through the Python API: the same refusals, in the same words."""

import os
import re
import shlex
from pathlib import Path

import pytest

import ltl_twin
from conftest import ROOT, cli_error, partial_files


def test_the_classes_are_errors_of_the_package_and_of_python():
    assert issubclass(ltl_twin.InputError, ltl_twin.Error) and issubclass(ltl_twin.InputError, ValueError)
    assert issubclass(ltl_twin.BudgetError, ltl_twin.InputError)
    assert issubclass(ltl_twin.NoPlanError, ltl_twin.Error) and not issubclass(ltl_twin.NoPlanError, ValueError)
    assert issubclass(ltl_twin.OutputError, ltl_twin.Error) and issubclass(ltl_twin.OutputError, OSError)
    assert issubclass(ltl_twin.InternalError, ltl_twin.Error)
    assert issubclass(ltl_twin.Error, Exception)
    assert ltl_twin.InputError.__module__ == "ltl_twin" and ltl_twin.InputError.__doc__


def test_a_rust_panic_arrives_as_internal_error():
    with pytest.raises(ltl_twin.InternalError, match="a bug in ltl_twin.*: boom"):
        ltl_twin._panic("boom")


def test_every_function_has_a_docstring():
    for name in ["dfa", "plan", "run", "batch", "Task", "Dfa"]:
        assert len(getattr(ltl_twin, name).__doc__ or "") > 100, name
    for name in ["step", "accepts", "to_dot", "to_hoa", "to_dict"]:
        assert getattr(ltl_twin.Dfa, name).__doc__, name


# The CLI's flags as the Python API's keywords; cases that use another flag are the CLI's alone.
KEYWORDS = {
    "--scene": "scene",
    "--formula": "formula",
    "--max-states": "max_states",
    "--max-table": "max_table",
    "--max-bdd-nodes": "max_bdd_nodes",
    "--max-nodes": "max_nodes",
    "--search": "search",
    "--knock-limit": "knock_limit",
    "--episodes": "episodes",
    "--seed": "seed",
    "--threads": "threads",
    "--shard": "shard",
    "--start-yaw": "start_yaw",
    "--start-offset": "start_offset",
    "--mass-scale": "mass_scale",
    "--friction-scale": "friction_scale",
    "--nudge": "nudge",
    "--move": "move",
    "--drop": "drop",
}
LISTS = {"nudge", "move", "drop"}
NUMBERS = {"max_states", "max_table", "max_bdd_nodes", "max_nodes", "episodes", "seed", "threads"}
FLOATS = {"knock_limit", "start_yaw", "start_offset"}


def call_of(args):
    """The Python call of a CLI command line, or None when the line uses what the Python API does not take."""
    command, *rest = args
    positional, keywords = [], {}
    i = 0
    while i < len(rest):
        arg = rest[i]
        if arg in ("--no-record", "--full-abstraction"):
            if arg == "--full-abstraction":
                keywords["full_abstraction"] = True
            i += 1
            continue
        if arg == "--out":
            keywords["record" if command == "run" else "out"] = rest[i + 1]
            i += 2
            continue
        flag, _, joined = arg.partition("=")
        if flag.startswith("--"):
            if flag not in KEYWORDS or (not joined and (i + 1 == len(rest) or rest[i + 1].startswith("--"))):
                return None
            value = joined or rest[i + 1]
            i += 1 if joined else 2
            key = KEYWORDS[flag]
            if key in NUMBERS:
                try:
                    value = int(value)
                except ValueError:
                    return None
            elif key in FLOATS:
                value = float(value)
            if key in LISTS:
                keywords.setdefault(key, []).append(value)
            else:
                keywords[key] = value
            continue
        positional.append(arg)
        i += 1
    if command == "dfa":
        if positional:
            keywords["task"] = positional.pop()
        if "formula" in keywords:
            positional.append(keywords.pop("formula"))
        if not positional and "task" not in keywords:
            return None
    elif not positional:
        return None
    if command == "run" and "record" not in keywords and "--no-record" not in rest:
        return None
    return getattr(ltl_twin, command), positional, keywords


def cases():
    tomllib = pytest.importorskip("tomllib")
    return tomllib.loads((ROOT / "tests/data/hostile/cases.toml").read_text())["case"]


def prepare(case, folder: Path):
    """The case's files in `folder`, as tests/integration/hostile.rs makes them; the filled-in arguments."""
    for p in list(folder.iterdir()) if folder.exists() else []:
        if p.is_dir() and not p.is_symlink():
            import shutil

            shutil.rmtree(p)
        else:
            p.unlink()
    folder.mkdir(exist_ok=True)
    r = case.get("formula")
    formula = r["open"] * r["times"] + r["middle"] + r["close"] * r["times"] if r else ""

    def edited(path, edits):
        text = path.read_text()
        for old, new in edits:
            assert old in text
            text = text.replace(old, new, 1)
        return text

    urdf = ROOT / "assets/jaco/jaco.urdf"
    if case.get("urdf_edit"):
        (folder / "jaco.urdf").write_text(edited(urdf, case["urdf_edit"]))
        urdf = folder / "jaco.urdf"
    scene = edited(ROOT / "scenes/assistive_table.toml", case.get("scene_edit", []))
    scene = scene.replace('urdf = "../assets/jaco/jaco.urdf"', f'urdf = "{urdf}"')
    (folder / "scene.toml").write_text(scene)
    if "task" in case:
        (folder / "task.toml").write_text(case["task"].replace("{formula}", formula))
    if case.get("setup") == "fifo":
        os.mkfifo(folder / "out.rrd")
    elif case.get("setup") == "symlink":
        os.symlink(folder / "target.rrd", folder / "out.rrd")

    def fill(s):
        return (
            s.replace("{scene}", str(folder / "scene.toml"))
            .replace("{task}", str(folder / "task.toml"))
            .replace("{dir}", str(folder))
            .replace("{formula}", formula)
        )

    return [fill(a) for a in case["args"]], fill


def test_the_hostile_corpus_is_refused_in_the_clis_words_and_leaves_nothing(cli, tmp_path):
    replayed = 0
    for case in cases():
        folder = tmp_path / "case"
        args, fill = prepare(case, folder)
        call = call_of(args)
        if call is None or case["exit"] != 2:
            continue
        code, _, stderr = cli(*args)
        assert code == 2, case["name"]
        args, fill = prepare(case, folder)
        function, positional, keywords = call
        what = f"{case['name']}: {shlex.join(args)[:200]}"
        clap = re.match(r"invalid value '(.*?)' for '(--[a-z-]+)", cli_error(stderr))
        with pytest.raises((ltl_twin.Error, TypeError, OverflowError)) as raised:
            function(*positional, **keywords)
        if clap:
            # The CLI's argument parser refused it first, in clap's words. Python refuses the same option: a
            # negative count or a fraction as an int's conversion does, a value out of range in the library's words.
            value, flag = clap.groups()
            keyword = flag[2:].replace("-", "_")
            if isinstance(raised.value, ltl_twin.Error):
                assert str(raised.value).startswith(f"{flag} {value}: "), what
            else:
                notes = getattr(raised.value, "__notes__", [])
                assert f"'{keyword}'" in " ".join([str(raised.value), *notes]), what
        else:
            assert isinstance(raised.value, ltl_twin.Error), what
            assert str(raised.value) == cli_error(stderr), what
            assert case["message"].strip() in str(raised.value), what
        assert not isinstance(raised.value, ltl_twin.InternalError), what
        for path in case.get("absent", []):
            assert not Path(fill(path)).exists(), what
        assert partial_files(folder) == [], what
        replayed += 1
    assert replayed >= 90, replayed
