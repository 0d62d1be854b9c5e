<!--
  UR3 (CB3) arm + 1-DOF parallel gripper, written from the published numbers in docs/SOURCES.md (no copied MJCF/URDF).
  World frame = ROS base_link (x front, y left, z up). The kinematic chain follows the standard DH table
  (standard DH, S8/S9): body i carries joint i about its local +z; child offsets are (a_i, 0, d_i) followed by Rx(alpha_i).
    d1 0.1519, a2 -0.24365, a3 -0.21325, d4 0.11235, d5 0.08535, d6 0.0819; alpha = pi/2, 0, 0, pi/2, -pi/2, 0.
  The root body "base" is Rz(pi) from base_link: it is UR's controller `base` frame = DH frame 0.
  Masses, CoMs (DH-body column) and principal inertias from sources S1/S5/S9 (docs/SOURCES.md).
  Collision bitmasks (MJX collision practice, J1): static ct=1 ca=14; arm ct=2 ca=0 (no self-collision, hits the world);
  palm/fingers ct=4 ca=8 (object + world); object ct=8 ca=5.
-->
<mujoco model="ur3_gripper">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="ur3">
      <joint axis="0 0 1" armature="0.1" range="-6.283185307179586 6.283185307179586"/>
      <geom type="capsule" contype="2" conaffinity="0" group="3" rgba="0.6 0.65 0.7 1" density="0"/>
      <position forcelimited="true"/>
      <default class="gripper">
        <geom type="box" contype="4" conaffinity="8" friction="1 0.005 0.0001" priority="1" solref="0.004 1" rgba="0.2 0.2 0.2 1"
              density="0"/>
        <joint type="slide" range="0 0.0425" damping="5" armature="0.01"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" quat="0 0 0 1" childclass="ur3">
      <geom name="base_vis" type="cylinder" size="0.075 0.019" pos="0 0 0.019" contype="0"
            conaffinity="0" group="1"/>
      <body name="shoulder_link" gravcomp="1">
        <inertial pos="0 0 0.1319" mass="2.0" diaginertia="0.0080932 0.0080932 0.005625"/>
        <joint name="shoulder_pan"/>
        <geom name="shoulder_col" size="0.06" contype="0" fromto="0 0 0.09 0 0 0.17"/>
        <body name="upper_arm_link" pos="0 0 0.1519" quat="0.7071067811865476 0.7071067811865476 0 0"
              gravcomp="1">
          <inertial pos="-0.11365 0 0.1157" mass="3.42" diaginertia="0.0096188 0.0217285 0.0217285"/>
          <joint name="shoulder_lift"/>
          <geom name="upper_arm_col" size="0.054" contype="16" fromto="0 0 0.12 -0.24365 0 0.12"/>
          <body name="forearm_link" pos="-0.24365 0 0" gravcomp="1">
            <inertial pos="-0.16325 0 0.0238" mass="1.26"
                      diaginertia="0.0035438 0.0065468 0.0065468"/>
            <joint name="elbow" range="-3.141592653589793 3.141592653589793"/>
            <geom name="forearm_col" size="0.04" fromto="0 0 0.027 -0.21325 0 0.027"/>
            <body name="wrist_1_link" pos="-0.21325 0 0" gravcomp="1">
              <inertial pos="0 -0.01 0.11235" mass="0.8" diaginertia="0.0016106 0.0016106 0.00225"/>
              <joint name="wrist_1"/>
              <geom name="wrist_1_col" size="0.045" fromto="0 0 0.07 0 0 0.13"/>
              <body name="wrist_2_link" pos="0 0 0.11235" quat="0.7071067811865476 0.7071067811865476 0 0"
                    gravcomp="1">
                <inertial pos="0 0.01 0.08535" mass="0.8" diaginertia="0.0015722 0.0015722 0.00225"/>
                <joint name="wrist_2"/>
                <geom name="wrist_2_col" size="0.045" fromto="0 0 0.04 0 0 0.09"/>
                <body name="wrist_3_link" pos="0 0 0.08535"
                      quat="0.7071067811865476 -0.7071067811865476 0 0" gravcomp="1">
                  <inertial pos="0 0 0.0619" mass="0.35" diaginertia="0.00013627 0.00013627 0.0001792"/>
                  <joint name="wrist_3"/>
                  <geom name="wrist_3_col" size="0.035" fromto="0 0 0.045 0 0 0.075"/>
                  <site name="flange" pos="0 0 0.0819" size="0.005" group="4"/>
                  <!-- gripper: palm on the flange, fingers slide along tool x, TCP 0.085 m along tool z -->
                  <body name="gripper" pos="0 0 0.0819" childclass="gripper" gravcomp="1">
                    <inertial pos="0 0 0.02" mass="0.4" diaginertia="0.000107 0.000457 0.000457"/>
                    <geom name="palm" size="0.055 0.02 0.02" pos="0 0 0.02"/>
                    <site name="tcp" pos="0 0 0.085" size="0.006" rgba="1 0 0 1" group="4"/>
                    <body name="finger_left" gravcomp="1">
                      <inertial pos="0.0485 0 0.0725" mass="0.1" diaginertia="4.3e-5 3.6e-5 8.7e-6"/>
                      <joint name="finger_left" axis="-1 0 0"/>
                      <geom name="pad_left" size="0.006 0.015 0.0325" pos="0.0485 0 0.0725"/>
                    </body>
                    <body name="finger_right" gravcomp="1">
                      <inertial pos="-0.0485 0 0.0725" mass="0.1" diaginertia="4.3e-5 3.6e-5 8.7e-6"/>
                      <joint name="finger_right" axis="1 0 0"/>
                      <geom name="pad_right" size="0.006 0.015 0.0325" pos="-0.0485 0 0.0725"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <joint name="finger_mirror" joint1="finger_right" joint2="finger_left" polycoef="0 1 0 0 0"
           solref="0.005 1"/>
  </equality>

  <!-- kp / kv from our tracking probe (docs/PHYSICS.md) that track well with gravcomp + velocity feed-forward; forcerange = UR3 torque
       limits (§2: 56 56 28 12 12 12 Nm); ctrlrange = joint range. -->
  <actuator>
    <position class="ur3" name="shoulder_pan" joint="shoulder_pan" kp="2000" kv="200"
              forcerange="-56 56" ctrlrange="-6.283185307179586 6.283185307179586"/>
    <position class="ur3" name="shoulder_lift" joint="shoulder_lift" kp="2000" kv="200"
              forcerange="-56 56" ctrlrange="-6.283185307179586 6.283185307179586"/>
    <position class="ur3" name="elbow" joint="elbow" kp="1000" kv="100" forcerange="-28 28"
              ctrlrange="-3.141592653589793 3.141592653589793"/>
    <position class="ur3" name="wrist_1" joint="wrist_1" kp="500" kv="50" forcerange="-12 12"
              ctrlrange="-6.283185307179586 6.283185307179586"/>
    <position class="ur3" name="wrist_2" joint="wrist_2" kp="500" kv="50" forcerange="-12 12"
              ctrlrange="-6.283185307179586 6.283185307179586"/>
    <position class="ur3" name="wrist_3" joint="wrist_3" kp="500" kv="50" forcerange="-12 12"
              ctrlrange="-6.283185307179586 6.283185307179586"/>
    <position class="ur3" name="gripper" joint="finger_left" kp="1000" forcerange="-20 20"
              ctrlrange="0 0.0425"/>
  </actuator>
</mujoco>
