<?xml version="1.0"?>
<!-- A Jackal-sized differential drive (Clearpath Jackal, the BARN challenge's robot):
     a 0.508 x 0.430 m chassis, wheel radius 0.098 m, track 0.37 m, 17.0 kg,
     2.0 m/s at most (each wheel 2.0 / 0.098 = 20.408 rad/s).

     The real Jackal is a four-wheel skid steer. Here two driven wheels on one
     axle under the centre and two frictionless ball casters carry it instead:
     a skid steer turns by scrubbing its tyres sideways, so its yaw rate is not
     (v_r - v_l) / track but depends on tyre slip (ROS's diff_drive_controller
     corrects the Jackal's with a wheel_separation_multiplier of 1.5), while two
     wheels and casters follow the unicycle model the controller and the
     prediction assume. The outline, mass, speed and wheel size are the Jackal's,
     and the outline is what BARN's gaps test.

     The wheel joints state no <limit effort>: the motors are sized from the mass
     (rna_bullet/robot_model.py: torque = m * 4 m/s^2 * r = 6.66 N*m each, twice
     what 4 m/s^2 needs, which is the acceleration limit the controller gets).
     The casters stop 2 mm above the ground, so the wheels carry the weight (on
     four points touching at once the solver gives most of it to the casters and
     the wheels slip). Each wheel's collision cylinder is 0.01 m wide (the visual one
     0.04 m): a wide cylinder touches the ground at a point that wanders across its
     width as the robot rocks, so the track, and with it the point it turns about,
     moved: turning on the spot the base drifted by up to 38 mm (at 180 degrees, 2 rad/s),
     8 mm with the narrow one. <pybullet cylinders="implicit"/> asks for true cylinders:
     PyBullet's default turns a URDF cylinder into a faceted hull, over whose
     facets a 17 kg robot hops and veers by several degrees at 2 m/s.
     Inertias are the solid-body formulas for each shape. -->
<robot name="rna_jackal">
  <pybullet cylinders="implicit"/>
  <material name="body"><color rgba="0.95 0.75 0.10 1"/></material>
  <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="caster"><color rgba="0.7 0.7 0.7 1"/></material>

  <!-- The base frame sits on the wheel axle, 0.098 m above the ground; the chassis spans
       0.05 to 0.21 m above the ground. -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <mass value="15.6"/>
      <!-- solid box 0.508 x 0.430 x 0.16: Ixx = m(y^2 + z^2)/12, Iyy = m(x^2 + z^2)/12, Izz = m(x^2 + y^2)/12 -->
      <inertia ixx="0.273650" ixy="0" ixz="0" iyy="0.368763" iyz="0" izz="0.575853"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <geometry><box size="0.508 0.430 0.16"/></geometry>
      <material name="body"/>
    </visual>
    <visual>
      <!-- a nose to show the heading -->
      <origin xyz="0.20 0 0.115" rpy="0 0 0"/>
      <geometry><box size="0.08 0.06 0.01"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <geometry><box size="0.508 0.430 0.16"/></geometry>
    </collision>
  </link>

  <link name="left_wheel">
    <contact><lateral_friction value="1.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <mass value="0.6"/>
      <!-- solid cylinder r = 0.098, w = 0.04 about its axle (local z) -->
      <inertia ixx="0.0015206" ixy="0" ixz="0" iyy="0.0015206" iyz="0" izz="0.0028812"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.098" length="0.04"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.098" length="0.01"/></geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.185 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit velocity="20.408163265306122"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="right_wheel">
    <contact><lateral_friction value="1.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0015206" ixy="0" ixz="0" iyy="0.0015206" iyz="0" izz="0.0028812"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.098" length="0.04"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.098" length="0.01"/></geometry>
    </collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.185 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit velocity="20.408163265306122"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="front_caster">
    <contact><lateral_friction value="0.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial>
      <mass value="0.1"/>
      <!-- solid sphere r = 0.03: I = 2 m r^2 / 5 -->
      <inertia ixx="0.000036" ixy="0" ixz="0" iyy="0.000036" iyz="0" izz="0.000036"/>
    </inertial>
    <visual><geometry><sphere radius="0.03"/></geometry><material name="caster"/></visual>
    <collision><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <joint name="front_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="front_caster"/>
    <origin xyz="0.20 0 -0.066" rpy="0 0 0"/>
  </joint>

  <link name="rear_caster">
    <contact><lateral_friction value="0.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial>
      <mass value="0.1"/>
      <inertia ixx="0.000036" ixy="0" ixz="0" iyy="0.000036" iyz="0" izz="0.000036"/>
    </inertial>
    <visual><geometry><sphere radius="0.03"/></geometry><material name="caster"/></visual>
    <collision><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <joint name="rear_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="rear_caster"/>
    <origin xyz="-0.20 0 -0.066" rpy="0 0 0"/>
  </joint>
</robot>
