"""The check (wbc.executive.force_skills.check) under the robot's own force estimate (the plant's force model on):
a retained plug is judged held before the true pull reaches the gripper's release force, a spurious pull reading
(+45 N, 10 ms) during the check of a plug that is not retained gives no false success, a spurious push (-45 N)
during the check of a retained plug gives no false "came back"; the debounced stop alone."""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest
from wbc.sim import ForceModel, GroundTruth, Plant, PlantConfig

from wbc.executive import InsertionConfig
from wbc.executive.context import RobotContext
from wbc.executive.executive import Executive
from wbc.executive.force_skills import RELEASE_PEAK, HeldStop, check, pull_shape, release
from wbc.executive.search_plan import SearchPlan
from wbc.executive.strategies import force_insertion_tree
from wbc.moves import MoveSample, make_controller
from wbc.trials.insertion_trial import default_model, default_scene, force_sensing, rough_alignment

RELEASE = PlantConfig().release_force


def _robot(seed: int):
    scene = default_scene()
    model = default_model()
    fm = ForceModel.draw(np.random.default_rng([seed, 99]))
    plant = Plant.from_scene(scene, seed=seed, arm_q=model.posture("deploy"), force_model=fm)
    robot = force_sensing(plant, scene)
    for _ in range(250):
        robot.command_arm_velocity(np.zeros(7))
        robot.step()
    robot.tare(window=0.2)
    return plant, robot, model


def _run(seed: int, tree_of, spike: float | None = None, delay: float = 0.0, spike_length: float = 0.01,
         phase: str = "check"):
    """Run ``tree_of(ctx)`` on a deployed, tared robot; a spike of ``spike`` [N] along the ee's z for ``spike_length``
    [s] (default 10 ms) starts
    ``delay`` [s] after the check starts. Returns (check phases, whether the gripper held the plug throughout every
    check phase, the largest true pull during the checks [N], the ground truth at the end)."""
    plant, robot, model = _robot(seed)
    ctx = RobotContext(robot, model, insertion=InsertionConfig(), controllers={"arm": make_controller(model, "qp")})
    truth = GroundTruth(plant)
    seen = {"t0": None, "held": True, "pull": -np.inf}

    def hook(_s) -> None:
        if ctx.phase != phase:
            return
        t = plant.time()
        if seen["t0"] is None:
            seen["t0"] = t
            if spike is not None:
                t1 = t + delay
                spikes = ((t1, t1 + spike_length, 0.0, 0.0, spike),)
                plant.faults = dataclasses.replace(plant.faults, force_spikes=spikes)
        seen["held"] &= bool(truth.plug_state().held)
        seen["pull"] = max(seen["pull"], float(truth.wrench()[2]))

    ctx.tick_hooks.append(hook)
    ex = Executive(ctx, tree_of(ctx), max_sim_time=30.0)
    ex.run({"/wbc/alignment": (rough_alignment(plant, model), "base"), "/wbc/search_plan": SearchPlan()})
    checks = [p for p in ctx.log.phases if p.name == phase]
    assert seen["t0"] is not None, f"the {phase} never ran"
    return checks, seen["held"], seen["pull"], truth.plug_state()


def _insertion(ctx):
    return force_insertion_tree(ctx, 1)


def test_the_debounced_stop_ignores_a_reading_shorter_than_its_hold():
    stop = HeldStop.until_held("force", "z", ">", 20.0, 0.02, name="held")
    T = np.eye(4)

    def trips(values, dt=0.002):
        for k, v in enumerate(values):
            s = MoveSample(k * dt, T, np.array([0.0, 0.0, v, 0.0, 0.0, 0.0]))
            if not stop.satisfied(stop.measure(s)):
                return k
        return None

    assert trips([25.0] * 9 + [0.0] * 20) is None            # 18 ms above: not yet
    stop._since = None
    assert trips([0.0] * 3 + [25.0] * 20) == 3 + 10          # the 20 ms are reached at the 11th sample above
    stop._since = None
    assert trips([25.0] * 8 + [19.0] + [25.0] * 8) is None   # a break starts the count again


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 3, 8])
def test_a_retained_plug_is_judged_held_before_the_gripper_lets_go(seed):
    checks, held, pull, st = _run(seed, _insertion)
    assert st.inserted_hole == "target"
    assert checks[-1].label == "plug held" and checks[-1].ok
    # the stop came before the true pull reached the release force: the gripper held the plug through the check
    assert held and pull < RELEASE - 3.0, pull


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.05, 0.6, 1.6])
def test_a_pull_spike_gives_no_false_success_for_a_plug_not_retained(delay):
    # the check alone, in free air after the deploy: nothing holds the plug (slow part 1.33 s, then the fast pull)
    checks, held, pull, st = _run(2, lambda ctx: check(ctx), spike=45.0, delay=delay)
    assert not st.inserted and st.held
    assert checks[-1].label == "plug came back" and not checks[-1].ok
    assert all(p.label != "plug held" for p in checks)


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.2, 0.36, 0.39])
def test_a_push_spike_gives_no_false_came_back_for_a_retained_plug(delay):
    checks, held, pull, st = _run(3, _insertion, spike=-45.0, delay=delay)
    assert st.inserted_hole == "target"
    assert checks[-1].ok and checks[-1].label.startswith("plug held"), [p.label for p in checks]


