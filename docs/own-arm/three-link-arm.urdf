<?xml version="1.0"?>
<!--
  A small three-joint arm, as a user would describe their own: a base yaw
  joint about z, a shoulder pitch and an elbow pitch about y, a 0.40 m upper
  arm and a 0.35 m forearm, 7.7 kg moving. Nothing else in the project
  describes it; it shows what the arm reader (setup/urdf_arm.hpp) takes.

  Frames: base_link is the world, z up, gravity (0, 0, -9.81) m/s^2. Every
  link frame is its joint's frame turned by q; at q = 0 the arm points
  straight up (+z) and a positive shoulder or elbow angle leans it toward +x
  (right-handed about +y).

  The inertials were built from simple solids (aluminium tubes and housings,
  motors as solid cylinders, brackets as boxes), lumped about each link's
  COM with the parallel-axis theorem and rounded to 1e-6 kg m^2. Off-axis
  motors put the COMs a few millimetres off the link axis and give the
  tensors their products of inertia. URDF's ixy, ixz, iyz are the tensor's
  entries (-integral of x y dm etc.).
-->
<robot name="three_link_arm">
  <!-- The mounting plate: the world frame, massless (the ground carries no dynamics). -->
  <link name="base_link"/>

  <!-- Base yaw, 5 cm above the plate (the yaw bearing). -->
  <joint name="base_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="60" velocity="2.0"/>
  </joint>

  <!-- The turret, 4.0 kg: a 130 mm aluminium housing 150 mm tall (1.6 kg), the
       shoulder motor and gearbox beside the yaw axis (1.4 kg, 56 mm x 100 mm,
       at x = 30 mm, y = -15 mm), the shoulder bracket on top (1.0 kg). Its
       moments, about 0.01 kg m^2, are those of a 4 kg body some 15 cm across. -->
  <link name="turret">
    <inertial>
      <origin xyz="0.0105 -0.00525 0.096" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.011571" ixy="0.000409" ixz="0.000462"
               iyy="0.012852" iyz="-0.000231" izz="0.009471"/>
    </inertial>
  </link>

  <!-- Shoulder pitch, at the top of the turret. -->
  <joint name="shoulder" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="60" velocity="2.0"/>
  </joint>

  <!-- The upper arm, 2.5 kg, 0.40 m: a 60 x 3 mm aluminium tube (0.9 kg), its
       shoulder clamp (0.4 kg) and the elbow motor and gearbox near the far end
       (1.2 kg, 20 mm and 12 mm off the tube's axis), so the COM sits 0.25 m out
       and ~1 cm off the axis. About the pitch axes it is a 0.4 m rod of
       2.5 kg with a heavy end (0.052 kg m^2, against m l^2 / 12 = 0.033 for a
       uniform rod); about its own axis only the tube's and the motor's radii
       count (0.0019 kg m^2). -->
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.0096 0.00576 0.2528" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.052053" ixy="-0.00015" ixz="-0.002813"
               iyy="0.052263" iyz="-0.001688" izz="0.001855"/>
    </inertial>
  </link>

  <!-- Elbow pitch, at the end of the upper arm. -->
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" effort="30" velocity="2.5"/>
  </joint>

  <!-- The forearm, 1.2 kg, 0.35 m: a 44 x 3 mm aluminium tube (0.55 kg), the
       elbow clamp (0.35 kg) and a tool plate at the end (0.3 kg, 10 mm off the
       axis). The COM sits 0.167 m out; about the pitch axes 0.022 kg m^2. -->
  <link name="forearm">
    <inertial>
      <origin xyz="0.0025 0.001 0.16729" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.022087" ixy="-0.000009" ixz="-0.000518"
               iyy="0.022166" iyz="-0.000207" izz="0.000653"/>
    </inertial>
  </link>

  <!-- The tool point: the face of the tool plate, at the forearm's end. -->
  <joint name="tool_joint" type="fixed">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="0 0 0.35" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
