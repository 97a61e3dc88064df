"""What the installed wheel holds: the stable-ABI module, the stubs and py.typed, its metadata;
the stubs match the module (mypy.stubtest) and type-check a caller; docstrings state units."""

import importlib.metadata
import os
import subprocess
import sys
from pathlib import Path

import microimu
import microimu._core


def test_the_installed_package_is_tested() -> None:
    here = Path(microimu.__file__).resolve().parent
    repo = os.environ.get("MICROIMU_REPO")
    if repo:
        assert Path(repo).resolve() not in here.parents, f"{here} is inside the source tree"
    assert (here / "py.typed").is_file() and (here / "_core.pyi").is_file()
    # One module for every CPython from 3.10 on.
    assert Path(microimu._core.__file__).name.endswith(".abi3.so")


def test_metadata_declares_numpy_and_python() -> None:
    meta = importlib.metadata.metadata("microimu")
    assert meta["Requires-Python"] == ">=3.10"
    requires = importlib.metadata.requires("microimu") or []
    assert any(r.replace(" ", "").startswith("numpy>=1.23") for r in requires), requires
    assert importlib.metadata.version("microimu") == microimu.__version__


def test_stubs_match_the_module(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "microimu"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "MYPY_CACHE_DIR": str(tmp_path / "cache")},
    )
    assert out.returncode == 0, out.stdout + out.stderr


GOOD = """
import numpy as np
import microimu

r: microimu.AllanResult = microimu.allan(np.zeros(100), 10.0, taus=[0.1, 0.2])
n: float | None = r.noise().N
q = microimu.orientation(np.arange(3.0), np.zeros((3, 3)), np.zeros((3, 3)))
frames = microimu.StreamDecoder().feed(b"\\x00")
rec = microimu.Recording.from_arrays(t=np.arange(3.0), accel=np.zeros((3, 3)), gyro=[[0, 0, 0]] * 3)
acc: microimu.TriadSection = microimu.calibrate_accel(rec, loss="l2")
cal = microimu.Calibration(accel=acc)
fixed: microimu.Recording = cal.apply(rec)
path: np.ndarray = microimu.track(fixed, calibration=cal).position
with microimu.Daemon(["sim:static"], duration_s=1.0) as d:
    for b in d:
        g: np.ndarray = b.gyro
"""

BAD = """
import microimu

r = microimu.allan([1.0, 2.0], rate="fast")
x: str = r.noise().B
"""


def test_stubs_type_check_a_caller(tmp_path: Path) -> None:
    (tmp_path / "good.py").write_text(GOOD)
    (tmp_path / "bad.py").write_text(BAD)
    cmd = [sys.executable, "-m", "mypy", "--strict", "--cache-dir", str(tmp_path / "cache")]
    good = subprocess.run(cmd + ["good.py"], capture_output=True, text=True, cwd=tmp_path)
    assert good.returncode == 0, good.stdout + good.stderr
    bad = subprocess.run(cmd + ["bad.py"], capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == 1, bad.stdout
    assert 'Argument "rate" to "allan"' in bad.stdout and "[assignment]" in bad.stdout


def test_every_public_name_has_a_docstring_with_units() -> None:
    for name in microimu.__all__:
        obj = getattr(microimu, name)
        if name == "__version__":
            continue
        assert obj.__doc__ and len(obj.__doc__.strip()) > 20, name
    assert "Hz" in microimu.allan.__doc__ and "rad/s" in microimu.allan.__doc__
    for f in (microimu.orientation, microimu.OnlineTracker, microimu.OnlineTracker.push):
        assert "m/s²" in f.__doc__ and "rad/s" in f.__doc__, f
    assert "(m)" in microimu.Trajectory.position.__doc__
    assert "u/√Hz" in microimu.NoiseParameters.N.__doc__
