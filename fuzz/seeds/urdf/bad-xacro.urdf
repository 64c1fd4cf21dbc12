<?xml version="1.0"?>
<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(find my_robot_support)/urdf/macro.xacro"/>
  <xacro:my_robot prefix=""/>
</robot>
