<?xml version="1.0"?>
<!-- Planar 2-DoF arm of Birrell, Abdulali & Iida (2022), §2.3 and Fig. 3A.
     Two revolute joints about z, segments l1 = l2 = 0.5 m along x, the arm in the plane z = 0.
     Where every number comes from: README.md in this folder. -->
<robot name="planar_2dof">

  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="hub_dark"><color rgba="0.12 0.12 0.14 1"/></material>
  <material name="link1_blue"><color rgba="0.16 0.45 0.80 1"/></material>
  <material name="link2_orange"><color rgba="0.95 0.55 0.15 1"/></material>
  <material name="ee_red"><color rgba="0.85 0.15 0.15 1"/></material>

  <!-- Fixed base: a cylinder just under the arm's plane (top face at z = -0.01 m). -->
  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.05"/></geometry>
      <material name="base_grey"/>
    </visual>
    <inertial>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <mass value="1.5268"/>
      <inertia ixx="0.0016922" ixy="0" ixz="0" iyy="0.0016922" iyz="0" izz="0.0027483"/>
    </inertial>
  </link>

  <!-- Segment 1: l1 = 0.5 m along x, a 0.5 x 0.04 x 0.02 m aluminium bar with a hub at joint1. -->
  <link name="link1">
    <visual>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.04 0.02"/></geometry>
      <material name="link1_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.03"/></geometry>
      <material name="hub_dark"/>
    </visual>
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.08"/>
      <inertia ixx="0.00018" ixy="0" ixz="0" iyy="0.022536" iyz="0" izz="0.022644"/>
    </inertial>
  </link>

  <!-- Segment 2: l2 = 0.5 m along x, same bar, hub at joint2. -->
  <link name="link2">
    <visual>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.04 0.02"/></geometry>
      <material name="link2_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.03"/></geometry>
      <material name="hub_dark"/>
    </visual>
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.08"/>
      <inertia ixx="0.00018" ixy="0" ixz="0" iyy="0.022536" iyz="0" izz="0.022644"/>
    </inertial>
  </link>

  <!-- End effector: the tip of segment 2, drawn as a small sphere. -->
  <link name="ee_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="ee_red"/>
    </visual>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0905"/>
      <inertia ixx="1.4476e-05" ixy="0" ixz="0" iyy="1.4476e-05" iyz="0" izz="1.4476e-05"/>
    </inertial>
  </link>

  <!-- Shoulder at the base origin. Limits ±π as in the paper (θ = π y, eq 11). -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="10" velocity="6.283185307179586"/>
  </joint>

  <!-- Elbow at the end of segment 1 (l1 = 0.5 m). -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="10" velocity="6.283185307179586"/>
  </joint>

  <!-- End-effector frame at the end of segment 2 (l2 = 0.5 m). -->
  <joint name="ee_joint" type="fixed">
    <parent link="link2"/>
    <child link="ee_link"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>

</robot>
