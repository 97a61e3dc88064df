#!/usr/bin/env python3
"""Helper for benches/allan_vs_allantools.sh (allantools side and comparisons).

Subcommands:
  gen OUT_PREFIX N RATE SEED   write OUT_PREFIX.f64 (raw little-endian float64, one gyro axis)
                               and OUT_PREFIX.csv (t,gx,gy,gz; # rate_hz=RATE), white rate noise
                               N = 1.2e-4 rad/s/sqrt(Hz) + rate random walk K = 1e-6 rad/s/sqrt(s)
                               plus a 0.01 rad/s bias (the known-answer series of
                               ../shared/reference/allan-peers.md section 3)
  oadev FILE.f64 RATE REPEATS  allantools.oadev(taus='octave', data_type='freq'); prints JSON
                               with the best wall time of the call
  e2e FILE.csv RATE            pandas.read_csv + allantools oadev octave for gx, gy, gz
  compare A.json B.json        max relative difference of the deviations, term counts equal
"""
import json
import sys
import time

import numpy as np


def gen(prefix, n, rate, seed):
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate
    cols = []
    for _ in range(3):
        white = 1.2e-4 * np.sqrt(rate) * rng.standard_normal(n)
        walk = np.cumsum(1e-6 * np.sqrt(dt) * rng.standard_normal(n))
        cols.append(0.01 + white + walk)
    cols[0].astype("<f8").tofile(prefix + ".f64")
    t = np.arange(n) * dt
    with open(prefix + ".csv", "w") as f:
        f.write(f"# rate_hz={rate:g}\n")
        f.write("t,gx,gy,gz\n")
        block = 200_000
        for s in range(0, n, block):
            e = min(n, s + block)
            arr = np.column_stack([t[s:e], cols[0][s:e], cols[1][s:e], cols[2][s:e]])
            np.savetxt(f, arr, fmt=["%.6f", "%.9e", "%.9e", "%.9e"], delimiter=",")


def oadev(path, rate, repeats):
    import allantools as at

    y = np.fromfile(path, dtype="<f8")
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        taus, devs, errs, ns = at.oadev(y, rate=rate, data_type="freq", taus="octave")
        best = min(best, time.perf_counter() - t0)
    m = [int(round(t * rate)) for t in taus]
    print(json.dumps({"seconds": best, "m": m, "taus": list(map(float, taus)),
                      "ns": list(map(int, ns)), "devs": list(map(float, devs)),
                      "input_bytes": int(y.nbytes)}))


def e2e(path, rate):
    import allantools as at
    import pandas as pd

    t0 = time.perf_counter()
    df = pd.read_csv(path, comment="#")
    out = {}
    for c in ("gx", "gy", "gz"):
        taus, devs, errs, ns = at.oadev(df[c].to_numpy(), rate=rate, data_type="freq", taus="octave")
        out[c] = list(map(float, devs))
    print(json.dumps({"seconds": time.perf_counter() - t0, "columns": list(out)}))


def compare(a, b):
    ja = json.load(open(a))
    jb = json.load(open(b))
    assert ja["ns"] == jb["ns"], f"term counts differ: {ja['ns']} vs {jb['ns']}"
    da = np.array(ja["devs"])
    db = np.array(jb["devs"])
    rel = np.abs(da - db) / np.abs(db)
    print(json.dumps({"points": len(da), "max_rel_diff": float(rel.max()),
                      "counts_equal": True}))


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "gen":
        gen(sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5]))
    elif cmd == "oadev":
        oadev(sys.argv[2], float(sys.argv[3]), int(sys.argv[4]))
    elif cmd == "e2e":
        e2e(sys.argv[2], float(sys.argv[3]))
    elif cmd == "compare":
        compare(sys.argv[2], sys.argv[3])
    else:
        raise SystemExit(__doc__)
