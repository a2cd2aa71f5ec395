<?xml version="1.0"?>
<!--
  RABBIT standing with its legs together (thesis §3.3.1, Fig. 3.1): the two
  tibias and the two femurs as single links (masses and inertias doubled,
  torque limits of the two actuators added), torso on top. Parameters:
  rabbit.yaml (one file for this model and the 5-link walking model).
-->
<robot name="rabbit" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="planar_chain.xacro"/>
  <xacro:property name="p" value="${xacro.load_yaml('rabbit.yaml')}"/>
  <xacro:property name="tibia" value="${p['tibia']}"/>
  <xacro:property name="femur" value="${p['femur']}"/>
  <xacro:property name="torso" value="${p['torso']}"/>
  <xacro:planar_chain links="${[
    dict(name='tibias', length=tibia['length'], mass=2 * tibia['mass'],
         com=tibia['length'] - tibia['com_below_knee'], inertia=2 * tibia['inertia'],
         torque_limit=0.0, joint='pivot', radius=tibia['radius']),
    dict(name='femurs', length=femur['length'], mass=2 * femur['mass'],
         com=femur['length'] - femur['com_below_hip'], inertia=2 * femur['inertia'],
         torque_limit=2 * p['knee_torque_limit'], joint='knee', radius=femur['radius']),
    dict(name='torso', length=torso['length'], mass=torso['mass'],
         com=torso['com_above_hip'], inertia=torso['inertia'],
         torque_limit=2 * p['hip_torque_limit'], joint='hip', radius=torso['radius'])]}"/>
  <xacro:standing_options standing="${p['standing']}"/>
</robot>
