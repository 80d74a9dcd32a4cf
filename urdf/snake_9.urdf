<?xml version='1.0' encoding='utf-8'?>
<robot name="snake_9">
  <link name="link_0">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001779166667" iyz="0" izz="0.001779166667"/>
    </inertial>
    <visual name="link_0_visual">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <material name="head_color"/>
    </visual>
    <collision name="link_0_collision">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
    </collision>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001779166667" iyz="0" izz="0.001779166667"/>
    </inertial>
    <visual name="link_1_visual">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <material name="unit_color"/>
    </visual>
    <collision name="link_1_collision">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
    </collision>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001779166667" iyz="0" izz="0.001779166667"/>
    </inertial>
    <visual name="link_2_visual">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <material name="unit_color"/>
    </visual>
    <collision name="link_2_collision">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
    </collision>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001779166667" iyz="0" izz="0.001779166667"/>
    </inertial>
    <visual name="link_3_visual">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <material name="unit_color"/>
    </visual>
    <collision name="link_3_collision">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
    </collision>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001779166667" iyz="0" izz="0.001779166667"/>
    </inertial>
    <visual name="link_4_visual">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <material name="unit_color"/>
    </visual>
    <collision name="link_4_collision">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
    </collision>
  </link>
  <link name="link_5">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001779166667" iyz="0" izz="0.001779166667"/>
    </inertial>
    <visual name="link_5_visual">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <material name="unit_color"/>
    </visual>
    <collision name="link_5_collision">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
    </collision>
  </link>
  <link name="link_6">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001779166667" iyz="0" izz="0.001779166667"/>
    </inertial>
    <visual name="link_6_visual">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <material name="unit_color"/>
    </visual>
    <collision name="link_6_collision">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
    </collision>
  </link>
  <link name="link_7">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001779166667" iyz="0" izz="0.001779166667"/>
    </inertial>
    <visual name="link_7_visual">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <material name="unit_color"/>
    </visual>
    <collision name="link_7_collision">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
    </collision>
  </link>
  <link name="link_8">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001779166667" iyz="0" izz="0.001779166667"/>
    </inertial>
    <visual name="link_8_visual">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <material name="unit_color"/>
    </visual>
    <collision name="link_8_collision">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
    </collision>
  </link>
  <link name="link_9">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001779166667" iyz="0" izz="0.001779166667"/>
    </inertial>
    <visual name="link_9_visual">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <material name="unit_color"/>
    </visual>
    <collision name="link_9_collision">
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
    </collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="link_0"/>
    <child link="link_1"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="3" lower="-0.436332312999" upper="0.436332312999"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="3" lower="-0.436332312999" upper="0.436332312999"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="3" lower="-0.436332312999" upper="0.436332312999"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="3" lower="-0.436332312999" upper="0.436332312999"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="3" lower="-0.436332312999" upper="0.436332312999"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="3" lower="-0.436332312999" upper="0.436332312999"/>
  </joint>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="3" lower="-0.436332312999" upper="0.436332312999"/>
  </joint>
  <joint name="joint_8" type="revolute">
    <parent link="link_7"/>
    <child link="link_8"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="3" lower="-0.436332312999" upper="0.436332312999"/>
  </joint>
  <joint name="joint_9" type="revolute">
    <parent link="link_8"/>
    <child link="link_9"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="3" lower="-0.436332312999" upper="0.436332312999"/>
  </joint>
  <material name="head_color">
    <color rgba="0.9 0.4 0.1 1"/>
  </material>
  <material name="unit_color">
    <color rgba="0.2 0.5 0.8 1"/>
  </material>
</robot>
