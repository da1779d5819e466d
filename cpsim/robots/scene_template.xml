<mujoco model="robot scene">
  <!-- cpsim robot add's scene: the robot (robot.toml [robot] urdf) is attached at base_pos. -->
  <option timestep="0.001" gravity="0 0 -9.81"/>
  <statistic center="0.1 0 0.9" extent="1.6"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="150" elevation="-15" offwidth="1280" offheight="720"/>
    <quality shadowsize="1024" offsamples="0"/>
  </visual>
  <default>
    <default class="env">
      <geom contype="1" conaffinity="3" condim="3"/>
    </default>
    <default class="stand">
      <geom contype="0" conaffinity="0" group="1" rgba="0.3 0.3 0.33 1"/>
    </default>
  </default>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.35 0.5 0.7" rgb2="0 0 0" width="128" height="768"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
      reflectance="0.2"/>
  </asset>
  <worldbody>
    <light name="key" pos="1.5 -1 4" dir="-0.35 0.25 -1" directional="true" castshadow="true"/>
    <light name="fill" pos="-1 2 3" dir="0.3 -0.6 -1" directional="true" castshadow="false"
      diffuse="0.3 0.3 0.3"/>
    <geom name="floor" class="env" size="0 0 0.05" type="plane" material="groundplane"/>
    <!-- The DB's camera names, aimed at the smaller robot (xyaxes: look-at with z up);
         closeup_right looks at the right arm's reaching grid. -->
    <camera name="front" pos="2.4 0 1.05" xyaxes="0 1 -0 -0.08663 0 0.9962" fovy="45"/>
    <camera name="side" pos="0 -2.4 1.05" xyaxes="0.9991 -0.04163 0 0.003454 0.0829 0.9966" fovy="45"/>
    <camera name="three_quarter" pos="1.75 -1.6 1.4" xyaxes="0.6961 0.7179 -0 -0.1671 0.162 0.9725" fovy="45"/>
    <camera name="closeup_right" pos="1.25 -1.25 1.4" xyaxes="0.7597 0.6502 -0 -0.1308 0.1528 0.9796" fovy="45"/>
  </worldbody>
</mujoco>
