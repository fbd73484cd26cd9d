<?xml version="1.0"?>
<!-- tabletop_arm: a 6-joint arm of UR5e size written for tabletop. Zero pose: straight up.
     Shoulder 0.2 m above the base plate, upper arm 0.425 m, forearm 0.39 m, then a wrist of three
     perpendicular axes as on UR arms (wrist 1 pitches like the shoulder and elbow, wrist 2 tilts the
     hand sideways, wrist 3 rolls the tool about its own axis: 0.09 + 0.09 + 0.03 m), and a 4 cm
     suction cup whose face is the tool point `tcp`. With the tool pointing down and wrist 2 at 0,
     no two wrist axes line up, and wrist 3 alone sets the tool's yaw.
     Collision shapes are primitives; inertias are those of solid cylinders of the given mass.
     Masses follow the UR5e (20.6 kg in all). Joint efforts in N·m, velocities in rad/s. -->
<robot name="tabletop_arm">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <inertial><origin xyz="0 0 0.0500"/><mass value="4.0"/><inertia ixx="0.009733" iyy="0.009733" izz="0.012800" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0500"/><geometry><cylinder radius="0.08" length="0.1"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.0500"/><geometry><cylinder radius="0.08" length="0.1"/></geometry></collision>
  </link>
  <link name="shoulder_link">
    <inertial><origin xyz="0 0 0.0500"/><mass value="3.7"/><inertia ixx="0.006413" iyy="0.006413" izz="0.006660" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0500"/><geometry><cylinder radius="0.06" length="0.1"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.0500"/><geometry><cylinder radius="0.06" length="0.1"/></geometry></collision>
  </link>
  <link name="upper_arm_link">
    <inertial><origin xyz="0 0 0.2125"/><mass value="8.4"/><inertia ixx="0.131687" iyy="0.131687" izz="0.010500" ixy="0" ixz="0" iyz="0"/></inertial>
  >
  </link>
  <link name="suction_cup">
    <inertial><origin xyz="0 0 0.0200"/><mass value="0.1"/><inertia ixx="0.000023" iyy="0.000023" izz="0.000020" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0200"/><geometry><cylinder radius="0.02" length="0.04"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0.0200"/><geometry><cylinder radius="0.02" length="0.04"/></geometry></collision>
  </link>
  <!-- The tool point: the centre of the suction cup's face, tool z pointing out of it. -->
  <link name="tcp"/>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="150" velocity="3.14"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="150" velocity="3.14"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="0 0 0.425" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.8000" upper="2.8000" effort="150" velocity="3.14"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="0 0 0.39" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="28" velocity="6.28"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0 0.09" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="28" velocity="6.28"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0 0 0.09" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="28" velocity="6.28"/>
  </joint>
  <joint name="suction_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="suction_cup"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
  </joint>
  <joint name="tcp_joint" type="fixed">
    <parent link="suction_cup"/><child link="tcp"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
  </joint>
</robot>
