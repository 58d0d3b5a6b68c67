"""The QP's default terms are RMRC's law (SPEC 4) with limits: the same command where no constraint is active, the
base held once the end-effector is on a still target, and on far reaches a minimum arm manipulability at least
RMRC's with no more base travel, on a description written here (a 7-joint arm on a differential base)."""

import math

import numpy as np
import pytest
from wbc.tasks import BaseTask, FrameTask
from wbc.tasks.frame_task import singular_damping

import wbc
from wbc.geometry.rotations import exp_so3

# an anthropomorphic 7-joint arm (alternating z / y axes), every joint in its own link, on a planar base
_ARM = [("a1", "0 0 1", "0.15 0 0.45", 2.8), ("a2", "0 1 0", "0 0 0.1", 1.9), ("a3", "0 0 1", "0 0 0.2", 2.8),
        ("a4", "0 1 0", "0 0 0.2", 2.6), ("a5", "0 0 1", "0 0 0.2", 2.8), ("a6", "0 1 0", "0 0 0.18", 1.9),
        ("a7", "0 0 1", "0 0 0.08", 2.8)]
HOME = np.array([0.0, 0.5, 0.0, 1.6, 0.0, 0.7, 0.0])


def _link(name: str) -> str:
    return (f'<link name="{name}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" '
            'ixz="0" iyz="0"/></inertial></link>')


def _chain_urdf(robot: str, joints: list, tool_z: float) -> str:
    """A serial chain, one link per joint: (name, kind, axis, xyz, roll, lower, upper, speed) each ("fixed": no axis
    or limit), then a tool frame tool_z along the last link's z."""
    s = [f'<?xml version="1.0"?><robot name="{robot}">', _link("root")]
    prev = "root"
    for name, kind, axis, xyz, roll, lo, hi, vel in joints:
        s.append(_link(name + "_link"))
        moving = "" if kind == "fixed" else (f'<axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="50" '
                                               f'velocity="{vel}"/>')
        s.append(f'<joint name="{name}" type="{kind}"><parent link="{prev}"/><child link="{name}_link"/>'
                 f'<origin xyz="{xyz}" rpy="{roll} 0 0"/>{moving}</joint>')
        prev = name + "_link"
    s.append(_link("tool"))
    s.append(f'<joint name="tool_fixed" type="fixed"><parent link="{prev}"/><child link="tool"/>'
             f'<origin xyz="0 0 {tool_z}"/></joint></robot>')
    return "".join(s)


_BASE = [("base_x", "prismatic", "1 0 0", "0 0 0", 0.0, -50, 50, 0.5),
         ("base_y", "prismatic", "0 1 0", "0 0 0", 0.0, -50, 50, 0.5),
         ("base_yaw", "revolute", "0 0 1", "0 0 0", 0.0, -1e3, 1e3, 1.0)]


def _urdf() -> str:
    return _chain_urdf("seven_on_wheels", _BASE + [(n, "revolute", axis, xyz, 0.0, -lim, lim, 1.5)
                                                  for n, axis, xyz, lim in _ARM], 0.1)


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    path = tmp_path_factory.mktemp("rmrc_law") / "seven_on_wheels.urdf"
    path.write_text(_urdf())
    return wbc.RobotModel.from_urdf(str(path), ee_frame="tool", base_joints=("base_x", "base_y", "base_yaw"),
                                    base="differential")


def _home(robot):
    q = robot.neutral()
    q[robot.arm_idx] = HOME
    return q


def _far_reach(robot, rng, reach=0.75):
    """A pose ``reach`` from the shoulder within +-90 deg of azimuth and +-30 deg of elevation, the tool along the
    azimuth (examples/compare_rmrc_qp.py's far reaches, on this arm)."""
    shoulder = robot.fk(_home(robot), frame="a2_link")[:3, 3]
    az, el = rng.uniform(-math.pi / 2, math.pi / 2), rng.uniform(-math.pi / 6, math.pi / 6)
    T = np.eye(4)
    T[:3, :3] = exp_so3(np.array([0.0, 0.0, az])) @ np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    T[:3, 3] = shoulder + reach * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    return T


