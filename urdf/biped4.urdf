<?xml version="1.0"?>
<!--
  falldet four-link planar biped: foot, shank, thigh, torso (head-arms-trunk, "HAT").

  A human-sized lumped sagittal model (both legs lumped into one), since no public
  source gives the link parameters of the paper's robot (Wandercraft Atalante + wearer).

  Sources of every number (body height H = 1.75 m, body mass M = 75 kg, chosen as a
  typical adult; all ratios from D. A. Winter, "Biomechanics and Motor Control of
  Human Movement", 4th ed., Table 4.1 (segment masses, CoM locations, radii of
  gyration) and Fig. 4.1 (segment lengths / landmark heights as fractions of H)):

    segment  mass fraction            length              CoM from proximal   radius of gyration
    foot     2 x 0.0145 M = 2.175 kg  0.152 H = 0.2660 m  0.500 L (mid-foot)  0.475 L
    shank    2 x 0.0465 M = 6.975 kg  0.246 H = 0.4305 m  0.433 L (from knee) 0.302 L
    thigh    2 x 0.100  M = 15.00 kg  0.245 H = 0.42875 m 0.433 L (from hip)  0.323 L
    HAT      0.678 M      = 50.85 kg  0.288 H = 0.5040 m  0.626 L (from hip)  0.496 L
             (HAT length: greater trochanter 0.530 H to glenohumeral joint 0.818 H;
              the link extends to the top of the head at H, i.e. 0.470 H = 0.8225 m)
    ankle height above the sole: 0.039 H = 0.06825 m.
    heel behind the ankle: 0.050 m (assumption: about 0.19 of the foot length, a
    typical calcaneus offset; Winter gives no horizontal landmark).

  Moment of inertia about the CoM (y axis, the only one the planar dynamics use):
  I = m (rho L)^2 : foot 0.03472, shank 0.11790, thigh 0.28768, HAT 3.17772 kg m^2.
  The x inertia equals the y one; the z (long-axis) inertia is a small nominal value.

  Planar floating base: foot_x (prismatic x), foot_z (prismatic z), foot_angle
  (revolute y), then ankle, knee, hip (revolute y): q = [foot_x, foot_z, foot_angle,
  ankle, knee, hip] as eq. (3) of the paper. Rotations are about +y, so a positive
  angle turns a link's +z axis towards +x (forward lean) and turns the toe down.
  The foot frame sits on the sole directly below the ankle; at q = 0 the sole lies on
  z = 0 and every link is upright.
-->
<robot name="biped4">
  <link name="world"/>
  <link name="base_x">
    <inertial><origin xyz="0 0 0"/><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <link name="base_z">
    <inertial><origin xyz="0 0 0"/><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>

  <joint name="foot_x" type="prismatic">
    <parent link="world"/><child link="base_x"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/>
  </joint>
  <joint name="foot_z" type="prismatic">
    <parent link="base_x"/><child link="base_z"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/>
  </joint>
  <joint name="foot_angle" type="revolute">
    <parent link="base_z"/><child link="foot"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="0" velocity="100"/>
  </joint>

  <!-- foot: heel at x = -0.050, toe at x = 0.216 (length 0.266), CoM at mid-foot -->
  <link name="foot">
    <inertial>
      <origin xyz="0.083 0 0.034125"/>
      <mass value="2.175"/>
      <inertia ixx="0.03472" ixy="0" ixz="0" iyy="0.03472" iyz="0" izz="0.005"/>
    </inertial>
    <visual>
      <origin xyz="0.083 0 0.034125"/>
      <geometry><box size="0.266 0.10 0.06825"/></geometry>
      <material name="foot_grey"><color rgba="0.35 0.35 0.4 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.083 0 0.034125"/>
      <geometry><box size="0.266 0.10 0.06825"/></geometry>
    </collision>
  </link>

  <link name="heel"/>
  <joint name="heel_joint" type="fixed">
    <parent link="foot"/><child link="heel"/><origin xyz="-0.050 0 0"/>
  </joint>
  <link name="toe"/>
  <joint name="toe_joint" type="fixed">
    <parent link="foot"/><child link="toe"/><origin xyz="0.216 0 0"/>
  </joint>

  <joint name="ankle" type="revolute">
    <parent link="foot"/><child link="shank"/>
    <origin xyz="0 0 0.06825"/><axis xyz="0 1 0"/>
    <limit lower="-0.7" upper="0.7" effort="250" velocity="10"/>
  </joint>
  <!-- shank: ankle to knee 0.4305 m, CoM 0.433 L below the knee -->
  <link name="shank">
    <inertial>
      <origin xyz="0 0 0.24409"/>
      <mass value="6.975"/>
      <inertia ixx="0.11790" ixy="0" ixz="0" iyy="0.11790" iyz="0" izz="0.01"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.21525"/>
      <geometry><cylinder radius="0.05" length="0.4305"/></geometry>
      <material name="shank_blue"><color rgba="0.2 0.45 0.8 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.21525"/>
      <geometry><cylinder radius="0.05" length="0.4305"/></geometry>
    </collision>
  </link>

  <joint name="knee" type="revolute">
    <parent link="shank"/><child link="thigh"/>
    <origin xyz="0 0 0.4305"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="0.1" effort="300" velocity="10"/>
  </joint>
  <!-- thigh: knee to hip 0.42875 m, CoM 0.433 L below the hip -->
  <link name="thigh">
    <inertial>
      <origin xyz="0 0 0.24310"/>
      <mass value="15.0"/>
      <inertia ixx="0.28768" ixy="0" ixz="0" iyy="0.28768" iyz="0" izz="0.03"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.214375"/>
      <geometry><cylinder radius="0.07" length="0.42875"/></geometry>
      <material name="thigh_blue"><color rgba="0.2 0.55 0.9 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.214375"/>
      <geometry><cylinder radius="0.07" length="0.42875"/></geometry>
    </collision>
  </link>

  <joint name="hip" type="revolute">
    <parent link="thigh"/><child link="torso"/>
    <origin xyz="0 0 0.42875"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="2.0" effort="300" velocity="10"/>
  </joint>
  <!-- torso (HAT): hip to top of head 0.8225 m, CoM 0.626 x 0.504 = 0.3155 m above the hip -->
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.31550"/>
      <mass value="50.85"/>
      <inertia ixx="3.17772" ixy="0" ixz="0" iyy="3.17772" iyz="0" izz="0.3"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.32"/>
      <geometry><box size="0.22 0.34 0.64"/></geometry>
      <material name="torso_orange"><color rgba="0.9 0.5 0.15 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0.7225"/>
      <geometry><sphere radius="0.1"/></geometry>
      <material name="head_skin"><color rgba="0.95 0.8 0.65 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.32"/>
      <geometry><box size="0.22 0.34 0.64"/></geometry>
    </collision>
  </link>

  <!-- head: top of the torso link (top of the head), checked by the fall monitor -->
  <link name="head"/>
  <joint name="head_joint" type="fixed">
    <parent link="torso"/><child link="head"/><origin xyz="0 0 0.8225"/>
  </joint>
  <!-- push: where the disturbance force acts, at the torso CoM -->
  <link name="push"/>
  <joint name="push_joint" type="fixed">
    <parent link="torso"/><child link="push"/><origin xyz="0 0 0.31550"/>
  </joint>
</robot>
