<?xml version="1.0"?>
<!--
  UR5e arm written from primitives for ivs_drake (no meshes, no package:// URIs).

  Kinematics: the published standard Denavit-Hartenberg parameters of the UR5e
  (Universal Robots, "DH parameters for calculations of kinematics and dynamics"):
      d     = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996] m
      a     = [0, -0.425, -0.3922, 0, 0, 0] m
      alpha = [pi/2, 0, 0, pi/2, -pi/2, 0] rad
  A DH step is T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) (rotate about the joint first);
  a URDF joint origin is Trans(xyz) Rot(rpy) (translate first). So the frame of link i is the
  DH frame i-1 turned by q_i about its z axis, and step i's offsets (a_i, 0, d_i) and alpha_i
  go on the origin of joint i+1 (and of tool0 for i = 6). tool0 is the DH frame 6 (the flange),
  base_link is the DH frame 0. At q = 0, tool0 is at (-0.8172, -0.2329, 0.0628) m in base_link.
  The base is NOT welded to the world here: ivs_drake.drake.arm.add_arm welds base_link.

  Limits (Universal Robots e-Series User Manual, UR5e; UR article "Max. joint torques"; as
  collected in UniversalRobots/Universal_Robots_ROS2_Description config/ur5e/joint_limits.yaml):
      position: +-360 deg on every joint. The elbow is limited to +-180 deg here, as in that
      description: its physical range is larger, but the upper arm blocks it beyond about +-pi.
      velocity: 180 deg/s = 3.14159 rad/s on every joint (base, shoulder, elbow, wrists 1-3).
      effort: 150 N m (base, shoulder, elbow), 28 N m (wrists). Drake reads them as the
      actuators' effort limits and clamps the actuation there (robot.arm_model: dynamic).
  Masses: the published UR5e link masses (same DH article): 3.761, 8.058, 2.846, 1.37, 1.3,
  0.365 kg; base 4.0 kg. Centres of mass: the published ones (given in DH frame i), moved into
  these link frames: p = (a_i, 0, d_i) + Rx(alpha_i) c_i. Rotational inertias: approximations,
  solid cylinders (or a box) of the link's main visual dimensions about the centre of mass, with
  axes of the link frame (only needed by the optional dynamic mode, where gravity acts on
  these masses and the joint controller's model is this same URDF).

  camera_link: fixed on tool0, 0.05 m along tool0's +z, same orientation. Its frame is the
  camera frame of Drake's RgbdSensor and of the vision code: +z optical axis (tool0's +z),
  +x image right, +y image down (tool0's +x, +y). Its box visual lies behind the optical centre
  (z in [-0.045, -0.005] m) so that it never enters its own image.

  Collision geometry (proximity role): every visual primitive is also a collision shape, the
  same cylinder or box at the same place (no inflation: the run's clearance
  robot.collision_clearance_m is the margin), named for the part it models (base,
  shoulder_pan_housing, shoulder_lift_housing, upper_arm_tube, elbow_housing, forearm_tube,
  wrist_1_housing, wrist_2_housing, wrist_3_housing, flange, camera_body). Cylinders and a box
  only: Drake's signed-distance queries support every pair of them, and each of them with
  the target's plates (convex prisms). Neighbouring links overlap where their housings meet (e.g. wrist_1 and
  wrist_2 by 0.042 m, the elbow housing and the forearm tube by 0.04 m): those pairs are
  joined by a joint, and Drake filters them, as it filters bodies welded together
  (wrist_3_link, tool0, camera_link). The drake:collision_filter_group elements below the
  joints filter four more pairs, which cannot touch at any joint position: their gap is
  fixed by the links' geometry (checked over random joint positions in
  tests/drake/test_collision.py), and would otherwise only hide the clearance that depends on
  the arm's configuration: forearm/wrist_2 (the wrist_2 housing lies 0.0483 m beyond the
  forearm tube along the joints' parallel axes), wrist_1/wrist_3 and wrist_1/camera_link
  (wrist_3's housing, flange and the camera body all lie within 0.04 m of wrist_3's axis,
  which stays in the plane 0.0997 m off wrist_1's axis: >= 0.0197 m and >= 0.0237 m),
  wrist_2/camera_link (the camera body lies 0.1046-0.1446 m along wrist_3's axis, the wrist_2
  housing within 0.04 m of it: >= 0.0646 m). The other pairs are watched: e.g. the upper arm
  swung down onto the base, the elbow folded onto the upper arm, the wrist onto the forearm.
  ivs_drake.drake.arm.arm_collision_filters reads these pairs back from this file.
-->
<robot name="ur5e" xmlns:drake="http://drake.mit.edu">
  <material name="ur_grey"><color rgba="0.75 0.75 0.78 1"/></material>
  <material name="ur_blue"><color rgba="0.30 0.55 0.80 1"/></material>
  <material name="ur_dark"><color rgba="0.20 0.20 0.22 1"/></material>
  <material name="camera_black"><color rgba="0.08 0.08 0.08 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.045"/>
      <mass value="4.0"/>
      <inertia ixx="0.008325" ixy="0" ixz="0" iyy="0.008325" iyz="0" izz="0.01125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.045"/>
      <geometry><cylinder radius="0.075" length="0.09"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="base">
      <origin xyz="0 0 0.045"/>
      <geometry><cylinder radius="0.075" length="0.09"/></geometry>
    </collision>
  </link>

  <!-- Link 1: DH frame 0 turned by q1. Next joint at (a1, 0, d1) = (0, 0, 0.1625), Rx(pi/2):
       the shoulder-lift axis is this link's -y. -->
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 -0.00193 0.13689"/>
      <mass value="3.761"/>
      <inertia ixx="0.01044" ixy="0" ixz="0" iyy="0.01044" iyz="0" izz="0.00677"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.13"/>
      <geometry><cylinder radius="0.06" length="0.08"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="shoulder_pan_housing">
      <origin xyz="0 0 0.13"/>
      <geometry><cylinder radius="0.06" length="0.08"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.06 0.1625" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_lift_housing">
      <origin xyz="0 -0.06 0.1625" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>

  <!-- Link 2: DH frame 1 turned by q2. Next joint at (a2, 0, d2) = (-0.425, 0, 0).
       The tube is offset 0.138 m along the joint axis as on the real arm. -->
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.2125 0 0.11336"/>
      <mass value="8.058"/>
      <inertia ixx="0.01175" ixy="0" ixz="0" iyy="0.12716" iyz="0" izz="0.12716"/>
    </inertial>
    <visual>
      <origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.425"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="upper_arm_tube">
      <origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.425"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.425 0 0.085"/>
      <geometry><cylinder radius="0.05" length="0.16"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="elbow_housing">
      <origin xyz="-0.425 0 0.085"/>
      <geometry><cylinder radius="0.05" length="0.16"/></geometry>
    </collision>
  </link>

  <!-- Link 3: DH frame 2 turned by q3. Next joint at (a3, 0, d3) = (-0.3922, 0, 0). -->
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.2422 0 0.0265"/>
      <mass value="2.846"/>
      <inertia ixx="0.002277" ixy="0" ixz="0" iyy="0.03758" iyz="0" izz="0.03758"/>
    </inertial>
    <visual>
      <origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.038" length="0.3922"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="forearm_tube">
      <origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.038" length="0.3922"/></geometry>
    </collision>
  </link>

  <!-- Link 4: DH frame 3 turned by q4. Next joint at (a4, 0, d4) = (0, 0, 0.1333), Rx(pi/2). -->
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 -0.01634 0.1315"/>
      <mass value="1.37"/>
      <inertia ixx="0.002192" ixy="0" ixz="0" iyy="0.002192" iyz="0" izz="0.001096"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07"/>
      <geometry><cylinder radius="0.04" length="0.13"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_1_housing">
      <origin xyz="0 0 0.07"/>
      <geometry><cylinder radius="0.04" length="0.13"/></geometry>
    </collision>
  </link>

  <!-- Link 5: DH frame 4 turned by q5. Next joint at (a5, 0, d5) = (0, 0, 0.0997), Rx(-pi/2). -->
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0.01634 0.0979"/>
      <mass value="1.3"/>
      <inertia ixx="0.00208" ixy="0" ixz="0" iyy="0.00208" iyz="0" izz="0.00104"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03"/>
      <geometry><cylinder radius="0.04" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_2_housing">
      <origin xyz="0 0 0.03"/>
      <geometry><cylinder radius="0.04" length="0.12"/></geometry>
    </collision>
  </link>

  <!-- Link 6: DH frame 5 turned by q6. tool0 at (a6, 0, d6) = (0, 0, 0.0996). -->
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 0.098441"/>
      <mass value="0.365"/>
      <inertia ixx="0.000195" ixy="0" ixz="0" iyy="0.000195" iyz="0" izz="0.000292"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_3_housing">
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.0923"/>
      <geometry><cylinder radius="0.032" length="0.0146"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="flange">
      <origin xyz="0 0 0.0923"/>
      <geometry><cylinder radius="0.032" length="0.0146"/></geometry>
    </collision>
  </link>

  <link name="tool0"/>

  <link name="camera_link">
    <inertial>
      <origin xyz="0 0 -0.025"/>
      <mass value="0.1"/>
      <inertia ixx="2.354e-5" ixy="0" ixz="0" iyy="4.021e-5" iyz="0" izz="4.333e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.025"/>
      <geometry><box size="0.06 0.04 0.04"/></geometry>
      <material name="camera_black"/>
    </visual>
    <collision name="camera_body">
      <origin xyz="0 0 -0.025"/>
      <geometry><box size="0.06 0.04 0.04"/></geometry>
    </collision>
  </link>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793"
           effort="150.0"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.1625" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793"
           effort="150.0"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.141592653589793"
           effort="150.0"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.3922 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793"
           effort="28.0"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.1333" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793"
           effort="28.0"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.0997" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793"
           effort="28.0"/>
  </joint>
  <joint name="tool0_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.0996" rpy="0 0 0"/>
  </joint>
  <joint name="camera_joint" type="fixed">
    <parent link="tool0"/>
    <child link="camera_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>

  <!-- Collision filters: pairs of links that cannot touch at any joint position (see the
       header), each a group of two that ignores itself. -->
  <drake:collision_filter_group name="forearm_link__wrist_2_link">
    <drake:member link="forearm_link"/>
    <drake:member link="wrist_2_link"/>
    <drake:ignored_collision_filter_group name="forearm_link__wrist_2_link"/>
  </drake:collision_filter_group>
  <drake:collision_filter_group name="wrist_1_link__wrist_3_link">
    <drake:member link="wrist_1_link"/>
    <drake:member link="wrist_3_link"/>
    <drake:ignored_collision_filter_group name="wrist_1_link__wrist_3_link"/>
  </drake:collision_filter_group>
  <drake:collision_filter_group name="wrist_1_link__camera_link">
    <drake:member link="wrist_1_link"/>
    <drake:member link="camera_link"/>
    <drake:ignored_collision_filter_group name="wrist_1_link__camera_link"/>
  </drake:collision_filter_group>
  <drake:collision_filter_group name="wrist_2_link__camera_link">
    <drake:member link="wrist_2_link"/>
    <drake:member link="camera_link"/>
    <drake:ignored_collision_filter_group name="wrist_2_link__camera_link"/>
  </drake:collision_filter_group>

  <transmission name="shoulder_pan_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_pan_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_pan_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="shoulder_lift_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_lift_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_lift_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="elbow_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="elbow_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="wrist_1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_1_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="wrist_2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_2_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_2_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="wrist_3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_3_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_3_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
