<?xml version="1.0"?>
<!-- Materials, inertia helpers and the passive joint codes of the family. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- Passive joint codes: the passive joints in chain order. -->
  <xacro:property name="passive_codes" value="${dict(
      PU=['pz', 'rx', 'ry'],
      PS=['pz', 'rx', 'ry', 'rz'],
      PPPU=['px', 'py', 'pz', 'rx', 'ry'],
      PPPS=['px', 'py', 'pz', 'rx', 'ry', 'rz'])}"/>

  <material name="base_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="platform_blue"><color rgba="0.20 0.40 0.75 1"/></material>
  <material name="housing_dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="rod_steel"><color rgba="0.80 0.80 0.82 1"/></material>
  <material name="passive_orange"><color rgba="0.90 0.55 0.15 1"/></material>

  <!-- Solid cylinder along the local z axis, centred at (0, 0, z). -->
  <xacro:macro name="cylinder_inertial" params="mass radius length z">
    <inertial>
      <origin xyz="0 0 ${z}" rpy="0 0 0"/>
      <mass value="${mass}"/>
      <inertia ixx="${mass * (3 * radius**2 + length**2) / 12}" ixy="0" ixz="0"
               iyy="${mass * (3 * radius**2 + length**2) / 12}" iyz="0"
               izz="${mass * radius**2 / 2}"/>
    </inertial>
  </xacro:macro>

  <!-- Small solid sphere, for the links of a joint cross. -->
  <xacro:macro name="sphere_inertial" params="mass radius">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="${mass}"/>
      <inertia ixx="${0.4 * mass * radius**2}" ixy="0" ixz="0"
               iyy="${0.4 * mass * radius**2}" iyz="0" izz="${0.4 * mass * radius**2}"/>
    </inertial>
  </xacro:macro>
</robot>
