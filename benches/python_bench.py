#!/usr/bin/env python3
"""Benchmarks of the Python package microimu, in one process and one run:

  allan    microimu.allan against allantools.oadev, octave τ, overlapping ADEV of N rate samples
           (default 4.9 M, 2 h at 680 Hz), compute only (arrays already in memory); best of
           REPEATS wall times each, and the largest relative difference of the deviations.
           Timed twice: as allantools computes (deviations and term counts, confidence=None)
           and with the default 68.3 % bounds (noise identification and EDF at every τ)
  orientation microimu.orientation (the paper's filter) against imufusion's Ahrs.update loop
           (x-io, no magnetometer) and the ahrs package's EKF on the same arrays: the simulated
           walk (microimu.simulate("walk", seed=1), 67 s at 640 Hz); best of REPEATS wall times.
           Different filters: the figure is the cost of an attitude per sample, not accuracy
  overhead the time of one call on a 640-sample array (1 s at 640 Hz): median of many calls,
           for allan, orientation, OnlineTracker.push, armse_2d, a trivial path_length_2d,
           Recording.from_arrays, Recording.accel and track

Run it against a release build of the package (what `pip install ./crates/pybind` installs):

  python3 -m venv /tmp/bench && /tmp/bench/bin/pip install ./crates/pybind allantools==2024.6 \
      imufusion==1.3.3 ahrs==0.4.0
  /tmp/bench/bin/python benches/python_bench.py [--samples N] [--repeats R]

Prints one JSON object. The series is the known-answer gyro axis of benches/allan_bench.py:
white rate noise 1.2e-4 rad/s/√Hz, rate random walk 1e-6 rad/s/√s, a 0.01 rad/s bias.
"""

import argparse
import json
import platform
import statistics
from importlib.metadata import version
import time

import allantools
import numpy as np

import microimu


def series(n: int, rate: float, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    white = 1.2e-4 * np.sqrt(rate) * rng.standard_normal(n)
    walk = np.cumsum(1e-6 * np.sqrt(1.0 / rate) * rng.standard_normal(n))
    return 0.01 + white + walk


def best(f, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), times, out


def bench_allan(n: int, rate: float, repeats: int) -> dict:
    y = series(n, rate)
    ours_s, ours_all, r = best(lambda: microimu.allan(y, rate, taus="octave", confidence=None), repeats)
    bounds_s, bounds_all, _ = best(lambda: microimu.allan(y, rate, taus="octave"), repeats)
    theirs_s, theirs_all, (taus, dev, _e, ns) = best(
        lambda: allantools.oadev(y, rate=rate, data_type="freq", taus="octave"), repeats
    )
    ours_m = {int(m): k for k, m in enumerate(r.m)}
    shared = [(ours_m[int(round(t * rate))], j) for j, t in enumerate(taus) if int(round(t * rate)) in ours_m]
    rel = max(abs(r.deviation[i] / dev[j] - 1) for i, j in shared)
    counts_equal = all(int(r.n[i]) == int(ns[j]) for i, j in shared)
    return {
        "samples": n,
        "rate_hz": rate,
        "microimu_s": ours_s,
        "microimu_runs_s": ours_all,
        "microimu_with_bounds_s": bounds_s,
        "microimu_with_bounds_runs_s": bounds_all,
        "allantools_s": theirs_s,
        "allantools_runs_s": theirs_all,
        "speedup": theirs_s / ours_s,
        "speedup_with_bounds": theirs_s / bounds_s,
        "shared_taus": len(shared),
        "max_relative_difference": rel,
        "term_counts_equal": counts_equal,
    }


def bench_orientation(repeats: int) -> dict:
    import ahrs
    import imufusion

    rec, _ = microimu.simulate("walk", seed=1)
    t, acc, gyr, rate = rec.t, rec.accel, rec.gyro, rec.rate_hz
    ours_s, ours_all, _ = best(lambda: microimu.orientation(t, acc, gyr, filter="paper"), repeats)

    def fusion() -> np.ndarray:
        f = imufusion.Ahrs()
        f.set_sample_period(1.0 / rate)
        g, a = np.degrees(gyr), acc / 9.80665  # its units: deg/s and g
        out = np.empty((len(t), 4))
        for i in range(len(t)):
            f.update_no_magnetometer(g[i], a[i])
            out[i] = f.get_quaternion()
        return out

    fusion_s, fusion_all, _ = best(fusion, repeats)
    ekf_s, ekf_all, _ = best(lambda: ahrs.filters.EKF(gyr=gyr, acc=acc, frequency=rate).Q, repeats)
    return {
        "samples": len(t),
        "rate_hz": rate,
        "microimu_s": ours_s,
        "microimu_runs_s": ours_all,
        "imufusion_s": fusion_s,
        "imufusion_runs_s": fusion_all,
        "ahrs_ekf_s": ekf_s,
        "ahrs_ekf_runs_s": ekf_all,
        "speedup_vs_imufusion": fusion_s / ours_s,
        "speedup_vs_ahrs_ekf": ekf_s / ours_s,
        "versions": {"imufusion": version("imufusion"), "ahrs": ahrs.__version__},
    }


def per_call_us(f, calls: int) -> float:
    f()  # warm up
    samples = []
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(calls):
            f()
        samples.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(samples)


def bench_overhead() -> dict:
    n, rate = 640, 640.0
    rng = np.random.default_rng(2)
    t = np.arange(n) / rate
    accel = np.tile([0.0, 0.0, 9.80665], (n, 1)) + rng.normal(0, 0.01, (n, 3))
    gyro = rng.normal(0, 0.001, (n, 3))
    xy = np.cumsum(rng.normal(0, 0.01, (n, 2)), axis=0)
    tracker = microimu.OnlineTracker(rate)
    rec = microimu.Recording.from_arrays(t=t, accel=accel, gyro=gyro)
    state = {"t0": 0.0}

    def push() -> None:
        tracker.push(t + state["t0"], accel, gyro)
        state["t0"] += 1.0

    return {
        "array_samples": n,
        "allan_us": per_call_us(lambda: microimu.allan(gyro[:, 0], rate), 200),
        "orientation_us": per_call_us(lambda: microimu.orientation(t, accel, gyro), 200),
        "online_push_us": per_call_us(push, 200),
        "armse_2d_us": per_call_us(lambda: microimu.armse_2d(xy, xy[::-1]), 2000),
        "path_length_2d_us": per_call_us(lambda: microimu.path_length_2d(xy), 5000),
        "from_arrays_us": per_call_us(
            lambda: microimu.Recording.from_arrays(t=t, accel=accel, gyro=gyro), 2000
        ),
        "recording_accel_us": per_call_us(lambda: rec.accel, 5000),
        "track_us": per_call_us(lambda: microimu.track(rec), 200),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--samples", type=int, default=4_896_000)
    p.add_argument("--rate", type=float, default=680.0)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    out = {
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "allantools": allantools.__version__ if hasattr(allantools, "__version__") else "?",
            "microimu": microimu.__version__,
            "processor": platform.processor() or platform.machine(),
        },
        "allan": bench_allan(a.samples, a.rate, a.repeats),
        "orientation": bench_orientation(a.repeats),
        "overhead": bench_overhead(),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
