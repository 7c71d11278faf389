<!--
  Scenario thermos: a 0.25 m thermos at the cup-edge place; its 0.13 m wide foot does not fit in the open gripper.
  Includes the static world and the arm; the object has a free joint and its frame (site
  "object") is at the centre of its bottom face.
-->
<mujoco model="thermos">
  <include file="world.xml"/>
  <include file="arm.xml"/>

  <default>
    <default class="object">
      <geom contype="3" conaffinity="3" condim="4" friction="1 0.005 0.0001" group="3"
            rgba="0.4 0.6 0.9 0.4"/>
    </default>
    <default class="object_visual">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
    </default>
  </default>

  <worldbody>
    <body name="object" pos="0.65 -0.65 0.72">
      <freejoint name="object"/>
      <!-- Thermos: 0.25 m tall; the lower 0.12 m is a foot of radius 0.065 m (0.13 m wide, wider
           than the 0.102 m open gripper), the upper part a body of radius 0.04 m that the gripper
           fits. The foot is polished steel: its low friction takes precedence over the pads'
           (priority 2), so jaws that close on its curved front slide off instead of wedging. -->
      <geom name="object_foot_col" class="object" type="cylinder" size="0.065 0.06" pos="0 0 0.06"
            mass="0.3" friction="0.3 0.005 0.0001" priority="2"/>
      <geom name="object_col" class="object" type="cylinder" size="0.04 0.065" pos="0 0 0.185" mass="0.15"/>
      <geom class="object_visual" type="cylinder" size="0.065 0.06" pos="0 0 0.06" rgba="0.2 0.45 0.75 1"/>
      <geom class="object_visual" type="cylinder" size="0.04 0.065" pos="0 0 0.185" rgba="0.75 0.78 0.8 1"/>
      <geom class="object_visual" type="cylinder" size="0.042 0.012" pos="0 0 0.238" rgba="0.15 0.15 0.15 1"/>
      <site name="object" pos="0 0 0" size="0.005" group="4"/>
    </body>
  </worldbody>

  <keyframe>
    <!-- rest: raised in front of the user, TCP 2 cm below the table top's height and 0.15 m in
         front of its near edge, gripper pitched 20 deg down. -->
    <key name="rest" qpos="-0.784 1.427 -0.604 -1.966 -0.959 -1.826 0.186 0.045 0.045 0.65 -0.65 0.72 1 0 0 0" ctrl="-0.784 1.427 -0.604 -1.966 -0.959 -1.826 0.186 0.045"/>
    <!-- home: TCP 0.13 m above the cup-edge cup and 0.10 m to its right, gripper horizontal, +x. -->
    <key name="home" qpos="-0.653 0.943 -0.565 -1.715 -0.866 -1.596 0.704 0.045 0.045 0.65 -0.65 0.72 1 0 0 0" ctrl="-0.653 0.943 -0.565 -1.715 -0.866 -1.596 0.704 0.045"/>
  </keyframe>
</mujoco>
