"""Long calls release the GIL (other threads run, two calls run in parallel) and stop on Ctrl-C."""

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


def test_two_calls_in_two_threads_run_in_parallel() -> None:
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert cores is not None and cores >= 2, f"this test needs 2 cores, the process may use {cores}"
    work = sized_work()

    def one() -> float:
        t0 = time.perf_counter()
        work()
        return time.perf_counter() - t0

    def two() -> float:
        ths = [threading.Thread(target=work) for _ in range(2)]
        t0 = time.perf_counter()
        for th in ths:
            th.start()
        for th in ths:
            th.join()
        return time.perf_counter() - t0

    # Best of three of each: other load on the machine only ever makes a run slower, and a
    # GIL held by the call would make two calls take at least twice one call's best. A busy
    # machine (other builds on both cores) can hide the parallelism, so a few rounds are tried
    # before the test fails; an idle machine passes in the first.
    seen = []
    for _ in range(5):
        single = min(one() for _ in range(3))
        double = min(two() for _ in range(3))
        seen.append(f"{double:.3f} s / {single:.3f} s = {double / single:.2f}")
        if double < 1.7 * single:
            return
    raise AssertionError(
        "two calls in two threads took 1.7x one call or more in every round (a GIL held, or "
        "both cores busy with other work): " + "; ".join(seen)
    )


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
