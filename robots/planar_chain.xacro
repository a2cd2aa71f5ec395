<?xml version="1.0"?>
<!--
  Planar point-foot chain of n >= 2 links (gaitstop standing model, thesis Fig. 3.1).
  The root link "foot" is the contact point; joint "pivot" (unactuated) turns
  link 0 about it. Links stand along +z at zero configuration (upright); every
  joint turns about (0, -1, 0), so a positive angle turns +x towards +z.
  Each entry of `links` has: name, length, mass, com (distance of the centre of
  mass from the link's lower joint along the link), inertia (about the sagittal
  axis through the centre of mass), torque_limit (of the joint at the link's
  lower end; ignored for link 0), joint (the name of that joint; ignored for
  link 0) and radius (visual only).
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">

  <xacro:macro name="chain_link" params="links index parent">
    <xacro:property name="link" value="${links[index]}"/>
    <xacro:property name="below" value="${links[index - 1]['length'] if index > 0 else 0.0}"/>
    <xacro:if value="${index == 0}">
      <joint name="pivot" type="continuous">
        <parent link="${parent}"/>
        <child link="${link['name']}"/>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <axis xyz="0 -1 0"/>
      </joint>
    </xacro:if>
    <xacro:unless value="${index == 0}">
      <joint name="${link['joint']}" type="revolute">
        <parent link="${parent}"/>
        <child link="${link['name']}"/>
        <origin xyz="0 0 ${below}" rpy="0 0 0"/>
        <axis xyz="0 -1 0"/>
        <limit lower="${-pi}" upper="${pi}" effort="${link['torque_limit']}" velocity="30"/>
      </joint>
    </xacro:unless>
    <link name="${link['name']}">
      <inertial>
        <origin xyz="0 0 ${link['com']}" rpy="0 0 0"/>
        <mass value="${link['mass']}"/>
        <inertia ixx="${link['inertia']}" ixy="0" ixz="0" iyy="${link['inertia']}" iyz="0"
                 izz="${link['inertia']}"/>
      </inertial>
      <visual>
        <origin xyz="0 0 ${link['length'] / 2}" rpy="0 0 0"/>
        <geometry>
          <cylinder radius="${link['radius']}" length="${link['length']}"/>
        </geometry>
      </visual>
    </link>
    <xacro:if value="${index + 1 == len(links)}">
      <joint name="tip_joint" type="fixed">
        <parent link="${link['name']}"/>
        <child link="tip"/>
        <origin xyz="0 0 ${link['length']}" rpy="0 0 0"/>
      </joint>
      <link name="tip"/>
    </xacro:if>
    <xacro:unless value="${index + 1 == len(links)}">
      <xacro:chain_link links="${links}" index="${index + 1}" parent="${link['name']}"/>
    </xacro:unless>
  </xacro:macro>

  <xacro:macro name="planar_chain" params="links">
    <link name="foot"/>
    <xacro:chain_link links="${links}" index="0" parent="foot"/>
  </xacro:macro>

  <!-- The physical options a URDF does not hold, read by gaitstop.load_biped
       (other URDF readers ignore the element). -->
  <xacro:macro name="standing_options" params="standing">
    <gaitstop gravity="${standing['gravity']}"
              friction_coefficient="${standing['friction_coefficient']}"
              max_normal_force="${standing['max_normal_force']}"/>
  </xacro:macro>

</robot>
