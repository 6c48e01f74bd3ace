<!--
  Underwater swimming manipulator (Eelume-style USM), 9 links, 8 joints, 7 thrusters.
  Every number's source is listed in README.md beside this file (thesis Appendix A, tables A.1-A.3).

  Body frames are the thesis's link frames: x toward the head (end-effector), y right, z down
  relative to the robot. MuJoCo's world is z-up, so the upright robot's base has quaternion
  (0, 1, 0, 0) in the world (180 deg about x).
-->
<mujoco model="usm">
  <compiler angle="radian" autolimits="true"/>

  <custom>
    <!-- displaced volume of link0..link8 [m^3]: each link neutrally buoyant, m_i / rho -->
    <numeric name="link_volumes" data="0.0143 0.0060 0.0127 0.0060 0.0098 0.0060 0.0127 0.0060 0.0078"/>
    <!-- largest joint speed [rad/s] a velocity command may ask for (not given in the thesis) -->
    <numeric name="max_joint_speed" data="1.0"/>
  </custom>

  <default>
    <default class="usm">
      <joint type="hinge" damping="3000" range="-1.0471975511965976 1.0471975511965976"/>
      <geom type="cylinder" contype="0" conaffinity="0" group="2" density="0"/>
      <site group="4" size="0.01"/>
      <default class="servo">
        <!-- kp = joint damping / 0.1 s: a first-order servo with a 100 ms time constant -->
        <position kp="30000" forcerange="-4000 4000" ctrlrange="-1.0471975511965976 1.0471975511965976"/>
      </default>
      <default class="module">
        <geom size="0.085" material="module" fluidshape="ellipsoid"/>
      </default>
      <default class="coupling">
        <geom size="0.085" material="coupling" fluidshape="ellipsoid"/>
      </default>
      <default class="knuckle">
        <geom type="sphere" size="0.085" material="coupling" group="1"/>
      </default>
      <default class="thruster">
        <geom type="cylinder" size="0.035 0.09" material="thruster" group="1"/>
        <site type="box" size="0.03 0.004 0.004" rgba="1 0.2 0.1 1" group="3"/>
        <motor gear="1 0 0 0 0 0" ctrlrange="-50 50"/>
      </default>
      <default class="yaw">
        <joint axis="0 0 1"/>
      </default>
      <default class="pitch">
        <joint axis="0 1 0"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="module" rgba="0.95 0.75 0.1 1" specular="0.4" shininess="0.3"/>
    <material name="coupling" rgba="0.55 0.55 0.58 1" specular="0.4" shininess="0.3"/>
    <material name="thruster" rgba="0.15 0.15 0.17 1"/>
  </asset>

  <worldbody>
    <body name="link0" childclass="usm" quat="0 1 0 0">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="1.65 3.4 -1.6" xyaxes="1 0 0 0 -1.6 -3.4"/>
      <inertial pos="0.303 0 0" mass="14.3" fullinertia="0.0579 0.3737 0.3737 0 0 0"/>
      <geom name="link0" class="module" fromto="0 0 0 0.620 0 0"/>
      <site name="cob0" pos="0.303 0 0"/>
      <site name="imu" pos="0 0 0"/>
      <body name="link1" pos="0.620 0 0">
        <joint name="joint1" class="yaw"/>
        <inertial pos="0.052 0 0" mass="6.0"
                  fullinertia="0.0163 0.0103 0.0163 1.647e-4 -9.143e-9 3.372e-7"/>
        <geom name="link1" class="coupling" fromto="0 0 0 0.104 0 0"/>
        <geom class="knuckle"/>
        <site name="cob1" pos="0.052 0 0"/>
        <body name="link2" pos="0.104 0 0">
          <joint name="joint2" class="pitch"/>
          <inertial pos="0.292 0 0.070" mass="12.7"
                    fullinertia="0.0487 0.3479 0.3479 -9.456e-5 -9.513e-5 -1.017e-6"/>
          <geom name="link2" class="module" fromto="0 0 0 0.584 0 0"/>
          <geom class="knuckle"/>
          <site name="cob2" pos="0.292 0 0"/>
          <site name="thruster1" class="thruster" pos="0.237 0 0" quat="0.7071067811865476 0 -0.7071067811865476 0"/>
          <site name="thruster2" class="thruster" pos="0.347 0 0" quat="0.7071067811865476 0 0 0.7071067811865476"/>
          <geom class="thruster" pos="0.237 0 0"/>
          <geom class="thruster" pos="0.347 0 0" zaxis="0 1 0"/>
          <body name="link3" pos="0.584 0 0">
            <joint name="joint3" class="yaw"/>
            <inertial pos="0.052 0 0" mass="6.0"
                      fullinertia="0.0163 0.0103 0.0163 1.647e-4 -9.143e-9 3.372e-7"/>
            <geom name="link3" class="coupling" fromto="0 0 0 0.104 0 0"/>
            <geom class="knuckle"/>
            <site name="cob3" pos="0.052 0 0"/>
            <body name="link4" pos="0.104 0 0">
              <joint name="joint4" class="pitch"/>
              <inertial pos="0.362 0 0.070" mass="9.8"
                        fullinertia="0.0506 0.3671 0.3826 -4.580e-5 -1.238e-5 2.825e-6"/>
              <geom name="link4" class="module" fromto="0 0 0 0.726 0 0"/>
              <geom class="knuckle"/>
              <site name="cob4" pos="0.362 0 0"/>
              <site name="thruster3" class="thruster" pos="0.278 -0.100 0"/>
              <site name="thruster4" class="thruster" pos="0.278 0.100 0"/>
              <site name="thruster5" class="thruster" pos="0.488 0 0" quat="0.7071067811865476 0 -0.7071067811865476 0"/>
              <geom class="thruster" pos="0.278 -0.100 0" zaxis="1 0 0" size="0.035 0.03"/>
              <geom class="thruster" pos="0.278 0.100 0" zaxis="1 0 0" size="0.035 0.03"/>
              <geom class="thruster" pos="0.488 0 0"/>
              <body name="link5" pos="0.726 0 0">
                <joint name="joint5" class="yaw"/>
                <inertial pos="0.052 0 0" mass="6.0"
                          fullinertia="0.0163 0.0103 0.0163 1.647e-4 -9.143e-9 3.372e-7"/>
                <geom name="link5" class="coupling" fromto="0 0 0 0.104 0 0"/>
                <geom class="knuckle"/>
                <site name="cob5" pos="0.052 0 0"/>
                <body name="link6" pos="0.104 0 0">
                  <joint name="joint6" class="pitch"/>
                  <inertial pos="0.292 0 0.070" mass="12.7"
                            fullinertia="0.0487 0.3480 0.3480 -9.564e-5 -9.436e-5 2.5433e-6"/>
                  <geom name="link6" class="module" fromto="0 0 0 0.584 0 0"/>
                  <geom class="knuckle"/>
                  <site name="cob6" pos="0.292 0 0"/>
                  <site name="thruster6" class="thruster" pos="0.237 0 0" quat="0.7071067811865476 0 0 0.7071067811865476"/>
                  <site name="thruster7" class="thruster" pos="0.347 0 0" quat="0.7071067811865476 0 -0.7071067811865476 0"/>
                  <geom class="thruster" pos="0.237 0 0" zaxis="0 1 0"/>
                  <geom class="thruster" pos="0.347 0 0"/>
                  <body name="link7" pos="0.584 0 0">
                    <joint name="joint7" class="yaw"/>
                    <inertial pos="0.052 0 0" mass="6.0"
                              fullinertia="0.0163 0.0103 0.0163 1.647e-4 -9.143e-9 3.372e-7"/>
                    <geom name="link7" class="coupling" fromto="0 0 0 0.104 0 0"/>
                    <geom class="knuckle"/>
                    <site name="cob7" pos="0.052 0 0"/>
                    <body name="link8" pos="0.104 0 0">
                      <joint name="joint8" class="pitch"/>
                      <inertial pos="0.193 0 0" mass="7.8"
                                fullinertia="0.0302 0.0966 0.0968 3.4143e-5 9.1293e-6 1.3929e-6"/>
                      <geom name="link8" class="module" fromto="0 0 0 0.370 0 0"/>
                      <geom class="knuckle"/>
                      <site name="cob8" pos="0.193 0 0"/>
                      <site name="ee" pos="0.370 0 0" type="sphere" size="0.02" rgba="0.9 0.1 0.6 1" group="3"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="servo1" class="servo" joint="joint1"/>
    <position name="servo2" class="servo" joint="joint2"/>
    <position name="servo3" class="servo" joint="joint3"/>
    <position name="servo4" class="servo" joint="joint4"/>
    <position name="servo5" class="servo" joint="joint5"/>
    <position name="servo6" class="servo" joint="joint6"/>
    <position name="servo7" class="servo" joint="joint7"/>
    <position name="servo8" class="servo" joint="joint8"/>
    <motor name="thruster1" class="thruster" site="thruster1"/>
    <motor name="thruster2" class="thruster" site="thruster2"/>
    <motor name="thruster3" class="thruster" site="thruster3"/>
    <motor name="thruster4" class="thruster" site="thruster4"/>
    <motor name="thruster5" class="thruster" site="thruster5"/>
    <motor name="thruster6" class="thruster" site="thruster6"/>
    <motor name="thruster7" class="thruster" site="thruster7"/>
  </actuator>

  <sensor>
    <!-- joint encoders -->
    <jointpos name="joint1_pos" joint="joint1"/>
    <jointpos name="joint2_pos" joint="joint2"/>
    <jointpos name="joint3_pos" joint="joint3"/>
    <jointpos name="joint4_pos" joint="joint4"/>
    <jointpos name="joint5_pos" joint="joint5"/>
    <jointpos name="joint6_pos" joint="joint6"/>
    <jointpos name="joint7_pos" joint="joint7"/>
    <jointpos name="joint8_pos" joint="joint8"/>
    <jointvel name="joint1_vel" joint="joint1"/>
    <jointvel name="joint2_vel" joint="joint2"/>
    <jointvel name="joint3_vel" joint="joint3"/>
    <jointvel name="joint4_vel" joint="joint4"/>
    <jointvel name="joint5_vel" joint="joint5"/>
    <jointvel name="joint6_vel" joint="joint6"/>
    <jointvel name="joint7_vel" joint="joint7"/>
    <jointvel name="joint8_vel" joint="joint8"/>
    <!-- base navigation: position fix, IMU orientation, DVL velocity and gyroscope (base frame) -->
    <framepos name="base_pos" objtype="site" objname="imu"/>
    <framequat name="base_quat" objtype="site" objname="imu"/>
    <velocimeter name="base_lin_vel" site="imu"/>
    <gyro name="base_ang_vel" site="imu"/>
    <!-- end-effector pose and twist in the world frame -->
    <framepos name="ee_pos" objtype="site" objname="ee"/>
    <framequat name="ee_quat" objtype="site" objname="ee"/>
    <framelinvel name="ee_lin_vel" objtype="site" objname="ee"/>
    <frameangvel name="ee_ang_vel" objtype="site" objname="ee"/>
  </sensor>

  <keyframe>
    <!-- home: every joint at zero (a kinematic singularity: straight robot) -->
    <key name="home" qpos="0 0 0 0 1 0 0  0 0 0 0 0 0 0 0"
         ctrl="0 0 0 0 0 0 0 0  0 0 0 0 0 0 0"/>
    <!-- twitch: q0 of eq. 4.3, (0, 5, 0, -5, 0, 5, 0, -5) deg -->
    <key name="twitch"
         qpos="0 0 0 0 1 0 0  0 0.08726646259971647 0 -0.08726646259971647 0 0.08726646259971647 0 -0.08726646259971647"
         ctrl="0 0.08726646259971647 0 -0.08726646259971647 0 0.08726646259971647 0 -0.08726646259971647  0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
