<?xml version="1.0"?>
<!--
  The planar two-link arm of the paper's simulation section (Section IV, eqs. 42-45):
  m1 = 10 kg and m2 = 5 kg as point masses at the ends of links of l1 = 0.7 m and
  l2 = 0.5 m (eq. 42 is the inertia of point masses: no rotational inertia).

  The arm moves in the vertical x-z plane: the links lie along x at q = 0 and both joints
  turn about -y, so q > 0 lifts a link against gravity along -z and G1 carries cos(q1)
  as in eq. 44. With gravity (0, 0, -9.8) its M, C and G are exactly rt_core::TwoLinkArm's
  (checked in tests/arm_urdf.rs); the URDF default gravity is (0, 0, -9.81).
-->
<robot name="paper-2link">
  <link name="base_link"/>
  <joint name="joint1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.7 0 0" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.7 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
