<?xml version="1.0"?>
<!--
  Pepper (SoftBank / Aldebaran), leg and mobile base, written by the omnimpc
  project from the published figures collected in PEPPER.md (masses, centres
  of mass, inertias, joint origins, axes and limits). Arms and head are lumped
  as rigid links fixed to the torso (their totals match the published figures);
  the inertias of those three lumped links are estimates (sphere for the head,
  slender rod for each arm) and are marked below.

  The chain runs from the torso down, as in Aldebaran's description, so joint
  signs are those of the real robot: with the base on the ground a positive
  KneePitch or HipPitch leans the upper body backward (-x), a positive HipRoll
  leans it to the left (+y). The ground frame is base_footprint, 0.334 m below
  the knee axis. Wheels: spin axis = joint x axis, turned by the axle yaw;
  radius 0.07 m; contact directly below the wheel centre.

  Collision shapes are simple primitives for the simulator: a sphere per wheel
  (the usual stand-in for an omniwheel rim), a cylinder for the base skirt and
  a box for the trunk.
-->
<robot name="omnimpc_pepper">
  <link name="torso">
    <inertial>
      <origin xyz="0.00322 0 -0.01029" rpy="0 0 0"/>
      <mass value="3.99533"/>
      <inertia ixx="0.04528" ixy="0" ixz="0" iyy="0.04327" iyz="0" izz="0.02589"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.18 0.28 0.30"/></geometry>
    </collision>
  </link>

  <!-- head and neck lumped; inertia estimated as a 0.10 m sphere -->
  <link name="Head">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.79284"/>
      <inertia ixx="0.00717" ixy="0" ixz="0" iyy="0.00717" iyz="0" izz="0.00717"/>
    </inertial>
  </link>
  <joint name="HeadFixed" type="fixed">
    <parent link="torso"/>
    <child link="Head"/>
    <origin xyz="-0.0357 0 0.2603" rpy="0 0 0"/>
  </joint>

  <!-- each arm, shoulder to fingers, lumped (zero posture: stretched forward);
       inertia estimated as a 0.5 m rod along x -->
  <link name="LArm">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5341"/>
      <inertia ixx="0.0020" ixy="0" ixz="0" iyy="0.0320" iyz="0" izz="0.0320"/>
    </inertial>
  </link>
  <joint name="LArmFixed" type="fixed">
    <parent link="torso"/>
    <child link="LArm"/>
    <origin xyz="0.0898 0.1573 0.0881" rpy="0 0 0"/>
  </joint>
  <link name="RArm">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5341"/>
      <inertia ixx="0.0020" ixy="0" ixz="0" iyy="0.0320" iyz="0" izz="0.0320"/>
    </inertial>
  </link>
  <joint name="RArmFixed" type="fixed">
    <parent link="torso"/>
    <child link="RArm"/>
    <origin xyz="0.0898 -0.1573 0.0881" rpy="0 0 0"/>
  </joint>

  <link name="Hip">
    <inertial>
      <origin xyz="0.00032 0 -0.06039" rpy="0 0 0"/>
      <mass value="1.02338"/>
      <inertia ixx="0.005024" ixy="0" ixz="0" iyy="0.006410" iyz="0" izz="0.004411"/>
    </inertial>
  </link>
  <joint name="HipRoll" type="revolute">
    <parent link="torso"/>
    <child link="Hip"/>
    <origin xyz="0.00002 0 -0.139" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.514872" upper="0.514872" velocity="2.27032" effort="10.1884"/>
  </joint>

  <link name="Pelvis">
    <inertial>
      <origin xyz="0.00237 0 -0.09654" rpy="0 0 0"/>
      <mass value="2.45917"/>
      <inertia ixx="0.03435" ixy="0" ixz="0" iyy="0.03031" iyz="0" izz="0.01438"/>
    </inertial>
  </link>
  <joint name="HipPitch" type="revolute">
    <parent link="Hip"/>
    <child link="Pelvis"/>
    <origin xyz="0 0 -0.079" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.03847" upper="1.03847" velocity="2.93276" effort="19.787"/>
  </joint>

  <link name="Tibia">
    <inertial>
      <origin xyz="0.0022 0 -0.1857" rpy="0 0 0"/>
      <mass value="11.6015"/>
      <inertia ixx="0.12923" ixy="0" ixz="0" iyy="0.12284" iyz="0" izz="0.10817"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.22" length="0.25"/></geometry>
    </collision>
  </link>
  <joint name="KneePitch" type="revolute">
    <parent link="Pelvis"/>
    <child link="Tibia"/>
    <origin xyz="0 0 -0.268" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.514872" upper="0.514872" velocity="2.93276" effort="27.702"/>
  </joint>

  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="Tibia"/>
    <child link="base_footprint"/>
    <origin xyz="0 0 -0.334" rpy="0 0 0"/>
  </joint>

  <link name="WheelFL_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.58028"/>
      <inertia ixx="0.0029976" ixy="0" ixz="0" iyy="0.0030323" iyz="0" izz="0.0029659"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="WheelFL" type="continuous">
    <parent link="Tibia"/>
    <child link="WheelFL_link"/>
    <origin xyz="0.09 0.155 -0.264" rpy="0 0 1.07517"/>
    <axis xyz="1 0 0"/>
    <limit velocity="6.28319" effort="3.25"/>
  </joint>

  <link name="WheelFR_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.58028"/>
      <inertia ixx="0.0029976" ixy="0" ixz="0" iyy="0.0030323" iyz="0" izz="0.0029659"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="WheelFR" type="continuous">
    <parent link="Tibia"/>
    <child link="WheelFR_link"/>
    <origin xyz="0.09 -0.155 -0.264" rpy="0 0 -1.07517"/>
    <axis xyz="1 0 0"/>
    <limit velocity="6.28319" effort="3.25"/>
  </joint>

  <link name="WheelB_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.58028"/>
      <inertia ixx="0.0029976" ixy="0" ixz="0" iyy="0.0030323" iyz="0" izz="0.0029659"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="WheelB" type="continuous">
    <parent link="Tibia"/>
    <child link="WheelB_link"/>
    <origin xyz="-0.17 0 -0.264" rpy="0 0 -3.14159265358979"/>
    <axis xyz="1 0 0"/>
    <limit velocity="6.28319" effort="3.25"/>
  </joint>
</robot>
