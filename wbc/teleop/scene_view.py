"""The simulated scene mirrored in a viser scene: meshes sent once, one pose update per moving body per frame.

:class:`SceneView` takes a :class:`wbc.sim.scene_meshes.SceneMeshes` (plain numpy meshes, read from MuJoCo by the
simulation layer; this module never imports mujoco) and builds under ``root`` one frame node per body, named
``<root>/<body>``, with one child per part, ``<root>/<body>/<part>``: a mesh in the part's colour (``opacity`` when its
alpha is below 1), or, for a textured tag plate, the tag image on the plate's printed face. Static bodies are placed
once; :meth:`SceneView.show` moves the dynamic ones.

Poses are ``[x, y, z, qw, qx, qy, qz]`` rows (world frame, [m], scalar-first unit quaternion), in
``meshes.dynamic_names`` order, as :meth:`SceneMeshes.poses` returns them; viser's world is z-up like MuJoCo's.

Cost: viser's pose setters drop an update that is ``np.allclose`` to the value last sent (relative tolerance 1e-5:
about 10 um at 1 m from the origin, so smaller motions show once they add up past it), and that test is most of their
cost (about 15 us a call). ``show()`` applies the same test to all rows at once and calls only the setters that would
send (position and wxyz separately), all inside one ``server.atomic()`` block.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wbc.errors import ConfigError

if TYPE_CHECKING:  # annotations only: importing wbc.sim.scene_meshes imports mujoco
    import viser

    from wbc.sim.scene_meshes import SceneMeshes

__all__ = ["SceneView"]


#: np.allclose's defaults, the test viser's pose setters apply before sending
_RTOL, _ATOL = 1e-5, 1e-8


def _node_name(name: str) -> str:
    return name.replace("/", "_") or "_"


class SceneView:
    """The bodies of ``meshes`` as viser scene nodes under ``root`` (see the module docstring).

    Attributes: ``frames`` (body name -> viser ``FrameHandle``), ``dynamic_frames`` (the handles in
    ``meshes.dynamic_names`` order, the rows of :meth:`show`'s poses), ``parts`` (``"<body>/<part>"`` -> the mesh or
    image handle)."""

    def __init__(self, server: viser.ViserServer, meshes: SceneMeshes, root: str = "/plant") -> None:
        for attr in ("bodies", "dynamic_names", "static_names", "static_poses"):
            if not hasattr(meshes, attr):
                raise ConfigError(f"SceneView needs a SceneMeshes; got {type(meshes).__name__} (no .{attr})")
        if not hasattr(server, "scene") or not hasattr(server, "atomic"):
            raise ConfigError(f"SceneView needs a viser.ViserServer; got {type(server).__name__}")
        if not (isinstance(root, str) and root.startswith("/") and len(root) > 1 and not root.endswith("/")):
            raise ConfigError(f"root must be a scene-tree path like '/plant' (leading '/', no trailing '/'); "
                              f"got {root!r}")
        self.server, self.root = server, root
        self.dynamic_names = list(meshes.dynamic_names)
        static_pose = dict(zip(meshes.static_names, meshes.static_poses(), strict=True))
        scene = server.scene
        self.frames: dict = {}
        self.parts: dict = {}
        with server.atomic():
            self._root = scene.add_frame(root, show_axes=False)
            for body in meshes.bodies:
                path = f"{root}/{_node_name(body.name)}"
                pose = static_pose.get(body.name) if body.static else None
                kw = {} if pose is None else {"position": pose[:3], "wxyz": pose[3:]}
                self.frames[body.name] = scene.add_frame(path, show_axes=False, **kw)
                for part in body.parts:
                    self.parts[f"{body.name}/{part.name}"] = self._add_part(f"{path}/{_node_name(part.name)}", part)
        self.dynamic_frames = [self.frames[n] for n in self.dynamic_names]
        self._shown = np.full((len(self.dynamic_frames), 7), np.nan)

    def _add_part(self, name: str, part):
        scene = self.server.scene
        if part.texture is not None:
            # viser draws an image's row 0 along its node's -y (a camera's image convention); the face's is +y
            w, h = part.texture_size
            return scene.add_image(name, np.ascontiguousarray(part.texture[::-1]), w, h, format="png",
                                   position=part.texture_pose[:3], wxyz=part.texture_pose[3:])
        r, g, b, a = part.rgba
        return scene.add_mesh_simple(name, part.vertices, part.faces, color=(r, g, b),
                                     opacity=None if a >= 1.0 else float(a))

    def show(self, poses: np.ndarray) -> None:
        """Move the dynamic bodies to ``poses`` (n_dynamic, 7) ``[x, y, z, qw, qx, qy, qz]`` (world, [m]) in one
        batched update. Call from one thread at a time."""
        if self._root is None:
            raise ConfigError("this SceneView was removed")
        p = np.asarray(poses, dtype=float)
        if p.shape != self._shown.shape or not np.isfinite(p).all():
            raise ConfigError(f"poses must be a finite array of shape {self._shown.shape} (rows "
                              f"[x, y, z, qw, qx, qy, qz] in dynamic_names order); got shape {p.shape}")
        # viser's own test (np.allclose against the value it last sent), vectorised: only the setters that would
        # send are called, so that a body at rest or one that only translates costs nothing or one setter
        close = np.isclose(p, self._shown, rtol=_RTOL, atol=_ATOL)
        move = np.flatnonzero(~close[:, :3].all(axis=1))
        turn = np.flatnonzero(~close[:, 3:].all(axis=1))
        if move.size == 0 and turn.size == 0:
            return
        frames = self.dynamic_frames
        with self.server.atomic():
            for i in move:
                frames[i].position = p[i, :3]
            for i in turn:
                frames[i].wxyz = p[i, 3:]
        self._shown[move, :3] = p[move, :3]
        self._shown[turn, 3:] = p[turn, 3:]

    def remove(self) -> None:
        """Remove every node of this view from the scene (the root and all below it); idempotent."""
        if self._root is not None:
            self._root.remove()
        self._root = None
        self.frames, self.parts, self.dynamic_frames = {}, {}, []
