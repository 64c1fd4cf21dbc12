<?xml version="1.0"?>
<!--
  DENSO VS-087, kinematic chain only (meshes, inertias, transmissions and gazebo tags removed).
  Source: github.com/DENSORobot/denso_robot_ros, pull request #10 head (Nishida-Lab fork),
          denso_robot_descriptions/vs087_description/vs087/vs087_original.urdf (commit d790810, 2018-09-22).
  Joint origins, axes, position and velocity limits are copied unchanged from that file.
  effort="1" is a placeholder in the source (no torque data).
  Acceleration limits (rad/s^2) from the same PR, denso_robot_moveit_config/vs087_moveit_config/config/vs087/joint_limits.yaml:
    joint_1 11.4043303983813, joint_2 9.70403064108847, joint_3 10.9706160792608,
    joint_4 11.8366484541003, joint_5 11.1404366154798, joint_6 14.0368105091644
  Added here (not in source): link "flange" fixed to J6 with identity transform (J6 frame = mechanical flange, z along tool axis).
  OPW parameters (verified, see README.md): a1=0.030 a2=-0.020 b=0 c1=0.395 c2=0.445 c3=0.430 c4=0.080, offsets 0, signs +1.
-->
<robot name="vs087">
  <link name="world"/>
  <link name="base_link"/>
  <link name="J1"/>
  <link name="J2"/>
  <link name="J3"/>
  <link name="J4"/>
  <link name="J5"/>
  <link name="J6"/>
  <link name="flange"/>
  <joint name="joint_w" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="joint_1" type="prismatic">
    <parent link="base_link"/>
    <child link="J1"/>
    <origin xyz="0 0 0.1975" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.96706" upper="2.96706" velocity="3.14159265358979" effort="1.0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="J1"/>
    <child link="J2"/>
    <origin xyz="0.03 0 0.1975" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-1.745329" upper="2.356194" velocity="2.87979326579064" effort="1.0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="J2"/>
    <child link="J3"/>
    <origin xyz="0 0 0.445" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-2.373648" upper="2.670354" velocity="3.45575191894877" effort="1.0"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="J3"/>
    <child link="J4"/>
    <origin xyz="-0.02 0 0.287" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-4.712389" upper="4.712389" velocity="4.31968989868597" effort="1.0"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="J4"/>
    <child link="J5"/>
    <origin xyz="0 0 0.143" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="4.31968989868597" effort="1.0"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="J5"/>
    <child link="J6"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-6.283185" upper="6.283185" velocity="6.91150383789755" effort="1.0"/>
  </joint>
  <!-- added: identity flange frame -->
  <joint name="joint_6-flange" type="fixed">
    <parent link="J6"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
