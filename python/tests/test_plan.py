"""ltl_twin.plan and ltl_twin.Task: the object of `ltl-twin plan --json`."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import ltl_twin
from conftest import ROOT, SCENE, TASK1, TASK2, cli_error, without

TIMINGS = ("stats.dfa_us", "stats.search_us", "stats.plan_us")


@pytest.mark.parametrize("task", [TASK1, TASK2], ids=["task1", "task2"])
@pytest.mark.parametrize("search", ["astar", "dijkstra"])
def test_a_plan_is_the_object_of_plan_json_timings_aside(cli_json, task, search):
    cli = cli_json("plan", task, "--search", search, "--json")
    ours = ltl_twin.plan(task, search=search)
    assert without(ours, *TIMINGS) == without(cli, *TIMINGS)
    assert list(ours) == list(cli)
    assert ours["verified"] and ours["accepted"]


def test_the_readme_check_prints_task2s_cost_from_the_checkout():
    # The check, as a user types it in the checkout.
    code = "import ltl_twin; print(ltl_twin.plan('specs/task2.toml')['cost'])"
    printed = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert round(float(printed.stdout), 3) == 6.207


def test_paths_scenes_and_the_full_abstraction_are_as_the_cli_takes_them(cli_json):
    cli = cli_json("plan", TASK1, "--scene", SCENE, "--full-abstraction", "--json")
    ours = ltl_twin.plan(Path(TASK1), scene=Path(SCENE), full_abstraction=True)
    assert without(ours, *TIMINGS) == without(cli, *TIMINGS)
    assert ours["stats"]["abstraction_nodes"] == 40656


def test_a_task_built_in_code_plans_as_its_task_file_does():
    file = ltl_twin.plan(TASK1)
    task = ltl_twin.Task(
        "F(p_mh & p_sp & X F p_mp)",
        {"p_mh": ("meat", "heat"), "p_sp": ("salad", "pers"), "p_mp": ("meat", "pers")},
        scene=SCENE,
        name="task1",
    )
    assert task.formula == "F(p_mh & p_sp & X F p_mp)"
    assert task.propositions["p_sp"] == ("salad", "pers")
    assert (task.name, task.scene) == ("task1", str(SCENE))
    assert without(ltl_twin.plan(task), *TIMINGS) == without(file, *TIMINGS)
    # A task without a scene of its own takes the one given.
    bare = ltl_twin.Task("F p", {"p": ("meat", "heat")})
    assert bare.name == "task" and bare.scene is None
    assert ltl_twin.plan(bare, SCENE)["final_locations"]["meat"] == "heat"
    assert "Task(\"F p\", {\"p\": (\"meat\", \"heat\")}, scene=None, name=\"task\")" == repr(bare)


def test_a_task_built_in_code_is_checked_as_a_task_file_is():
    with pytest.raises(ltl_twin.InputError, match=r"^task `kitchen`: proposition `q` of the formula has no binding"):
        ltl_twin.Task("F(p & q)", {"p": ("meat", "heat")}, name="kitchen")
    with pytest.raises(ltl_twin.InputError) as raised:
        ltl_twin.Task("F p & G q", {"p": ("meat", "heat"), "q": ("meat", "pers")})
    assert str(raised.value).splitlines() == [
        "task `task`: in `formula`: `G q` is not co-safe: `G` (always) is never satisfied by a finite prefix: only "
        "an infinite run can show it holds; to keep `q` until the task is done, write `q U p` (it must hold until the "
        "goal does)",
        "  F p & G q",
        "        ^^^",
    ]
    with pytest.raises(ltl_twin.InputError, match="a task's name must not be empty"):
        ltl_twin.Task("F p", {"p": ("meat", "heat")}, name=" ")
    with pytest.raises(ltl_twin.InputError, match="the task names no scene"):
        ltl_twin.plan(ltl_twin.Task("F p", {"p": ("meat", "heat")}))
    with pytest.raises(ltl_twin.InputError, match="the scene has no object `soup`"):
        ltl_twin.plan(ltl_twin.Task("F p", {"p": ("soup", "heat")}), SCENE)
    with pytest.raises(TypeError):
        ltl_twin.Task("F p", {"p": "meat"})


def test_a_task_no_plan_satisfies_raises_no_plan_error_with_the_clis_words(cli, tmp_path):
    # The meat cannot be heated and served at once.
    task = tmp_path / "both.toml"
    task.write_text(
        f'scene = "{SCENE}"\nformula = "F(p & q)"\n[propositions]\n'
        'p = { object = "meat", label = "heat" }\nq = { object = "meat", label = "pers" }\n'
    )
    code, _, stderr = cli("plan", task)
    assert code == 2
    with pytest.raises(ltl_twin.NoPlanError) as raised:
        ltl_twin.plan(task)
    assert str(raised.value) == cli_error(stderr)
    assert "no plan" in str(raised.value)
    assert not isinstance(raised.value, ValueError)


def test_a_search_past_its_budget_raises_budget_error_with_the_clis_words(cli):
    code, _, stderr = cli("plan", TASK2, "--search", "dijkstra", "--max-nodes", "1000")
    assert code == 2
    with pytest.raises(ltl_twin.BudgetError) as raised:
        ltl_twin.plan(TASK2, search="dijkstra", max_nodes=1000)
    assert str(raised.value) == cli_error(stderr)
    assert "--max-nodes 1000" in str(raised.value)


def test_bad_arguments_are_refused_before_anything_is_read():
    with pytest.raises(ltl_twin.InputError, match=r"^--search `A\*`: expected astar or dijkstra$"):
        ltl_twin.plan(TASK1, search="A*")
    with pytest.raises(ltl_twin.InputError, match=r"^--max-nodes 0: expected a whole number from 1$"):
        ltl_twin.plan(TASK1, max_nodes=0)
    with pytest.raises(TypeError, match="expected a task file's path"):
        ltl_twin.plan(42)
    with pytest.raises(ltl_twin.InputError) as raised:
        ltl_twin.plan(os.fspath(ROOT / "specs" / "missing.toml"))
    assert str(raised.value).endswith("missing.toml: cannot read the file: No such file or directory (os error 2)")
