<?xml version="1.0"?>
<!--
  The central passive leg: a serial chain of prismatic (px, py, pz) and
  revolute (rx, ry, rz) joints from base_link to the platform, all with zero
  offsets, so that the platform centre is at (x, y, z) and its rotation is the
  product of the passive rotations in chain order.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="passive_chain" params="joints parent">
    <xacro:if value="${len(joints) > 0}">
      <xacro:property name="code" value="${joints[0]}"/>
      <xacro:property name="child" value="${'platform' if len(joints) == 1 else 'passive_link_' + code}"/>
      <xacro:property name="axis" value="${dict(x='1 0 0', y='0 1 0', z='0 0 1')[code[1]]}"/>
      <joint name="passive_${code}" type="${'prismatic' if code[0] == 'p' else 'revolute'}">
        <parent link="${parent}"/>
        <child link="${child}"/>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <axis xyz="${axis}"/>
        <xacro:if value="${code == 'pz'}">
          <limit lower="$(arg z_min)" upper="$(arg z_max)" effort="5000" velocity="1"/>
        </xacro:if>
        <xacro:if value="${code in ('px', 'py')}">
          <limit lower="${-float($(arg lateral_limit))}" upper="$(arg lateral_limit)" effort="5000" velocity="1"/>
        </xacro:if>
        <xacro:if value="${code[0] == 'r'}">
          <limit lower="${-radians(float($(arg tilt_limit)))}" upper="${radians(float($(arg tilt_limit)))}" effort="500" velocity="2"/>
        </xacro:if>
      </joint>
      <xacro:unless value="${len(joints) == 1}">
        <link name="${child}">
          <xacro:if value="${code == 'pz'}">
            <!-- The passive column: a rod hanging from the universal joint. -->
            <visual>
              <origin xyz="0 0 ${-float($(arg z_min)) / 2 - 0.25}" rpy="0 0 0"/>
              <geometry><cylinder radius="${1.4 * leg_r}" length="${float($(arg z_min)) + 0.5}"/></geometry>
              <material name="passive_orange"/>
            </visual>
            <xacro:cylinder_inertial mass="${rho * pi * (1.4 * leg_r)**2 * (float($(arg z_min)) + 0.5)}"
                                     radius="${1.4 * leg_r}" length="${float($(arg z_min)) + 0.5}"
                                     z="${-float($(arg z_min)) / 2 - 0.25}"/>
          </xacro:if>
          <xacro:unless value="${code == 'pz'}">
            <visual>
              <origin xyz="0 0 0" rpy="0 0 0"/>
              <geometry><sphere radius="${2 * leg_r}"/></geometry>
              <material name="passive_orange"/>
            </visual>
            <xacro:sphere_inertial mass="${rho * 4 / 3 * pi * (2 * leg_r)**3}" radius="${2 * leg_r}"/>
          </xacro:unless>
        </link>
      </xacro:unless>
      <xacro:passive_chain joints="${joints[1:]}" parent="${child}"/>
    </xacro:if>
  </xacro:macro>
</robot>
