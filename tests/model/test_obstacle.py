"""wbc.Obstacle: sphere, box and capsule values, their coal shapes, and the refusal of sizes and poses that cannot
be."""

import coal
import numpy as np
import pytest

import wbc


def test_each_kind_keeps_its_size_pose_and_frame():
    s = wbc.Obstacle.sphere(0.1, [1.0, 2.0, 3.0])
    assert s.kind == "sphere" and s.size == (0.1,) and s.attached_to == "world"
    assert np.allclose(s.T[:3, 3], [1.0, 2.0, 3.0])
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.0, 0.2]
    b = wbc.Obstacle.box([0.1, 0.2, 0.3], T, attached_to="base", name="crate")
    assert b.size == (0.1, 0.2, 0.3) and b.attached_to == "base" and b.label(0) == "crate"
    c = wbc.Obstacle.capsule(0.05, 0.4, T)
    assert c.label(3) == "capsule3"
    assert hash(s) != hash(b)     # values: usable as keys


def test_coal_shapes_take_full_lengths():
    box = wbc.Obstacle.box([0.1, 0.2, 0.3], np.eye(4)).shape()
    assert isinstance(box, coal.Box) and np.allclose(box.halfSide, [0.1, 0.2, 0.3])
    cap = wbc.Obstacle.capsule(0.05, 0.4, np.eye(4)).shape()
    assert isinstance(cap, coal.Capsule) and cap.radius == 0.05 and cap.halfLength == pytest.approx(0.2)
    assert wbc.Obstacle.sphere(0.1, [0, 0, 0]).shape().radius == 0.1


@pytest.mark.parametrize("make,match", [
    (lambda: wbc.Obstacle.sphere(0.0, [0, 0, 0]), "radius"),
    (lambda: wbc.Obstacle.sphere(-0.1, [0, 0, 0]), "radius"),
    (lambda: wbc.Obstacle.sphere(np.nan, [0, 0, 0]), "radius"),
    (lambda: wbc.Obstacle.sphere(0.1, [0, np.inf, 0]), "center"),
    (lambda: wbc.Obstacle.sphere(0.1, [0, 0]), "center"),
    (lambda: wbc.Obstacle.box([0.1, 0.0, 0.1], np.eye(4)), "half_extents"),
    (lambda: wbc.Obstacle.box([0.1, 0.1], np.eye(4)), "half_extents"),
    (lambda: wbc.Obstacle.box([0.1, 0.1, 0.1], np.full((4, 4), np.nan)), "finite"),
    (lambda: wbc.Obstacle.box([0.1, 0.1, 0.1], np.eye(3)), "4, 4"),
    (lambda: wbc.Obstacle.box([0.1, 0.1, 0.1], 2.0 * np.eye(4)), "rigid"),
    (lambda: wbc.Obstacle.capsule(0.1, -1.0, np.eye(4)), "length"),
    (lambda: wbc.Obstacle.capsule(0.1, 0.2, np.eye(4), attached_to=""), "attached_to"),
    (lambda: wbc.Obstacle("cone", (0.1,), tuple(map(tuple, np.eye(4)))), "kind"),
])
def test_bad_obstacles_are_refused_naming_what_to_change(make, match):
    with pytest.raises(wbc.ConfigError, match=match):
        make()