@pytest.mark.slow
def test_a_gripper_that_let_go_during_the_pull_is_recognised(monkeypatch):
    # a stop made too late on purpose (the fast pull from the start, F_z held 60 ms): the true pull opens the
    # gripper first; the tool's spring-back after the felt pull says the board held the plug
    late = InsertionConfig(check_slow_speed=0.02, check_hold=0.06)
    monkeypatch.setattr(sys.modules[__name__], "InsertionConfig", lambda: late)
    checks, held, pull, st = _run(1, _insertion)
    assert st.inserted_hole == "target" and not held and pull > RELEASE
    assert checks[-1].ok and checks[-1].label == "plug held: the gripper let go"


@pytest.mark.slow
def test_a_let_go_too_soft_to_spring_back_is_recognised_by_the_pull_s_shape(monkeypatch):
    # a stop made too late on purpose again (F_z held 60 ms), at a pull whose force rises at about 300 N/s (twice
    # what the arm reaching sideways beside a line gives at its half-speed check), with the spring-back's speed out
    # of reach (as where the arm is stiff along the tool's axis): the pull held above 10 N up to a peak over 20 N
    # and then fell says the board held the plug
    late = InsertionConfig(check_slow_speed=0.006, check_hold=0.06, letgo_speed=10.0)
    monkeypatch.setattr(sys.modules[__name__], "InsertionConfig", lambda: late)
    checks, held, pull, st = _run(1, _insertion)
    assert st.inserted_hole == "target" and not held and pull > RELEASE
    assert checks[-1].ok and checks[-1].label.startswith("plug held: the gripper let go (the pull rose to")


def _shape(trace) -> dict:
    state = {"peak": -math.inf, "t_peak": None, "above": None, "fell": False}
    for t, f in trace:
        pull_shape(state, t, f, InsertionConfig().letgo_force)
    return state


def test_the_pull_shape_takes_a_lagging_estimate_s_peak_under_check_force():
    """Traced beside a line: the estimate rose from -32 N (the insertion's end) at ~150 N/s to 19.6 N, under the
    check's 20 N, while the true pull opened the gripper at 30 N; then it fell to 0 within 40 ms: a held plug."""
    rise = [(0.002 * k, -32.0 + 0.3 * k) for k in range(int(51.6 / 0.3) + 1)]         # to 19.6 N
    t_end = rise[-1][0]
    fall = [(t_end + 0.002 * k, 19.6 - 0.98 * k) for k in range(1, 21)]             # to 0 N in 40 ms
    state = _shape(rise + fall)
    assert max(f for _, f in rise) < InsertionConfig().check_force and state["fell"]
    assert not _shape(rise)["fell"]                                                   # no fall: not yet


def test_the_pull_shape_ignores_spikes_and_a_pull_that_never_rose_far():
    spike = [(0.002 * k, 45.0 if 100 <= k < 105 else 0.0) for k in range(300)]       # +45 N for 10 ms
    assert not _shape(spike)["fell"]
    low = [(0.002 * k, min(0.1 * k, 13.0) if k < 200 else 0.0) for k in range(300)]  # up to 13 N, then let go
    assert not _shape(low)["fell"]


@pytest.mark.slow
def test_a_check_that_ends_its_slow_part_still_pressed_pulls_on_slowly(monkeypatch):
    # the check alone in free air (its slow part 1.33 s), the estimate reading a push of 25 N over the slow part's
    # end (as beside a line whose board crept towards the tool during the check): the slow pull goes on for another
    # check_slow_distance instead of the fast one, then the plug, not retained, is judged come back
    events = []
    monkeypatch.setattr(RobotContext, "event", lambda self, text: events.append(text))
    checks, held, pull, st = _run(2, lambda ctx: check(ctx), spike=-25.0, delay=1.15, spike_length=0.3)
    assert any(e.startswith("check: still pressing (F_z") for e in events), events
    assert not st.inserted and st.held
    assert checks[-1].label == "plug came back" and not checks[-1].ok
    c = InsertionConfig()
    slow = c.check_slow_distance / c.check_slow_speed
    assert sum(p.duration for p in checks) > 2 * slow, [(p.label, p.duration) for p in checks]


@pytest.mark.slow
def test_a_release_that_felt_no_pull_has_let_go_whatever_its_last_reading():
    # the release alone in free air (nothing held), the estimate reading +9 N over the pull's second half (the
    # offset measured beside a line while the arm moves back): no pull reached RELEASE_PEAK over the whole travel,
    # so nothing held on, although the last reading is above RELEASE_FORCE
    releases, held, pull, st = _run(2, lambda ctx: release(ctx), spike=9.0, delay=0.5, spike_length=0.8,
                                    phase="release")
    assert 9.0 < RELEASE_PEAK and releases[-1].ok, [(p.label, p.ok) for p in releases]
    assert releases[-1].label.startswith("gripper let go (no pull felt: F_z at most +"), releases[-1].label
