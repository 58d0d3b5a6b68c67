"""The README's quick start and .ci/run say the same thing: same install, same test command."""

from __future__ import annotations

import os
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
CI = ROOT / ".ci" / "run"


def _quick_start_commands() -> list[str]:
    text = README.read_text()
    match = re.search(r"^## Quick start\s*$(.*?)(?=^## |\Z)", text, re.M | re.S)
    assert match, "README has no '## Quick start' section"
    block = re.search(r"^```[^\n]*\n(.*?)^```", match.group(1), re.M | re.S)
    assert block, "the Quick start section has no fenced code block"
    return [line.strip() for line in block.group(1).splitlines() if line.strip() and not line.strip().startswith("#")]


def _ci_lines() -> list[str]:
    return [line.strip() for line in CI.read_text().splitlines()]


def test_quick_start_has_exactly_two_commands():
    commands = _quick_start_commands()
    assert len(commands) == 2, commands
    install, test = commands
    assert install.startswith("pip install ") and "wbc demo" in install
    assert test.startswith("pytest")


def test_ci_runs_the_readme_test_command_verbatim():
    test = _quick_start_commands()[1]
    assert test in _ci_lines()


def test_ci_installs_as_the_readme_does():
    install = _quick_start_commands()[0]
    pip_part, _, job = (part.strip() for part in install.partition("&&"))
    assert pip_part in _ci_lines()
    assert any(line.startswith(job) for line in _ci_lines()), f"{job!r} is not run by .ci/run"


def test_ci_script_is_strict_and_uses_a_fresh_venv():
    text = CI.read_text()
    assert text.startswith("#!/usr/bin/env bash") or text.startswith("#!/bin/bash")
    assert "set -euo pipefail" in text
    assert re.search(r"-m venv ", text)
    assert os.access(CI, os.X_OK), ".ci/run is not executable"


def test_no_machine_specific_paths():
    for path in (README, CI):
        text = path.read_text()
        for marker in ("/work/", "/root/", "/home/", "/Users/", "C:\\"):
            assert marker not in text, f"{path.name} mentions {marker}"


_NUMBER = re.compile(r"[-+]?\d+\.\d+|[-+]?\d+")


def _same_within(a: str, b: str, tol: float) -> bool:
    """Two output lines agree: the same words, and numbers within ``tol`` (a change in the last printed digit from
    floating-point rounding elsewhere is not a different run)."""
    if _NUMBER.sub("#", a) != _NUMBER.sub("#", b):
        return False
    return all(abs(float(x) - float(y)) <= tol for x, y in zip(_NUMBER.findall(a), _NUMBER.findall(b), strict=True))


@pytest.mark.slow
def test_readme_shows_the_run_as_it_runs_now(capsys):
    """The pasted `wbc run` output is real: a fresh run (same start, seed 0, projected vision) prints the same lines."""
    from wbc.cli import main

    text = README.read_text()
    match = re.search(r"^\$ wbc run --strategy vs-fi --start 2 0.5 20 --seed 0\n(.*?)^```", text, re.M | re.S)
    assert match, "README lacks the pasted `wbc run` output"
    pasted = [line.rstrip() for line in match.group(1).splitlines()]
    assert main(["run", "--strategy", "vs-fi", "--start", "2", "0.5", "20", "--seed", "0"]) == 0
    now = [line.rstrip() for line in capsys.readouterr().out.splitlines()]
    assert len(pasted) == len(now), "re-paste `wbc run` into the README"
    for a, b in zip(pasted, now, strict=True):
        assert _same_within(a, b, 0.02), f"re-paste `wbc run` into the README: {a!r} is now {b!r}"
    assert any(line.startswith("SUCCESS") for line in pasted)


def test_readme_names_the_reach_command():
    text = README.read_text()
    assert "`wbc reach`" in text and "--base" in text
