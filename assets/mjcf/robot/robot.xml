<mujoco model="gat_robot">
  <!-- The GAT disinfection robot: three-wheeled holonomic base, lift/shoulder/wrist arm, UVC lamp
       house with an RGB and a ToF depth camera, a VLP-16-class LiDAR and a top RGB camera.
       Every number is explained in README.md next to this file. SI units, radians. -->
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="gat_robot">
      <joint armature="0.01" damping="0"/>
      <default class="visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom type="box" contype="1" conaffinity="1" group="3" density="0" condim="3"/>
      </default>
      <!-- The base is driven by velocity servos acting in the base frame (site transmission on
           base_site, no refsite), standing in for the omni-wheel drive's velocity controller. -->
      <default class="base_planar">
        <joint type="slide" damping="0" armature="0"/>
        <velocity kv="1500" ctrlrange="-0.8 0.8" forcerange="-250 250"/>
      </default>
      <default class="base_yaw">
        <joint type="hinge" damping="0" armature="0"/>
        <velocity kv="300" ctrlrange="-1.2 1.2" forcerange="-80 80"/>
      </default>
      <default class="lift">
        <joint type="slide" axis="0 0 1" range="0 1.3" damping="50" armature="1"/>
        <position kp="20000" dampratio="1" ctrlrange="0 1.3" forcerange="-600 600"/>
      </default>
      <default class="shoulder">
        <joint type="hinge" axis="0 -1 0" range="-1.4 1.5" damping="5" armature="0.5"/>
        <position kp="600" dampratio="1" ctrlrange="-1.4 1.5" forcerange="-80 80"/>
      </default>
      <default class="wrist">
        <joint type="hinge" axis="0 -1 0" range="-2.4 1.6" damping="0.5" armature="0.05"/>
        <position kp="60" dampratio="1" ctrlrange="-2.4 1.6" forcerange="-15 15"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="chassis_white" rgba="0.92 0.92 0.9 1"/>
    <material name="trim_dark" rgba="0.18 0.19 0.21 1"/>
    <material name="wheel_black" rgba="0.08 0.08 0.08 1"/>
    <material name="aluminium" rgba="0.72 0.74 0.76 1"/>
    <material name="arm_orange" rgba="0.95 0.5 0.12 1"/>
    <material name="lamp_grey" rgba="0.35 0.36 0.4 1"/>
    <material name="uvc_violet" rgba="0.55 0.3 0.95 1" emission="0.6"/>
    <material name="sensor_black" rgba="0.05 0.05 0.06 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="gat_robot">
      <!-- Slides then hinge in one body: the slides act along the world axes (MuJoCo applies a
           body's joints in order), the hinge turns the base about its own vertical axis. -->
      <joint name="base_x_joint" class="base_planar" axis="1 0 0"/>
      <joint name="base_y_joint" class="base_planar" axis="0 1 0"/>
      <joint name="base_yaw_joint" class="base_yaw" axis="0 0 1"/>
      <!-- 46 kg chassis (drives, batteries, PCs) + 5 kg mast, lumped. -->
      <inertial pos="-0.02 0 0.25" mass="51" diaginertia="2.6 2.6 2.1"/>
      <geom name="chassis_visual" class="visual" type="cylinder" size="0.3 0.12" pos="0 0 0.23"
        material="chassis_white"/>
      <geom name="bumper_visual" class="visual" type="cylinder" size="0.302 0.02" pos="0 0 0.13"
        material="trim_dark"/>
      <geom name="top_plate_visual" class="visual" type="cylinder" size="0.29 0.005" pos="0 0 0.355"
        material="trim_dark"/>
      <geom name="chassis_collision" class="collision" type="cylinder" size="0.3 0.12" pos="0 0 0.23"/>
      <!-- Omni wheels (152 mm), 120 deg apart, axles radial: drawn only; the base's motion is the
           planar joints'. -->
      <geom name="wheel_0_visual" class="visual" type="cylinder" size="0.076 0.025" pos="0.21 0 0.076"
        zaxis="1 0 0" material="wheel_black"/>
      <geom name="wheel_1_visual" class="visual" type="cylinder" size="0.076 0.025"
        pos="-0.105 0.181865 0.076" zaxis="-0.5 0.866025 0" material="wheel_black"/>
      <geom name="wheel_2_visual" class="visual" type="cylinder" size="0.076 0.025"
        pos="-0.105 -0.181865 0.076" zaxis="-0.5 -0.866025 0" material="wheel_black"/>
      <geom name="mast_visual" class="visual" size="0.04 0.06 0.7" pos="-0.1 0 1.06" material="aluminium"/>
      <geom name="mast_collision" class="collision" size="0.04 0.06 0.7" pos="-0.1 0 1.06"/>
      <geom name="lidar_visual" class="visual" type="cylinder" size="0.0515 0.03585" pos="0.17 0 0.39585"
        material="sensor_black"/>
      <geom name="lidar_collision" class="collision" type="cylinder" size="0.0515 0.03585"
        pos="0.17 0 0.39585"/>
      <geom name="top_camera_visual" class="visual" size="0.03 0.05 0.025" pos="-0.08 0 1.785"
        material="sensor_black"/>
      <site name="base_site" pos="0 0 0.2" size="0.02" group="4"/>
      <!-- VLP-16 optical centre 37.7 mm above its base (Velodyne VLP-16 user manual). -->
      <site name="lidar_site" pos="0.17 0 0.3977" size="0.01" group="4"/>
      <!-- Looks forward (+x), pitched 15 deg down; fovy from the 1/2.7" sensor and 2.7 mm lens. -->
      <camera name="top_camera" pos="-0.05 0 1.785" xyaxes="0 -1 0 0.258819 0 0.965926" fovy="61.93"/>
      <body name="lift_link" pos="-0.1 0 0.4" gravcomp="1">
        <joint name="lift_joint" class="lift"/>
        <inertial pos="0.02 0 0" mass="3" diaginertia="0.02 0.02 0.015"/>
        <geom name="carriage_visual" class="visual" size="0.07 0.08 0.06" pos="0.0 0 0"
          material="trim_dark"/>
        <geom name="carriage_collision" class="collision" size="0.07 0.08 0.06" pos="0.0 0 0"/>
        <body name="upper_arm" pos="0.1 0 0" gravcomp="1">
          <joint name="shoulder_joint" class="shoulder"/>
          <inertial pos="0.33 0 0" mass="2.5" diaginertia="0.004 0.09 0.09"/>
          <geom name="upper_arm_visual" class="visual" size="0.31 0.035 0.03" pos="0.34 0 0"
            material="arm_orange"/>
          <geom name="upper_arm_collision" class="collision" size="0.31 0.035 0.03" pos="0.34 0 0"/>
          <body name="lamp_house" pos="0.65 0 0" gravcomp="1">
            <joint name="wrist_joint" class="wrist"/>
            <!-- Lamp frame: +x is the optical axis at wrist_joint = 0. -->
            <inertial pos="0.1 0 0" mass="2" diaginertia="0.008 0.008 0.012"/>
            <geom name="lamp_housing_visual" class="visual" size="0.09 0.1 0.06" pos="0.11 0 0"
              material="lamp_grey"/>
            <geom name="lamp_emitter_visual" class="visual" size="0.003 0.085 0.045" pos="0.197 0 0"
              material="uvc_violet"/>
            <geom name="lamp_housing_collision" class="collision" size="0.09 0.1 0.06" pos="0.11 0 0"/>
            <site name="lamp_site" pos="0.2 0 0" zaxis="1 0 0" size="0.01" group="4"/>
            <camera name="lamp_rgb_camera" pos="0.205 0.06 0.07" xyaxes="0 -1 0 0 0 1" fovy="61.93"/>
            <camera name="lamp_depth_camera" pos="0.205 -0.06 0.07" xyaxes="0 -1 0 0 0 1" fovy="44"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="base_x" class="base_planar" site="base_site" gear="1 0 0 0 0 0"/>
    <velocity name="base_y" class="base_planar" site="base_site" gear="0 1 0 0 0 0"/>
    <velocity name="base_yaw" class="base_yaw" site="base_site" gear="0 0 0 0 0 1"/>
    <position name="lift" class="lift" joint="lift_joint"/>
    <position name="shoulder" class="shoulder" joint="shoulder_joint"/>
    <position name="wrist" class="wrist" joint="wrist_joint"/>
  </actuator>

  <keyframe>
    <!-- Stowed: arm folded up in front of the mast, lamp level, everything inside the base's
         0.30 m footprint radius. -->
    <key name="home" qpos="0 0 0 0.1 1.45 -1.45" ctrl="0 0 0 0.1 1.45 -1.45"/>
  </keyframe>
</mujoco>
