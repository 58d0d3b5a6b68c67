"""wbc.sim: the MuJoCo plant standing in for the mobile WAM and its world (robot description in ``assets/``).

Only this subpackage touches MuJoCo state; the controller sees the robot through the robot interface
(:class:`wbc.robot_interface.RobotInterface`), which :class:`Plant` implements.

The plant and scene names load lazily (``wbc.sim.Plant`` imports mujoco on first use), so that importing the paths
and the robot factories (``wbc.sim.mobile_wam``) stays free of MuJoCo.
"""

from __future__ import annotations

from wbc.sim.paths import ASSETS_DIR, MOBILE_WAM_XML

from wbc.lazy_exports import lazy_exports

_LAZY = {
    "Plant": "plant", "PlantConfig": "plant_config", "Faults": "plant_faults", "SENSORS": "plant_sensors",
    "ForceModel": "force_model", "LineMotion": "line",
    "PlantIndex": "plant_index", "PlugStatus": "plug",
    "PlugState": "ground_truth", "GroundTruth": "ground_truth",
    "Scene": "scene", "SceneConfig": "scene", "ContactParams": "scene", "build_scene": "scene", "build_spec": "scene",
    "default_board_pose": "scene", "HOLES": "scene", "SCENE_XML": "scene", "coarse_planes": "plane_drawing",
    "approach_pose": "poses", "solve_arm": "poses", "arm_posture": "postures", "ARM_POSTURES": "postures",
    "mobile_wam": "robots",
    "TagSpec": "tags", "BOARD_TAG": "tags", "WRIST_TAG": "tags", "tag_corners": "tags", "tag_image": "tags",
    "StereoCameraModel": "cameras", "stereo_camera_model": "cameras", "camera_intrinsics": "cameras",
    "CameraRenderer": "cameras", "StereoCameras": "cameras", "degrade": "cameras", "ImageDegrader": "degradation",
    "VisionRig": "vision_rig",
    "SnapshotCameras": "snapshot_cameras", "StateRenderer": "snapshot_cameras",
    "nominal_mounts": "rig_description",
    "TagProjector": "tag_projection", "ProjectionNoise": "tag_projection",
    "SceneMeshes": "scene_meshes", "BodyMeshes": "scene_meshes", "MeshPart": "scene_meshes",
    "ClutterLayout": "clutter", "ClutterPart": "clutter", "nominal_layout": "clutter",
}

__all__ = ["ASSETS_DIR", "MOBILE_WAM_XML", *_LAZY]

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
