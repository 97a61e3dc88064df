"""Long calls release the GIL (other Python threads run meanwhile) and stop on Ctrl-C.

That two calls in two threads also take about the time of one is a speed figure, not a test:
under other load it is not, and speed belongs in benches/python_bench.py."""

import os
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np

import microimu


def sized_work(min_seconds: float = 0.3):
    """An allan call on white noise long enough to take at least min_seconds on this build
    (debug and release builds differ a hundredfold)."""
    n = 1 << 17
    while True:
        x = np.random.default_rng(0).normal(size=n)
        t0 = time.perf_counter()
        microimu.allan(x, 100.0, deviation="mdev")
        if time.perf_counter() - t0 >= min_seconds or n >= 1 << 25:
            return lambda: microimu.allan(x, 100.0, deviation="mdev")
        n *= 2


def test_other_python_threads_run_during_a_call() -> None:
    work = sized_work()
    done = threading.Event()

    def worker() -> None:
        work()
        done.set()

    th = threading.Thread(target=worker)
    t0 = time.perf_counter()
    th.start()
    stamps = [t0]
    while not done.is_set():
        stamps.append(time.perf_counter())
    th.join()
    duration = time.perf_counter() - t0
    gaps = np.diff(stamps)
    # Holding the GIL would stop this loop for the whole call: one gap as long as the call.
    assert len(stamps) > 1000 and gaps.max() < 0.5 * duration, (len(stamps), gaps.max(), duration)


INTERRUPTED = """
import os, signal, threading, time
import numpy as np
import microimu

x = np.random.default_rng(0).normal(size=100_000)
# Total deviation at every averaging factor: O(N²), minutes in a debug build, seconds in a
# release build; SIGINT (what Ctrl-C sends) arrives after 0.3 s.
threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
t0 = time.perf_counter()
try:
    microimu.allan(x, 1.0, deviation="totdev", taus="all")
except KeyboardInterrupt:
    print(f"interrupted after {time.perf_counter() - t0:.2f} s")
else:
    print("finished")
"""


def test_ctrl_c_interrupts_a_long_call() -> None:
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(INTERRUPTED)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    words = out.stdout.split()
    assert words[:2] == ["interrupted", "after"], out.stdout
    # Stopped at the next averaging factor, not at the end of the run.
    assert float(words[2]) < 5.0, out.stdout