def _run(robot, ctrl, T, seconds=4.0, dt=0.002, q0=None):
    q = (_home(robot) if q0 is None else q0).copy()
    arm = robot.arm_idx
    out = {"min_m": math.inf, "travel": 0.0, "crossings": 0, "m": [], "err": [], "travel_at": []}
    for _ in range(int(round(seconds / dt))):
        m = robot.manipulability(q, arm_only=True)
        out["min_m"] = min(out["min_m"], m)
        out["m"].append(m)
        out["err"].append(float(np.linalg.norm(robot.fk(q)[:3, 3] - T[:3, 3])))
        out["crossings"] += bool(np.any(q[arm] < robot.q_min[arm]) or np.any(q[arm] > robot.q_max[arm]))
        q_next = robot.integrate(q, ctrl.velocity(q, T), dt)
        out["travel"] += float(np.linalg.norm(q_next[:2] - q[:2]))
        out["travel_at"].append(out["travel"])
        q = q_next
    out["final_err"] = float(np.linalg.norm(robot.fk(q)[:3, 3] - T[:3, 3]))
    return out


@pytest.mark.parametrize("saturation", ["null_space", "uniform"])
@pytest.mark.parametrize("fast_path", [True, False])
def test_the_command_is_rmrcs_where_no_constraint_is_active(robot, fast_path, saturation):
    """Seeded configurations well inside the joint limits and away from singularities, targets 5-30 cm away: the QP's
    command equals RMRC's (pseudo-inverse, null-space climb at k_null = 2) to 1e-7 of its size wherever RMRC's command
    fits the velocity limits; where it does not, RMRC scales it uniformly, and so does the QP with
    saturation="uniform" (to the same 1e-7), while the default saturates in the null space instead
    (tests/control/test_null_space_saturation.py)."""
    rng = np.random.default_rng(11)
    rmrc = wbc.RMRC(robot)
    qp = wbc.QPController(robot, fast_path=fast_path, saturation=saturation)
    assert (qp._fast is not None) == fast_path
    unsaturated = 0
    arm = robot.arm_idx
    checked = 0
    for _ in range(60):
        q = _home(robot)
        q[robot.base_idx] = rng.uniform(-1.0, 1.0, 3)
        q[arm] = rng.uniform(0.75 * robot.q_min[arm], 0.75 * robot.q_max[arm])
        if np.min(np.minimum(q[arm] - robot.q_min[arm], robot.q_max[arm] - q[arm])) < 0.3:
            continue        # inside a damper's influence zone: not this test's case
        if robot.manipulability(q) < 0.02:
            continue        # RMRC damps its pseudo-inverse there, and its damped N leaks the climb into the pose
        T = robot.fk(q)
        T[:3, 3] += rng.uniform(0.05, 0.3) * rng.normal(size=3) / math.sqrt(3)
        T[:3, :3] = exp_so3(rng.uniform(-0.3, 0.3, 3)) @ T[:3, :3]
        v_r, v_q = rmrc.velocity(q, T), qp.velocity(q, T)
        assert qp.status == "solved"
        fits = np.max(np.abs(v_r) / robot.v_max) < 1.0 - 1e-9      # RMRC's own scaling did not act
        unsaturated += fits
        if fits or saturation == "uniform":
            assert np.linalg.norm(v_q - v_r) <= 1e-7 * np.linalg.norm(v_r), (v_q, v_r)
        else:
            assert qp.last_scale > 0.0 and qp.last_stages == 2
        checked += 1
    assert checked >= 20 and unsaturated >= 8, (checked, unsaturated)


def test_a_stronger_or_weaker_climb_is_not_rmrcs(robot):
    """The equality above is the climb's doing too: at twice the climb cost the null-space part doubles."""
    q = _home(robot)
    T = robot.fk(q)
    T[:3, 3] += [0.1, 0.0, 0.0]
    qp = wbc.QPController(robot)
    qp.tasks[1].cost = 4e-5
    v_r = wbc.RMRC(robot).velocity(q, T)
    assert np.allclose(qp.velocity(q, T), v_r + (v_r - wbc.RMRC(robot, k_null=0.0).velocity(q, T)), rtol=1e-6)


