<!--
  The static world: floor, wheelchair and table. World frame: origin on the floor under the seat
  centre, x forward, y left, z up. Static geoms use contype=1 conaffinity=2 so they collide with
  the arm (contype=2 conaffinity=1) and the objects, not with each other.
-->
<mujoco model="world">
  <compiler angle="radian" autolimits="true"/>

  <!-- 500 Hz physics; elliptic friction cones with impratio 10 keep grasped objects from
       creeping out of the jaws. multiccd gives box-on-cylinder contacts several points (on by
       default in MuJoCo 4, stated for older versions). autoreset is off so that a diverging
       simulation keeps its state and is reported as sim_unstable instead of jumping to qpos0. -->
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10">
    <flag multiccd="enable" autoreset="disable"/>
  </option>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="960" azimuth="200" elevation="-25"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.85 0.88 0.92" rgb2="0.55 0.6 0.68"
             width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.78 0.78 0.76" rgb2="0.7 0.7 0.68"
             width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="6 6" reflectance="0.05"/>
    <material name="wood" rgba="0.62 0.45 0.3 1"/>
    <material name="frame" rgba="0.55 0.57 0.6 1" specular="0.6"/>
    <material name="cushion" rgba="0.15 0.22 0.35 1"/>
    <material name="tyre" rgba="0.08 0.08 0.08 1"/>
  </asset>

  <default>
    <default class="static">
      <geom contype="1" conaffinity="2" friction="0.8 0.005 0.0001"/>
      <default class="static_visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0.4 -0.6 2.6" dir="0 0 -1" directional="false" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <geom name="floor" class="static" type="plane" size="3 3 0.05" material="floor"/>

    <!-- overview: from the front left, showing the chair, the arm and the table. -->
    <camera name="overview" pos="2.1 0.9 1.8" xyaxes="-0.592 0.806 0 -0.378 -0.278 0.883" fovy="38"/>
    <!-- side: from the left, level with the table top: shows heights (approach below the edge). -->
    <camera name="side" pos="0.5 1.7 1.0" xyaxes="-1 0 0 0 -0.118 0.993" fovy="50"/>

    <!-- Wheelchair: seat, back, armrests, drive wheels, casters, footrest. -->
    <body name="wheelchair" childclass="static">
      <geom name="seat" type="box" size="0.22 0.22 0.04" pos="0 0 0.48" material="cushion"/>
      <geom name="back" type="box" size="0.03 0.22 0.24" pos="-0.25 0 0.76" euler="0 -0.12 0"
            material="cushion"/>
      <geom name="armrest_left" type="box" size="0.18 0.03 0.02" pos="-0.03 0.26 0.66" material="frame"/>
      <geom name="armrest_right" type="box" size="0.18 0.03 0.02" pos="-0.03 -0.26 0.66" material="frame"/>
      <geom name="post_left" type="capsule" fromto="0.12 0.26 0.44 0.12 0.26 0.64" size="0.012" material="frame"/>
      <geom name="post_right" type="capsule" fromto="0.12 -0.26 0.44 0.12 -0.26 0.64" size="0.012" material="frame"/>
      <!-- Arm mount at the front of the right armrest; its top face carries the arm base. -->
      <geom name="arm_mount" type="box" size="0.06 0.06 0.03" pos="0.2 -0.30 0.67" material="frame"/>
      <geom name="mount_strut" type="capsule" fromto="0.12 -0.27 0.66 0.2 -0.30 0.64" size="0.015" material="frame"/>
      <geom name="wheel_left" type="cylinder" size="0.30 0.018" pos="-0.12 0.31 0.30" euler="1.5708 0 0" material="tyre"/>
      <geom name="wheel_right" type="cylinder" size="0.30 0.018" pos="-0.12 -0.31 0.30" euler="1.5708 0 0" material="tyre"/>
      <geom name="caster_left" type="cylinder" size="0.07 0.015" pos="0.22 0.2 0.07" euler="1.5708 0 0" material="tyre"/>
      <geom name="caster_right" type="cylinder" size="0.07 0.015" pos="0.22 -0.2 0.07" euler="1.5708 0 0" material="tyre"/>
      <geom name="frame_low" type="box" size="0.2 0.2 0.015" pos="0 0 0.40" material="frame"/>
      <geom name="leg_rest" type="capsule" fromto="0.2 0 0.42 0.38 0 0.12" size="0.02" material="frame"/>
      <geom name="footrest" type="box" size="0.08 0.18 0.01" pos="0.4 0 0.1" material="frame"/>
    </body>

    <!-- Table: top at z = 0.72, near edge at x = 0.55, centred to the right of the chair. -->
    <body name="table" childclass="static">
      <!-- priority: the wood's friction holds for everything on the table, the thermos's foot too. -->
      <geom name="table_top" type="box" size="0.4 0.5 0.02" pos="0.95 -0.55 0.70" material="wood"
            priority="3"/>
      <geom name="table_leg1" type="box" size="0.025 0.025 0.34" pos="0.6 -0.1 0.34" material="wood"/>
      <geom name="table_leg2" type="box" size="0.025 0.025 0.34" pos="0.6 -1.0 0.34" material="wood"/>
      <geom name="table_leg3" type="box" size="0.025 0.025 0.34" pos="1.3 -0.1 0.34" material="wood"/>
      <geom name="table_leg4" type="box" size="0.025 0.025 0.34" pos="1.3 -1.0 0.34" material="wood"/>
    </body>
  </worldbody>
</mujoco>
