"""The ``wbc`` command: help, the force-insertion demo's phases and JSON line, the reach's table, one-line errors."""

from __future__ import annotations

import json
import math
import pathlib
import shutil
import subprocess
import sys

import pytest

from wbc.cli import main


def _last_json(text: str) -> dict:
    lines = [line for line in text.splitlines() if line.strip()]
    return json.loads(lines[-1])


def test_help_names_the_commands(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "demo" in out and "reach" in out and "force insertion" in out


@pytest.mark.parametrize("command,flags", [
    ("demo", ("--seed", "--controller", "--max-offset", "--json", "qp", "rmrc")),
    ("reach", ("--seed", "--base", "--json", "differential", "holonomic", "locked")),
])
def test_subcommand_help_names_its_flags(capsys, command, flags):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for flag in flags:
        assert flag in out


def test_no_command_prints_help(capsys):
    assert main([]) == 0
    assert "usage: wbc" in capsys.readouterr().out


def test_demo_runs_the_force_insertion_and_its_json_agrees(capsys):
    assert main(["demo", "--seed", "0", "--json"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    # the human summary came first: every phase of the attempt, with its result and the force that ended it
    for phase, result in (("approach", "at the stand-off"), ("touch", "board found"), ("find hole", "hole found"),
                          ("insert", "plug inserted"), ("check", "plug held"), ("release", "gripper let go")):
        assert any(line.strip().startswith(phase) and result in line for line in lines), (phase, out)
    touch = [float(line.split("F_z")[1].split("N")[0]) for line in lines if line.strip().startswith("touch")]
    assert touch and -14.0 < touch[0] <= -12.0     # stopped at the first reading past the -12 N threshold
    fig = _last_json(out)
    assert isinstance(fig["success"], bool) and isinstance(fig["attempts"], int)
    assert isinstance(fig["sim_time_s"], float) and math.isfinite(fig["sim_time_s"]) and fig["seed"] == 0
    assert "trace" not in fig
    # seed 0 succeeds (as do all 100 seeds of the committed campaign), and the verdict line says the same
    assert fig["success"] and fig["hole"] == "target" and fig["attempts"] == 1 and fig["sim_time_s"] < 15.0
    verdict = [line for line in lines if line.startswith(("SUCCESS", "FAILURE"))]
    assert verdict == [f"SUCCESS: check passed, the plug is in the target hole (ground truth); 1 attempt, "
                       f"{fig['sim_time_s']:.2f} s simulated"]
    phases = fig["attempt_results"][0]["phases"]
    assert [p["name"] for p in phases] == ["approach", "touch", "find_hole", "insert", "check", "release"]


def test_demo_with_rmrc(capsys):
    assert main(["demo", "--seed", "1", "--controller", "rmrc", "--max-offset", "10", "--json"]) == 0
    fig = _last_json(capsys.readouterr().out)
    assert fig["controller"] == "rmrc" and fig["seed"] == 1 and fig["offset_mm"] <= 10.0
    assert isinstance(fig["success"], bool)


def test_reach_json_in_process(capsys):
    assert main(["reach", "--seed", "3", "--json"]) == 0
    out = capsys.readouterr().out
    assert "pos err [mm]" in out and "M arm" in out          # the table came first
    fig = _last_json(out)
    assert fig["seed"] == 3 and fig["base"] == "differential"
    assert "samples" not in fig
    for key in ("final_position_error_mm", "final_orientation_error_deg", "min_arm_manipulability"):
        assert math.isfinite(fig[key])
    assert fig["final_position_error_mm"] < 1.0 and fig["final_orientation_error_deg"] < 0.5
    locked = fig["locked_base"]
    assert locked["base"] == "locked" and locked["seed"] == 3 and "samples" not in locked
    assert fig["final_arm_manipulability"] > locked["final_arm_manipulability"]


def test_reach_table_rows_every_half_second(capsys):
    assert main(["reach", "--base", "holonomic", "--duration", "2", "--no-compare"]) == 0
    out = capsys.readouterr().out
    times = [float(line.split()[0]) for line in out.splitlines() if line[:6].strip().replace(".", "").isdigit()]
    assert times == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert "locked" not in out


def test_locked_base_json_has_no_comparison(capsys):
    assert main(["reach", "--base", "locked", "--duration", "1", "--json"]) == 0
    fig = _last_json(capsys.readouterr().out)
    assert fig["base"] == "locked" and "locked_base" not in fig
    assert fig["base_travel_m"] == 0.0


def test_package_error_is_one_line_and_exit_2(capsys):
    assert main(["reach", "--duration", "-1"]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wbc: error: ") and "duration" in err[0]
    assert "Traceback" not in captured.err + captured.out


@pytest.mark.parametrize("command", [["demo"], ["reach"]])
def test_negative_seed_is_a_package_error(capsys, command):
    assert main([*command, "--seed", "-1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wbc: error: ") and "seed" in err and "Traceback" not in err


def test_negative_offset_is_a_package_error(capsys):
    assert main(["demo", "--max-offset", "-5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wbc: error: ") and "max_offset" in err


def test_bad_choice_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["reach", "--base", "tracked"])
    assert info.value.code == 2
    assert "differential" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["demo", "--controller", "placo"])
    assert info.value.code == 2
    assert "rmrc" in capsys.readouterr().err


def test_console_script_in_a_subprocess(tmp_path):
    script = pathlib.Path(sys.executable).with_name("wbc")
    if not script.exists():
        script = shutil.which("wbc")
    cmd = [str(script)] if script else [sys.executable, "-m", "wbc.cli"]
    proc = subprocess.run([*cmd, "demo", "--seed", "2", "--json"], capture_output=True, text=True, cwd=tmp_path,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    fig = _last_json(proc.stdout)
    assert fig["seed"] == 2 and isinstance(fig["success"], bool) and isinstance(fig["attempts"], int)
    assert math.isfinite(fig["sim_time_s"])


def test_module_entry_point(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "wbc.cli", "reach", "--duration", "0.5", "--no-compare", "--json"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert _last_json(proc.stdout)["duration_s"] == pytest.approx(0.5)


def test_reach_demo_rejects_bad_arguments_naming_the_choices():
    import wbc
    from wbc.demo import reach_demo

    with pytest.raises(wbc.ConfigError) as info:
        reach_demo(base="tracked")
    assert all(kind in str(info.value) for kind in ("differential", "holonomic", "locked"))
    for kw in ({"dt": 0.0}, {"duration": float("nan")}, {"seed": 1.5}):
        with pytest.raises(wbc.ConfigError):
            reach_demo(**kw)


def test_reach_demo_is_reproducible_from_its_seed():
    from wbc.demo import reach_demo

    a, b, c = (reach_demo(seed=s, duration=0.2) for s in (4, 4, 5))
    assert a["target_position_m"] == b["target_position_m"] and a["samples"] == b["samples"]
    assert a["target_position_m"] != c["target_position_m"]
    import numpy as np
    from wbc.sim import mobile_wam

    from wbc.demo import deployed_configuration

    robot = mobile_wam("differential")
    shoulder = robot.fk(deployed_configuration(robot), frame="wam_link1")[:3, 3]
    assert np.linalg.norm(np.array(a["target_position_m"]) - shoulder) == pytest.approx(1.0, abs=1e-12)
    assert a["target_position_m"][0] > shoulder[0] + 0.8   # ahead of the base
