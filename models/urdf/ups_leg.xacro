<?xml version="1.0"?>
<!--
  One actuated UPS leg, and the recursion that places m of them.

  Leg i starts at B_i = rb (cos a_i, sin a_i, 0), a_i = base_angle + (i-1) 360/m,
  and ends on the platform at r_i = rp (cos b_i, sin b_i, 0) in the platform
  frame, b_i = platform_angle + (i-1) 360/m.  Even-numbered legs add
  base_stagger to a_i and platform_stagger to b_i (both 0 by default: evenly
  spaced points); a stagger pairs the points, as on a Gough-Stewart platform.  The U is leg<i>_u1 (about the
  radial axis) then leg<i>_u2; at zero the leg points along +z.  The prismatic
  joint's value is the leg length.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="ups_leg" params="i">
    <xacro:property name="a" value="${radians(float($(arg base_angle)) + (i - 1) * 360.0 / m + (float($(arg base_stagger)) if i % 2 == 0 else 0.0))}"/>
    <xacro:property name="b" value="${radians(float($(arg platform_angle)) + (i - 1) * 360.0 / m + (float($(arg platform_stagger)) if i % 2 == 0 else 0.0))}"/>
    <xacro:property name="u_lim" value="${radians(float($(arg u_limit)))}"/>
    <xacro:property name="h_len" value="${float($(arg housing_length))}"/>
    <xacro:property name="r_len" value="${float($(arg rod_length))}"/>

    <joint name="leg${i}_u1" type="revolute">
      <parent link="base_link"/>
      <child link="leg${i}_cross"/>
      <origin xyz="${rb * cos(a)} ${rb * sin(a)} 0" rpy="0 0 ${a}"/>
      <axis xyz="1 0 0"/>
      <limit lower="${-u_lim}" upper="${u_lim}" effort="500" velocity="2"/>
    </joint>
    <link name="leg${i}_cross">
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <geometry><sphere radius="${1.3 * leg_r}"/></geometry>
        <material name="housing_dark"/>
      </visual>
      <xacro:sphere_inertial mass="${rho * 4 / 3 * pi * (1.3 * leg_r)**3}" radius="${1.3 * leg_r}"/>
    </link>
    <joint name="leg${i}_u2" type="revolute">
      <parent link="leg${i}_cross"/>
      <child link="leg${i}_housing"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
      <limit lower="${-u_lim}" upper="${u_lim}" effort="500" velocity="2"/>
    </joint>
    <link name="leg${i}_housing">
      <visual>
        <origin xyz="0 0 ${h_len / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${leg_r}" length="${h_len}"/></geometry>
        <material name="housing_dark"/>
      </visual>
      <xacro:cylinder_inertial mass="${rho * pi * leg_r**2 * h_len}" radius="${leg_r}" length="${h_len}" z="${h_len / 2}"/>
    </link>
    <joint name="leg${i}_prismatic" type="prismatic">
      <parent link="leg${i}_housing"/>
      <child link="leg${i}_rod"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit lower="$(arg leg_min)" upper="$(arg leg_max)" effort="$(arg actuator_effort)" velocity="0.5"/>
    </joint>
    <link name="leg${i}_rod">
      <visual>
        <origin xyz="0 0 ${-r_len / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${0.6 * leg_r}" length="${r_len}"/></geometry>
        <material name="rod_steel"/>
      </visual>
      <xacro:cylinder_inertial mass="${rho * pi * (0.6 * leg_r)**2 * r_len}" radius="${0.6 * leg_r}" length="${r_len}" z="${-r_len / 2}"/>
    </link>
    <joint name="leg${i}_tip" type="fixed">
      <parent link="leg${i}_rod"/>
      <child link="closing_leg${i}_1"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </joint>
    <link name="closing_leg${i}_1"/>
    <joint name="leg${i}_socket" type="fixed">
      <parent link="platform"/>
      <child link="closing_leg${i}_2"/>
      <origin xyz="${rp * cos(b)} ${rp * sin(b)} 0" rpy="0 0 0"/>
    </joint>
    <link name="closing_leg${i}_2">
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <geometry><sphere radius="${1.2 * leg_r}"/></geometry>
        <material name="rod_steel"/>
      </visual>
    </link>
    <transmission name="leg${i}_transmission">
      <type>transmission_interface/SimpleTransmission</type>
      <joint name="leg${i}_prismatic">
        <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      </joint>
      <actuator name="leg${i}_actuator">
        <mechanicalReduction>1</mechanicalReduction>
      </actuator>
    </transmission>
  </xacro:macro>

  <xacro:macro name="ups_legs" params="i">
    <xacro:if value="${i &lt;= m}">
      <xacro:ups_leg i="${i}"/>
      <xacro:ups_legs i="${i + 1}"/>
    </xacro:if>
  </xacro:macro>
</robot>
