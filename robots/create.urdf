<?xml version="1.0"?>
<!--
  create: the iRobot Create (first generation), a differential-drive base taking velocity commands
  (v, omega) through its Open Interface, as the robots of the UTIAS MRCLAM dataset were.

  Where the numbers come from; values marked "approximate" are rounded public figures, not measured:
  - body diameter 0.33 m (approximate: the round body is about 33 cm across): the collision cylinder of
    radius 0.165 m;
  - wheel separation 0.26 m (approximate: the Open Interface's drive commands put the wheels about
    260 mm apart): the two wheel joints 0.13 m either side of the body's centre;
  - wheel radius 0.033 m (approximate);
  - top speed 0.5 m/s (the Open Interface's drive velocity range is -500 to 500 mm/s): the wheel
    joints' velocity limit 0.5 / 0.033 = 15.1515 rad/s, so the loader derives max_speed = 0.5 m/s;
  - max_turn_rate 3.8462 rad/s: both wheels at 0.5 m/s in opposite directions, 2 x 0.5 / 0.26 rad/s;
  - mass about 2.5 kg (approximate: the bare base with its battery): 2.4 kg in the body, 0.05 kg in
    each wheel;
  - drive unicycle_velocity: the commands are tracked exactly unless a world adds actuator entries
    ([[dynamics.actuator]]: delay, gain, lag, saturation, noise), which `swarmlens sysid` fits to logs;
  - drag 0 and max_force 0: a velocity drive has no force or drag term. The body's height (0.07 m,
    approximate) is never used by the planar simulation.
  Radius, mass, max_speed and the wheel geometry are standard URDF here (the base collision, the
  inertial masses, the wheel joints); the drive and the turn rate are in the swarmlens extension element.
-->
<robot name="create" xmlns:swarmlens="https://swarmlens.dev/urdf">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <mass value="2.4"/>
      <!-- solid cylinder: ixx = iyy = m (3 r^2 + h^2) / 12, izz = m r^2 / 2 -->
      <inertia ixx="0.0173150" ixy="0" ixz="0" iyy="0.0173150" iyz="0" izz="0.032670"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.165" length="0.07"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.165" length="0.07"/>
      </geometry>
    </collision>
  </link>
  <link name="left_wheel">
    <inertial>
      <mass value="0.05"/>
      <inertia ixx="1.45e-05" ixy="0" ixz="0" iyy="1.45e-05" iyz="0" izz="2.72e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.033" length="0.02"/>
      </geometry>
    </collision>
  </link>
  <link name="right_wheel">
    <inertial>
      <mass value="0.05"/>
      <inertia ixx="1.45e-05" ixy="0" ixz="0" iyy="1.45e-05" iyz="0" izz="2.72e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.033" length="0.02"/>
      </geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.13 0.033" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" velocity="15.151515151515152"/>
  </joint>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.13 0.033" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" velocity="15.151515151515152"/>
  </joint>
  <swarmlens:robot drive="unicycle_velocity" max_force="0" max_turn_rate="3.8461538461538463" drag="0"/>
</robot>
