<?xml version="1.0"?>
<!-- The orange target sphere. Visual only (no collision shape, no mass): ivrkit.Sim places it on
     its trajectory p(t) at every step. -->
<robot name="target_sphere">
  <material name="orange"><color rgba="1 0.6 0.1 1"/></material>
  <link name="target">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual>
      <geometry><sphere radius="0.4"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
</robot>
