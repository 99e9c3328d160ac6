<mujoco model="ur5e">
  <!--
  Universal Robots UR5e, 6 revolute joints.  Kinematics and inertial data from Universal
  Robots, "DH parameters for calculations of kinematics and dynamics" (universal-robots.com,
  support article), UR5e column (standard Denavit-Hartenberg):
      a = [0, -0.425, -0.3922, 0, 0, 0] m,  d = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996] m,
      alpha = [pi/2, 0, 0, pi/2, -pi/2, 0],
      mass = [3.761, 8.058, 2.846, 1.37, 1.3, 0.365] kg,
      centre of mass in DH frame i: [0, -0.02561, 0.00193], [0.2125, 0, 0.11336],
      [0.15, 0, 0.0265], [0, -0.0018, 0.01634], [0, 0.0018, 0.01634], [0, 0, -0.001159] m.
  UR does not publish the inertia tensors with that table; as in the ur_description ROS
  package of that time, each link's inertia about its centre of mass is that of a uniform
  solid cylinder (radius r, length L, axis along the DH frame's x for the upper arm and the
  forearm, z otherwise): (r, L) = (0.06, 0.15), (0.054, 0.425), (0.045, 0.392),
  (0.045, 0.12), (0.045, 0.12), (0.0375, 0.0345) m.
  Limits (UR5e technical specification): +-2 pi rad on every joint, +-pi on the elbow;
  torques 150 N m (joints 1-3, size-3 joints), 28 N m (joints 4-6, size-1 joints).
  Each body frame here is the joint frame: DH frame i-1 turned by q_i about its z; the centres
  and tensors above are mapped by Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i).  Tip: the tool flange.
  -->
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="shoulder_link" pos="0 0 0">
      <joint name="shoulder_pan_joint" type="hinge" axis="0 0 1" limited="true" range="-6.283185307 6.283185307" actuatorfrclimited="true" actuatorfrcrange="-150 150"/>
      <inertial pos="0 -0.00193 0.13689" mass="3.761" fullinertia="0.010436775 0.0067698 0.010436775 0 0 0"/>
      <body name="upper_arm_link" pos="0 0 0.1625" quat="0.7071067812 0.7071067812 0 0">
        <joint name="shoulder_lift_joint" type="hinge" axis="0 0 1" limited="true" range="-6.283185307 6.283185307" actuatorfrclimited="true" actuatorfrcrange="-150 150"/>
        <inertial pos="-0.2125 0 0.11336" mass="8.058" fullinertia="0.011748564 0.1271639695 0.1271639695 0 0 0"/>
        <body name="forearm_link" pos="-0.425 0 0">
          <joint name="elbow_joint" type="hinge" axis="0 0 1" limited="true" range="-3.141592654 3.141592654" actuatorfrclimited="true" actuatorfrcrange="-150 150"/>
          <inertial pos="-0.2422 0 0.0265" mass="2.846" fullinertia="0.002881575 0.03788476617 0.03788476617 0 0 0"/>
          <body name="wrist_1_link" pos="-0.3922 0 0">
            <joint name="wrist_1_joint" type="hinge" axis="0 0 1" limited="true" range="-6.283185307 6.283185307" actuatorfrclimited="true" actuatorfrcrange="-28 28"/>
            <inertial pos="0 -0.01634 0.1315" mass="1.37" fullinertia="0.0023375625 0.001387125 0.0023375625 0 0 0"/>
            <body name="wrist_2_link" pos="0 0 0.1333" quat="0.7071067812 0.7071067812 0 0">
              <joint name="wrist_2_joint" type="hinge" axis="0 0 1" limited="true" range="-6.283185307 6.283185307" actuatorfrclimited="true" actuatorfrcrange="-28 28"/>
              <inertial pos="0 0.01634 0.0979" mass="1.3" fullinertia="0.002218125 0.00131625 0.002218125 0 0 0"/>
              <body name="wrist_3_link" pos="0 0 0.0997" quat="0.7071067812 -0.7071067812 0 0">
                <joint name="wrist_3_joint" type="hinge" axis="0 0 1" limited="true" range="-6.283185307 6.283185307" actuatorfrclimited="true" actuatorfrcrange="-28 28"/>
                <inertial pos="0 0 0.098441" mass="0.365" fullinertia="0.00016452375 0.00016452375 0.000256640625 0 0 0"/>
                <site name="tip" pos="0 0 0.0996"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
