<?xml version="1.0"?>
<!--
  A 6-joint test arm with everything the loader must get right and the PUMA does not have:
  revolute, continuous and prismatic joints about skewed non-unit axes, origins with all three
  rpy angles, inertials with their own rpy and full inertia tensors, a fixed mount under the
  first joint, a fixed link in the middle of the chain and a fixed side link (a camera).
  Numbers are arbitrary (random, rounded to 4 digits). Reference values from Pinocchio:
  tests/reference/pinocchio_check.py.
-->
<robot name="skewed6">
  <link name="world"/>
  <joint name="mount" type="fixed"><parent link="world"/><child link="base"/>
    <origin xyz="0.05 -0.02 0.4" rpy="0.1 -0.05 0.3"/></joint>
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0.1967 0.211 0.0425" rpy="-0.7151 -1.4986 0.4885"/><axis xyz="-0.119 1.0389 -0.5074"/><limit lower="-0.5" upper="0.5" effort="50" velocity="1"/></joint>
  <link name="l1"><inertial><origin xyz="0.061 -0.0469 0.0607" rpy="0.3714 0.6886 -0.3288"/><mass value="0.826"/><inertia ixx="0.05453" ixy="0.01491" ixz="0.02162" iyy="0.02987" iyz="0.01125" izz="0.04084"/></inertial></link>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.2001 0.2024 0.0226" rpy="-1.2187 -0.9085 0.4048"/><axis xyz="-0.8353 1.8055 0.3543"/><limit lower="-0.5" upper="0.5" effort="50" velocity="1"/></joint>
  <link name="l2"><inertial><origin xyz="0.0953 -0.0943 -0.0277" rpy="0.2035 -0.3914 0.1783"/><mass value="0.8139"/><inertia ixx="0.0413" ixy="-0.01086" ixz="-0.00882" iyy="0.07683" iyz="0.02369" izz="0.04454"/></inertial></link>
  <joint name="camera_mount" type="fixed"><parent link="l2"/><child link="camera"/>
    <origin xyz="0.076 0.0051 -0.0766" rpy="0.3255 -0.3754 -0.6076"/></joint>
  <link name="camera"><inertial><origin xyz="0.0809 0.0241 -0.0388" rpy="-0.2452 -0.2217 -0.7463"/><mass value="3.9996"/><inertia ixx="0.05446" ixy="0.0102" ixz="0.035" iyy="0.08569" iyz="0.01398" izz="0.07415"/></inertial></link>
  <joint name="j3" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="-0.1731 0.0114 0.1732" rpy="-0.3067 1.4429 -0.7641"/><axis xyz="1.917 1.569 0.6809"/></joint>
  <link name="l3"><inertial><origin xyz="0.0493 -0.0468 -0.0025" rpy="0.5681 -0.6557 -0.9563"/><mass value="0.9322"/><inertia ixx="0.06228" ixy="0.01677" ixz="-0.00836" iyy="0.03421" iyz="0.01143" izz="0.05552"/></inertial></link>
  <joint name="spacer_joint" type="fixed"><parent link="l3"/><child link="spacer"/>
    <origin xyz="0.0768 0.0083 -0.0231" rpy="-0.0969 0.8552 -0.4905"/></joint>
  <link name="spacer"><inertial><origin xyz="0.0609 -0.0353 0.0318" rpy="0.9415 0.8462 -0.2479"/><mass value="2.6106"/><inertia ixx="0.04631" ixy="0.0014" ixz="-0.0058" iyy="0.02879" iyz="0.01445" izz="0.04893"/></inertial></link>
  <joint name="j4" type="revolute"><parent link="spacer"/><child link="l4"/>
    <origin xyz="-0.0399 -0.0009 0.044" rpy="0.8803 1.3098 -0.6276"/><axis xyz="-1.9752 -0.2026 -1.7716"/><limit lower="-0.5" upper="0.5" effort="50" velocity="1"/></joint>
  <link name="l4"><inertial><origin xyz="0.0895 0.0227 -0.0156" rpy="0.5646 0.627 -0.0166"/><mass value="2.1411"/><inertia ixx="0.09137" ixy="-0.04968" ixz="-0.02666" iyy="0.06144" iyz="0.00046" izz="0.08577"/></inertial></link>
  <joint name="j5" type="prismatic"><parent link="l4"/><child link="l5"/>
    <origin xyz="-0.1499 -0.019 -0.1275" rpy="0.3768 0.3197 -1.0672"/><axis xyz="0.512 -1.6107 -1.5783"/><limit lower="-0.5" upper="0.5" effort="50" velocity="1"/></joint>
  <link name="l5"><inertial><origin xyz="0.0823 0.0815 0.0787" rpy="-0.096 0.3876 0.5827"/><mass value="0.9798"/><inertia ixx="0.04916" ixy="-0.02204" ixz="0.01778" iyy="0.05142" iyz="-0.01359" izz="0.06769"/></inertial></link>
  <joint name="j6" type="revolute"><parent link="l5"/><child link="l6"/>
    <origin xyz="0.2717 0.2544 0.0204" rpy="0.8355 -0.1588 -0.6708"/><axis xyz="0.8499 -1.7453 1.2008"/><limit lower="-0.5" upper="0.5" effort="50" velocity="1"/></joint>
  <link name="l6"><inertial><origin xyz="-0.0936 -0.0829 0.0633" rpy="0.2771 0.071 -0.9346"/><mass value="1.1065"/><inertia ixx="0.09482" ixy="-0.05959" ixz="0.06773" iyy="0.076" iyz="-0.0499" izz="0.08406"/></inertial></link>
</robot>
