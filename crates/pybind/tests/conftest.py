"""Rules and fixtures of the microimu package tests.

A skipped test fails the run: every test checks something the package claims, and a skip would
turn a missing check into a green run (MICROIMU_ALLOW_SKIPS=1 allows skips while working on a
machine that lacks a dependency).

The tests run against the installed package, usually from a copy of this folder outside the
source tree (scripts/test). Reference data are the files the Rust crates' tests use, found
through MICROIMU_REPO (the repository root), or relative to this file when it runs in place.
"""

import os
import subprocess
from pathlib import Path

import pytest

_skipped = []


def pytest_runtest_logreport(report):
    if report.skipped:
        _skipped.append(report.nodeid)


def pytest_sessionfinish(session, exitstatus):
    if _skipped and os.environ.get("MICROIMU_ALLOW_SKIPS") != "1" and session.exitstatus == 0:
        session.exitstatus = 1


def pytest_terminal_summary(terminalreporter):
    if _skipped and os.environ.get("MICROIMU_ALLOW_SKIPS") != "1":
        terminalreporter.write_line(
            f"FAILED: {len(_skipped)} test(s) skipped; every check must run "
            "(MICROIMU_ALLOW_SKIPS=1 to allow): " + ", ".join(_skipped),
            red=True,
        )


def _repo() -> Path:
    env = os.environ.get("MICROIMU_REPO")
    root = Path(env) if env else Path(__file__).resolve().parents[3]
    if not (root / "crates" / "allan" / "tests" / "data").is_dir():
        raise RuntimeError(
            f"reference data not found under {root}: set MICROIMU_REPO to the repository root"
        )
    return root


@pytest.fixture(scope="session")
def repo() -> Path:
    """The repository root (for the Rust crates' committed test data)."""
    return _repo()


@pytest.fixture(scope="session")
def allan_data(repo: Path) -> Path:
    """crates/allan/tests/data: Stable32 tables, NBS14 sets."""
    return repo / "crates" / "allan" / "tests" / "data"


@pytest.fixture(scope="session")
def proto_vectors(repo: Path) -> Path:
    """The wire protocol's byte-exact test vectors."""
    return repo / "crates" / "firmware-proto" / "tests" / "vectors" / "protocol_v1.json"


@pytest.fixture(scope="session")
def calib_data(repo: Path) -> Path:
    """crates/calib/tests/data: imu_tk's Xsens recording, two magnetometer rotations."""
    return repo / "crates" / "calib" / "tests" / "data"


@pytest.fixture(scope="session")
def ekf_data(repo: Path) -> Path:
    """crates/ekf/tests/data: two PyShoe VICON trials with reference positions."""
    return repo / "crates" / "ekf" / "tests" / "data"


@pytest.fixture(scope="session")
def basestation(repo: Path):
    """Runs the `basestation` command-line tool (the CLI whose results the package must equal).

    Found through MICROIMU_BASESTATION, else in $CARGO_TARGET_DIR/debug or the repository's
    target/debug (built by `cargo build -p basestation` or scripts/test).
    """
    env = os.environ.get("MICROIMU_BASESTATION")
    if env:
        exe = Path(env)
    else:
        targets = [Path(os.environ["CARGO_TARGET_DIR"])] if "CARGO_TARGET_DIR" in os.environ else []
        targets.append(repo / "target")
        exe = next((t / "debug" / "basestation" for t in targets
                    if (t / "debug" / "basestation").is_file()), targets[-1] / "debug" / "basestation")
    if not exe.is_file():
        raise RuntimeError(
            f"basestation not found at {exe}: run `cargo build -p basestation` or set "
            "MICROIMU_BASESTATION to the binary"
        )

    def run(*args: str) -> subprocess.CompletedProcess:
        r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)
        if r.returncode != 0:
            raise AssertionError(f"basestation {' '.join(map(str, args))} failed:\n{r.stderr}")
        return r

    return run
