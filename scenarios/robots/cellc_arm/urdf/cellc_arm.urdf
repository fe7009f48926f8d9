<?xml version="1.0"?>
<!-- A six-joint arm of the UR10's size (the published DH lengths of that arm:
     d1 12.73 cm, a2 61.2 cm, a3 57.23 cm, d4 16.39 cm, d5 11.57 cm,
     d6 9.22 cm), written by hand for cellc's shipped scenario and tests.
     Collision geometry: cylinders for the housings and tubes, and a mesh
     gripper found through package://cellc_arm. Joint limits +-360 deg
     like the real arm's; the scenario narrows them. -->
<robot name="cellc_arm">
  <link name="base_link">
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.12"/></geometry>
    </collision>
    <visual>
      <geometry><mesh filename="package://cellc_arm/meshes/visual/base.dae"/></geometry>
    </visual>
  </link>
  <link name="shoulder_link">
    <collision>
      <origin xyz="0 0.03 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.09" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="upper_arm_link">
    <collision>
      <origin xyz="0 0 0.306" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.612"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.02 0.612" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.075" length="0.17"/></geometry>
    </collision>
  </link>
  <link name="forearm_link">
    <collision>
      <origin xyz="0 0 0.286" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.572"/></geometry>
    </collision>
  </link>
  <link name="wrist_1_link">
    <collision>
      <origin xyz="0 0.06 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="wrist_2_link">
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="wrist_3_link">
    <collision>
      <origin xyz="0 0.045 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
    </collision>
  </link>
  <link name="tool0">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://cellc_arm/meshes/gripper.stl" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1273" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.16"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0.220941 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.16"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 -0.1719 0.612" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.15"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0.5723" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="54" velocity="3.2"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0.1149 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="54" velocity="3.2"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.1157" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="54" velocity="3.2"/>
  </joint>
  <joint name="tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0.0922 0" rpy="-1.5707963267948966 0 0"/>
  </joint>
</robot>
