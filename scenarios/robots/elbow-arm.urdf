<?xml version="1.0"?>
<!-- The paper's three-joint elbow arm (example A of "Multiple Depth/Presence
     Sensors: Integration and Optimal Placement for Human/Robot Coexistence")
     as a URDF: the same links as its DH table (standard convention,
     q1: a 0, alpha 90 deg, d 60 cm; q2: a 50 cm; q3: a 45 cm) with capsules
     of radius 8, 7 and 6 cm between the frames' origins. Written for cellc's
     tests: it must give the same P_R as the DH description. -->
<robot name="elbow_arm">
  <link name="base_link"/>
  <link name="link1">
    <collision>
      <origin xyz="0 0 0.3" rpy="0 0 0"/>
      <geometry><capsule radius="0.08" length="0.6"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <collision>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.07" length="0.5"/></geometry>
    </collision>
  </link>
  <link name="link3">
    <collision>
      <origin xyz="0.225 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.06" length="0.45"/></geometry>
    </collision>
  </link>
  <link name="tool"/>
  <joint name="q1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="2"/>
  </joint>
  <joint name="q2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.6" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.5707963267948966" effort="100" velocity="2"/>
  </joint>
  <joint name="q3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.356194490192345" upper="2.356194490192345" effort="100" velocity="2"/>
  </joint>
  <joint name="tool_fixed" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0.45 0 0" rpy="0 0 0"/>
  </joint>
</robot>
