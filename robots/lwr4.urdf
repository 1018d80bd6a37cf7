<?xml version="1.0"?>
<!-- KUKA LWR 4: kinematics, limits and CAD inertial parameters as documented in the README
     ("Sources"). Collision and visual geometry are primitives that roughly match the arm.
     Written for nullspace from published numbers; not derived from any vendor file. -->
<robot name="lwr4">
  <material name="kuka_orange"><color rgba="1.0 0.45 0.0 1.0"/></material>
  <material name="grey"><color rgba="0.6 0.6 0.6 1.0"/></material>
  <link name="link_0">
    <inertial>
      <origin xyz="-0.000638 5e-06 0.048229" rpy="0 0 0"/>
      <mass value="1.21032"/>
      <inertia ixx="0.0026256" ixy="-5.3e-07" ixz="3.779e-05" iyy="0.0028072" iyz="-2.6e-07" izz="0.00307"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.11"/></geometry>
    </collision>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0.023327 0.118146" rpy="0 0 0"/>
      <mass value="2.3034"/>
      <inertia ixx="0.0156081" ixy="6e-08" ixz="-1.6e-07" iyy="0.0153468" iyz="0.0031917" izz="0.0044074"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.1"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="1.3e-06 -0.032746 0.073656" rpy="0 0 0"/>
      <mass value="2.30344"/>
      <inertia ixx="0.0142349" ixy="-3.7e-08" ixz="1.7e-07" iyy="0.014132" iyz="0.0022809" izz="0.0042479"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.1"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="-1.4e-06 -0.02333 0.11815" rpy="0 0 0"/>
      <mass value="2.30342"/>
      <inertia ixx="0.0156098" ixy="4.8e-08" ixz="1.2e-07" iyy="0.0153477" iyz="-0.0031922" izz="0.0044071"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.1"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="1e-07 0.032744 0.073659" rpy="0 0 0"/>
      <mass value="2.30344"/>
      <inertia ixx="0.0142337" ixy="-5.9e-08" ixz="-1.6e-07" iyy="0.0141316" iyz="-0.0022806" izz="0.0042482"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.1"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link_5">
    <inertial>
      <origin xyz="-6e-07 0.020775 0.086205" rpy="0 0 0"/>
      <mass value="1.6006"/>
      <inertia ixx="0.0088081" ixy="1.2e-07" ixz="-5.7e-08" iyy="0.0081352" iyz="0.0026144" izz="0.0035971"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.1"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link_6">
    <inertial>
      <origin xyz="0 -0.004518 -0.002953" rpy="0 0 0"/>
      <mass value="1.49302"/>
      <inertia ixx="0.0029854" ixy="0" ixz="0" iyy="0.0029983" iyz="-2.54e-05" izz="0.0032363"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
    </collision>
  </link>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 -0.015815" rpy="0 0 0"/>
      <mass value="0.10869"/>
      <inertia ixx="4.179e-05" ixy="0" ixz="0" iyy="4.179e-05" iyz="0" izz="7.008e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="link_0"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.102" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="176" velocity="1.919862"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.2085" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="176" velocity="1.919862"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.1915" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="100" velocity="2.234021"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.2085" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="100" velocity="2.234021"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0.1915" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="100" velocity="3.560472"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.1985" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="38" velocity="3.211406"/>
  </joint>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="38" velocity="3.211406"/>
  </joint>
  <!-- Tool point: 0.1005 m beyond the wrist centre (0.0225 m beyond the flange), its z axis
       opposite the flange normal (turned by pi about x). -->
  <link name="tool">
    <visual>
      <origin xyz="0 0 0.01125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.0225"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.01125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.0225"/></geometry>
    </collision>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link_7"/>
    <child link="tool"/>
    <origin xyz="0 0 0.0225" rpy="3.141592653589793 0 0"/>
  </joint>
</robot>
