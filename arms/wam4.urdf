<?xml version="1.0"?>
<!--
  The 4-dof Barrett WAM (no wrist, blank outer link, no hand): the
  recommended model of ../shared/reference/wam4.md, section 1, the arm of
  the LASA skills; the same arm as core::wam4_parameters() with its default
  options (physical products of inertia, tool 0.35 m, no rotor inertia).

  Frames: base_link is DH frame 0, at the shoulder (the common point of the
  J1 and J2 axes) with z up; it is the world, and gravity is (0, 0, -9.81)
  m/s^2 in it. Link i's frame is DH frame i-1 turned by q_i about its z
  axis, so every joint turns about its own z; joint i+1's origin in link i
  is the rest of DH row i, Tz(d_i) Tx(a_i) Rx(alpha_i) (wam4.md section 3,
  Barrett manual Table 4), as xyz = (a_i, 0, d_i), rpy = (alpha_i, 0, 0).
  q = 0 is the arm straight up: elbow at (0, 0, 0.55), tool point at
  (0, 0, 0.90).

  Inertials (wam4.md section 4, Barrett AC-02, Sept 2008): Barrett gives each
  link's COM c_i and inertia about it in DH frame i. Here each <inertial>'s
  origin is DH frame i's pose in the link frame, (a_i, 0, d_i) + Rx(alpha_i)
  c_i with rpy = (alpha_i, 0, 0), so that its inertia holds Barrett's
  numbers on DH frame i's axes unchanged. The off-diagonal entries are the
  physical tensor's, the negatives of Barrett's printed Lxy, Lxz, Lyz
  (wam4.md section 5: Barrett prints products of inertia, +integral of x y
  dm; URDF wants the tensor's entries). Rotor inertia: URDF has no field for
  it; this is the paper's direct-drive arm (wam4.md section 6 has the
  reflected values, which core::Wam4Options can add).

  Limits: position, Barrett manual Table 6 (mechanical stops); effort, the
  continuous joint torque from the motor spec (wam4.md section 3, the LASA
  skills' torque bounds); Barrett publishes no joint velocity limit, and
  velocity="0" reads as none.
-->
<robot name="wam4">
  <!-- DH frame 0 at the shoulder; the mounting plate is 0.346 m below. -->
  <link name="base_link"/>

  <!-- J1, base yaw: about z0. -->
  <joint name="base_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_yaw_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="62.6" velocity="0"/>
  </joint>

  <!-- Link 1, the shoulder-yaw housing with motors M2-M4. In DH frame 1:
       c = (-0.00443422, 0.12189039, -0.00066489); printed Lxy = -0.00213041,
       Lxz = -0.00012485, Lyz = 0.00068555. -->
  <link name="shoulder_yaw_link">
    <inertial>
      <origin xyz="-0.00443422 -0.00066489 -0.12189039" rpy="-1.5707963267948966 0 0"/>
      <mass value="10.76768767"/>
      <inertia ixx="0.13488033" ixy="0.00213041" ixz="0.00012485"
               iyy="0.11328369" iyz="-0.00068555" izz="0.09046330"/>
    </inertial>
  </link>

  <!-- J2, shoulder pitch: DH row 1 (a 0, alpha -pi/2, d 0), then about z1. -->
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder_yaw_link"/>
    <child link="shoulder_pitch_link"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" effort="84.2" velocity="0"/>
  </joint>

  <!-- Link 2, the shoulder-pitch link. In DH frame 2:
       c = (-0.00236983, 0.03105614, 0.01542114); printed Lxy = 0.00027172,
       Lxz = 0.00002461, Lyz = -0.00181920. -->
  <link name="shoulder_pitch_link">
    <inertial>
      <origin xyz="-0.00236983 -0.01542114 0.03105614" rpy="1.5707963267948966 0 0"/>
      <mass value="3.87493756"/>
      <inertia ixx="0.02140958" ixy="-0.00027172" ixz="-0.00002461"
               iyy="0.01377875" iyz="0.00181920" izz="0.01558906"/>
    </inertial>
  </link>

  <!-- J3, shoulder roll (upper-arm twist): DH row 2 (a 0, alpha +pi/2, d 0), then about z2. -->
  <joint name="shoulder_roll" type="revolute">
    <parent link="shoulder_pitch_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="50.1" velocity="0"/>
  </joint>

  <!-- Link 3, the upper arm (0.55 m, 0.045 m jog at the elbow). In DH frame 3,
       which sits at (0.045, 0, 0.55) here: c = (-0.03825858, 0.20750770,
       0.00003309); printed Lxy = -0.00249612, Lxz = 0.00000738,
       Lyz = -0.00001767. -->
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="0.00674142 0.00003309 0.3424923" rpy="-1.5707963267948966 0 0"/>
      <mass value="1.80228141"/>
      <inertia ixx="0.05911077" ixy="0.00249612" ixz="-0.00000738"
               iyy="0.00324550" iyz="0.00001767" izz="0.05927043"/>
    </inertial>
  </link>

  <!-- J4, elbow: DH row 3 (a 0.045, alpha -pi/2, d 0.55), then about z3. -->
  <joint name="elbow" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0.045 0 0.55" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="3.1" effort="26.8" velocity="0"/>
  </joint>

  <!-- Link 4, the elbow and the blank outer link (4-dof arm). In DH frame 4,
       which sits at (-0.045, 0, 0) here: c = (0.01095471, -0.00002567,
       0.14053900); printed Lxy = 0.00000219, Lxz = -0.00160868,
       Lyz = 0.00000515. -->
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.03404529 -0.140539 -0.00002567" rpy="1.5707963267948966 0 0"/>
      <mass value="1.06513649"/>
      <inertia ixx="0.01848577" ixy="-0.00000219" ixz="0.00160868"
               iyy="0.01891658" iyz="-0.00000515" izz="0.00197517"/>
    </inertial>
  </link>

  <!-- The tool point: 0.35 m along z4 (Barrett manual and wiki; libbarrett's
       toolplate says 0.36), i.e. DH row 4 (a -0.045, alpha +pi/2, d 0) then
       Tz(0.35): (-0.045, 0, 0) + Rx(pi/2) (0, 0, 0.35). The tool frame has
       frame 4's orientation. -->
  <joint name="tool_joint" type="fixed">
    <parent link="forearm_link"/>
    <child link="tool"/>
    <origin xyz="-0.045 -0.35 0" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
