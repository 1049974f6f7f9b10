<?xml version="1.0"?>
<!-- Option 4.3's arm: robot.urdf with every joint sphere the links' near-black, so that the
     joints must be found without colour (the original shipped a second URDF like this one).
     The geometry is robot.urdf's, number for number (tests/test_sim.py checks it); each sphere
     keeps its name from the coloured arm in a comment.
     The assignment's 4-joint arm. World frame = base frame: origin at the yellow sphere's centre,
     z up, metres and radians as plain numbers (pybullet does not evaluate xacro expressions).
     Each sphere is centred on its joint (in the ROS original they sat half a radius along the link).
     The arm has no collision shapes: it collides with nothing. -->
<robot name="ivr_arm_black">
  <material name="white"><color rgba="1 1 1 1"/></material>
  <material name="near_black"><color rgba="0.08 0.08 0.08 1"/></material>

  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual>
      <origin xyz="0 0 -0.75"/>
      <geometry><cylinder radius="1.2" length="0.1"/></geometry>
      <material name="white"/>
    </visual>
    <visual>
      <geometry><sphere radius="0.7"/></geometry>
      <material name="near_black"/>  <!-- the yellow sphere -->
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="300" velocity="2"/>
    <dynamics damping="2.0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 1.25"/><mass value="3.0"/>
      <inertia ixx="1.65" ixy="0" ixz="0" iyy="1.65" iyz="0" izz="0.18"/>
    </inertial>
    <!-- Link 1 runs from the origin to joint 2; its visible part starts above the yellow
         sphere's silhouette as both cameras see it, so that nothing hides the yellow sphere. -->
    <visual>
      <origin xyz="0 0 1.7"/>
      <geometry><cylinder radius="0.35" length="1.6"/></geometry>
      <material name="near_black"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2_x"/>
    <origin xyz="0 0 2.5"/><axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="300" velocity="2"/>
    <dynamics damping="2.0"/>
  </joint>
  <!-- joints 2 and 3 share a point: this small link between them carries the blue sphere. -->
  <link name="link2_x">
    <inertial>
      <mass value="0.5"/><inertia ixx="0.07" ixy="0" ixz="0" iyy="0.07" iyz="0" izz="0.07"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.6"/></geometry>
      <material name="near_black"/>  <!-- the blue sphere -->
    </visual>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2_x"/><child link="link2"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="300" velocity="2"/>
    <dynamics damping="2.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 1.75"/><mass value="2.0"/>
      <inertia ixx="2.06" ixy="0" ixz="0" iyy="2.06" iyz="0" izz="0.04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 1.75"/>
      <geometry><cylinder radius="0.2" length="3.5"/></geometry>
      <material name="near_black"/>
    </visual>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 3.5"/><axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="150" velocity="2"/>
    <dynamics damping="1.0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 1.5"/><mass value="1.0"/>
      <inertia ixx="0.75" ixy="0" ixz="0" iyy="0.75" iyz="0" izz="0.005"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.4"/></geometry>
      <material name="near_black"/>  <!-- the green sphere -->
    </visual>
    <visual>
      <origin xyz="0 0 1.5"/>
      <geometry><cylinder radius="0.1" length="3.0"/></geometry>
      <material name="near_black"/>
    </visual>
  </link>

  <joint name="end_effector_joint" type="fixed">
    <parent link="link3"/><child link="end_effector"/>
    <origin xyz="0 0 3.0"/>
  </joint>
  <link name="end_effector">
    <inertial>
      <mass value="0.2"/><inertia ixx="0.007" ixy="0" ixz="0" iyy="0.007" iyz="0" izz="0.007"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.3"/></geometry>
      <material name="near_black"/>  <!-- the red sphere -->
    </visual>
  </link>
</robot>
