<?xml version="1.0"?>
<!--
  mobile_panda: a 7-DOF Franka Emika Panda on a differential-drive base.

  A held-out description for controller comparisons: the controllers were tuned on the mobile WAM, and this arm has
  different link lengths, offsets at the elbow and wrist, and an asymmetric elbow range.

  Base: three planar joints, each with its own link: base_x (slide along world x), base_y (slide along world y),
  base_yaw (hinge about z). Their position limits (+-50 m, +-1e3 rad) only keep the numbers finite; treat the base
  as unbounded. The differential-drive (nonholonomic) constraint is not in the URDF: the controller imposes it
  (RobotModel.from_urdf(..., base="differential")). Frame "base" lies on the ground under the centre of a box of
  about 0.6 m x 0.5 m whose deck is 0.45 m above the ground.

  Arm: kinematics from the Panda's published modified (Craig) Denavit-Hartenberg table,
       i    a_(i-1) [m]   d_i [m]   alpha_(i-1) [rad]
       1    0             0.333     0
       2    0             0         -pi/2
       3    0             0.316     pi/2
       4    0.0825        0         pi/2
       5    -0.0825       0.384     -pi/2
       6    0             0         pi/2
       7    0.088         0         pi/2
       flange: 0.107 m along z7.
  Each joint origin below is Rot_x(alpha_(i-1)) Trans_x(a_(i-1)) Trans_z(d_i) written as a URDF origin:
  rpy = (alpha_(i-1), 0, 0) and xyz = (a_(i-1), -sin(alpha_(i-1)) d_i, cos(alpha_(i-1)) d_i); each axis is the
  child link's z. panda_link0 sits on the deck 0.15 m ahead of the base centre. With every joint at zero the flange
  is 0.088 m ahead of and 0.926 m above panda_link0, pointing down (note q4 = 0 lies just outside q4's range).

  Limits are the published Panda figures: position [rad], velocity [rad/s], effort [Nm].

  Tool: frame/link "ee" is 0.10 m beyond the flange along the flange z (a straight tool, no rotation about z).

  Inertials are APPROXIMATE: round figures of the right order for the Panda (about 18 kg for the arm) and a box-shaped
  base, with centres of mass placed by eye from the link shapes. They are not identified parameters; do not use them
  for model-based torque control. There is no visual or collision geometry.
-->
<robot name="mobile_panda">
  <link name="world" />

  <!-- ================================================================ planar base -->
  <joint name="base_x" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0" />
    <parent link="world" />
    <child link="base_x_link" />
    <axis xyz="1 0 0" />
    <limit lower="-50" upper="50" effort="1000" velocity="0.5" />
  </joint>
  <link name="base_x_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.01" />
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05" />
    </inertial>
  </link>

  <joint name="base_y" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0" />
    <parent link="base_x_link" />
    <child link="base_y_link" />
    <axis xyz="0 1 0" />
    <limit lower="-50" upper="50" effort="1000" velocity="0.5" />
  </joint>
  <link name="base_y_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.01" />
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05" />
    </inertial>
  </link>

  <joint name="base_yaw" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0" />
    <parent link="base_y_link" />
    <child link="base" />
    <axis xyz="0 0 1" />
    <limit lower="-1000" upper="1000" effort="1000" velocity="1.0" />
  </joint>
  <!-- chassis: about 60 kg, a solid 0.6 x 0.5 x 0.4 m box between 0.05 m and the deck at 0.45 m -->
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.25" rpy="0 0 0" />
      <mass value="60" />
      <inertia ixx="2.05" ixy="0" ixz="0" iyy="2.6" iyz="0" izz="3.05" />
    </inertial>
  </link>

  <!-- the arm's base plate on the deck, 0.15 m ahead of the base centre -->
  <joint name="arm_mount" type="fixed">
    <origin xyz="0.15 0 0.45" rpy="0 0 0" />
    <parent link="base" />
    <child link="panda_link0" />
  </joint>

  <!-- ================================================================ Panda arm -->
  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.04 0 0.06" rpy="0 0 0" />
      <mass value="3.0" />
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015" />
    </inertial>
  </link>

  <!-- 1: a=0, d=0.333, alpha=0 -->
  <joint name="panda_joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0" />
    <parent link="panda_link0" />
    <child link="panda_link1" />
    <axis xyz="0 0 1" />
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175" />
  </joint>
  <link name="panda_link1">
    <inertial>
      <origin xyz="0 -0.03 -0.07" rpy="0 0 0" />
      <mass value="2.7" />
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.006" />
    </inertial>
  </link>

  <!-- 2: a=0, d=0, alpha=-pi/2 -->
  <joint name="panda_joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0" />
    <parent link="panda_link1" />
    <child link="panda_link2" />
    <axis xyz="0 0 1" />
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175" />
  </joint>
  <link name="panda_link2">
    <inertial>
      <origin xyz="0 -0.07 0.03" rpy="0 0 0" />
      <mass value="2.7" />
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.02" />
    </inertial>
  </link>

  <!-- 3: a=0, d=0.316, alpha=pi/2 -->
  <joint name="panda_joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0" />
    <parent link="panda_link2" />
    <child link="panda_link3" />
    <axis xyz="0 0 1" />
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175" />
  </joint>
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.04 0.03 -0.07" rpy="0 0 0" />
      <mass value="2.4" />
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.006" />
    </inertial>
  </link>

  <!-- 4: a=0.0825, d=0, alpha=pi/2 -->
  <joint name="panda_joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0" />
    <parent link="panda_link3" />
    <child link="panda_link4" />
    <axis xyz="0 0 1" />
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175" />
  </joint>
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.05 0.1 0.03" rpy="0 0 0" />
      <mass value="2.4" />
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.015" />
    </inertial>
  </link>

  <!-- 5: a=-0.0825, d=0.384, alpha=-pi/2 -->
  <joint name="panda_joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0" />
    <parent link="panda_link4" />
    <child link="panda_link5" />
    <axis xyz="0 0 1" />
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61" />
  </joint>
  <link name="panda_link5">
    <inertial>
      <origin xyz="0 0.04 -0.11" rpy="0 0 0" />
      <mass value="2.7" />
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.025" iyz="0" izz="0.008" />
    </inertial>
  </link>

  <!-- 6: a=0, d=0, alpha=pi/2 -->
  <joint name="panda_joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0" />
    <parent link="panda_link5" />
    <child link="panda_link6" />
    <axis xyz="0 0 1" />
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61" />
  </joint>
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.06 -0.01 0" rpy="0 0 0" />
      <mass value="1.6" />
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006" />
    </inertial>
  </link>

  <!-- 7: a=0.088, d=0, alpha=pi/2 -->
  <joint name="panda_joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0" />
    <parent link="panda_link6" />
    <child link="panda_link7" />
    <axis xyz="0 0 1" />
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61" />
  </joint>
  <link name="panda_link7">
    <inertial>
      <origin xyz="0 0 0.08" rpy="0 0 0" />
      <mass value="0.5" />
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0008" />
    </inertial>
  </link>

  <!-- flange: 0.107 m along z7 -->
  <joint name="panda_joint8" type="fixed">
    <origin xyz="0 0 0.107" rpy="0 0 0" />
    <parent link="panda_link7" />
    <child link="flange" />
  </joint>
  <link name="flange" />

  <!-- tool: its tip, frame "ee", 0.10 m beyond the flange along the flange z; a light 0.2 kg rod -->
  <joint name="ee_fixed" type="fixed">
    <origin xyz="0 0 0.10" rpy="0 0 0" />
    <parent link="flange" />
    <child link="ee" />
  </joint>
  <link name="ee">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0" />
      <mass value="0.2" />
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.00002" />
    </inertial>
  </link>
</robot>
