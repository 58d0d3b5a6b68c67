<!--
  The mobile WAM: a PowerBot-class differential-drive base carrying a 7-DOF Barrett WAM, a pan-tilt unit with a
  stereo pair beside the arm, and a plug held at the tool flange. This file is the single source of truth for the
  robot: MuJoCo simulates it and the controller's Pinocchio model is built from it (see wbc.RobotModel.from_mjcf).

  Conventions
  * The base is three planar joints in one body: base_x, base_y (slides) and base_yaw (hinge). How control inputs map
    onto them (differential v, omega or holonomic vx, vy, wz) is the controller's choice, not the description's.
  * WAM bodies follow the standard DH table of SPEC section 2: body wam_linkI sits at DH frame I-1 and its hinge wam_jI
    turns about that frame's z axis; the next body is placed at Tz(d) Tx(a) Rx(alpha) of row I.
  * Velocity limits have no MJCF attribute; they live in <custom> numerics named "velocity_limit:<joint>"
    ([m/s] for base_x/base_y, [rad/s] for hinges). For a differential base, base_x's limit bounds v and base_yaw's
    bounds omega.
  * No <frame> elements: pinocchio 3.8's MJCF reader silently drops everything below one.
  * Named arm postures are the keyframes at the end (deploy, stow, ready): the 7 WAM joints [rad], base and pan-tilt
    at zero. A keyframe holds this file's full qpos (base_x, base_y, base_yaw, wam_j1..wam_j7, pan, tilt); a scene
    that includes the file and adds joints gets the rest of each key from its qpos0 (MuJoCo pads a short key).
  Masses [kg] of the WAM links and torque limits [Nm] are SPEC section 2's; inertias are those of the primitive geoms.
