"""Pytest hooks: a skipped test fails the run unless its reason starts with :data:`ALLOWED_PREFIX`.

A skip on a missing dependency turns a broken install into a green run, so the only allowed skips are for optional
hardware (no OpenGL for offscreen rendering, say), written as ``pytest.skip("optional hardware: ...")``. Any other
skip, at collection (a module-level ``importorskip``) or in a test's setup, call or teardown, is listed at the end of
the run and makes the exit status a failure. An xfail is not a skip.

Where the hardware is known to be there (``WBC_REQUIRE_HARDWARE=1``, which ``.ci/run`` sets after installing Chromium
and the OpenGL libraries), an "optional hardware:" skip fails the run too: on CI those tests are required.

``tests/conftest.py`` re-exports the hook functions below; a conftest elsewhere can do the same to use the policy.
"""

from __future__ import annotations

import os

import pytest

#: The reason of every allowed skip starts with this.
ALLOWED_PREFIX = "optional hardware:"
#: The environment variable that makes the optional hardware required (its skips fail the run).
REQUIRE_HARDWARE = "WBC_REQUIRE_HARDWARE"

__all__ = ["ALLOWED_PREFIX", "REQUIRE_HARDWARE", "hardware_required", "pytest_collectreport",
           "pytest_runtest_logreport", "pytest_sessionfinish", "pytest_sessionstart", "pytest_terminal_summary",
           "skip_reason"]

#: (node id, reason) of every skip seen in this session whose reason lacks ALLOWED_PREFIX
_unexpected: list[tuple[str, str]] = []


def skip_reason(report) -> str:
    """The reason of a skipped report, without pytest's "Skipped: " prefix."""
    longrepr = report.longrepr
    reason = longrepr[2] if isinstance(longrepr, tuple) and len(longrepr) == 3 else str(longrepr)
    return reason.removeprefix("Skipped: ")


def hardware_required() -> bool:
    """Whether this run requires the optional hardware (``WBC_REQUIRE_HARDWARE=1``)."""
    return os.environ.get(REQUIRE_HARDWARE) == "1"


def _record(report) -> None:
    if report.skipped and not hasattr(report, "wasxfail"):
        reason = skip_reason(report)
        if not reason.startswith(ALLOWED_PREFIX) or hardware_required():
            _unexpected.append((report.nodeid, reason))


def pytest_sessionstart(session) -> None:
    _unexpected.clear()


def pytest_collectreport(report) -> None:
    _record(report)


def pytest_runtest_logreport(report) -> None:
    _record(report)


def pytest_sessionfinish(session, exitstatus) -> None:
    if _unexpected and exitstatus in (pytest.ExitCode.OK, pytest.ExitCode.NO_TESTS_COLLECTED):
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    if not _unexpected:
        return
    tr = terminalreporter
    tr.section("unexpected skips", sep="=", red=True, bold=True)
    if hardware_required():
        tr.line(f"{len(_unexpected)} test(s) skipped while {REQUIRE_HARDWARE}=1 makes every test required; the run "
                "fails (install what the reasons name).", red=True)
    else:
        tr.line(f"{len(_unexpected)} test(s) skipped for a reason other than {ALLOWED_PREFIX!r}; the run fails. A "
                "missing or broken dependency must fail its tests, not skip them (see tests/skip_policy.py).",
                red=True)
    for nodeid, reason in _unexpected:
        tr.line(f"UNEXPECTED SKIP {nodeid}: {reason}", red=True)
