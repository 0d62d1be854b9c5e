<!--
  Pick-and-place scene (paper V-C; our layout, reach checked by IK). World = ROS base_link, robot base on the floor.
  Object: cylinder r 0.02 h 0.08, 0.1 kg, free joint, front-right at (0.30, -0.20, 0.04). The primitive cylinder is
  visual only; it collides as a 16-sided convex prism (32 inline vertices), because MJX-JAX 3.17 has no
  cylinder-box collision (J1). Shelf cubby front-left, opening facing -x (the robot), board top z 0.15.
  Solver block: see docs/PHYSICS.md for the measured choice.
-->
<mujoco model="ur3_pickplace">
  <include file="ur3.xml"/>

  <option timestep="0.002" iterations="5" ls_iterations="8" integrator="implicitfast" cone="pyramidal">
    <flag eulerdamp="disable"/>
  </option>

  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>

  <asset>
    <mesh name="cyl16" vertex="0.02 0 -0.04 0.018478 0.007654 -0.04 0.014142 0.014142 -0.04 0.007654 0.018478 -0.04
      0 0.02 -0.04 -0.007654 0.018478 -0.04 -0.014142 0.014142 -0.04 -0.018478 0.007654 -0.04 -0.02 0 -0.04
      -0.018478 -0.007654 -0.04 -0.014142 -0.014142 -0.04 -0.007654 -0.018478 -0.04 0 -0.02 -0.04
      0.007654 -0.018478 -0.04 0.014142 -0.014142 -0.04 0.018478 -0.007654 -0.04
      0.02 0 0.04 0.018478 0.007654 0.04 0.014142 0.014142 0.04 0.007654 0.018478 0.04
      0 0.02 0.04 -0.007654 0.018478 0.04 -0.014142 0.014142 0.04 -0.018478 0.007654 0.04 -0.02 0 0.04
      -0.018478 -0.007654 0.04 -0.014142 -0.014142 0.04 -0.007654 -0.018478 0.04 0 -0.02 0.04
      0.007654 -0.018478 0.04 0.014142 -0.014142 0.04 0.018478 -0.007654 0.04"/>
  </asset>

  <default>
    <default class="static">
      <geom type="box" contype="1" conaffinity="14" rgba="0.55 0.45 0.35 1"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" class="static" type="plane" conaffinity="30" size="1 1 0.05" rgba="0.8 0.8 0.8 1"/>

    <!-- shelf cubby: x 0.26-0.42 inside, y 0.15-0.33 inside, board top 0.15, top board 0.35-0.36 -->
    <geom name="shelf_board" class="static" pos="0.34 0.24 0.075" size="0.08 0.09 0.075"/>
    <geom name="shelf_wall_right" class="static" pos="0.345 0.145 0.18" size="0.085 0.005 0.18"/>
    <geom name="shelf_wall_left" class="static" pos="0.345 0.335 0.18" size="0.085 0.005 0.18"/>
    <geom name="shelf_back" class="static" pos="0.425 0.24 0.18" size="0.005 0.09 0.18"/>
    <geom name="shelf_top" class="static" pos="0.345 0.24 0.355" size="0.085 0.1 0.005"/>
    <site name="place_target" pos="0.34 0.24 0.19" size="0.006" rgba="0 1 0 1" group="4"/>

    <body name="object" pos="0.30 -0.20 0.04">
      <freejoint name="object"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="6.3333e-5 6.3333e-5 2e-5"/>
      <geom name="object_vis" type="cylinder" size="0.02 0.04" contype="0" conaffinity="0" group="1"
            density="0" rgba="0.9 0.2 0.2 1"/>
      <geom name="object_col" type="mesh" mesh="cyl16" contype="8" conaffinity="5" group="3" density="0"
            friction="1 0.005 0.0001"/>
    </body>
  </worldbody>

  <keyframe>
    <!-- home: TCP (0.28, -0.16, 0.20), tool z yawed -90 deg from +x, tool y up (docs/PHYSICS.md) -->
    <key name="home" qpos="-0.388110298 -1.286136031 1.776315934 -0.490179904 2.753482356 0 0 0
                           0.30 -0.20 0.04 1 0 0 0"
         ctrl="-0.388110298 -1.286136031 1.776315934 -0.490179904 2.753482356 0 0"/>
  </keyframe>
</mujoco>
