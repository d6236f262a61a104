<!-- eigenskill grasp cell (§4, Fig. 5): a kinematic hand with two fingers and a "self-viewing"
     hand camera that sees its own fingers and the part below; a 6-axis F/T sensor at the wrist.
     Baufix-like parts lie on a wooden table: the target cube with its holes, a slat and a screw.
     The hand's goal pose is the mocap body's pose in this file. Units: m, kg, s. -->
<mujoco model="eigenskill_grasp">
  <option timestep="0.002" gravity="0 0 -9.81"/>
  <visual>
    <global offwidth="192" offheight="144"/>
    <quality shadowsize="1024"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="wood" type="2d" builtin="checker" rgb1="0.78 0.66 0.48" rgb2="0.70 0.58 0.40"
             width="512" height="512" mark="random" random="0.08" markrgb="0.45 0.33 0.2"/>
    <material name="table" texture="wood" texrepeat="6 6" reflectance="0"/>
    <material name="cube" rgba="0.85 0.12 0.1 1"/>
    <material name="hole" rgba="0.05 0.02 0.02 1"/>
    <material name="slat" rgba="0.86 0.72 0.48 1"/>
    <material name="screw" rgba="0.95 0.8 0.1 1"/>
    <material name="finger" rgba="0.22 0.22 0.25 1"/>
    <material name="pad" rgba="0.1 0.35 0.6 1"/>
  </asset>
  <worldbody>
    <light name="top" pos="0.3 -0.3 1.5" dir="-0.2 0.2 -1" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <geom name="table" type="plane" size="1 1 0.01" material="table"/>
    <!-- the Baufix cube to be grasped: 30 mm, a hole in the middle of each visible face -->
    <body name="cube" pos="0 0 0.015">
      <geom type="box" size="0.015 0.015 0.015" material="cube"/>
      <geom type="cylinder" size="0.0045 0.0002" pos="0 0 0.0151" material="hole" contype="0" conaffinity="0"/>
      <geom type="cylinder" size="0.0045 0.0002" pos="0 -0.0151 0" euler="90 0 0" material="hole" contype="0" conaffinity="0"/>
      <geom type="cylinder" size="0.0045 0.0002" pos="0.0151 0 0" euler="0 90 0" material="hole" contype="0" conaffinity="0"/>
      <geom type="cylinder" size="0.0045 0.0002" pos="-0.0151 0 0" euler="0 90 0" material="hole" contype="0" conaffinity="0"/>
    </body>
    <!-- clutter: a slat and a screw nearby, so the background is not empty -->
    <body name="slat" pos="0.0 0.075 0.004" euler="0 0 12">
      <geom type="box" size="0.07 0.0125 0.004" material="slat"/>
      <geom type="cylinder" size="0.0045 0.0002" pos="-0.05 0 0.0041" material="hole" contype="0" conaffinity="0"/>
      <geom type="cylinder" size="0.0045 0.0002" pos="0 0 0.0041" material="hole" contype="0" conaffinity="0"/>
      <geom type="cylinder" size="0.0045 0.0002" pos="0.05 0 0.0041" material="hole" contype="0" conaffinity="0"/>
    </body>
    <body name="screw" pos="-0.06 -0.02 0.006" euler="0 90 30">
      <geom type="cylinder" size="0.004 0.02" material="screw"/>
      <geom type="cylinder" size="0.007 0.003" pos="0 0 0.022" material="screw"/>
    </body>
    <!-- the hand: kinematic (mocap), its pose set by the simulator; goal = this pose -->
    <body name="hand" mocap="true" pos="0 0 0.1">
      <geom type="cylinder" size="0.012 0.02" pos="0 0.01 0.035" rgba="0.4 0.4 0.45 1" contype="0" conaffinity="0"/>
      <!-- the self-viewing camera: behind and above the fingers, tilted to see them and the part -->
      <camera name="handcam" pos="0 -0.055 0.035" euler="38 0 0" fovy="62"/>
      <body name="fingers" pos="0 0 0">
        <site name="ft" pos="0 0 0" size="0.004" rgba="0 0 0 0"/>
        <geom name="palm" type="box" size="0.04 0.008 0.005" pos="0 0 0" material="finger" mass="0.02"/>
        <geom name="finger_l" type="box" size="0.005 0.008 0.028" pos=" 0.026 0 -0.03" material="finger" mass="0.05"/>
        <geom name="finger_r" type="box" size="0.005 0.008 0.028" pos="-0.026 0 -0.03" material="finger" mass="0.05"/>
        <geom name="pad_l" type="box" size="0.0015 0.007 0.01" pos=" 0.0205 0 -0.048" material="pad" mass="0.0"/>
        <geom name="pad_r" type="box" size="0.0015 0.007 0.01" pos="-0.0205 0 -0.048" material="pad" mass="0.0"/>
      </body>
    </body>
  </worldbody>
  <sensor>
    <force name="wrist_force" site="ft"/>
    <torque name="wrist_torque" site="ft"/>
  </sensor>
</mujoco>
