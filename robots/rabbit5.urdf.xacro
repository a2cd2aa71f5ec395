<?xml version="1.0"?>
<!--
  The 5-link walking RABBIT (thesis §3.7.1, Fig. 3.4): torso with two legs
  (femur, tibia, point foot), rooted at the torso's hip point. Parameters:
  rabbit.yaml. At zero configuration the legs hang straight down.
-->
<robot name="rabbit5" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="planar_chain.xacro"/>
  <xacro:property name="p" value="${xacro.load_yaml('rabbit.yaml')}"/>
  <xacro:property name="tibia" value="${p['tibia']}"/>
  <xacro:property name="femur" value="${p['femur']}"/>
  <xacro:property name="torso" value="${p['torso']}"/>

  <xacro:macro name="inertial" params="mass z inertia">
    <inertial>
      <origin xyz="0 0 ${z}" rpy="0 0 0"/>
      <mass value="${mass}"/>
      <inertia ixx="${inertia}" ixy="0" ixz="0" iyy="${inertia}" iyz="0" izz="${inertia}"/>
    </inertial>
  </xacro:macro>

  <xacro:macro name="segment_visual" params="length radius direction">
    <visual>
      <origin xyz="0 0 ${direction * length / 2}" rpy="0 0 0"/>
      <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
    </visual>
  </xacro:macro>

  <link name="torso">
    <xacro:inertial mass="${torso['mass']}" z="${torso['com_above_hip']}" inertia="${torso['inertia']}"/>
    <xacro:segment_visual length="${torso['length']}" radius="${torso['radius']}" direction="1"/>
  </link>

  <xacro:macro name="leg" params="side">
    <joint name="${side}_hip" type="revolute">
      <parent link="torso"/>
      <child link="${side}_femur"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="0 -1 0"/>
      <limit lower="${-pi}" upper="${pi}" effort="${p['hip_torque_limit']}" velocity="30"/>
    </joint>
    <link name="${side}_femur">
      <xacro:inertial mass="${femur['mass']}" z="${-femur['com_below_hip']}" inertia="${femur['inertia']}"/>
      <xacro:segment_visual length="${femur['length']}" radius="${femur['radius']}" direction="-1"/>
    </link>
    <joint name="${side}_knee" type="revolute">
      <parent link="${side}_femur"/>
      <child link="${side}_tibia"/>
      <origin xyz="0 0 ${-femur['length']}" rpy="0 0 0"/>
      <axis xyz="0 -1 0"/>
      <limit lower="${-pi}" upper="${pi}" effort="${p['knee_torque_limit']}" velocity="30"/>
    </joint>
    <link name="${side}_tibia">
      <xacro:inertial mass="${tibia['mass']}" z="${-tibia['com_below_knee']}" inertia="${tibia['inertia']}"/>
      <xacro:segment_visual length="${tibia['length']}" radius="${tibia['radius']}" direction="-1"/>
    </link>
    <joint name="${side}_ankle" type="fixed">
      <parent link="${side}_tibia"/>
      <child link="${side}_foot"/>
      <origin xyz="0 0 ${-tibia['length']}" rpy="0 0 0"/>
    </joint>
    <link name="${side}_foot"/>
  </xacro:macro>

  <xacro:leg side="stance"/>
  <xacro:leg side="swing"/>
  <xacro:standing_options standing="${p['standing']}"/>
</robot>
