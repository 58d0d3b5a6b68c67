"""The skip policy (tests/skip_policy.py): pytest run on a tiny test directory fails on an unexpected skip, passes on an
"optional hardware:" skip or an xfail, and this suite's conftest uses the same hooks."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import textwrap

import conftest
import pytest
import skip_policy

TESTS = pathlib.Path(__file__).resolve().parent

# the conftest of the tiny directory loads the policy from this suite's tests/ folder, as tests/conftest.py does
CONFTEST = """\
import sys
sys.path.insert(0, {tests!r})
from skip_policy import (  # noqa: F401
    pytest_collectreport, pytest_runtest_logreport, pytest_sessionfinish, pytest_sessionstart,
    pytest_terminal_summary,
)
"""

CASES = {
    "skip_in_test": ("import pytest\ndef test_a():\n    pytest.skip('not today')\ndef test_b():\n    pass\n",
                     1, "not today"),
    "skip_marker": ("import pytest\n@pytest.mark.skip(reason='later')\ndef test_a():\n    pass\n", 1, "later"),
    "skip_in_fixture": ("import pytest\n@pytest.fixture\ndef thing():\n    pytest.skip('no thing')\n"
                        "def test_a(thing):\n    pass\ndef test_b():\n    pass\n", 1, "no thing"),
    "module_importorskip": ("import pytest\npytest.importorskip('no_such_module_xyz')\ndef test_a():\n    pass\n",
                            1, "no_such_module_xyz"),
    "hardware_skip": ("import pytest\ndef test_a():\n    pytest.skip('optional hardware: no OpenGL here')\n"
                      "def test_b():\n    pass\n", 0, None),
    "hardware_skipif": ("import pytest\n@pytest.mark.skipif(True, reason='optional hardware: no camera')\n"
                        "def test_a():\n    pass\n", 0, None),
    "xfail": ("import pytest\n@pytest.mark.xfail(reason='known')\ndef test_a():\n    assert False\n"
              "def test_b():\n    pytest.xfail('known too')\ndef test_c():\n    pass\n", 0, None),
    "plain_pass": ("def test_a():\n    pass\n", 0, None),
    "failure_stays_a_failure": ("import pytest\ndef test_a():\n    assert False\n"
                                "def test_b():\n    pytest.skip('optional hardware: x')\n", 1, None),
}


def _run(tmp_path: pathlib.Path, body: str, require: bool = False) -> subprocess.CompletedProcess:
    (tmp_path / "pytest.ini").write_text("[pytest]\n")  # the tiny directory is its own rootdir
    (tmp_path / "conftest.py").write_text(CONFTEST.format(tests=str(TESTS)))
    (tmp_path / "test_tiny.py").write_text(textwrap.dedent(body))
    env = {k: v for k, v in os.environ.items() if k != skip_policy.REQUIRE_HARDWARE}
    if require:
        env[skip_policy.REQUIRE_HARDWARE] = "1"
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120, env=env)


@pytest.mark.subprocess
@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_exit_status_follows_the_policy(tmp_path, case):
    body, expected, reason = CASES[case]
    proc = _run(tmp_path, body)
    assert proc.returncode == expected, proc.stdout + proc.stderr
    if reason is not None:
        lines = [line for line in proc.stdout.splitlines() if line.startswith("UNEXPECTED SKIP")]
        assert len(lines) == 1 and reason in lines[0] and "test_tiny.py" in lines[0], proc.stdout
        assert "unexpected skips" in proc.stdout
    else:
        assert "UNEXPECTED SKIP" not in proc.stdout


@pytest.mark.subprocess
@pytest.mark.slow
@pytest.mark.parametrize("case", ["hardware_skip", "hardware_skipif"])
def test_required_hardware_makes_its_skips_fail(tmp_path, case):
    """With WBC_REQUIRE_HARDWARE=1 (CI, after installing the hardware) an "optional hardware:" skip fails the run."""
    body, expected, _ = CASES[case]
    assert expected == 0
    proc = _run(tmp_path, body, require=True)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "UNEXPECTED SKIP" in proc.stdout and "optional hardware" in proc.stdout


def test_this_suite_uses_the_policy():
    for hook in ("pytest_collectreport", "pytest_runtest_logreport", "pytest_sessionfinish",
                 "pytest_sessionstart", "pytest_terminal_summary"):
        assert getattr(conftest, hook) is getattr(skip_policy, hook), hook
    assert skip_policy.ALLOWED_PREFIX == "optional hardware:"
