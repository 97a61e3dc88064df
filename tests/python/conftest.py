"""Suite-wide rule: a skipped test fails the run.

Every test here checks something the project's documents claim (our files read by decoders we did
not write); a skip would turn a missing check into a green run. Set MICROIMU_ALLOW_SKIPS=1 to
allow skips while working on a machine that lacks a dependency.
"""

import os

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
