<mujoco model="panda">
  <!--
  Franka Emika Panda, 7 revolute joints.  Kinematics (modified, Craig, DH: a_{i-1}, d_i,
  alpha_{i-1}) and limits from Franka Emika, "Robot and interface specifications"
  (frankaemika.github.io/docs/control_parameters.html):
      a = [0, 0, 0, 0.0825, -0.0825, 0, 0.088] m,  d = [0.333, 0, 0.316, 0, 0.384, 0, 0] m,
      alpha = [0, -pi/2, pi/2, pi/2, -pi/2, pi/2, pi/2],  flange 0.107 m along z7,
      q_min = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973] rad,
      q_max = [ 2.8973,  1.7628,  2.8973, -0.0698,  2.8973,  3.7525,  2.8973] rad,
      torque limits [87, 87, 87, 87, 12, 12, 12] N m.
  Inertial parameters (mass, centre of mass and inertia about it, in the joint frames) from
  C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic identification of
  the Franka Emika Panda robot with retrieval of feasible parameters using penalty-based
  optimization", IEEE RA-L 4(4), 2019, as tabulated in P. Corke's Robotics Toolbox
  (models/mdl_panda.m; there the z of link 1's centre, which plays no part in the dynamics of
  a fixed-base arm, is 0).  No friction (Gaz et al. identify a sigmoidal friction we do not model).
  -->
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="link1" pos="0 0 0.333">
      <joint name="joint1" type="hinge" axis="0 0 1" limited="true" range="-2.8973 2.8973" actuatorfrclimited="true" actuatorfrcrange="-87 87"/>
      <inertial pos="0.003875 0.002081 0" mass="4.970684" fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
      <body name="link2" pos="0 0 0" quat="0.7071067812 -0.7071067812 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1" limited="true" range="-1.7628 1.7628" actuatorfrclimited="true" actuatorfrcrange="-87 87"/>
        <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926" fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
        <body name="link3" pos="0 -0.316 0" quat="0.7071067812 0.7071067812 0 0">
          <joint name="joint3" type="hinge" axis="0 0 1" limited="true" range="-2.8973 2.8973" actuatorfrclimited="true" actuatorfrcrange="-87 87"/>
          <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604" fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
          <body name="link4" pos="0.0825 0 0" quat="0.7071067812 0.7071067812 0 0">
            <joint name="joint4" type="hinge" axis="0 0 1" limited="true" range="-3.0718 -0.0698" actuatorfrclimited="true" actuatorfrcrange="-87 87"/>
            <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895" fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
            <body name="link5" pos="-0.0825 0.384 0" quat="0.7071067812 -0.7071067812 0 0">
              <joint name="joint5" type="hinge" axis="0 0 1" limited="true" range="-2.8973 2.8973" actuatorfrclimited="true" actuatorfrcrange="-12 12"/>
              <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946" fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
              <body name="link6" pos="0 0 0" quat="0.7071067812 0.7071067812 0 0">
                <joint name="joint6" type="hinge" axis="0 0 1" limited="true" range="-0.0175 3.7525" actuatorfrclimited="true" actuatorfrcrange="-12 12"/>
                <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555" fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                <body name="link7" pos="0.088 0 0" quat="0.7071067812 0.7071067812 0 0">
                  <joint name="joint7" type="hinge" axis="0 0 1" limited="true" range="-2.8973 2.8973" actuatorfrclimited="true" actuatorfrcrange="-12 12"/>
                  <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522" fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741"/>
                  <site name="tip" pos="0 0 0.107"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
