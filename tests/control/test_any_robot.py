"""examples/any_robot.py on descriptions written here: a 6-DOF URDF arm on a planar base (three joints, each in its
own link) and a fixed-base 6-DOF MJCF arm. The model check, the table's rows and the JSON report; RMRC and the QP
reach every target; a controller that cannot be built gets a row saying why."""

from __future__ import annotations

import importlib.util
import json
import os
import pathlib
import subprocess
import sys

import pytest

import wbc

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "examples" / "any_robot.py"
#: two targets, up to 6 s each (the targets lie up to a metre away, and the pose law caps the speed at 0.5 m/s): with
#: seed 5 every controller reaches both targets on both descriptions within 2400 ticks (other seeds give targets where
#: the QP and placo stop at a joint limit, see the script's docstring)
TARGETS, TICKS, SEED = 2, 3000, 5

#: (joint, z offset [m] from the previous joint, axis, lower [rad], upper [rad], velocity limit [rad/s]); zero lies
#: outside j3's and j5's ranges (a straight elbow and wrist are singular), so the neutral start is clipped
ARM = (("j1", 0.40, "0 0 1", -2.8, 2.8, 2.0), ("j2", 0.10, "0 1 0", -1.9, 1.9, 2.0),
       ("j3", 0.40, "0 1 0", 0.3, 2.6, 2.0), ("j4", 0.35, "0 0 1", -2.8, 2.8, 3.0),
       ("j5", 0.10, "0 1 0", -2.0, -0.2, 3.0), ("j6", 0.08, "0 0 1", -2.8, 2.8, 3.0))
BASE = (("base_x", "prismatic", "1 0 0", 0.5), ("base_y", "prismatic", "0 1 0", 0.5),
        ("base_yaw", "revolute", "0 0 1", 1.0))
_INERTIAL = ('<inertial><origin xyz="0 0 0.05"/><mass value="1.0"/>'
             '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>')


def _urdf() -> str:
    lines = ['<?xml version="1.0"?>', '<robot name="planar_base_arm6">', '  <link name="world"/>']
    parent = "world"
    for name, kind, axis, vel in BASE:
        child = "base" if name == "base_yaw" else f"{name}_link"
        lim = 1000.0 if kind == "revolute" else 50.0
        lines += [f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
                  f'<axis xyz="{axis}"/><limit lower="{-lim}" upper="{lim}" effort="100" velocity="{vel}"/></joint>',
                  f'  <link name="{child}">{_INERTIAL}</link>']
        parent = child
    for name, z, axis, lo, hi, vel in ARM:
        child = f"link{name[1:]}"
        lines += [f'  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                  f'<origin xyz="0 0 {z}"/><axis xyz="{axis}"/>'
                  f'<limit lower="{lo}" upper="{hi}" effort="50" velocity="{vel}"/></joint>',
                  f'  <link name="{child}">{_INERTIAL}</link>']
        parent = child
    lines += [f'  <joint name="tool" type="fixed"><parent link="{parent}"/><child link="ee"/>'
              '<origin xyz="0 0 0.1"/></joint>', '  <link name="ee"/>', '</robot>']
    return "\n".join(lines) + "\n"


def _mjcf() -> str:
    """The same arm on a fixed base; j6 has no velocity_limit numeric (the model check must say so)."""
    lines = ['<mujoco model="arm6">', '  <compiler angle="radian" autolimits="true"/>', '  <custom>']
    lines += [f'    <numeric name="velocity_limit:{name}" data="{vel}"/>' for name, *_, vel in ARM if name != "j6"]
    lines += ['  </custom>', '  <worldbody>']
    indent = "    "
    for name, z, axis, lo, hi, _ in ARM:
        lines += [f'{indent}<body name="link{name[1:]}" pos="0 0 {z}">',
                  f'{indent}  <inertial pos="0 0 0.05" mass="1" diaginertia="0.01 0.01 0.01"/>',
                  f'{indent}  <joint name="{name}" type="hinge" axis="{axis}" range="{lo} {hi}"/>']
        indent += "  "
    lines.append(f'{indent}<site name="ee" pos="0 0 0.1"/>')
    for _ in ARM:
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines += ['  </worldbody>', '</mujoco>']
    return "\n".join(lines) + "\n"


def _run(path: pathlib.Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), str(path), "--ee", "ee", "--targets", str(TARGETS),
                           "--ticks", str(TICKS), "--seed", str(SEED), "--json", *args], capture_output=True, text=True,
                          cwd=path.parent, env=dict(os.environ, MPLBACKEND="Agg"), timeout=600)


