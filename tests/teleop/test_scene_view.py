"""SceneView: the real scene's meshes in a viser server (no client), moved by SceneMeshes.poses."""

from __future__ import annotations

import socket

import numpy as np
import pytest
import viser

from wbc.errors import ConfigError
from wbc.teleop.scene_view import SceneView


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.fixture(scope="module")
def plant():
    from wbc.sim import Plant

    from wbc.trials.insertion_trial import default_scene

    p = Plant.from_scene(default_scene(), seed=0)
    yield p
    p.close()


@pytest.fixture
def server():
    s = viser.ViserServer(host="127.0.0.1", port=_free_port())
    try:
        yield s
    finally:
        s.stop()


def _assert_shown(view: SceneView, poses: np.ndarray) -> None:
    for h, p in zip(view.dynamic_frames, poses, strict=True):
        assert np.allclose(h.position, p[:3], rtol=0, atol=1e-12), h.name
        assert np.allclose(h.wxyz, p[3:], rtol=0, atol=1e-12), h.name


def test_view_of_the_real_scene(plant, server):
    from wbc.sim import SceneMeshes

    meshes = SceneMeshes.from_plant(plant)
    view = SceneView(server, meshes)
    assert set(view.frames) == {b.name for b in meshes.bodies}
    assert len(view.parts) == sum(len(b.parts) for b in meshes.bodies)
    assert type(view.parts["board/board_tag"]).__name__ == "ImageHandle"
    assert type(view.parts["plug/plug_tip"]).__name__ == "MeshHandle"
    assert view.frames["plug"].name == "/plant/plug" and view.parts["plug/plug_tip"].name == "/plant/plug/plug_tip"
    for name, pose in zip(meshes.static_names, meshes.static_poses(), strict=True):
        assert np.allclose(view.frames[name].position, pose[:3]) and np.allclose(view.frames[name].wxyz, pose[3:])

    poses = meshes.poses(plant)
    view.show(poses)
    _assert_shown(view, poses)
    plant.command_base(0.2, 0.3)
    for _ in range(30):
        plant.heartbeat()
        plant.step()
    moved = meshes.poses(plant)
    view.show(moved)
    _assert_shown(view, moved)
    view.show(moved)                                    # unchanged: nothing to send, still shown
    _assert_shown(view, moved)

    with pytest.raises(ConfigError, match="shape"):
        view.show(moved[:-1])
    bad = moved.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ConfigError, match="finite"):
        view.show(bad)

    frame, part = view.frames["plug"], view.parts["plug/plug_tip"]
    view.remove()
    view.remove()                                       # idempotent
    for h in (frame, part):                             # the nodes are gone: viser warns on a second removal
        with pytest.warns(UserWarning, match="already removed"):
            h.remove()
    with pytest.raises(ConfigError, match="removed"):
        view.show(moved)
    again = SceneView(server, meshes)                   # the same root can be built again
    again.show(moved)
    _assert_shown(again, moved)
    again.remove()


def test_bad_arguments(plant, server):
    from wbc.sim import SceneMeshes

    meshes = SceneMeshes.from_plant(plant)
    with pytest.raises(ConfigError, match="SceneMeshes"):
        SceneView(server, object())
    with pytest.raises(ConfigError, match="ViserServer"):
        SceneView(object(), meshes)
    for root in ("plant", "/", "/plant/", ""):
        with pytest.raises(ConfigError, match="root"):
            SceneView(server, meshes, root=root)


@pytest.mark.subprocess
def test_the_view_module_does_not_import_mujoco(tmp_path):
    import subprocess
    import sys

    code = "import sys, wbc.teleop.scene_view; assert 'mujoco' not in sys.modules, 'mujoco imported'"
    # from a neutral directory: a checkout's wbc/ folder must not shadow the installed package
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