-->
<mujoco model="mobile_wam">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="wam">
      <joint damping="0.5" armature="0.05"/>
      <geom type="capsule" rgba="0.75 0.75 0.78 1" contype="0" conaffinity="0" group="1"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1"/>
    </default>
  </default>
  <custom>
    <numeric name="velocity_limit:base_x" data="0.5"/>
    <numeric name="velocity_limit:base_y" data="0.5"/>
    <numeric name="velocity_limit:base_yaw" data="1.0"/>
    <numeric name="velocity_limit:wam_j1" data="2.0"/>
    <numeric name="velocity_limit:wam_j2" data="2.0"/>
    <numeric name="velocity_limit:wam_j3" data="2.0"/>
    <numeric name="velocity_limit:wam_j4" data="2.0"/>
    <numeric name="velocity_limit:wam_j5" data="3.0"/>
    <numeric name="velocity_limit:wam_j6" data="3.0"/>
    <numeric name="velocity_limit:wam_j7" data="3.0"/>
    <numeric name="velocity_limit:pan" data="1.5"/>
    <numeric name="velocity_limit:tilt" data="1.5"/>
  </custom>
  <worldbody>
    <!-- planar base joints, one body each (pinocchio merges joints sharing a body into one composite joint) -->
    <body name="base_x_link">
      <joint name="base_x" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="1e-5 1e-5 1e-5"/>
    <body name="base_y_link">
      <joint name="base_y" type="slide" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="1e-5 1e-5 1e-5"/>
    <body name="base">
      <joint name="base_yaw" type="hinge" axis="0 0 1"/>
      <!-- PowerBot-sized chassis: 0.9 m long, 0.7 m wide, deck at 0.5 m -->
      <geom name="chassis" type="box" size="0.45 0.35 0.19" pos="0 0 0.31" mass="120" rgba="0.8 0.15 0.1 1"/>
      <geom name="deck" type="box" size="0.45 0.35 0.005" pos="0 0 0.495" mass="1" rgba="0.2 0.2 0.2 1"/>
      <geom name="wheel_l" class="visual" type="cylinder" size="0.125 0.04" pos="0 0.3 0.125" quat="0.7071068 0.7071068 0 0" mass="2" rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_r" class="visual" type="cylinder" size="0.125 0.04" pos="0 -0.3 0.125" quat="0.7071068 0.7071068 0 0" mass="2" rgba="0.1 0.1 0.1 1"/>
      <site name="base_center" pos="0 0 0.5" size="0.01"/>
      <!-- WAM base housing on the deck, shoulder (DH frame 0) 0.346 m above the deck -->
      <geom name="wam_base" class="visual" type="box" size="0.1 0.1 0.17" pos="0.2 0 0.67" mass="9.97" rgba="0.3 0.3 0.32 1"/>
      <body name="wam_link1" pos="0.2 0 0.846">
        <joint name="wam_j1" class="wam" axis="0 0 1" range="-2.6 2.6" actuatorfrcrange="-25 25"/>
        <geom class="wam" type="cylinder" size="0.09 0.07" mass="10.77"/>
        <body name="wam_link2" quat="0.70710678 -0.70710678 0 0">
          <joint name="wam_j2" class="wam" axis="0 0 1" range="-2.0 2.0" actuatorfrcrange="-20 20"/>
          <geom class="wam" type="sphere" size="0.08" mass="3.87"/>
          <body name="wam_link3" quat="0.70710678 0.70710678 0 0">
            <joint name="wam_j3" class="wam" axis="0 0 1" range="-2.8 2.8" actuatorfrcrange="-15 15"/>
            <geom class="wam" size="0.045" fromto="0 0 0.05 0 0 0.5" mass="1.80"/>
            <body name="wam_link4" pos="0.045 0 0.55" quat="0.70710678 -0.70710678 0 0">
              <joint name="wam_j4" class="wam" axis="0 0 1" range="-0.9 3.1" actuatorfrcrange="-15 15"/>
              <geom class="wam" size="0.04" fromto="-0.045 0 0 -0.045 -0.3 0" mass="2.17"/>
              <body name="wam_link5" pos="-0.045 0 0" quat="0.70710678 0.70710678 0 0">
                <joint name="wam_j5" class="wam" axis="0 0 1" range="-4.76 1.24" actuatorfrcrange="-5 5"/>
                <geom class="wam" type="cylinder" size="0.035 0.03" pos="0 0 0.27" mass="0.357"/>
                <body name="wam_link6" pos="0 0 0.3" quat="0.70710678 -0.70710678 0 0">
                  <joint name="wam_j6" class="wam" axis="0 0 1" range="-1.6 1.6" actuatorfrcrange="-5 5"/>
                  <geom class="wam" type="sphere" size="0.04" mass="0.409"/>
                  <body name="wam_link7" quat="0.70710678 0.70710678 0 0">
                    <joint name="wam_j7" class="wam" axis="0 0 1" range="-3.0 3.0" actuatorfrcrange="-5 5"/>
                    <geom class="wam" type="cylinder" size="0.03 0.015" pos="0 0 0.045" mass="0.0755"/>
                    <site name="flange" pos="0 0 0.06" size="0.005"/>
                    <!-- spring gripper (0.1 m) holding the plug; the ee site is the plug's tip -->
                    <body name="gripper" pos="0 0 0.06">
                      <geom name="gripper_body" class="visual" type="box" size="0.025 0.02 0.05" pos="0 0 0.05" mass="0.3" rgba="0.2 0.4 0.8 1"/>
                      <site name="ee" pos="0 0 0.13" size="0.003" rgba="1 0 0 1"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <!-- pan-tilt unit with the stereo pair, on the deck to the arm's left (+y) -->
      <body name="ptu" pos="0.3 0.25 0.75">
        <geom class="visual" type="cylinder" size="0.02 0.25" pos="0 0 -0.125" mass="1.0" rgba="0.3 0.3 0.3 1"/>
        <body name="ptu_pan">
          <joint name="pan" type="hinge" axis="0 0 1" range="-2.8 2.8" damping="0.1"/>
          <geom class="visual" type="box" size="0.03 0.03 0.03" mass="0.5"/>
          <body name="ptu_tilt" pos="0 0 0.05">
            <joint name="tilt" type="hinge" axis="0 1 0" range="-0.8 0.8" damping="0.1"/>
            <geom class="visual" type="box" size="0.025 0.08 0.02" mass="0.3" rgba="0.1 0.1 0.1 1"/>
            <!-- Bumblebee2-class pair: 12 cm baseline, 66 deg horizontal FOV at 1024x768 (fovy 51.94 deg).
                 A MuJoCo camera looks along its -z with +y up; these look along the mount's +x. -->
            <camera name="left" pos="0.03 0.06 0" xyaxes="0 -1 0 0 0 1" fovy="51.94" resolution="1024 768"/>
            <camera name="right" pos="0.03 -0.06 0" xyaxes="0 -1 0 0 0 1" fovy="51.94" resolution="1024 768"/>
            <site name="stereo_center" pos="0.03 0 0" size="0.005"/>
          </body>
        </body>
      </body>
    </body>
    </body>
    </body>
  </worldbody>
  <keyframe>
    <!--                base_x base_y base_yaw | wam_j1 .. wam_j7                   | pan tilt -->
    <key name="deploy" qpos="0 0 0   0.0  0.70 0.0 1.91 0.0 -1.04 0.0   0 0"/>
    <key name="stow"   qpos="0 0 0   0.0 -1.4  0.0 2.9  0.0 -1.4  0.0   0 0"/>
    <key name="ready"  qpos="0 0 0   0.0  0.6  0.0 1.8  0.0  0.6  0.0   0 0"/>
  </keyframe>
</mujoco>
