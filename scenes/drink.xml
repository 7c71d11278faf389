<!--
  Scenario drink: the cup-edge scene with a person seated in the wheelchair (person.xml), for
  bringing the cup to the mouth. The cup is cup_edge.xml's, at the same place; the keyframes are
  cup_edge.xml's, with the mocap head's position (mpos) added.
  Includes the static world, the arm and the person; the object has a free joint and its frame
  (site "object") is at the centre of its bottom face.
-->
<mujoco model="drink">
  <include file="world.xml"/>
  <include file="arm.xml"/>
  <include file="person.xml"/>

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
    <!-- drink: from the front, over the table: the person, the arm, the cup at the mouth. -->
    <camera name="drink" pos="1.65 -0.12 1.55" xyaxes="-0.132 0.991 0 -0.359 -0.048 0.932" fovy="45"/>
    <body name="object" pos="0.65 -0.65 0.72">
      <freejoint name="object"/>
      <!-- Cup: radius 0.038 m, height 0.10 m, 0.2 kg. -->
      <geom name="object_col" class="object" type="cylinder" size="0.038 0.05" pos="0 0 0.05" mass="0.2"/>
      <geom class="object_visual" type="cylinder" size="0.038 0.05" pos="0 0 0.05" rgba="0.85 0.15 0.15 1"/>
      <geom class="object_visual" type="cylinder" size="0.032 0.001" pos="0 0 0.1" rgba="0.35 0.05 0.05 1"/>
      <geom class="object_visual" type="capsule" fromto="-0.03 -0.05 0.075 -0.03 -0.05 0.03" size="0.007"
            rgba="0.85 0.15 0.15 1"/>
      <site name="object" pos="0 0 0" size="0.005" group="4"/>
    </body>
  </worldbody>

  <keyframe>
    <!-- rest: raised in front of the user, TCP 2 cm below the table top's height and 0.15 m in
         front of its near edge, gripper pitched 20 deg down. -->
    <key name="rest" qpos="-0.784 1.427 -0.604 -1.966 -0.959 -1.826 0.186 0.045 0.045 0.65 -0.65 0.72 1 0 0 0" mpos="-0.085 0 1.225" ctrl="-0.784 1.427 -0.604 -1.966 -0.959 -1.826 0.186 0.045"/>
    <!-- home: TCP 0.13 m above the cup-edge cup and 0.10 m to its right, gripper horizontal, +x. -->
    <key name="home" qpos="-0.653 0.943 -0.565 -1.715 -0.866 -1.596 0.704 0.045 0.045 0.65 -0.65 0.72 1 0 0 0" mpos="-0.085 0 1.225" ctrl="-0.653 0.943 -0.565 -1.715 -0.866 -1.596 0.704 0.045"/>
  </keyframe>
</mujoco>
