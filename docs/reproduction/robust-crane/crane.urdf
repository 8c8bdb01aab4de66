<?xml version="1.0"?>
<!--
  craneplan timber crane (Palfinger Epsilon-type forestry crane on a truck).
  Written from craneplan's SPEC section 1: DH table 4.1 of the thesis, inertial parameters
  (CAD-derived values published by TU Wien ACIN), control-safe limits.

  Structure: every DH row j is a moving joint "q<j>" (motion Rz(q) or Tz(q) about/along z of
  frame j-1, joint origin = identity) into a massless body link, followed by a fixed joint
  "dh<j>" holding the constant part Tz(d) Tx(a) Rx(alpha) (rpy = alpha 0 theta for constant theta)
  into the link "K<j>", which is the DH frame j and carries body j's inertial (centre of mass and
  inertia about it in K_j axes, kg m^2). The second telescope stage mimics q4 (both stages
  extend equally). q5 and q6 hang freely; q5's true limit is +-pi/2 around its hanging value
  (assets/crane/crane.toml), the range here is only its hull. Velocity limits are the control-safe
  ones; accelerations, friction, collision bodies, the start pose and Ts are in crane.toml.
-->
<robot name="craneplan_timber_crane">
  <!-- World: on the ground below the slewing axis, z up, x along the truck towards the cab -->
  <link name="world"/>
  <!-- DH frame 0: crane base on the pedestal -->
  <link name="K0"/>
  <joint name="base" type="fixed">
    <parent link="world"/>
    <child link="K0"/>
    <origin xyz="0.0 0.0 1.66" rpy="0.0 0.0 0.0"/>
  </joint>
  <!-- q1 slewing column (motion Rz(q1); DH fixed part to K1 follows) -->
  <link name="column"/>
  <joint name="q1" type="revolute">
    <parent link="K0"/>
    <child link="column"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.71" upper="3.71" velocity="0.76" effort="1000000.0"/>
  </joint>
  <!-- DH frame 1: column body -->
  <link name="K1">
    <inertial>
      <origin xyz="0.2071 -1.1596 0.0016" rpy="0.0 0.0 0.0"/>
      <mass value="515.49"/>
      <inertia ixx="282.76" ixy="19.11" ixz="1.4" iyy="31.47" iyz="-1.83" izz="305.47"/>
    </inertial>
  </link>
  <joint name="dh1" type="fixed">
    <parent link="column"/>
    <child link="K1"/>
    <origin xyz="0.18 0.0 2.425" rpy="1.5707963267948966 0.0 0.0"/>
  </joint>
  <!-- control box, fixed to the column, inertial in K1 axes -->
  <link name="K1_control_box">
    <inertial>
      <origin xyz="0.03 -0.91 -0.5" rpy="0.0 0.0 0.0"/>
      <mass value="150.0"/>
      <inertia ixx="13.0" ixy="0.0" ixz="0.0" iyy="20.0" iyz="0.0" izz="9.0"/>
    </inertial>
  </link>
  <joint name="control_box" type="fixed">
    <parent link="K1"/>
    <child link="K1_control_box"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <!-- valve block, fixed to the column, inertial in K1 axes -->
  <link name="K1_valve_block">
    <inertial>
      <origin xyz="-0.3 -0.74 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="150.0"/>
      <inertia ixx="10.0" ixy="0.0" ixz="0.0" iyy="6.0" iyz="0.0" izz="8.0"/>
    </inertial>
  </link>
  <joint name="valve_block" type="fixed">
    <parent link="K1"/>
    <child link="K1_valve_block"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <!-- q2 main boom (luff) -->
  <link name="main_boom"/>
  <joint name="q2" type="revolute">
    <parent link="K1"/>
    <child link="main_boom"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="1.563" velocity="0.24" effort="1000000.0"/>
  </joint>
  <!-- DH frame 2: main boom body -->
  <link name="K2">
    <inertial>
      <origin xyz="-1.8828 0.039 0.0038" rpy="0.0 0.0 0.0"/>
      <mass value="407.67"/>
      <inertia ixx="12.96" ixy="25.97" ixz="2.04" iyy="482.04" iyz="-0.03" izz="482.52"/>
    </inertial>
  </link>
  <joint name="dh2" type="fixed">
    <parent link="main_boom"/>
    <child link="K2"/>
    <origin xyz="3.493 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <!-- q3 jib / outer boom -->
  <link name="jib"/>
  <joint name="q3" type="revolute">
    <parent link="K2"/>
    <child link="jib"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.91" upper="1.32" velocity="0.33" effort="1000000.0"/>
  </joint>
  <!-- DH frame 3: jib body -->
  <link name="K3">
    <inertial>
      <origin xyz="0.3015 0.0 1.263" rpy="0.0 0.0 0.0"/>
      <mass value="275.94"/>
      <inertia ixx="236.51" ixy="0.0" ixz="0.0" iyy="236.05" iyz="0.0" izz="5.27"/>
    </inertial>
  </link>
  <joint name="dh3" type="fixed">
    <parent link="jib"/>
    <child link="K3"/>
    <origin xyz="-0.393 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
  </joint>
  <!-- q4 first telescope stage (prismatic along z3) -->
  <link name="telescope_outer"/>
  <joint name="q4" type="prismatic">
    <parent link="K3"/>
    <child link="telescope_outer"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="2.236" velocity="0.4" effort="1000000.0"/>
  </joint>
  <!-- DH frame 4: outer telescope body -->
  <link name="K4">
    <inertial>
      <origin xyz="0.2947 0.0 -1.6657" rpy="0.0 0.0 0.0"/>
      <mass value="128.16"/>
      <inertia ixx="128.14" ixy="0.0" ixz="-0.35" iyy="128.38" iyz="0.0" izz="1.09"/>
    </inertial>
  </link>
  <joint name="dh4" type="fixed">
    <parent link="telescope_outer"/>
    <child link="K4"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <!-- second telescope stage: extends by the same q4 (mimic) -->
  <link name="telescope_inner"/>
  <joint name="q4_stage2" type="prismatic">
    <parent link="K4"/>
    <child link="telescope_inner"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="2.236" velocity="0.4" effort="1000000.0"/>
    <mimic joint="q4" multiplier="1.0" offset="0.0"/>
  </joint>
  <!-- DH frame 5: inner telescope body -->
  <link name="K5">
    <inertial>
      <origin xyz="0.251 1.57 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="95.83"/>
      <inertia ixx="87.88" ixy="-3.65" ixz="0.0" iyy="1.11" iyz="0.0" izz="88.42"/>
    </inertial>
  </link>
  <joint name="dh5" type="fixed">
    <parent link="telescope_inner"/>
    <child link="K5"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 0.0 0.0"/>
  </joint>
  <!-- q5 grapple tip, pendulum axis 1 (not actuated) -->
  <link name="pendulum"/>
  <joint name="q5" type="revolute">
    <parent link="K5"/>
    <child link="pendulum"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="4.1" velocity="1.0" effort="1000000.0"/>
  </joint>
  <!-- DH frame 6: pendulum link -->
  <link name="K6">
    <inertial>
      <origin xyz="0.1065 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="15.0"/>
      <inertia ixx="0.0615" ixy="0.0" ixz="0.0" iyy="0.0374" iyz="0.0" izz="0.0893"/>
    </inertial>
  </link>
  <joint name="dh6" type="fixed">
    <parent link="pendulum"/>
    <child link="K6"/>
    <origin xyz="-0.213 0.0 0.0" rpy="-1.5707963267948966 0.0 0.0"/>
  </joint>
  <!-- q6 grapple tilt, pendulum axis 2 (not actuated) -->
  <link name="rotator"/>
  <joint name="q6" type="revolute">
    <parent link="K6"/>
    <child link="rotator"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.7853981633974483" upper="2.356194490192345" velocity="0.5" effort="1000000.0"/>
  </joint>
  <!-- DH frame 7: rotator -->
  <link name="K7">
    <inertial>
      <origin xyz="0.0 0.0 0.1715" rpy="0.0 0.0 0.0"/>
      <mass value="55.0"/>
      <inertia ixx="0.677" ixy="0.0" ixz="0.0" iyy="0.677" iyz="0.0" izz="0.275"/>
    </inertial>
  </link>
  <joint name="dh7" type="fixed">
    <parent link="rotator"/>
    <child link="K7"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 0.0 0.0"/>
  </joint>
  <!-- q7 rotator angle -->
  <link name="grapple"/>
  <joint name="q7" type="revolute">
    <parent link="K7"/>
    <child link="grapple"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.566370614359172" upper="12.566370614359172" velocity="2.1" effort="1000000.0"/>
  </joint>
  <!-- DH frame 8: grapple frame; its origin is the gripper point -->
  <link name="K8">
    <!-- Robustness study (thesis 4.2.2): grapple frame mass x 2.5 (67.61 -> 169.025 kg,
         inertias x 2.5) and its centre of gravity moved 16 cm along K8's x axis. -->
    <inertial>
      <origin xyz="0.1588 -0.0036 -0.0291" rpy="0.0 0.0 0.0"/>
      <mass value="169.025"/>
      <inertia ixx="10.6" ixy="0.0" ixz="0.0" iyy="6.175" iyz="0.0" izz="13.325"/>
    </inertial>
  </link>
  <joint name="dh8" type="fixed">
    <parent link="grapple"/>
    <child link="K8"/>
    <origin xyz="0.0 0.0 0.578" rpy="0.0 0.0 0.0"/>
  </joint>
  <!-- DH frame 9: first jaw hinge -->
  <link name="K9"/>
  <joint name="dh9" type="fixed">
    <parent link="K8"/>
    <child link="K9"/>
    <origin xyz="2.0818995585505005e-17 -0.34 0.0" rpy="1.5707963267948966 0.0 -1.5707963267948966"/>
  </joint>
  <!-- DH frame 10: first jaw -->
  <link name="K10">
    <inertial>
      <origin xyz="-0.614 -0.136 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="63.56"/>
      <inertia ixx="3.35" ixy="0.0" ixz="0.0" iyy="9.18" iyz="0.0" izz="7.44"/>
    </inertial>
  </link>
  <joint name="dh10" type="fixed">
    <parent link="K9"/>
    <child link="K10"/>
    <origin xyz="5.2476115343464086e-17 0.857 0.0" rpy="0.0 0.0 1.5707963267948966"/>
  </joint>
  <!-- DH frame 11: second jaw hinge, hangs off frame 8 (eq. 4.3) -->
  <link name="K11"/>
  <joint name="dh11" type="fixed">
    <parent link="K8"/>
    <child link="K11"/>
    <origin xyz="1.9900510486144492e-17 0.325 0.0" rpy="1.5707963267948966 0.0 1.5707963267948966"/>
  </joint>
  <!-- DH frame 12: second jaw -->
  <link name="K12">
    <inertial>
      <origin xyz="-0.616 -0.13 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="61.03"/>
      <inertia ixx="2.64" ixy="0.0" ixz="0.0" iyy="7.7" iyz="0.0" izz="6.43"/>
    </inertial>
  </link>
  <joint name="dh12" type="fixed">
    <parent link="K11"/>
    <child link="K12"/>
    <origin xyz="5.2476115343464086e-17 0.857 0.0" rpy="0.0 0.0 1.5707963267948966"/>
  </joint>
</robot>
