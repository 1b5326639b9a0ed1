<?xml version="1.0"?>
<!--
  HERON: a planar five-link, four-actuator biped of rabbit-pin's own design, the third
  robot of the URDF-swap tests (issue #11). Same structure as RABBIT (point feet, a hip
  and a knee per leg), other proportions and another mass distribution: a heavier torso
  with a low centre of mass, a thigh longer than the shank, the knee actuator carried
  high on the thigh, a light shank. It is not RABBIT scaled: RABBIT's torso is 37 % of
  its mass with its COM 0.30 leg lengths above the hip, HERON's is 54 % at 0.17; RABBIT's
  femur and tibia are equal, HERON's thigh is 0.50 m and its shank 0.45 m.

  | link  | mass kg | length m | COM from proximal joint m | I_yy about COM kg m^2 |
  | torso | 14.0    | 0.55     | 0.1604 above the hip      | 0.398                 |
  | thigh | 4.0     | 0.50     | 0.1438 below the hip      | 0.0615                |
  | shank | 2.0     | 0.45     | 0.2250 below the knee     | 0.0589                |
  Total mass 26 kg, leg length 0.95 m.

  Where the numbers come from (a design, not a measured robot; every body is a sum of
  simple parts, COM and I_yy about the COM computed by the parallel-axis theorem):
  - torso: a 7 kg frame (uniform box 0.55 m tall, 0.15 m deep, from the hip up: COM
    0.275, I = 7 (0.55^2 + 0.15^2)/12), a 4 kg battery (box 0.12 x 0.12 m centred 0.08 m
    above the hip) and the two 1.5 kg hip actuators on the hip axis (cylinders of radius
    0.05 m about y). COM (7*0.275 + 4*0.08)/14 = 0.1604 m; I_yy = 0.398 kg m^2.
  - thigh: a 1.5 kg tube (uniform, 0.50 m) and the 2.5 kg knee actuator 0.08 m below the
    hip (radius 0.05 m), driving the knee by a belt. COM 0.1438 m; I_yy = 0.0615 kg m^2.
  - shank: a 1.0 kg tube (uniform, 0.45 m), a 0.5 kg pulley and bearing at the knee
    (0.02 m below it) and a 0.5 kg foot (rubber tip and load cell, 0.43 m below it).
    COM 0.225 m; I_yy = 0.0589 kg m^2.
  - effort limits: 150 N m at the hips and knees, 0.62 m g l (RABBIT's 150 N m are 0.60
    of its m g l), so that the torque margin is RABBIT's at the same dimensionless gait.
  - joint ranges: hips -1.2 to 1.2 rad from the torso; knees 0 (straight, they cannot
    bend backwards) to 1.6 rad of flexion. Velocity limits 20 rad/s (not used).

  Conventions: the sagittal plane is x-z, z up, x the walking direction; every joint
  turns about +y; at zero joint angles the legs hang straight below the hip; the torso
  frame is at the hip. The loader adds the planar floating base. Only I_yy enters the
  planar dynamics; I_xx is set equal to I_yy and I_zz to a tenth of it, so that every 3-D
  inertia is positive definite. Visuals are offset laterally (y) to tell the legs apart.
-->
<robot name="heron">
  <material name="torso_grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <material name="left_blue"><color rgba="0.15 0.35 0.85 1"/></material>
  <material name="right_red"><color rgba="0.85 0.2 0.15 1"/></material>
  <material name="foot_black"><color rgba="0.1 0.1 0.1 1"/></material>

  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.1604" rpy="0 0 0"/>
      <mass value="14.0"/>
      <inertia ixx="0.398" ixy="0" ixz="0" iyy="0.398" iyz="0" izz="0.0398"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <geometry><box size="0.15 0.24 0.55"/></geometry>
      <material name="torso_grey"/>
    </visual>
  </link>

  <!-- left leg -->
  <joint name="left_hip" type="revolute">
    <parent link="torso"/>
    <child link="left_thigh"/>
    <origin xyz="0 0.14 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="150" velocity="20"/>
  </joint>
  <link name="left_thigh">
    <inertial>
      <origin xyz="0 0 -0.1438" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0615" ixy="0" ixz="0" iyy="0.0615" iyz="0" izz="0.00615"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.5"/></geometry>
      <material name="left_blue"/>
    </visual>
  </link>
  <joint name="left_knee" type="revolute">
    <parent link="left_thigh"/>
    <child link="left_shank"/>
    <origin xyz="0 0 -0.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="1.6" effort="150" velocity="20"/>
  </joint>
  <link name="left_shank">
    <inertial>
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0589" ixy="0" ixz="0" iyy="0.0589" iyz="0" izz="0.00589"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.45"/></geometry>
      <material name="left_blue"/>
    </visual>
  </link>
  <joint name="left_ankle" type="fixed">
    <parent link="left_shank"/>
    <child link="left_foot"/>
    <origin xyz="0 0 -0.45" rpy="0 0 0"/>
  </joint>
  <link name="left_foot">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="foot_black"/>
    </visual>
  </link>

  <!-- right leg -->
  <joint name="right_hip" type="revolute">
    <parent link="torso"/>
    <child link="right_thigh"/>
    <origin xyz="0 -0.14 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="150" velocity="20"/>
  </joint>
  <link name="right_thigh">
    <inertial>
      <origin xyz="0 0 -0.1438" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0615" ixy="0" ixz="0" iyy="0.0615" iyz="0" izz="0.00615"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.5"/></geometry>
      <material name="right_red"/>
    </visual>
  </link>
  <joint name="right_knee" type="revolute">
    <parent link="right_thigh"/>
    <child link="right_shank"/>
    <origin xyz="0 0 -0.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="1.6" effort="150" velocity="20"/>
  </joint>
  <link name="right_shank">
    <inertial>
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0589" ixy="0" ixz="0" iyy="0.0589" iyz="0" izz="0.00589"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.45"/></geometry>
      <material name="right_red"/>
    </visual>
  </link>
  <joint name="right_ankle" type="fixed">
    <parent link="right_shank"/>
    <child link="right_foot"/>
    <origin xyz="0 0 -0.45" rpy="0 0 0"/>
  </joint>
  <link name="right_foot">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="foot_black"/>
    </visual>
  </link>
</robot>
