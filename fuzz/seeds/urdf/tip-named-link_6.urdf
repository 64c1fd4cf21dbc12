<?xml version="1.0"?>
<!--
  ABB IRB 2400 (/10 and /16 share this geometry), kinematic chain only.
  Source: github.com/ros-industrial/abb, abb_irb2400_support/urdf/irb2400_macro.xacro (index commit 04df6ec).
  Values copied unchanged (already in radians). effort="0" as in the source. No acceleration limits in the source.
  OPW parameters (verified, see README.md): a1=0.100 a2=-0.135 b=0 c1=0.615 c2=0.705 c3=0.755 c4=0.085,
  offsets [0,0,-pi/2,0,0,0], sign corrections all +1.
-->
<robot name="abb_irb2400">
  <link name="base_link"/>
  <link name="link_1"/>
  <link name="link_2"/>
  <link name="link_3"/>
  <link name="link_4"/>
  <link name="link_5"/>
  <link name="link_6"/>
  <link name="base"/>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-3.1416" upper="3.1416" velocity="2.618" effort="0.0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.1 0 0.615" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-1.7453" upper="1.9199" velocity="2.618" effort="0.0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.705" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-1.0472" upper="1.1345" velocity="2.618" effort="0.0"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0.258 0 0.135" rpy="0 0 0"/>
    <axis xyz="1.0 0 0"/>
    <limit lower="-3.49" upper="3.49" velocity="6.2832" effort="0.0"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.497 0 0" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="6.2832" effort="0.0"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0.085 0 0" rpy="0 0 0"/>
    <axis xyz="1.0 0 0"/>
    <limit lower="-6.9813" upper="6.9813" velocity="7.854" effort="0.0"/>
  </joint>
  <joint name="base_link-base" type="fixed">
    <parent link="base_link"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
