<!-- eigenskill hole-search cell (§5, Fig. 7): two kinematic grippers. Gripper A ("slat_hand")
     holds a Baufix-like wooden slat with a hole; its hand camera looks through the hole at about 30°.
     Gripper B ("screw_hand") holds a screw below the slat, head up; the screw sits on a compliant
     slide joint (a spring), so positioning B above contact presses the head against the slat, and
     the wrist force/torque sensor of B feels the contact. A black patch on the table is where the
     slat lay when it was grasped (§5.1: the hole then shows the black desk top).
     Goal: the hole exactly above the screw, A at the pose in this file. Units: m, kg, s. -->
<mujoco model="eigenskill_hole">
  <option timestep="0.002" gravity="0 0 -9.81"/>
  <visual>
    <global offwidth="256" offheight="192"/>
    <quality shadowsize="1024"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.55 0.6 0.65" rgb2="0.35 0.4 0.45"
             width="512" height="512" mark="random" random="0.15" markrgb="0.9 0.9 0.85"/>
    <material name="table" texture="floor" texrepeat="40 40" reflectance="0"/>
    <texture name="grain" type="2d" builtin="gradient" rgb1="0.9 0.76 0.52" rgb2="0.72 0.56 0.34" width="64" height="64"/>
    <material name="slat" texture="grain" rgba="1 1 1 1"/>
    <material name="hole" rgba="0.08 0.05 0.03 1"/>
    <material name="black" rgba="0.02 0.02 0.02 1"/>
    <material name="screw" rgba="0.95 0.45 0.08 1"/>
    <material name="slot" rgba="0.25 0.08 0.02 1"/>
    <material name="finger" rgba="0.22 0.22 0.25 1"/>
  </asset>
  <worldbody>
    <light name="top" pos="0.2 -0.3 1.2" dir="-0.1 0.25 -1" diffuse="0.65 0.65 0.65" castshadow="true"/>
    <light name="side" pos="-0.5 0.4 0.8" dir="0.5 -0.4 -0.8" diffuse="0.25 0.25 0.3" castshadow="false"/>
    <geom name="table" type="plane" size="1 1 0.01" material="table"/>
    <geom name="desk_black" type="box" size="0.1 0.05 0.0005" pos="0.3 0 0.0005" material="black"/>
    <!-- clutter on the table, seen through the hole as the slat moves -->
    <geom type="box" size="0.015 0.015 0.015" pos="0.03 0.05 0.015" rgba="0.85 0.12 0.1 1"/>
    <geom type="box" size="0.07 0.0125 0.004" pos="-0.05 -0.02 0.004" euler="0 0 35" rgba="0.86 0.72 0.48 1"/>
    <geom type="cylinder" size="0.02 0.01" pos="0.04 -0.04 0.01" rgba="0.1 0.5 0.2 1"/>
    <!-- gripper A holding the slat; the hole is at A's origin -->
    <body name="slat_hand" mocap="true" pos="0 0 0.2">
      <camera name="handcam" pos="0 -0.025 0.043" euler="30 0 0" fovy="30"/>
      <geom type="box" size="0.006 0.02 0.03" pos="-0.055 0 0.032" material="finger" contype="0" conaffinity="0"/>
      <geom type="box" size="0.006 0.004 0.012" pos="-0.055 0.0165 0.0" material="finger" contype="0" conaffinity="0"/>
      <geom type="box" size="0.006 0.004 0.012" pos="-0.055 -0.0165 0.0" material="finger" contype="0" conaffinity="0"/>
      <body name="slat" pos="0 0 0">
        <geom type="box" size="0.03275 0.01250 0.002" pos="-0.03725 0.00000 0" material="slat"/>
        <geom type="box" size="0.03275 0.01250 0.002" pos="0.03725 0.00000 0" material="slat"/>
        <geom type="box" size="0.00450 0.00400 0.002" pos="0.00000 -0.00850 0" material="slat"/>
        <geom type="box" size="0.00450 0.00400 0.002" pos="0.00000 0.00850 0" material="slat"/>
        <geom type="cylinder" size="0.0045 0.0002" pos="-0.05 0 0.0021" material="hole" contype="0" conaffinity="0"/>
        <geom type="cylinder" size="0.0045 0.0002" pos="0.05 0 0.0021" material="hole" contype="0" conaffinity="0"/>
      </body>
    </body>
    <!-- gripper B holding the screw, head up, on a compliant slide joint -->
    <body name="screw_hand" mocap="true" pos="0 0 0.19">
      <geom type="box" size="0.012 0.004 0.008" pos="0 0.0065 -0.016" material="finger" contype="0" conaffinity="0"/>
      <geom type="box" size="0.012 0.004 0.008" pos="0 -0.0065 -0.016" material="finger" contype="0" conaffinity="0"/>
      <geom type="box" size="0.014 0.014 0.006" pos="0 0 -0.03" material="finger" contype="0" conaffinity="0"/>
      <body name="screw" pos="0 0 0">
        <joint name="compliance" type="slide" axis="0 0 1" stiffness="400" damping="4" range="-0.008 0.008" limited="true"/>
        <site name="screw_ft" pos="0 0 -0.01" size="0.002" rgba="0 0 0 0"/>
        <geom type="cylinder" size="0.004 0.0015" pos="0 0 0" material="screw" contype="0" conaffinity="0" mass="0.004"/>
        <geom type="box" size="0.0036 0.0006 0.0002" pos="0 0 0.0014" material="slot" contype="0" conaffinity="0" mass="0"/>
        <geom type="cylinder" size="0.0022 0.012" pos="0 0 -0.0135" material="screw" contype="0" conaffinity="0" mass="0.006"/>
        <!-- the flat head's contact surface (invisible): a disc of small spheres whose rim centres lie
             0.1 mm inside the head's 4 mm radius (a flat head does not catch on the hole's edge within
             the 0.3 mm tolerance), tops at the head's top face (sphere-box contacts are analytic) -->
        <geom type="sphere" size="0.0005" pos="0 0 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00130 0.00000 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00092 0.00092 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00000 0.00130 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00092 0.00092 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00130 0.00000 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00092 -0.00092 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00000 -0.00130 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00092 -0.00092 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00270 0.00000 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00191 0.00191 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00000 0.00270 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00191 0.00191 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00270 0.00000 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00191 -0.00191 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00000 -0.00270 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00191 -0.00191 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00390 0.00000 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00377 0.00101 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00338 0.00195 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00276 0.00276 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00195 0.00338 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00101 0.00377 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00000 0.00390 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00101 0.00377 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00195 0.00338 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00276 0.00276 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00338 0.00195 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00377 0.00101 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00390 0.00000 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00377 -0.00101 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00338 -0.00195 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00276 -0.00276 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00195 -0.00338 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00101 -0.00377 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="-0.00000 -0.00390 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00101 -0.00377 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00195 -0.00338 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00276 -0.00276 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00338 -0.00195 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
        <geom type="sphere" size="0.0005" pos="0.00377 -0.00101 0.001" rgba="0 0 0 0" group="3" mass="0.0001"/>
      </body>
    </body>
  </worldbody>
  <sensor>
    <force name="wrist_force" site="screw_ft"/>
    <torque name="wrist_torque" site="screw_ft"/>
  </sensor>
</mujoco>
