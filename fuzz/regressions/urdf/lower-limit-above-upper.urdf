<?xml version="1.0"?>
<!-- tabletop_arm: a ="wrist_3_link">
    <inertial><origin xyz="0 0 0.0150"/><mass value="0.2"/><inertia ixx="0.000076" iyy="0.000076" izz="0.000123" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0150"/><geometry><cylinder radius="0.035" length="0.03"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.0150"/><geometry><cylinder radius="0.035" length="0.03"/></geometry></collision>
  </link>
  <link name="suction_cup">
    <inertial><origin xyz="0 0 0.0200"/><mass value="0.1"/><inertia ixx="0.000023" iyy="0.000023" izz="0.000020" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0200"/><geometry><cylinder radius="0.02" length="0.04"/></geometry><material name="blac/s. -->
<robot name="tabletop_arm">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
 0<material name="black"><color rgba="0.1 0.1 0.1 1"/></material>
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
    <visual><origin xyz="0 0 0.2125"/><geometry><cylinder radius="0.05" length="0.4250"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0 0 0.2125"/><geometry><capsule radius="0.05" length="0.3250"/></geometry></collision>
  </link>
  <link name="forearm_link">
    <inertial><origin xyz="0 0 0.1950"/><mass value="2.3"/><inertia ixx="0.030073" iyy="0.030073" izz="0.001840" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.1950"/><geometry><cylinder radius="0.04" length="0.3900"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0 0 0.1950"/><geometry><capsule radius="0.04" length="0.3100"/></geometry></collision>
  </link>
  <link name="wrist_1_link">
0   <inertial><origin xyz="0 0 0.0450"/><mass value="1.2"/><inertia ixx="0.001177" iyy="0.001177" izz="0.000735" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0450"/><geometry><cylinder radius="0.035" length="0.09"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="5 0 0.0450"/><geometry><cylinder radius="0.035" length="0.09"/></geometry></collision>
  </link>
  <link name="wrist_2_link">
    <inertial><origin xyz="0 0 0.0450"/><mass value="1.2"/><inertia ixx="0.001177" iyy="0.001177" izz="0.000735" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0450"/><geometry><cylinder radius="0.035" length="0.09"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.0450"/><geometry><cylinder radius="0.035" length="0.09"/></geometry></collision>
  </link>
  <link name="wrist_3_link">
    <inertial><origin xyz="0 0 0.0150"/><mass value="0.2"/><inertia ixx="0.000076" iyy="0.000076" izz="0.000123" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0150"/><geometry><cylinder radius="0.035" length="0.03"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.0150"/><geometry><cylinder radius="0.035" length="0.03"/></geometry></collision>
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
    <limit lower="52.8000" upper="2.8000" effort="150" velocity="3.14"/>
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
