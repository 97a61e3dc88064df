"""Regenerates the full-precision allantools tables (tests/allantools_full.rs reads them).

    python3 crates/allan/tests/data/allantools_full/make.py      (allantools from PyPI)

For PHASE.DAT (phase, tau0 = 1 s) and pink_frequency.txt (fractional frequency, tau0 = 1 s):
every deviation at octave averaging factors, written as `m tau n deviation` with 17 significant
digits (enough to read back the same float64).
"""
import os

import allantools
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.dirname(HERE)


def series(rel):
    with open(os.path.join(DATA, rel)) as f:
        return np.array([float(l) for l in f if l.strip() and not l.lstrip().startswith("#")])


SETS = {
    "phasedat": (series("allantools_phasedat/PHASE.DAT"), "phase"),
    "pink": (series("allantools_pink/pink_frequency.txt"), "freq"),
}
DEVS = ["adev", "oadev", "mdev", "hdev", "ohdev", "totdev"]

for name, (x, kind) in SETS.items():
    for dev in DEVS:
        f = getattr(allantools, dev)
        taus, d, _err, n = f(x, rate=1.0, data_type=kind, taus="octave")
        out = os.path.join(HERE, f"{name}_{dev}.txt")
        with open(out, "w") as w:
            w.write(f"# allantools {allantools.__version__}: {dev}({name}, rate=1, data_type={kind!r}, taus='octave')\n")
            w.write("# m tau n deviation\n")
            for t, v, k in zip(taus, d, n):
                w.write(f"{int(round(t))} {float(t)!r} {int(k)} {v:.17e}\n")
