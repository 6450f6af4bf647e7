<?xml version="1.0"?>
<!-- rna_bullet's differential-drive robot: a 0.34 m base disc, two driven wheels
     (radius 0.05 m, track 0.26 m) on continuous joints, and two ball casters.
     The code reads wheel radius, track width, footprint, mass and limits from
     this file (rna_bullet/robot_model.py): each wheel motor gives at most 2 N·m
     and 40 rad/s (2 m/s at the rim). Masses are those of a small indoor robot
     (2.9 kg); inertias are the solid-body formulas for each shape. -->
<robot name="rna_diff_drive">
  <material name="body"><color rgba="0.15 0.45 0.85 1"/></material>
  <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="caster"><color rgba="0.7 0.7 0.7 1"/></material>

  <!-- The base frame sits on the wheel axle, 0.05 m above the ground. -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="2.5"/>
      <!-- solid cylinder r = 0.17, h = 0.10: Ixx = Iyy = m(3r^2 + h^2)/12, Izz = m r^2 / 2 -->
      <inertia ixx="0.020146" ixy="0" ixz="0" iyy="0.020146" iyz="0" izz="0.036125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.17" length="0.10"/></geometry>
      <material name="body"/>
    </visual>
    <visual>
      <!-- a nose to show the heading -->
      <origin xyz="0.12 0 0.075" rpy="0 0 0"/>
      <geometry><box size="0.06 0.04 0.01"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.17" length="0.10"/></geometry>
    </collision>
  </link>

  <link name="left_wheel">
    <contact><lateral_friction value="1.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <mass value="0.15"/>
      <!-- solid cylinder r = 0.05, w = 0.025 about its axle (local z) -->
      <inertia ixx="0.00010156" ixy="0" ixz="0" iyy="0.00010156" iyz="0" izz="0.0001875"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.05" length="0.025"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.05" length="0.025"/></geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.13 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="2.0" velocity="40.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="right_wheel">
    <contact><lateral_friction value="1.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.00010156" ixy="0" ixz="0" iyy="0.00010156" iyz="0" izz="0.0001875"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.05" length="0.025"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.05" length="0.025"/></geometry>
    </collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.13 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="2.0" velocity="40.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="front_caster">
    <contact><lateral_friction value="0.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial>
      <mass value="0.05"/>
      <!-- solid sphere r = 0.025: I = 2 m r^2 / 5 -->
      <inertia ixx="0.0000125" ixy="0" ixz="0" iyy="0.0000125" iyz="0" izz="0.0000125"/>
    </inertial>
    <visual><geometry><sphere radius="0.025"/></geometry><material name="caster"/></visual>
    <collision><geometry><sphere radius="0.025"/></geometry></collision>
  </link>
  <joint name="front_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="front_caster"/>
    <origin xyz="0.12 0 -0.025" rpy="0 0 0"/>
  </joint>

  <link name="rear_caster">
    <contact><lateral_friction value="0.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial>
      <mass value="0.05"/>
      <inertia ixx="0.0000125" ixy="0" ixz="0" iyy="0.0000125" iyz="0" izz="0.0000125"/>
    </inertial>
    <visual><geometry><sphere radius="0.025"/></geometry><material name="caster"/></visual>
    <collision><geometry><sphere radius="0.025"/></geometry></collision>
  </link>
  <joint name="rear_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="rear_caster"/>
    <origin xyz="-0.12 0 -0.025" rpy="0 0 0"/>
  </joint>
</robot>
