<!-- A differential-drive rover: a box chassis on two driven wheels and a frictionless caster ball. Each action
     entry is one wheel's target speed (velocity actuators): equal targets drive straight, opposite ones turn it
     on the spot. Free-jointed root, so gymnasium-robotics' maze builder places it like the ant. -->
<mujoco model="rover">
  <compiler angle="degree"/>
  <option timestep="0.01"/>
  <default>
    <joint damping="0.001"/>
    <geom contype="1" conaffinity="1" friction="1.0 0.005 0.0001"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.3 0.35 0.4" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="20 20" reflectance="0.1"/>
  </asset>
  <worldbody>
    <light directional="true" pos="0 0 10" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="40 40 0.1" material="grid"/>
    <body name="torso" pos="0 0 0.06">
      <freejoint name="root"/>
      <geom name="chassis" type="box" size="0.15 0.1 0.03" density="300" rgba="0.85 0.55 0.2 1"/>
      <geom name="caster" type="sphere" size="0.03" pos="-0.12 0 -0.03" friction="0 0 0" density="100"/>
      <body name="left_wheel" pos="0.05 0.125 0">
        <joint name="left_wheel" type="hinge" axis="0 1 0"/>
        <geom name="left_tyre" type="cylinder" size="0.06 0.02" euler="90 0 0" density="500" rgba="0.2 0.2 0.2 1"/>
      </body>
      <body name="right_wheel" pos="0.05 -0.125 0">
        <joint name="right_wheel" type="hinge" axis="0 1 0"/>
        <geom name="right_tyre" type="cylinder" size="0.06 0.02" euler="90 0 0" density="500" rgba="0.2 0.2 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- gear 0.05: a target of 1 is 20 rad/s at the wheel (1.2 m/s on 6 cm wheels) -->
    <velocity name="left" joint="left_wheel" gear="0.05" kv="20" ctrlrange="-1 1" ctrllimited="true"/>
    <velocity name="right" joint="right_wheel" gear="0.05" kv="20" ctrlrange="-1 1" ctrllimited="true"/>
  </actuator>
</mujoco>
