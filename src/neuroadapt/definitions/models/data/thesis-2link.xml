<mujoco model="thesis-2link">
  <!--
  The planar two-link arm of the thesis (eq. 2.9) as a chain: horizontal plane (gravity 0),
  joint axes z, viscous friction fv1 = 5.3, fv2 = 1.1 N m s/rad.

  The thesis gives only the lumped parameters p1 = 3.473, p2 = 0.242, p3 = 0.196 kg m² of
  M = [[p1 + 2 p2 cos q2, p3 + p2 cos q2], [p3 + p2 cos q2, p3]] (the direct-drive arm of
  Dixon, Behal, Dawson et al.).  For link lengths l1, masses m1, m2, centres of mass c1, c2
  on the link x axes and inertias I1, I2 about the centres (z axis), a planar two-link arm has
      J1 = I1 + m1 c1²,  J2 = I2 + m2 c2²,
      p1 = J1 + J2 + m2 l1²,   p2 = m2 l1 c2,   p3 = J2.
  Chosen: l1 = 0.55 m, m2 = 2 kg, c2 = 0.22 m           → p2 = 2 · 0.55 · 0.22 = 0.242;
          I2 = 0.0992                                   → p3 = 0.0992 + 2 · 0.22² = 0.196;
          m1 = 4 kg, c1 = 0.25 m, I1 = 2.422 (a direct-drive rotor dominates link 1)
                                                        → J1 = 2.422 + 4 · 0.25² = 2.672,
                                                          p1 = 2.672 + 0.196 + 2 · 0.55² = 3.473.
  The x and y moments (1.3, 1.3 and 0.05, 0.0992) play no part in planar motion; they are
  chosen to make each inertia physical (positive, triangle inequality).  Tip: l2 = 0.45 m.
  -->
  <compiler angle="radian"/>
  <option gravity="0 0 0"/>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="joint1" type="hinge" axis="0 0 1" damping="5.3"/>
      <inertial pos="0.25 0 0" mass="4" fullinertia="1.3 1.3 2.422 0 0 0"/>
      <body name="link2" pos="0.55 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1" damping="1.1"/>
        <inertial pos="0.22 0 0" mass="2" fullinertia="0.05 0.0992 0.0992 0 0 0"/>
        <site name="tip" pos="0.45 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
