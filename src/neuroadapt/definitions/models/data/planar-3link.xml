<mujoco model="planar-3link">
  <!--
  A planar three-link arm in the vertical x-y plane (joint axes z, gravity -9.81 along y).
  Links are uniform slender rods of lengths 0.5, 0.4, 0.3 m and masses 3, 2, 1 kg with a
  radius of 0.025 m: centre of mass at mid-length, inertia about the centre (rod along x)
      Ixx = m r² / 2,   Iyy = Izz = m (3 r² + l²) / 12
  (the textbook solid cylinder, e.g. Spong, Hutchinson, Vidyasagar, "Robot Modeling and
  Control", 2nd ed., Table 7.1).  Viscous friction 0.5, 0.3, 0.1 N m s/rad; effort limits
  60, 30, 10 N m; joint range ±2.8 rad.
  -->
  <compiler angle="radian"/>
  <option gravity="0 -9.81 0"/>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="joint1" type="hinge" axis="0 0 1" limited="true" range="-2.8 2.8" actuatorfrclimited="true" actuatorfrcrange="-60 60" damping="0.5"/>
      <inertial pos="0.25 0 0" mass="3" fullinertia="0.0009375 0.06296875 0.06296875 0 0 0"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1" limited="true" range="-2.8 2.8" actuatorfrclimited="true" actuatorfrcrange="-30 30" damping="0.3"/>
        <inertial pos="0.2 0 0" mass="2" fullinertia="0.000625 0.02697916667 0.02697916667 0 0 0"/>
        <body name="link3" pos="0.4 0 0">
          <joint name="joint3" type="hinge" axis="0 0 1" limited="true" range="-2.8 2.8" actuatorfrclimited="true" actuatorfrcrange="-10 10" damping="0.1"/>
          <inertial pos="0.15 0 0" mass="1" fullinertia="0.0003125 0.00765625 0.00765625 0 0 0"/>
          <site name="tip" pos="0.3 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
