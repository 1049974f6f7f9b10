<?xml version="1.0"?>
<!-- The orange box, the obstacle: upright, 0.4 x 0.4 x 0.8 m. Visual only (no collision shape,
     no mass): ivrkit.Sim places it on its trajectory b(t) at every step. -->
<robot name="box">
  <material name="orange"><color rgba="1 0.6 0.1 1"/></material>
  <link name="box">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual>
      <geometry><box size="0.4 0.4 0.8"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
</robot>
