<!--
  A 7-DoF lightweight arm with KUKA LWR 4+ proportions and a parallel-jaw gripper.

  Kinematics (joint axes z y z y z y z, like the LWR/iiwa): base to shoulder 0.31 m, upper arm
  0.40 m, forearm 0.39 m, wrist to flange 0.078 m. Joint ranges, joint speed limits (in the
  `user` field of each joint, rad/s) and torque limits are the LWR 4+ data-sheet figures.
  The base sits on the wheelchair's right armrest mount at (0.2, -0.30, 0.70) in the world.

  Gripper: two slide joints coupled by an equality, driven through a tendon by one position
  actuator whose force limit (100 N on the tendon, 50 N per finger) bounds the squeeze force.
  Each finger travels 0.045 m; the pads are 0.012 m apart when closed and 0.102 m apart when
  open. Pads: friction 1.8, condim 4 (torsional friction), stiff contacts (solref 4 ms), and
  priority so that their friction is the one used. The `tcp` site lies between the pads; its
  z axis is the approach direction and its y axis the closing direction.

  Actuators: position servos with kp from 4000 N m/rad (shoulder) to 400 N m/rad (flange),
  critically damped (dampratio 1), torque-limited; joint armature models the reflected rotor
  inertia of the harmonic drives and keeps the stiff servos stable at a 2 ms step.

  The arm and gripper bodies use gravcomp="1" with actuatorgravcomp on the joints: like the real
  LWR's joint controller, the actuators add the gravity torque (within their torque limits), so
  the position loop only has to track. A held object is not compensated.
