"""Long calls release the interpreter: two runs in two threads run at once, and Python goes on meanwhile."""

import threading
import time

import ltl_twin
from conftest import TASK1


def test_two_runs_in_two_threads_run_side_by_side_while_python_goes_on():
    spans = {}
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.001)

    def run(name):
        start = time.monotonic()
        report = ltl_twin.run(TASK1)
        spans[name] = (start, time.monotonic(), report["success"])

    counter = threading.Thread(target=count)
    counter.start()
    runs = [threading.Thread(target=run, args=(n,)) for n in "ab"]
    for t in runs:
        t.start()
    for t in runs:
        t.join()
    done.set()
    counter.join()
    (a0, a1, a_ok), (b0, b1, b_ok) = spans["a"], spans["b"]
    assert a_ok and b_ok
    # Both were in Rust at once for most of their time, and Python code ran meanwhile: neither held the
    # interpreter. (How much of two cores they got is a timing, measured in the README, not asserted here: the
    # machine may be shared.)
    overlap = min(a1, b1) - max(a0, b0)
    assert overlap > 0.8 * min(a1 - a0, b1 - b0)
    assert sum(1 for t in ticks if max(a0, b0) < t < min(a1, b1)) > 100
