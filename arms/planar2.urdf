<?xml version="1.0"?>
<!--
  The paper's two-link planar arm (../shared/reference/planar2.md), the
  arm of the planar skills; the same arm as core::PlanarTwoLinkArm and
  core::planar_two_link_chain(PlanarTwoLinkParameters{}).

  Frames: base_link is the world: y horizontal, z up; the arm moves in the
  y-z plane and both joint axes point along +x. Each link's frame is its
  joint's frame turned by q, with the link along its +y axis: q1 is link 1's
  angle from +y, positive toward +z (right-handed about +x), q2 is link 2's
  angle relative to link 1. q = (0, 0) is the straight arm along +y.
  Gravity is (0, 0, -9.81) m/s^2 in base_link (the reader's convention).

  Links are thin rods: the COM at mid-link, the moment of inertia about the
  COM m l^2 / 12 about every axis normal to the rod (ixx, the joint axis, is
  the one the planar motion feels), none about the rod's own axis (iyy).
  Joints are continuous, as in the planar skills (angles wrap); effort 40
  N m is the paper's torque bound |tau| <= 40 N m; the paper gives no
  velocity limit, and velocity="0" reads as none.
-->
<robot name="planar2">
  <!-- The world frame; the ground carries no dynamics. -->
  <link name="base_link"/>

  <joint name="shoulder" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="40" velocity="0"/>
  </joint>

  <!-- Link 1: l1 = 0.5 m, m1 = 3 kg, COM lc1 = 0.25 m, I1 = 3 * 0.5^2 / 12 = 0.0625 kg m^2. -->
  <link name="link1">
    <inertial>
      <origin xyz="0 0.25 0" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.0625" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.0625"/>
    </inertial>
  </link>

  <joint name="elbow" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.5 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="40" velocity="0"/>
  </joint>

  <!-- Link 2: l2 = 0.5 m, m2 = 2 kg, COM lc2 = 0.25 m, I2 = 2 * 0.5^2 / 12 = 1/24 kg m^2. -->
  <link name="link2">
    <inertial>
      <origin xyz="0 0.25 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.041666666666666667" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.041666666666666667"/>
    </inertial>
  </link>

  <!-- The tool point: the tip of link 2, whose (y, z) the planar skills track. -->
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0 0.5 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
