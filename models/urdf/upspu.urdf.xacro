<?xml version="1.0"?>
<!--
  The nUPS-(passive) family of parallel manipulators.

  m actuated UPS legs join a fixed base to a moving platform; a central
  passive leg (joint code PU, PS, PPPU or PPPS) gives the platform its
  degrees of freedom.  Every argument below is a plain number or a known code;
  upspu_pin checks them before xacro sees them.

  Conventions read by upspu_pin (and by anyone loading these files):
  * passive joints are named passive_<axis> and form one serial chain from
    base_link to the link "platform"; the platform's rotation is the product
    of the passive rotations in chain order (PU: Q = Rx(theta2) Ry(theta3));
  * leg i is leg<i>_u1, leg<i>_u2 (revolute, the U), leg<i>_prismatic
    (actuated, marked with a <transmission>; its value is the leg length, the
    distance from the U centre to the S centre [m]);
  * each S is a loop closure between the frames closing_leg<i>_1 (the leg's
    tip) and closing_leg<i>_2 (on the platform), in the onshape-to-robot
    convention.  A loader closes it with a 3-D point anchor constraint.
  Units: SI (m, rad, kg).  Angles given as arguments are in degrees.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="ups_family">
  <xacro:arg name="m" default="3"/>
  <xacro:arg name="passive" default="PU"/>
  <xacro:arg name="rb" default="0.16"/>
  <xacro:arg name="rp" default="0.07"/>
  <xacro:arg name="base_angle" default="30"/>
  <xacro:arg name="platform_angle" default="90"/>
  <xacro:arg name="base_stagger" default="0"/>
  <xacro:arg name="platform_stagger" default="0"/>
  <xacro:arg name="leg_min" default="0.15"/>
  <xacro:arg name="leg_max" default="1.45"/>
  <xacro:arg name="u_limit" default="80"/>
  <xacro:arg name="tilt_limit" default="60"/>
  <xacro:arg name="z_min" default="0.1"/>
  <xacro:arg name="z_max" default="1.5"/>
  <xacro:arg name="lateral_limit" default="0.3"/>
  <xacro:arg name="leg_radius" default="0.016"/>
  <xacro:arg name="housing_length" default="0.42"/>
  <xacro:arg name="rod_length" default="0.42"/>
  <xacro:arg name="density" default="2700"/>
  <xacro:arg name="actuator_effort" default="2000"/>

  <xacro:include filename="common.xacro"/>
  <xacro:include filename="passive_leg.xacro"/>
  <xacro:include filename="ups_leg.xacro"/>

  <xacro:property name="m" value="${int($(arg m))}"/>
  <xacro:property name="rb" value="${float($(arg rb))}"/>
  <xacro:property name="rp" value="${float($(arg rp))}"/>
  <xacro:property name="rho" value="${float($(arg density))}"/>
  <xacro:property name="leg_r" value="${float($(arg leg_radius))}"/>
  <xacro:property name="disc_t" value="0.02"/>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 ${-disc_t / 2}" rpy="0 0 0"/>
      <geometry><cylinder radius="${rb + 0.03}" length="${disc_t}"/></geometry>
      <material name="base_grey"/>
    </visual>
    <xacro:cylinder_inertial mass="${rho * pi * (rb + 0.03)**2 * disc_t}" radius="${rb + 0.03}" length="${disc_t}" z="${-disc_t / 2}"/>
  </link>

  <xacro:passive_chain joints="${passive_codes['$(arg passive)']}" parent="base_link"/>

  <link name="platform">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="${rp + 0.02}" length="${disc_t}"/></geometry>
      <material name="platform_blue"/>
    </visual>
    <xacro:cylinder_inertial mass="${rho * pi * (rp + 0.02)**2 * disc_t}" radius="${rp + 0.02}" length="${disc_t}" z="0"/>
  </link>

  <xacro:ups_legs i="1"/>
</robot>