def _check_report(proc: subprocess.CompletedProcess, has_base: bool) -> dict:
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    report = json.loads(lines[-1])
    rows = {line.split()[0]: line for line in lines if line.split() and line.split()[0] in ("RMRC", "QP", "placo")}
    assert set(rows) == {"RMRC", "QP", "placo"}, proc.stdout
    header = next(line for line in lines if line.startswith("controller"))
    assert ("base travel [m]" in header) == has_base
    for name in ("RMRC", "QP"):
        r = report["controllers"][name]
        assert r["ok"], r["error"]
        assert r["reached"] == TARGETS, (name, r)                  # within 1 mm and 1 deg
        assert rows[name].split()[1:4] == [str(TARGETS), "/", str(TARGETS)], rows[name]
        assert r["worst_pos_mm"] < 1.0 and r["worst_ang_deg"] < 1.0
        assert r["min_arm_manipulability"] > 0.0 and r["median_tick_us"] > 0.0
        assert (r["base_travel_m"] > 0.0) if has_base else (r["base_travel_m"] is None)
    assert report["controllers"]["QP"]["limit_crossing_ticks"] == 0   # the QP's joint-limit dampers
    placo = report["controllers"]["placo"]
    if not placo["ok"]:   # placo may not load every description yet: its row must say why
        assert placo["error"] and "failed:" in rows["placo"], rows["placo"]
    assert report["targets"] == TARGETS and report["ticks"] == TICKS and report["seed"] == SEED
    assert report["dt"] == 0.002 and report["start"] == "neutral"
    q0 = dict(zip([j["name"] for j in report["joints"]], report["q0"], strict=True))
    assert q0["j3"] == pytest.approx(0.3) and q0["j5"] == pytest.approx(-0.2)    # neutral, clipped into limits
    assert q0["j1"] == 0.0
    return report


@pytest.mark.subprocess
@pytest.mark.slow
def test_urdf_arm_on_a_planar_base(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(_urdf())
    proc = _run(path, "--base", "differential", "--base-joints", "base_x", "base_y", "base_yaw")
    report = _check_report(proc, has_base=True)
    assert "loaded robot.urdf (URDF)" in proc.stdout
    assert report["format"] == "urdf" and report["base"] == "differential"
    joints = report["joints"]
    assert [j["name"] for j in joints] == [b[0] for b in BASE] + [a[0] for a in ARM]
    assert [j["role"] for j in joints] == ["base"] * 3 + ["arm"] * 6
    assert [j["kind"] for j in joints] == ["prismatic", "prismatic"] + ["revolute"] * 7
    assert joints[0]["lower"] is None and joints[5]["lower"] == pytest.approx(0.3)
    inputs = {i["name"]: i for i in report["inputs"]}
    assert list(inputs) == ["v", "omega", "j1", "j2", "j3", "j4", "j5", "j6"]
    assert inputs["v"]["v_max"] == 0.5 and inputs["omega"]["v_max"] == 1.0 and inputs["j6"]["v_max"] == 3.0
    assert all(i["declared"] for i in inputs.values())
    assert "no defaults applied" in proc.stdout


@pytest.mark.subprocess
@pytest.mark.slow
def test_mjcf_fixed_arm(tmp_path):
    path = tmp_path / "arm.xml"
    path.write_text(_mjcf())
    proc = _run(path)
    report = _check_report(proc, has_base=False)
    assert "loaded arm.xml (MJCF)" in proc.stdout
    assert report["format"] == "mjcf" and report["base"] is None and report["base_joints"] == []
    assert [j["name"] for j in report["joints"]] == [a[0] for a in ARM]
    inputs = {i["name"]: i for i in report["inputs"]}
    assert [name for name, i in inputs.items() if not i["declared"]] == ["j6"]
    check = next(line for line in proc.stdout.splitlines() if "not in the description" in line)
    assert "j6" in check and "j5" not in check


def test_a_controller_that_cannot_be_built_gets_a_row(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("any_robot", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)

    def refuse(robot, dt):
        raise wbc.ModelError("this description has no frame 'tool0'")

    module.CONTROLLERS = {"RMRC": wbc.RMRC, "refuser": refuse}     # the fresh module's own table
    path = tmp_path / "arm.xml"
    path.write_text(_mjcf())
    assert module.main([str(path), "--ee", "ee", "--targets", "1", "--ticks", "20", "--json"]) == 0
    out = capsys.readouterr().out.splitlines()
    row = next(line for line in out if line.startswith("refuser"))
    assert "failed: construction: ModelError: this description has no frame 'tool0'" in row
    report = json.loads(out[-1])["controllers"]
    assert report["refuser"] == {"ok": False, "error": "construction: ModelError: this description has no frame "
                                 "'tool0'", "runs": 0}
    assert report["RMRC"]["ok"] and report["RMRC"]["runs"] == 1


@pytest.mark.subprocess
def test_unknown_suffix_is_refused(tmp_path):
    path = tmp_path / "robot.sdf"
    path.write_text("<sdf/>")
    proc = subprocess.run([sys.executable, str(SCRIPT), str(path), "--ee", "ee"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and ".urdf" in proc.stderr