-->
<mujoco model="lwr_arm">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="arm">
      <joint damping="0.5" armature="0.1" limited="true" actuatorgravcomp="true"/>
      <position inheritrange="1" dampratio="1"/>
      <default class="arm_visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0" rgba="0.93 0.5 0.15 1"/>
        <default class="arm_visual_dark">
          <geom rgba="0.25 0.25 0.27 1"/>
        </default>
      </default>
      <default class="arm_collision">
        <geom type="capsule" contype="2" conaffinity="1" group="3" rgba="0.4 0.6 0.9 0.4"/>
      </default>
      <default class="finger">
        <joint type="slide" range="0 0.045" damping="2" armature="0.01"/>
        <geom type="box" contype="2" conaffinity="1" group="3" friction="1 0.005 0.0001"
              rgba="0.4 0.6 0.9 0.4"/>
        <default class="pad">
          <geom friction="1.8 0.02 0.0001" condim="4" solref="0.004 1" solimp="0.95 0.99 0.001"
                priority="1"/>
        </default>
        <default class="finger_visual">
          <geom contype="0" conaffinity="0" group="2" density="0" rgba="0.2 0.2 0.22 1"/>
        </default>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="link0" pos="0.2 -0.30 0.70" childclass="arm">
      <geom class="arm_visual_dark" type="cylinder" size="0.07 0.055" pos="0 0 0.055"/>
      <geom class="arm_collision" type="cylinder" size="0.07 0.055" pos="0 0 0.055" mass="2"/>
      <body name="link1" pos="0 0 0.11" gravcomp="1">
        <joint name="a1" axis="0 0 1" range="-2.967 2.967" armature="0.3" user="1.920"/>
        <geom class="arm_visual" fromto="0 0 0.03 0 0 0.2" size="0.065"/>
        <geom class="arm_collision" name="link1_col" fromto="0 0 0.03 0 0 0.2" size="0.065" mass="4"/>
        <body name="link2" pos="0 0 0.20" gravcomp="1">
          <joint name="a2" axis="0 1 0" range="-2.094 2.094" armature="0.3" user="1.920"/>
          <geom class="arm_visual_dark" type="sphere" size="0.07"/>
          <geom class="arm_visual" fromto="0 0 0.02 0 0 0.2" size="0.062"/>
          <geom class="arm_collision" name="link2_col" fromto="0 0 0 0 0 0.2" size="0.065" mass="4"/>
          <body name="link3" pos="0 0 0.20" gravcomp="1">
            <joint name="a3" axis="0 0 1" range="-2.967 2.967" armature="0.2" user="2.234"/>
            <geom class="arm_visual" fromto="0 0 0 0 0 0.18" size="0.06"/>
            <geom class="arm_collision" name="link3_col" fromto="0 0 0 0 0 0.18" size="0.062" mass="3"/>
            <body name="link4" pos="0 0 0.20" gravcomp="1">
              <joint name="a4" axis="0 -1 0" range="-2.094 2.094" armature="0.2" user="2.234"/>
              <geom class="arm_visual_dark" type="sphere" size="0.063"/>
              <geom class="arm_visual" fromto="0 0 0.02 0 0 0.19" size="0.057"/>
              <geom class="arm_collision" name="link4_col" fromto="0 0 0 0 0 0.19" size="0.06" mass="2.7"/>
              <body name="link5" pos="0 0 0.19" gravcomp="1">
                <joint name="a5" axis="0 0 1" range="-2.967 2.967" armature="0.1" user="3.560"/>
                <geom class="arm_visual" fromto="0 0 0 0 0 0.15" size="0.05"/>
                <geom class="arm_collision" name="link5_col" fromto="0 0 0 0 0 0.15" size="0.05" mass="1.7"/>
                <body name="link6" pos="0 0 0.20" gravcomp="1">
                  <joint name="a6" axis="0 1 0" range="-2.094 2.094" armature="0.05" user="3.211"/>
                  <geom class="arm_visual_dark" type="sphere" size="0.05"/>
                  <geom class="arm_collision" name="link6_col" type="sphere" size="0.05" mass="1.6"/>
                  <body name="link7" pos="0 0 0.078" gravcomp="1">
                    <joint name="a7" axis="0 0 1" range="-2.967 2.967" armature="0.05" user="3.211"/>
                    <geom class="arm_visual_dark" type="cylinder" size="0.04 0.012" pos="0 0 -0.012"/>
                    <site name="flange" size="0.005" group="4"/>
                    <!-- Gripper palm: narrow in x so that it passes low over the table top. -->
                    <body name="palm" pos="0 0 0.015" gravcomp="1">
                      <geom class="arm_visual_dark" type="box" size="0.024 0.07 0.015"/>
                      <geom class="arm_collision" name="palm_col" type="box" size="0.024 0.07 0.015"
                            mass="0.5"/>
                      <site name="tcp" pos="0 0 0.06" size="0.008" rgba="1 0.2 0.2 1" group="4"/>
                      <body name="finger_left" pos="0 0.006 0.015" gravcomp="1">
                        <joint class="finger" name="finger_left" axis="0 1 0"/>
                        <geom class="finger_visual" type="box" size="0.012 0.006 0.03" pos="0 0.006 0.03"/>
                        <geom class="finger" name="finger_left_col" size="0.012 0.006 0.03" pos="0 0.006 0.03"
                              mass="0.08"/>
                        <geom class="pad" name="pad_left" size="0.011 0.002 0.013" pos="0 0.002 0.045"
                              mass="0.01" rgba="0.1 0.1 0.1 1" group="2"/>
                      </body>
                      <body name="finger_right" pos="0 -0.006 0.015" gravcomp="1">
                        <joint class="finger" name="finger_right" axis="0 -1 0"/>
                        <geom class="finger_visual" type="box" size="0.012 0.006 0.03" pos="0 -0.006 0.03"/>
                        <geom class="finger" name="finger_right_col" size="0.012 0.006 0.03"
                              pos="0 -0.006 0.03" mass="0.08"/>
                        <geom class="pad" name="pad_right" size="0.011 0.002 0.013" pos="0 -0.002 0.045"
                              mass="0.01" rgba="0.1 0.1 0.1 1" group="2"/>
                      </body>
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

  <contact>
    <exclude body1="palm" body2="finger_left"/>
    <exclude body1="palm" body2="finger_right"/>
  </contact>

  <tendon>
    <fixed name="grip">
      <joint joint="finger_left" coef="0.5"/>
      <joint joint="finger_right" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint joint1="finger_left" joint2="finger_right" solref="0.005 1"/>
  </equality>

  <actuator>
    <position class="arm" name="a1" joint="a1" kp="4000" forcerange="-176 176"/>
    <position class="arm" name="a2" joint="a2" kp="4000" forcerange="-176 176"/>
    <position class="arm" name="a3" joint="a3" kp="2500" forcerange="-100 100"/>
    <position class="arm" name="a4" joint="a4" kp="2500" forcerange="-100 100"/>
    <position class="arm" name="a5" joint="a5" kp="1200" forcerange="-100 100"/>
    <position class="arm" name="a6" joint="a6" kp="800" forcerange="-38 38"/>
    <position class="arm" name="a7" joint="a7" kp="400" forcerange="-38 38"/>
    <!-- Tendon length is the mean finger travel; the force limit of 100 N on the tendon is
         50 N squeeze per finger (tendon coefficients 0.5). -->
    <position name="gripper" tendon="grip" kp="3000" dampratio="1" ctrlrange="0 0.045"
              forcerange="-100 100"/>
  </actuator>
</mujoco>
