"""Trials in the cluttered scene (issue 21, item 3): the robot's drawing of the clutter against the plant's parts,
the --clutter options of wbc run and wbc campaign, the record's fields, and one seeded VS-FI trial that succeeds
without touching an obstacle."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from wbc.sim import Plant, build_scene, nominal_mounts
from wbc.sim.clutter import PART_SHIFT, PART_TURN_DEG, PILLAR_SHIFT, ClutterLayout, nominal_layout
from wbc.sim.world import World

import wbc
from wbc.cli import _build_parser, main
from wbc.trials.strategy_trial import known_clutter, run_trial, trial_clutter


@pytest.mark.parametrize("seed", [0, 7])
def test_the_robots_drawing_agrees_with_the_plants_parts_within_the_perturbation(seed):
    layout = ClutterLayout.draw(seed)
    scene = build_scene(world=World.draw(seed), clutter=layout)
    known = known_clutter(nominal_mounts(scene)["T_tag_hole"])
    plant = Plant.from_scene(scene, seed=seed)
    try:
        m, d = plant.model, plant.index.data
        mujoco.mj_forward(m, d)
        R_b, p_b = plant.index.R_board, plant.index.p_board
        for ob in known.board_parts:
            g = m.geom(f"clutter_{ob.name}").id
            p_true = R_b.T @ (d.geom_xpos[g] - p_b)                      # board frame
            R_true = R_b.T @ d.geom_xmat[g].reshape(3, 3)
            T = ob.T
            assert np.abs(p_true[:2] - T[:2, 3]).max() <= PART_SHIFT + 1e-6
            assert p_true[2] == pytest.approx(T[2, 3], abs=1e-9)
            turn = math.degrees(math.atan2(R_true[1, 0], R_true[0, 0]) - math.atan2(T[1, 0], T[0, 0]))
            assert abs(turn) <= PART_TURN_DEG + 1e-6
            size = m.geom_size[g]
            assert np.allclose(size[:len(ob.size)] if ob.kind == "box" else (size[0], 2.0 * size[1]), ob.size)
        pillar = known.fixed[0]
        g = m.geom("clutter_pillar").id
        assert np.abs(d.geom_xpos[g][:2] - pillar.T[:2, 3]).max() <= PILLAR_SHIFT + 1e-9
        assert pillar.size == (0.06, 1.88)
    finally:
        plant.close()


def test_the_robot_is_told_the_drawing_not_the_draw():
    known = known_clutter(np.eye(4))
    nominal = nominal_layout()
    for ob, p in zip(known.board_parts, nominal.parts, strict=True):
        assert np.allclose(ob.T, p.T)
    assert trial_clutter(True, 3) == ClutterLayout.draw(3) != nominal
    assert trial_clutter(False, 3) is None


def test_bad_clutter_options_are_package_errors():
    with pytest.raises(wbc.ConfigError, match="clutter must be"):
        run_trial("vs-fi", clutter="yes")
    with pytest.raises(wbc.ConfigError, match="QP controller"):
        run_trial("vs-fi", controller="rmrc", clutter=True)


def test_the_cli_takes_clutter(tmp_path, capsys):
    parser = _build_parser()
    assert parser.parse_args(["run", "--clutter"]).clutter
    assert not parser.parse_args(["run"]).clutter
    assert parser.parse_args(["campaign", "compare", "--out", str(tmp_path), "--clutter"]).clutter
    assert main(["campaign", "line", "--out", str(tmp_path / "l"), "--clutter"]) == 2
    assert "compare and grid" in capsys.readouterr().err
    assert main(["campaign", "grid", "--out", str(tmp_path / "g"), "--clutter", "--controller", "rmrc"]) == 2
    assert "QP controller" in capsys.readouterr().err


def test_a_campaign_passes_clutter_to_its_trials():
    from wbc.campaign.plan import CampaignPlan, PlannedTrial
    from wbc.campaign.strategies import KEEP, StrategyTrial

    p = CampaignPlan("compare", (PlannedTrial(0, "vs-fi", (2.0, 0.0, 0.0), 0),))
    assert StrategyTrial(p, "project", "qp", clutter=True).clutter
    assert not StrategyTrial(p, "project", "qp").clutter
    assert "arm_obstacle_contacts" in KEEP and "clutter" in KEEP


@pytest.mark.slow
def test_a_vs_fi_trial_with_clutter_succeeds_without_touching_an_obstacle():
    rec = run_trial("vs-fi", (2.0, 0.5, 20.0), seed=0, clutter=True)
    assert rec["success"], rec["reason"]
    assert rec["arm_obstacle_contacts"] == 0
    assert rec["clutter"] == ClutterLayout.draw(0).to_dict()
    assert [p["name"] for p in rec["clutter"]["parts"]] == ["block_top", "block_right", "clip"]
