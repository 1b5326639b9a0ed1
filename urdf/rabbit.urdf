<?xml version="1.0"?>
<!--
  RABBIT: the five-link, four-actuator planar biped of LAG/LAAS (Grenoble).

  Sources of the parameters (see also docs/conventions.md):
  - masses, link lengths and inertias: Chevallereau et al., "RABBIT: a testbed for
    advanced control theory", IEEE Control Systems Magazine 23(5), 2003, Table II;
  - COM distances and inertias about the COM: Westervelt, Grizzle and Koditschek,
    "Hybrid zero dynamics of planar biped walkers", IEEE TAC 48(1), 2003, and
    Westervelt et al., IJRR 2004, Table 1 (the femur COM printed as 1.11 is 0.11 m).

  | link  | mass kg | length m | I_yy about COM kg m^2 | COM from proximal joint m |
  | torso | 12.0    | 0.625    | 1.33                  | 0.24 above the hip        |
  | femur | 6.8     | 0.4      | 0.47                  | 0.11 below the hip        |
  | tibia | 3.2     | 0.4      | 0.20                  | 0.24 below the knee       |
  Total mass 32 kg. Effort limits: 150 N m peak (Harmonic Drive, ratio 50).
  Joint ranges (not published; chosen): the knees stop straight, 0 to 1.5 rad of flexion,
  so that a knee cannot bend backwards; the hips turn -1.2 to 1.2 rad from the torso.

  Conventions: the sagittal plane is x-z, z up, x the walking direction; every joint
  turns about +y. At zero joint angles the legs hang straight below the hip. The torso
  frame is at the hip. The planar floating base (x, z, pitch) is added by the loader.
  Only I_yy enters planar dynamics; I_xx and I_zz are set to plausible positive values
  so that the 3-D inertia is positive definite.
  Visual shapes are offset laterally (y) so that the legs can be told apart; the
  offsets do not change the planar dynamics.
-->
<robot name="rabbit">
  <material name="torso_grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <material name="left_blue"><color rgba="0.15 0.35 0.85 1"/></material>
  <material name="right_red"><color rgba="0.85 0.2 0.15 1"/></material>
  <material name="foot_black"><color rgba="0.1 0.1 0.1 1"/></material>

  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.24" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="1.33" ixy="0" ixz="0" iyy="1.33" iyz="0" izz="0.10"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.3125" rpy="0 0 0"/>
      <geometry><box size="0.06 0.22 0.625"/></geometry>
      <material name="torso_grey"/>
    </visual>
  </link>

  <!-- left leg -->
  <joint name="left_hip" type="revolute">
    <parent link="torso"/>
    <child link="left_femur"/>
    <origin xyz="0 0.13 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="150" velocity="20"/>
  </joint>
  <link name="left_femur">
    <inertial>
      <origin xyz="0 0 -0.11" rpy="0 0 0"/>
      <mass value="6.8"/>
      <inertia ixx="0.47" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0.02"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.4"/></geometry>
      <material name="left_blue"/>
    </visual>
  </link>
  <joint name="left_knee" type="revolute">
    <parent link="left_femur"/>
    <child link="left_tibia"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="1.5" effort="150" velocity="20"/>
  </joint>
  <link name="left_tibia">
    <inertial>
      <origin xyz="0 0 -0.24" rpy="0 0 0"/>
      <mass value="3.2"/>
      <inertia ixx="0.20" ixy="0" ixz="0" iyy="0.20" iyz="0" izz="0.01"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.022" length="0.4"/></geometry>
      <material name="left_blue"/>
    </visual>
  </link>
  <joint name="left_ankle" type="fixed">
    <parent link="left_tibia"/>
    <child link="left_foot"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
  </joint>
  <link name="left_foot">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.03"/></geometry>
      <material name="foot_black"/>
    </visual>
  </link>

  <!-- right leg -->
  <joint name="right_hip" type="revolute">
    <parent link="torso"/>
    <child link="right_femur"/>
    <origin xyz="0 -0.13 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="150" velocity="20"/>
  </joint>
  <link name="right_femur">
    <inertial>
      <origin xyz="0 0 -0.11" rpy="0 0 0"/>
      <mass value="6.8"/>
      <inertia ixx="0.47" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0.02"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.4"/></geometry>
      <material name="right_red"/>
    </visual>
  </link>
  <joint name="right_knee" type="revolute">
    <parent link="right_femur"/>
    <child link="right_tibia"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="1.5" effort="150" velocity="20"/>
  </joint>
  <link name="right_tibia">
    <inertial>
      <origin xyz="0 0 -0.24" rpy="0 0 0"/>
      <mass value="3.2"/>
      <inertia ixx="0.20" ixy="0" ixz="0" iyy="0.20" iyz="0" izz="0.01"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.022" length="0.4"/></geometry>
      <material name="right_red"/>
    </visual>
  </link>
  <joint name="right_ankle" type="fixed">
    <parent link="right_tibia"/>
    <child link="right_foot"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
  </joint>
  <link name="right_foot">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.03"/></geometry>
      <material name="foot_black"/>
    </visual>
  </link>
</robot>
