#!/usr/bin/env python3
"""Synthetic climate-chamber run for docs/calibration.md (Fig. 11 analogue): a static gyro warmed
from 5 to 55 degC over 50 min at 20 Hz, offset drift = smooth non-polynomial curve of a few deg/s,
white noise 0.3 deg/s per sample. Writes CSV to stdout. Seeded, so the figure is reproducible."""
import math, random
random.seed(11)
rate, dur = 20.0, 3000.0
print("# synthetic climate chamber (docs/scripts/calib_synth_chamber.py), truth: see drift()")
print(f"# rate_hz={rate:g}")
print("t,gx,gy,gz,temp")
def drift(tc, a):
    u = (tc - 30.0) / 25.0
    base = [0.02, -0.015, 0.01][a]
    return base + 0.03*u + [0.01, -0.02, 0.005][a]*u*u + 0.008*u**3 + 0.004*math.sin(3*u)
n = int(rate*dur)
for i in range(n):
    t = i / rate
    tc = 5.0 + 50.0 * (1 - math.exp(-3.0 * t / dur)) / (1 - math.exp(-3.0)) + random.gauss(0, 0.05)
    g = [drift(tc, a) + random.gauss(0, math.radians(0.3)) for a in range(3)]
    print(f"{t:.3f},{g[0]:.6f},{g[1]:.6f},{g[2]:.6f},{tc:.3f}")
