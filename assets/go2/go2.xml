<!--
  Unitree Go2, omnimimic-jax model. Inertial, kinematic and limit numbers: unitree_ros go2_description
  URDF (BSD-3-Clause); see README.md beside this file for the source, the symmetrisation and the choices.
  This one file is loaded by MuJoCo/MJX (through scene.xml) and by pinocchio.buildModelFromMJCF.
-->
<mujoco model="go2">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <option timestep="0.005" integrator="Euler" cone="pyramidal" iterations="1" ls_iterations="4">
    <flag eulerdamp="disable"/>
  </option>

  <default>
    <default class="go2">
      <!-- Rotor inertia and viscous joint damping, equal on every joint so that left and right match. -->
      <joint axis="0 1 0" damping="0.1" armature="0.01" frictionloss="0"/>
      <geom contype="0" conaffinity="0"/>
      <default class="hip">
        <joint axis="1 0 0" range="-1.0472 1.0472"/>
        <motor ctrlrange="-23.7 23.7"/>
      </default>
      <default class="thigh_front">
        <joint range="-1.5708 3.4907"/>
      </default>
      <default class="thigh_rear">
        <joint range="-0.5236 4.5379"/>
      </default>
      <default class="calf">
        <joint range="-2.7227 -0.83776"/>
        <motor ctrlrange="-35.55 35.55"/>
      </default>
      <default class="visual">
        <geom group="2" rgba="0.75 0.75 0.78 1"/>
      </default>
      <default class="foot">
        <!-- The only collision geoms: a 22 mm sphere per foot, 2 mm behind the foot frame
             (pos is given on each element: Pinocchio does not apply class defaults of pos). -->
        <geom type="sphere" size="0.022" contype="1" conaffinity="0" condim="3"
          friction="1 0.005 0.0001" priority="1" group="3" rgba="0.1 0.1 0.1 1"/>
        <site type="sphere" size="0.024" group="4"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.35" childclass="go2">
      <freejoint name="root"/>
      <inertial pos="0.021112 0 -0.005366" mass="6.921" fullinertia="0.02448 0.098077 0.107 0 0.0014849 0"/>
      <geom class="visual" type="box" size="0.1881 0.04675 0.057" rgba="0.25 0.25 0.3 1"/>
      <geom class="visual" type="cylinder" size="0.05 0.045" pos="0.285 0 0.01"/>
      <site name="imu" pos="-0.02557 0 0.04232" size="0.01"/>
      <body name="FL_hip" pos="0.1934 0.0465 0">
        <inertial pos="-0.0054 0.00194 -0.000105" mass="0.678" fullinertia="0.00048 0.000884 0.000596 -3.01e-06 1.11e-06 -1.42e-06"/>
        <joint name="FL_hip_joint" class="hip"/>
        <geom class="visual" type="cylinder" size="0.046 0.02" pos="0 0.08 0" euler="1.5707963267948966 0 0"/>
        <body name="FL_thigh" pos="0 0.0955 0">
          <inertial pos="-0.00374 -0.0223 -0.0327" mass="1.152" fullinertia="0.00584 0.0058 0.00103 8.72e-05 -0.000289 0.000808"/>
          <joint name="FL_thigh_joint" class="thigh_front"/>
          <geom class="visual" type="capsule" size="0.017" fromto="0 0 0 0 0 -0.213" rgba="0.75 0.75 0.78 1"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.00548 -0.000975 -0.115" mass="0.154" fullinertia="0.00108 0.0011 3.29e-05 3.4e-07 1.72e-05 8.28e-06"/>
            <joint name="FL_calf_joint" class="calf"/>
            <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0.006 0 -0.2" rgba="0.2 0.2 0.2 1"/>
            <body name="FL_foot" pos="0 0 -0.213">
              <inertial pos="0 0 0" mass="0.04" fullinertia="9.6e-06 9.6e-06 9.6e-06 0 0 0"/>
              <geom name="FL_foot" class="foot" pos="-0.002 0 0"/>
              <site name="FL_foot" class="foot" pos="-0.002 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <body name="FR_hip" pos="0.1934 -0.0465 0">
        <inertial pos="-0.0054 -0.00194 -0.000105" mass="0.678" fullinertia="0.00048 0.000884 0.000596 3.01e-06 1.11e-06 1.42e-06"/>
        <joint name="FR_hip_joint" class="hip"/>
        <geom class="visual" type="cylinder" size="0.046 0.02" pos="0 -0.08 0" euler="1.5707963267948966 0 0"/>
        <body name="FR_thigh" pos="0 -0.0955 0">
          <inertial pos="-0.00374 0.0223 -0.0327" mass="1.152" fullinertia="0.00584 0.0058 0.00103 -8.72e-05 -0.000289 -0.000808"/>
          <joint name="FR_thigh_joint" class="thigh_front"/>
          <geom class="visual" type="capsule" size="0.017" fromto="0 0 0 0 0 -0.213" rgba="0.55 0.55 0.6 1"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0.00548 0.000975 -0.115" mass="0.154" fullinertia="0.00108 0.0011 3.29e-05 -3.4e-07 1.72e-05 -8.28e-06"/>
            <joint name="FR_calf_joint" class="calf"/>
            <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0.006 0 -0.2" rgba="0.2 0.2 0.2 1"/>
            <body name="FR_foot" pos="0 0 -0.213">
              <inertial pos="0 0 0" mass="0.04" fullinertia="9.6e-06 9.6e-06 9.6e-06 0 0 0"/>
              <geom name="FR_foot" class="foot" pos="-0.002 0 0"/>
              <site name="FR_foot" class="foot" pos="-0.002 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.1934 0.0465 0">
        <inertial pos="0.0054 0.00194 -0.000105" mass="0.678" fullinertia="0.00048 0.000884 0.000596 3.01e-06 -1.11e-06 -1.42e-06"/>
        <joint name="RL_hip_joint" class="hip"/>
        <geom class="visual" type="cylinder" size="0.046 0.02" pos="0 0.08 0" euler="1.5707963267948966 0 0"/>
        <body name="RL_thigh" pos="0 0.0955 0">
          <inertial pos="-0.00374 -0.0223 -0.0327" mass="1.152" fullinertia="0.00584 0.0058 0.00103 8.72e-05 -0.000289 0.000808"/>
          <joint name="RL_thigh_joint" class="thigh_rear"/>
          <geom class="visual" type="capsule" size="0.017" fromto="0 0 0 0 0 -0.213" rgba="0.75 0.75 0.78 1"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.00548 -0.000975 -0.115" mass="0.154" fullinertia="0.00108 0.0011 3.29e-05 3.4e-07 1.72e-05 8.28e-06"/>
            <joint name="RL_calf_joint" class="calf"/>
            <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0.006 0 -0.2" rgba="0.2 0.2 0.2 1"/>
            <body name="RL_foot" pos="0 0 -0.213">
              <inertial pos="0 0 0" mass="0.04" fullinertia="9.6e-06 9.6e-06 9.6e-06 0 0 0"/>
              <geom name="RL_foot" class="foot" pos="-0.002 0 0"/>
              <site name="RL_foot" class="foot" pos="-0.002 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.1934 -0.0465 0">
        <inertial pos="0.0054 -0.00194 -0.000105" mass="0.678" fullinertia="0.00048 0.000884 0.000596 -3.01e-06 -1.11e-06 1.42e-06"/>
        <joint name="RR_hip_joint" class="hip"/>
        <geom class="visual" type="cylinder" size="0.046 0.02" pos="0 -0.08 0" euler="1.5707963267948966 0 0"/>
        <body name="RR_thigh" pos="0 -0.0955 0">
          <inertial pos="-0.00374 0.0223 -0.0327" mass="1.152" fullinertia="0.00584 0.0058 0.00103 -8.72e-05 -0.000289 -0.000808"/>
          <joint name="RR_thigh_joint" class="thigh_rear"/>
          <geom class="visual" type="capsule" size="0.017" fromto="0 0 0 0 0 -0.213" rgba="0.55 0.55 0.6 1"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.00548 0.000975 -0.115" mass="0.154" fullinertia="0.00108 0.0011 3.29e-05 -3.4e-07 1.72e-05 -8.28e-06"/>
            <joint name="RR_calf_joint" class="calf"/>
            <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0.006 0 -0.2" rgba="0.2 0.2 0.2 1"/>
            <body name="RR_foot" pos="0 0 -0.213">
              <inertial pos="0 0 0" mass="0.04" fullinertia="9.6e-06 9.6e-06 9.6e-06 0 0 0"/>
              <geom name="RR_foot" class="foot" pos="-0.002 0 0"/>
              <site name="RR_foot" class="foot" pos="-0.002 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="FL_hip" joint="FL_hip_joint" class="hip"/>
    <motor name="FL_thigh" joint="FL_thigh_joint" class="hip"/>
    <motor name="FL_calf" joint="FL_calf_joint" class="calf"/>
    <motor name="FR_hip" joint="FR_hip_joint" class="hip"/>
    <motor name="FR_thigh" joint="FR_thigh_joint" class="hip"/>
    <motor name="FR_calf" joint="FR_calf_joint" class="calf"/>
    <motor name="RL_hip" joint="RL_hip_joint" class="hip"/>
    <motor name="RL_thigh" joint="RL_thigh_joint" class="hip"/>
    <motor name="RL_calf" joint="RL_calf_joint" class="calf"/>
    <motor name="RR_hip" joint="RR_hip_joint" class="hip"/>
    <motor name="RR_thigh" joint="RR_thigh_joint" class="hip"/>
    <motor name="RR_calf" joint="RR_calf_joint" class="calf"/>
  </actuator>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
