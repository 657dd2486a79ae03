"""Plan pick-and-place tasks from co-safe LTL and run them on a simulated robot arm (a physics digital twin).

dfa(formula) translates a formula to its minimal DFA; plan(task), run(task) and batch(task, episodes=N) return the
objects `ltl-twin plan --json`, `run --json` and `batch` write, as dicts and lists. A task is a task file's path or
a Task built in code. Errors are ltl_twin.Error and its subclasses, with the CLI's messages.
"""

import os
from typing import Any, Callable, Iterable, Literal, Mapping, Optional, Sequence, Tuple, Union

__version__: str

_Path = Union[str, "os.PathLike[str]"]
_Letter = Iterable[str]
_Range = Union[Tuple[float, float], str]

class Error(Exception):
    """The base of every error ltl_twin raises; its message is the CLI's (without `error: `)."""

class InputError(Error, ValueError):
    """Bad input: an unreadable or invalid task, scene or URDF file, a formula that does not parse or is not
    co-safe (the message ends with the formula and a caret line under the wrong part), a value out of its range, an
    interference that cannot apply, an output path that names an input."""

class BudgetError(InputError):
    """A translation or search budget ran out (max_states, max_table, max_bdd_nodes, max_nodes); the message says
    what was explored and which budget to raise."""

class NoPlanError(Error):
    """No plan satisfies the task on the scene; the message says how many product nodes were explored."""

class OutputError(Error, OSError):
    """An output cannot be written (a recording, a batch folder, a folder another batch is writing). When the work
    itself ran, `result` holds what the call would have returned."""

    result: Any

class InternalError(Error):
    """A bug in ltl_twin (a Rust panic, or a plan that failed its own verification)."""

class Task:
    """A task built in code: a co-safe formula in Spot syntax and, for each proposition, the object and the label
    of the locations where it holds ("object is at a location labelled label").

        Task("F(p_mh & X F p_mp)", {"p_mh": ("meat", "heat"), "p_mp": ("meat", "pers")},
             scene="scenes/assistive_table.toml", name="meat")

    Checked as a task file is (the formula parses and is co-safe, every proposition is bound, the name can be
    printed); InputError otherwise. `scene` is the default scene of plan, run and batch (relative to the current
    folder); `name` (default "task") names the task in reports and errors."""

    def __init__(
        self,
        formula: str,
        propositions: Optional[Mapping[str, Tuple[str, str]]] = None,
        *,
        scene: Optional[_Path] = None,
        name: Optional[str] = None,
    ) -> None: ...
    @property
    def formula(self) -> str:
        """The formula as written."""
    @property
    def propositions(self) -> dict[str, Tuple[str, str]]:
        """Each proposition's (object, label)."""
    @property
    def scene(self) -> Optional[str]:
        """The default scene's path, or None."""
    @property
    def name(self) -> str: ...

class Dfa:
    """The minimal DFA of a co-safe formula, as `ltl-twin dfa` builds it.

    States are ints from 0 (the initial state) to state_count - 1, the rejecting sink included when the formula has
    one; `states` and `edges` count as the CLI and Spot count (sink left out, one edge per source and destination).
    A letter is the set of propositions that hold (any iterable of names but a str); a name the formula does not
    have raises InputError."""

    @property
    def formula(self) -> str:
        """The formula as written."""
    @property
    def states(self) -> int:
        """States, as the CLI counts them (without the rejecting sink)."""
    @property
    def edges(self) -> int:
        """Edges, as the CLI counts them (one per source and destination, none to the rejecting sink)."""
    @property
    def state_count(self) -> int:
        """Every state id, the rejecting sink included: ids run from 0 to state_count - 1."""
    @property
    def propositions(self) -> list[str]:
        """The formula's propositions, in order of first appearance."""
    @property
    def initial(self) -> int:
        """The initial state (0)."""
    @property
    def accepting(self) -> list[int]:
        """The accepting states, in increasing order."""
    @property
    def rejecting_sink(self) -> Optional[int]:
        """The rejecting sink (no accepting state can be reached from it), or None."""
    @property
    def translate_us(self) -> float:
        """Translation time in µs (as `dfa --json`'s translate_us)."""
    def step(self, state: int, true_props: _Letter) -> int:
        """The state reached from `state` when exactly the propositions in `true_props` hold."""
    def accepts(self, trace: Iterable[_Letter]) -> bool:
        """Whether the DFA accepts `trace`, a list of letters read from the initial state. The empty trace is never
        accepted."""
    def to_dot(self) -> str:
        """The DFA in Graphviz DOT (`ltl-twin dfa --format dot`)."""
    def to_hoa(self) -> str:
        """The DFA in HOA v1 (`ltl-twin dfa --format hoa`), readable by Spot's autfilt."""
    def to_dict(self) -> dict[str, Any]:
        """The object of `ltl-twin dfa --json`."""

def dfa(
    formula: Optional[str] = None,
    *,
    task: Union[_Path, Task, None] = None,
    max_states: Optional[int] = None,
    max_table: Optional[int] = None,
    max_bdd_nodes: Optional[int] = None,
) -> Dfa:
    """Translates a co-safe formula (Spot syntax) to its minimal DFA, as `ltl-twin dfa --formula` does; or, with
    `task=`, the formula of a task file (a path) or of a Task, as `ltl-twin dfa TASK` does. Give one of the two.

    The budgets (None: 1 000 000 states, 20 000 000 table entries, 4 000 000 BDD nodes) stop a translation that
    grows too large with BudgetError; a formula that does not parse or is not co-safe raises InputError, its message
    ending with the formula and a caret line under the part that is wrong."""