def test_the_base_holds_once_on_a_still_target(robot):
    """After the end-effector is within 0.1 mm of a still target the QP's base moves less than 1 mm more, while
    RMRC's keeps climbing with it (more than 5 mm); the arm's manipulability does not fall during the hold. On RMRC's
    path: the approach saturates the velocity limits, which the QP then scales uniformly as RMRC does (the default's
    saturation in the null space reaches sooner on another path, which ends in a damper's zone, where the task's last
    0.1 mm of correction lowers M by up to 3e-8 a tick in either mode)."""
    T = _far_reach(robot, np.random.default_rng(3))
    qp = _run(robot, wbc.QPController(robot, saturation="uniform"), T, 6.0)
    rm = _run(robot, wbc.RMRC(robot), T, 6.0)
    k = next(i for i, e in enumerate(qp["err"]) if e < 1e-4)
    assert k < 0.75 * len(qp["err"])
    assert qp["travel"] - qp["travel_at"][k] < 1e-3
    assert rm["travel"] - rm["travel_at"][k] > 5e-3
    assert np.min(np.diff(qp["m"][k:])) > -1e-9
    assert qp["final_err"] < 1e-4 and qp["travel"] < rm["travel"]


def test_no_hold_while_the_target_moves(robot):
    q = _home(robot)
    frame = FrameTask()
    base = BaseTask(robot, frame)
    frame.set_target(robot.fk(q))
    kin = robot.kinematics(q)
    assert base.null_weight(robot, kin) == pytest.approx(base.hold_cost)
    frame.set_target(robot.fk(q), np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert base.null_weight(robot, kin) == base.null_cost == 0.0
    T = robot.fk(q)
    T[0, 3] += 2e-3      # 10 hold distances away: the hold has faded
    frame.set_target(T)
    assert base.null_weight(robot, kin) < 1e-30


@pytest.mark.slow
def test_far_reaches_keep_rmrcs_manipulability_with_less_base_travel(robot):
    """Eight seeded far reaches: the QP's minimum arm manipulability is at least RMRC's (equal within 1e-6 where
    RMRC's path is the QP's), it ends under 0.1 mm and crosses no joint limit; where RMRC's path stays inside the
    limits (the QP then follows it), the QP's base travels no further (the hold). Where RMRC crosses a limit its
    path is not one the QP may take, and the base travel is not compared. With RMRC's own saturation (uniform): the
    default's saturation in the null space reaches 2-9 % sooner on these reaches by another path, whose minimum arm
    manipulability is higher on five and lower on three (down to 0.77 of RMRC's; examples/compare_saturation.py)."""
    rng = np.random.default_rng(0)
    inside = 0
    for _ in range(8):
        T = _far_reach(robot, rng)
        qp = _run(robot, wbc.QPController(robot, saturation="uniform"), T, 6.0)
        rm = _run(robot, wbc.RMRC(robot), T, 6.0)
        assert qp["min_m"] >= rm["min_m"] * (1.0 - 1e-6), (qp["min_m"], rm["min_m"])
        assert qp["final_err"] < 1e-4 and qp["crossings"] == 0
        if rm["crossings"] == 0:
            inside += 1
            assert qp["travel"] < rm["travel"], (qp["travel"], rm["travel"])
        else:
            assert qp["min_m"] > rm["min_m"]
    assert inside >= 4


def test_singular_damping_is_rmrcs_rule():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(6, 9))
    G, L = np.zeros((6, 6)), np.zeros((6, 6))
    m = math.sqrt(np.linalg.det(J @ J.T))
    assert singular_damping(J, 0.05**2, 0.5 * m, G, L) == 0.0
    assert singular_damping(J, 0.05**2, 2.0 * m, G, L) == pytest.approx(0.05**2 * 0.75)
    assert singular_damping(J, 0.0, 2.0 * m, G, L) == 0.0
    J[5] = J[4]         # singular: the full damping
    assert singular_damping(J, 0.05**2, 0.02, G, L) == pytest.approx(0.05**2)


@pytest.mark.parametrize("kw,says", [({"hold_cost": -1.0}, "hold_cost"), ({"hold_distance": 0.0}, "hold_distance"),
                                     ({"null_cost": float("nan")}, "null_cost")])
def test_base_hold_settings_are_validated(robot, kw, says):
    with pytest.raises(wbc.ConfigError, match=says):
        BaseTask(robot, FrameTask(), **kw)


