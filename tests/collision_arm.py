"""A small inline URDF arm with collision shapes, shared by the collision tests (not a test module).

base_link (box 0.2 x 0.2 x 0.1 at the origin) - j1 (z, at z 0.05) - link1 (cylinder r 0.04, 0.3 long, up to the
shoulder at z 0.35) - j2 (y) - link2 (no shape) - j3 (x, at the same point) - link3 (a sphere r 0.05 at the shoulder,
always inside link1's cylinder top, and a box 0.2 x 0.06 x 0.06 from x 0.1 to 0.3) - j4 (y, at x 0.3) - link4
(sphere r 0.05 at x 0.1) - ee (x 0.2). At q = 0 the link4 sphere is centred at (0.4, 0, 0.35).
"""

import pathlib

URDF = """<?xml version="1.0"?>
<robot name="collision_arm">
  <link name="base_link"><collision name="base_box"><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.05"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <link name="link1"><collision name="link1_cyl"><origin xyz="0 0 0.15"/>
    <geometry><cylinder radius="0.04" length="0.3"/></geometry></collision></link>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="10" velocity="2"/></joint>
  <link name="link2"/>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/>
    <axis xyz="1 0 0"/><limit lower="-2.5" upper="2.5" effort="10" velocity="2"/></joint>
  <link name="link3">
    <collision name="link3_knuckle"><geometry><sphere radius="0.05"/></geometry></collision>
    <collision name="link3_box"><origin xyz="0.2 0 0"/><geometry><box size="0.2 0.06 0.06"/></geometry></collision>
  </link>
  <joint name="j4" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="10" velocity="2"/></joint>
  <link name="link4"><collision name="link4_ball"><origin xyz="0.1 0 0"/><geometry><sphere radius="0.05"/></geometry>
    </collision></link>
  <joint name="tool" type="fixed"><parent link="link4"/><child link="ee"/><origin xyz="0.2 0 0"/></joint>
  <link name="ee"/>
</robot>
"""


def write(tmp_path: pathlib.Path) -> pathlib.Path:
    path = tmp_path / "collision_arm.urdf"
    path.write_text(URDF)
    return path
