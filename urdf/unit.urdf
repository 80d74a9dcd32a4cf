<?xml version="1.0" encoding="utf-8"?>
<!-- The basic modular unit of snake-bullet: one link with one active yaw joint.
     "attachment" is only the frame the unit hangs from (the previous unit, or the
     head); it has no body.  Frames: a link's frame sits at its front end, the body
     extends along -x, and the next unit's joint is one link length behind it.
     The generator reads this file with yourdfpy; every value can be overridden. -->
<robot name="snake_unit">
  <material name="unit_color">
    <color rgba="0.2 0.5 0.8 1"/>
  </material>
  <link name="attachment"/>
  <link name="unit_link">
    <inertial>
      <origin xyz="-0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <!-- solid cylinder of radius 0.03 m and length 0.2 m about its own x axis -->
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.0017791667" iyz="0" izz="0.0017791667"/>
    </inertial>
    <visual>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
      <material name="unit_color"/>
    </visual>
    <collision>
      <origin xyz="-0.1 0 0" rpy="1.5707963268 0 1.5707963268"/>
      <geometry>
        <cylinder radius="0.03" length="0.2"/>
      </geometry>
    </collision>
  </link>
  <joint name="unit_joint" type="revolute">
    <parent link="attachment"/>
    <child link="unit_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.4363323130" upper="0.4363323130" effort="50" velocity="3"/>
  </joint>
</robot>
