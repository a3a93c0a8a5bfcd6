<?xml version="1.0"?>
<!--
  PUMA 560, six revolute joints, with the "consensus" kinematic and inertial parameters of
  P. Corke and B. Armstrong-Helouvry, "A search for consensus among model parameters
  reported for the PUMA 560 robot", Proc. IEEE ICRA 1994, pp. 1608-1613, as tabulated in
  the Robotics Toolbox (mdl_puma560.m; roboticstoolbox-python models/DH/Puma560.py):

    link  d (m)    a (m)    alpha    m (kg)  r = c.o.m. in DH frame i (m)   I about c.o.m. (Ixx Iyy Izz, kg m^2)
    1     0        0        +pi/2    0       (0, 0, 0)                      (0, 0.35, 0)
    2     0        0.4318   0        17.4    (-0.3638, 0.006, 0.2275)       (0.13, 0.524, 0.539)
    3     0.15005  0.0203   -pi/2    4.8     (-0.0203, -0.0141, 0.070)      (0.066, 0.086, 0.0125)
    4     0.4318   0        +pi/2    0.82    (0, 0.019, 0)                  (1.8e-3, 1.3e-3, 1.8e-3)
    5     0        0        -pi/2    0.34    (0, 0, 0)                      (0.3e-3, 0.4e-3, 0.3e-3)
    6     0        0        0        0.09    (0, 0, 0.032)                  (0.15e-3, 0.15e-3, 0.04e-3)

  Joint limits: Wang and Chen, IEEE Trans. RA 7(4), 1991 (as in the toolbox). Not modelled:
  the motor (armature) inertias Jm, gear ratios and friction of the table (URDF has no place
  for them), and the toolbox-python pedestal height (d1 = 0 here, as in mdl_puma560.m; a
  shift along joint 1's vertical axis, which does not change the dynamics).

  From standard DH to URDF: link_i's frame is DH frame i-1 turned by q_i about its z axis.
  Joint i+1's origin is link i's DH transform Tz(d_i) Tx(a_i) Rx(alpha_i): xyz = (a_i, 0, d_i),
  rpy = (alpha_i, 0, 0). Link i's inertial is placed by the same transform:
  xyz = (a_i, 0, d_i) + Rx(alpha_i) r_i, rpy = (alpha_i, 0, 0), inertia = the table's.
  The fixed joint to tool0 is DH frame 6 (identity here); tool0 is a massless frame.
  Checked against Pinocchio: tests/reference/pinocchio_check.py.
-->
<robot name="puma560">
  <link name="base_link"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.792526803191" upper="2.792526803191" effort="100" velocity="5"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.35" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.919862177194" upper="1.919862177194" effort="100" velocity="5"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.068 0.006 0.2275" rpy="0 0 0"/>
      <mass value="17.4"/>
      <inertia ixx="0.13" ixy="0" ixz="0" iyy="0.524" iyz="0" izz="0.539"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.356194490192" upper="2.356194490192" effort="100" velocity="5"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0.07 0.16415" rpy="-1.5707963267948966 0 0"/>
      <mass value="4.8"/>
      <inertia ixx="0.066" ixy="0" ixz="0" iyy="0.086" iyz="0" izz="0.0125"/>
    </inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0203 0 0.15005" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.642575810305" upper="4.642575810305" effort="100" velocity="5"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.4508" rpy="1.5707963267948966 0 0"/>
      <mass value="0.82"/>
      <inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.0013" iyz="0" izz="0.0018"/>
    </inertial>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.4318" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.745329251994" upper="1.745329251994" effort="100" velocity="5"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
      <mass value="0.34"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.642575810305" upper="4.642575810305" effort="100" velocity="5"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.00015" ixy="0" ixz="0" iyy="0.00015" iyz="0" izz="4e-05"/>
    </inertial>
  </link>
  <joint name="flange" type="fixed">
    <parent link="link6"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
