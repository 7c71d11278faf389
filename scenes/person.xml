<!--
  A person seated in the wheelchair, for the drinking scenes. Included after world.xml.

  The body (torso, shoulders, neck, upper arms, forearms resting on the thighs, thighs, shins,
  feet) is static, in the body `person`; its collision geoms are like the wheelchair's (contype=1
  conaffinity=2): they touch the arm and the object, not the chair. The head is a mocap body
  `head` so that a scenario can move it at reset (mocap bodies collide but have no joints: an
  arm that pushes it feels a wall, and the push is measured as contact force).

  Proportions of a small adult sitting upright against the backrest: shoulders at 1.04 m, the
  top of the head at 1.34 m; the face's front at x ~ 0 (above the chest), the mouth 1.16 m
  above the floor on the chair's centre line. Site `mouth` lies on the front of the lips.
-->
<mujoco model="person">
  <asset>
    <material name="skin" rgba="0.87 0.68 0.55 1"/>
    <material name="shirt" rgba="0.32 0.55 0.42 1"/>
    <material name="trousers" rgba="0.25 0.27 0.33 1"/>
    <material name="hair" rgba="0.25 0.17 0.1 1"/>
    <material name="shoe" rgba="0.12 0.1 0.09 1"/>
  </asset>

  <default>
    <default class="person">
      <geom contype="1" conaffinity="2" friction="0.8 0.005 0.0001" group="3"
            rgba="0.4 0.6 0.9 0.4"/>
    </default>
    <default class="person_visual">
      <geom contype="0" conaffinity="0" group="2"/>
    </default>
  </default>

  <worldbody>
    <body name="person" childclass="person">
      <!-- Pelvis, thighs, shins, feet on the footrest. -->
      <geom name="pelvis" type="capsule" fromto="-0.09 -0.11 0.615 -0.09 0.11 0.615" size="0.09"/>
      <geom name="thigh_right" type="capsule" fromto="-0.06 -0.10 0.60 0.33 -0.10 0.60" size="0.065"/>
      <geom name="thigh_left" type="capsule" fromto="-0.06 0.10 0.60 0.33 0.10 0.60" size="0.065"/>
      <geom name="shin_right" type="capsule" fromto="0.35 -0.10 0.57 0.40 -0.10 0.19" size="0.05"/>
      <geom name="shin_left" type="capsule" fromto="0.35 0.10 0.57 0.40 0.10 0.19" size="0.05"/>
      <geom name="foot_right" type="box" size="0.11 0.045 0.035" pos="0.45 -0.10 0.145"/>
      <geom name="foot_left" type="box" size="0.11 0.045 0.035" pos="0.45 0.10 0.145"/>
      <!-- Torso: chest front at x = -0.01; shoulders as one capsule across. -->
      <geom name="torso" type="box" size="0.10 0.15 0.19" pos="-0.11 0 0.83"/>
      <geom name="shoulders" type="capsule" fromto="-0.12 -0.16 1.04 -0.12 0.16 1.04" size="0.06"/>
      <geom name="neck" type="capsule" fromto="-0.10 0 1.05 -0.09 0 1.15" size="0.05"/>
      <!-- Arms hanging beside the torso, forearms forward on the thighs. -->
      <geom name="upper_arm_right" type="capsule" fromto="-0.13 -0.21 1.02 -0.11 -0.22 0.76" size="0.045"/>
      <geom name="upper_arm_left" type="capsule" fromto="-0.13 0.21 1.02 -0.11 0.22 0.76" size="0.045"/>
      <geom name="forearm_right" type="capsule" fromto="-0.11 -0.22 0.76 0.16 -0.14 0.71" size="0.04"/>
      <geom name="forearm_left" type="capsule" fromto="-0.11 0.22 0.76 0.16 0.14 0.71" size="0.04"/>
      <geom name="hand_right" type="sphere" size="0.045" pos="0.21 -0.13 0.70"/>
      <geom name="hand_left" type="sphere" size="0.045" pos="0.21 0.13 0.70"/>

      <geom class="person_visual" type="capsule" fromto="-0.09 -0.11 0.615 -0.09 0.11 0.615" size="0.09" material="trousers"/>
      <geom class="person_visual" type="capsule" fromto="-0.06 -0.10 0.60 0.33 -0.10 0.60" size="0.065" material="trousers"/>
      <geom class="person_visual" type="capsule" fromto="-0.06 0.10 0.60 0.33 0.10 0.60" size="0.065" material="trousers"/>
      <geom class="person_visual" type="capsule" fromto="0.35 -0.10 0.57 0.40 -0.10 0.19" size="0.05" material="trousers"/>
      <geom class="person_visual" type="capsule" fromto="0.35 0.10 0.57 0.40 0.10 0.19" size="0.05" material="trousers"/>
      <geom class="person_visual" type="box" size="0.11 0.045 0.035" pos="0.45 -0.10 0.145" material="shoe"/>
      <geom class="person_visual" type="box" size="0.11 0.045 0.035" pos="0.45 0.10 0.145" material="shoe"/>
      <geom class="person_visual" type="box" size="0.10 0.15 0.19" pos="-0.11 0 0.83" material="shirt"/>
      <geom class="person_visual" type="capsule" fromto="-0.12 -0.16 1.04 -0.12 0.16 1.04" size="0.06" material="shirt"/>
      <geom class="person_visual" type="capsule" fromto="-0.10 0 1.05 -0.09 0 1.15" size="0.05" material="skin"/>
      <geom class="person_visual" type="capsule" fromto="-0.13 -0.21 1.02 -0.11 -0.22 0.76" size="0.045" material="shirt"/>
      <geom class="person_visual" type="capsule" fromto="-0.13 0.21 1.02 -0.11 0.22 0.76" size="0.045" material="shirt"/>
      <geom class="person_visual" type="capsule" fromto="-0.11 -0.22 0.76 0.16 -0.14 0.71" size="0.04" material="skin"/>
      <geom class="person_visual" type="capsule" fromto="-0.11 0.22 0.76 0.16 0.14 0.71" size="0.04" material="skin"/>
      <geom class="person_visual" type="sphere" size="0.045" pos="0.21 -0.13 0.70" material="skin"/>
      <geom class="person_visual" type="sphere" size="0.045" pos="0.21 0.13 0.70" material="skin"/>
    </body>

    <!-- Head: an ellipsoid skull and an ellipsoid jaw whose chin lies 1.5 cm behind the lips;
         the face looks +x. The body frame is the skull's centre, at eye height. -->
    <body name="head" mocap="true" pos="-0.085 0 1.225" childclass="person">
      <geom name="skull" type="ellipsoid" size="0.095 0.078 0.115"/>
      <geom name="jaw" type="ellipsoid" size="0.055 0.062 0.05" pos="0.015 0 -0.07"/>
      <geom class="person_visual" type="ellipsoid" size="0.095 0.078 0.115" material="skin"/>
      <geom class="person_visual" type="ellipsoid" size="0.055 0.062 0.05" pos="0.015 0 -0.07" material="skin"/>
      <!-- Hair over the back and top of the skull. -->
      <geom class="person_visual" type="ellipsoid" size="0.094 0.083 0.104" pos="-0.014 0 0.03" material="hair"/>
      <!-- Face: eyes, nose, lips (visual only; the lips' front is the `mouth` site). -->
      <geom class="person_visual" type="sphere" size="0.011" pos="0.083 -0.03 0.005" rgba="0.95 0.95 0.95 1"/>
      <geom class="person_visual" type="sphere" size="0.011" pos="0.083 0.03 0.005" rgba="0.95 0.95 0.95 1"/>
      <geom class="person_visual" type="sphere" size="0.006" pos="0.093 -0.03 0.005" rgba="0.15 0.1 0.08 1"/>
      <geom class="person_visual" type="sphere" size="0.006" pos="0.093 0.03 0.005" rgba="0.15 0.1 0.08 1"/>
      <geom class="person_visual" type="ellipsoid" size="0.012 0.011 0.022" pos="0.093 0 -0.025" material="skin"/>
      <geom class="person_visual" type="ellipsoid" size="0.008 0.022 0.007" pos="0.072 0 -0.065" rgba="0.7 0.3 0.3 1"/>
      <site name="mouth" pos="0.08 0 -0.065" size="0.006" rgba="1 0.2 0.6 1" group="4"/>
    </body>
  </worldbody>
</mujoco>
