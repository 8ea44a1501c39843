<?xml version="1.0"?>
<!--
  Pelican: the two-link direct-drive planar arm of the paper (Kelly, Santibanez and Loria,
  "Control of Robot Manipulators in Joint Space", Springer 2005). Sources: link lengths and
  the output map from the paper; centres of mass, masses and inertias are the book's
  values (as used in public code of that book; one source gives I2 = 0.01616, most use
  0.0116); the torque limits 150 and 15 N m are the commonly cited ones. Friction and the
  experiment: pelican.toml beside this file.

  The arm moves in the world x-z plane; both joint axes are (0, -1, 0), so that with
  gravity along -z the tip's world (x, z) equals the paper's output
      h(q) = [ l1 sin q1 + l2 sin(q1 + q2) ; -l1 cos q1 - l2 cos(q1 + q2) ].
  q = 0 hangs straight down. Each link's inertia about its centre of mass is I about
  every axis (only the y entry matters for planar motion).
  Visual geometry is made of primitives so that it draws without mesh files.
-->
<robot name="pelican">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1.0"/></material>
  <material name="link_orange"><color rgba="0.95 0.45 0.10 1.0"/></material>
  <material name="link_blue"><color rgba="0.15 0.45 0.85 1.0"/></material>
  <material name="tip_red"><color rgba="0.85 0.10 0.10 1.0"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0.05 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.06"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150.0" velocity="6.0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.0983" rpy="0 0 0"/>
      <mass value="6.5225"/>
      <inertia ixx="0.1213" ixy="0" ixz="0" iyy="0.1213" iyz="0" izz="0.1213"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <geometry><box size="0.04 0.03 0.26"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.03" length="0.04"/></geometry>
      <material name="link_orange"/>
    </visual>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 -0.26" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="15.0" velocity="6.0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 -0.0229" rpy="0 0 0"/>
      <mass value="2.0458"/>
      <inertia ixx="0.0116" ixy="0" ixz="0" iyy="0.0116" iyz="0" izz="0.0116"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.035 -0.13" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.26"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="0 -0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.025" length="0.03"/></geometry>
      <material name="link_blue"/>
    </visual>
  </link>

  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0 0 -0.26" rpy="0 0 0"/>
  </joint>

  <link name="tip">
    <visual>
      <origin xyz="0 -0.035 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="tip_red"/>
    </visual>
  </link>
</robot>