@pytest.mark.parametrize("kw,says", [({"singular_damping": -0.1}, "singular_damping"),
                                     ({"singular_threshold": 0.0}, "singular_threshold")])
def test_singular_damping_settings_are_validated(kw, says):
    with pytest.raises(wbc.ConfigError, match=says):
        FrameTask(**kw)


# a Franka Panda's published kinematics and limits on a differential base (origin xyz, rpy about x, limits, speed)
_PANDA = [("p1", "0 0 0.333", 0.0, -2.8973, 2.8973, 2.175), ("p2", "0 0 0", -math.pi / 2, -1.7628, 1.7628, 2.175),
          ("p3", "0 -0.316 0", math.pi / 2, -2.8973, 2.8973, 2.175),
          ("p4", "0.0825 0 0", math.pi / 2, -3.0718, -0.0698, 2.175),
          ("p5", "-0.0825 0.384 0", -math.pi / 2, -2.8973, 2.8973, 2.61),
          ("p6", "0 0 0", math.pi / 2, -0.0175, 3.7525, 2.61), ("p7", "0.088 0 0", math.pi / 2, -2.8973, 2.8973, 2.61)]
PANDA_HOME = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.7, math.pi / 4])


def _panda_urdf() -> str:
    arm = [(n, "revolute", "0 0 1", xyz, roll, lo, hi, vel) for n, xyz, roll, lo, hi, vel in _PANDA]
    return _chain_urdf("panda_on_wheels", _BASE + [("mount", "fixed", "", "0.15 0 0.45", 0.0, 0, 0, 0)] + arm, 0.207)


def test_while_a_damper_binds_the_base_is_held_where_that_costs_no_manipulability(tmp_path, monkeypatch):
    """Far reaches where RMRC's own path crosses a joint limit (a Panda-like arm on wheels, 0.9 m from the second
    joint): the QP, held inside the limit, tries stage 2 with the base held while a damper binds and keeps it where
    M falls no faster. With that, its base travels no further than RMRC's there (without it: up to 1.10x), at the
    same minimum arm manipulability as without it, and the pose is reached inside the limits. With RMRC's own
    saturation (uniform), which these claims are about: the default's saturation in the null space lets the base make
    up for arm joints held at their speed limits, which on these two reaches about doubles the base's travel."""
    path = tmp_path / "panda_on_wheels.urdf"
    path.write_text(_panda_urdf())
    robot = wbc.RobotModel.from_urdf(str(path), ee_frame="tool", base_joints=("base_x", "base_y", "base_yaw"),
                                     base="differential")
    q0 = robot.neutral()
    q0[robot.arm_idx] = PANDA_HOME
    shoulder = robot.fk(q0, frame="p2_link")[:3, 3]
    rng = np.random.default_rng(0)
    crossing = 0
    for k in range(8):
        az, el = rng.uniform(-math.pi / 2, math.pi / 2), rng.uniform(-math.pi / 6, math.pi / 6)
        if k not in (0, 7):
            continue        # the reaches of this seed where RMRC crosses a limit and the base went further
        T = np.eye(4)
        T[:3, :3] = exp_so3(np.array([0.0, 0.0, az])) @ np.array([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]])
        T[:3, 3] = shoulder + 0.9 * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        runs = {}
        for name, make in (("rmrc", lambda: wbc.RMRC(robot)),
                           ("held", lambda: wbc.QPController(robot, saturation="uniform")),
                           ("unheld", lambda: wbc.QPController(robot, saturation="uniform"))):
            ctrl = make()
            if name == "unheld":
                monkeypatch.setattr(ctrl, "_held_base", lambda *args: None)
            runs[name] = _run(robot, ctrl, T, q0=q0)
        assert runs["rmrc"]["crossings"] > 0
        crossing += 1
        held, unheld = runs["held"], runs["unheld"]
        assert held["crossings"] == 0 and held["final_err"] < 1e-4
        assert held["min_m"] >= unheld["min_m"] * (1.0 - 1e-6)
        assert unheld["travel"] > runs["rmrc"]["travel"] > held["travel"], (unheld["travel"], runs["rmrc"]["travel"],
                                                                             held["travel"])
    assert crossing == 2

