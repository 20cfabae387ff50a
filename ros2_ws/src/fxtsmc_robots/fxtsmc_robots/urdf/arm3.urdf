<?xml version="1.0"?>
<!--
  arm3: the fxtsmc suite's own 3-DOF anthropomorphic arm (fixed base).

  The paper's robot (Arteaga et al. 2024, ref. 31) is not public; this arm stands in for it.
  Every number below is also in fxtsmc_sim/robot.py as ARM3 (tests/test_robot.py checks that
  the two agree and that PyBullet's H(q) and inverse dynamics equal the analytic model).

  Kinematics (all joints continuous: the controller tracks errors of about 100 deg, so
  there are no position limits to hit)
    joint1  base yaw        axis +z,  origin 0.10 m above base_link         (base height h0)
    joint2  shoulder pitch  axis -y,  origin l1 = 0.40 m above joint1 along z1
    joint3  elbow pitch     axis -y,  origin l2 = 0.50 m from joint2 along x2
    link3 length l3 = 0.50 m (tip; no joint there)
  At q = 0 links 2 and 3 are horizontal along x; positive q2, q3 raise them (axis -y).

  Links: uniform solids, COM on the link axis, principal axes = link frame axes
    link  shape                                 mass [kg]  COM [m]        Ixx, Iyy, Izz at COM [kg m^2]
    1     cylinder r = 0.10, length 0.40 (z)     12         z = lc1 = 0.20  0.19,   0.19,   0.06
    2     box 0.50 (x) x 0.10 (y) x 0.12 (z)     9          x = lc2 = 0.25  0.0183, 0.1983, 0.195
    3     box 0.50 (x) x 0.08 (y) x 0.10 (z)     6          x = lc3 = 0.25  0.0082, 0.13,   0.1282
    cylinder: Ixx = Iyy = m(3r^2 + L^2)/12, Izz = m r^2/2;
    box a x b x c: Ixx = m(b^2 + c^2)/12, Iyy = m(a^2 + c^2)/12, Izz = m(a^2 + b^2)/12.
  base_link is fixed to the world (load with useFixedBase=True); its <inertial> (a 5 kg
  pedestal, cylinder r = 0.15, length 0.10) has no effect on the dynamics and is there only
  so that PyBullet does not warn about a link without inertial data.
  Load with flags=URDF_USE_INERTIA_FROM_FILE so PyBullet uses these tensors.
  There are no <collision> elements: the arm is simulated free of contacts.

  Actuator limits <limit effort velocity>
    effort   [N m]    1000, 800, 500 (K_s = diag(200, 100, 35) plus the largest gravity torques,
                                      |g2| <= 66.2 and |g3| <= 14.7, fit with margin; and the elbow
                                      can counter the shoulder's coupling torque through H23, so
                                      scenario (69) settles well within 2 s: 0.79 s at 10 kHz and
                                      1.05 s at 1 kHz control; with 400, 300, 120 it took 3.2 s
                                      and with 800, 600, 400 1.8 s, in-process loop at 10 kHz)
    velocity [rad/s]  150, 150, 150 (reported, not enforced: scenario (69) reaches ~100 rad/s)
  <dynamics damping="0" friction="0"/>: the viscous friction D = diag(0.5, 0.4, 0.2) N m s/rad
  of model (1) is applied by the plant as an explicit torque -D q_dot, not by PyBullet.
  Gravity 9.81 m/s^2 along -z (set by the plant).
-->
<robot name="arm3">
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.0322917" ixy="0" ixz="0" iyy="0.0322917" iyz="0" izz="0.05625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.15" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="150"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="12"/>
      <inertia ixx="0.19" ixy="0" ixz="0" iyy="0.19" iyz="0" izz="0.06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.4"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="800" velocity="150"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="9"/>
      <inertia ixx="0.0183" ixy="0" ixz="0" iyy="0.1983" iyz="0" izz="0.195"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.1 0.12"/></geometry>
      <material name="blue"/>
    </visual>
  </link>

  <joint name="joint3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="500" velocity="150"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="6"/>
      <inertia ixx="0.0082" ixy="0" ixz="0" iyy="0.13" iyz="0" izz="0.1282"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.08 0.1"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
</robot>
