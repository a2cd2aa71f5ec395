<?xml version="1.0"?>
<!-- A planar chain from one YAML of per-link parameters (robots/<robot>.yaml). -->
<robot name="$(arg robot)" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="robot" default="acrobot"/>
  <xacro:include filename="planar_chain.xacro"/>
  <xacro:property name="params" value="${xacro.load_yaml('$(arg robot).yaml')}"/>
  <xacro:planar_chain links="${params['links']}"/>
  <xacro:standing_options standing="${params['standing']}"/>
</robot>