def plan(
    task: Union[_Path, Task],
    scene: Optional[_Path] = None,
    *,
    search: Literal["astar", "dijkstra"] = "astar",
    max_nodes: Optional[int] = None,
    max_states: Optional[int] = None,
    max_table: Optional[int] = None,
    max_bdd_nodes: Optional[int] = None,
    full_abstraction: bool = False,
) -> dict[str, Any]:
    """Plans a task on a scene: the shortest pick-and-place plan whose label trace satisfies the task's formula,
    verified independently, as `ltl-twin plan TASK --json` does. Returns that command's object (cost, steps,
    final_locations, label_trace, dfa_states, stats, ...).

    `task` is a task file's path or a Task; `scene` a scene file's path, by default the task's own. `search` is
    "astar" or "dijkstra" (the paper's; same cost, more nodes). `max_nodes` (None: 50 000 000 product nodes) and the
    translation budgets (see dfa) raise BudgetError when they run out; a task no plan satisfies raises NoPlanError;
    bad files InputError. `full_abstraction=True` also counts the reachable abstraction
    (stats["abstraction_nodes"]). The interpreter is released while it works."""

def run(
    task: Union[_Path, Task],
    scene: Optional[_Path] = None,
    *,
    record: Union[_Path, bool, None] = None,
    move: Union[str, Iterable[str]] = (),
    drop: Union[int, str, Iterable[Union[int, str]]] = (),
    nudge: Union[str, Iterable[str]] = (),
    replan: bool = True,
    max_replans: int = 8,
    knock_limit: float = 0.01,
    seed: Optional[int] = None,
    search: Literal["astar", "dijkstra"] = "astar",
    max_nodes: Optional[int] = None,
    max_states: Optional[int] = None,
    max_table: Optional[int] = None,
    max_bdd_nodes: Optional[int] = None,
) -> dict[str, Any]:
    """Plans a task and executes it in the physics twin (one episode), as `ltl-twin run TASK --json` does. Returns
    that command's object: success, accepted, failure (None or {kind, text, ...}), actions, replans, interferences,
    final_objects, contacts, qp, sim_time_s, wall_time_s, recording, ...

    `record` is where to write the Rerun recording (a path), True for recordings/<task>.rrd, None for none. `move`,
    `drop` and `nudge` take the CLI's text forms, one or a list: "salad@4:cool" (a person sets the salad down in
    region cool as action 4 starts), 7 (the held cuboid slips halfway through action 7, a carry; "7@0.25" a quarter
    of the way), "salad@5:0.03,0,0" (slide
    the salad 3 cm as action 5 starts); actions count from 1. `replan=False` runs the first plan open loop;
    `max_replans` bounds the replans; a cuboid no action moved that moves farther than `knock_limit` metres fails the
    run as "knocked". `seed` replays the episode of that seed of a batch (its start drawn from the scene's
    [randomize], as `ltl-twin run --seed`). `search` and the budgets are as for plan.

    A failed episode is a report (success False), not an exception. Bad input raises before anything runs
    (InputError, NoPlanError, BudgetError); a recording that cannot be written raises OutputError after the run,
    with the report as its `result`. The interpreter is released while it works; Ctrl-C stops the run at its next
    control tick and raises KeyboardInterrupt, writing no recording (a file already at `record` stays)."""

def batch(
    task: Union[_Path, Task],
    scene: Optional[_Path] = None,
    *,
    episodes: int,
    seed: int = 0,
    threads: Optional[int] = None,
    shard: Union[str, Tuple[int, int], None] = None,
    out: Optional[_Path] = None,
    replan: bool = True,
    max_replans: int = 8,
    knock_limit: float = 0.01,
    search: Literal["astar", "dijkstra"] = "astar",
    max_nodes: Optional[int] = None,
    max_states: Optional[int] = None,
    max_table: Optional[int] = None,
    max_bdd_nodes: Optional[int] = None,
    progress: Union[bool, Callable[[dict[str, Any]], Any], None] = None,
    start_offset: Optional[float] = None,
    start_yaw: Optional[float] = None,
    mass_scale: Optional[_Range] = None,
    friction_scale: Optional[_Range] = None,
    interference_rate: Optional[float] = None,
) -> dict[str, Any]:
    """Runs randomised episodes of a task in parallel (Monte Carlo), as `ltl-twin batch TASK --episodes N` does.
    Returns {"summary": the summary.json object, "episodes": the episodes.jsonl objects in episode order,
    "recordings": the paths of the failed episodes' recordings}.

    Episode i has seed `seed + i`; `threads` workers (None: one per core); `shard` ("K/M" or (K, M)) runs the
    episodes i with i % M == K. `out` also writes the CLI's folder (episodes.jsonl, summary.json, and
    failed/episode-<i>.rrd for each failed episode, run again with the recorder); None writes nothing. The last five
    keywords override the scene's [randomize]: start_offset (m), start_yaw (rad), mass_scale and friction_scale
    ((low, high) or "LOW,HIGH"), interference_rate (per action). `replan`, `max_replans`, `knock_limit`, `search` and
    the budgets are as for run. `progress=True` shows a line on stderr as episodes end; a callable is called with
    each episode's line (a dict); by default nothing is shown.

    The interpreter is released while it works; Ctrl-C stops the batch (running episodes at their next control
    tick, no further episode starts) and raises KeyboardInterrupt, writing nothing (an earlier batch's output in
    `out` stays as it was)."""
