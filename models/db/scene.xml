<mujoco model="db scene">
  <include file="db.xml"/>

  <!-- 1 kHz physics: the controller runs once per step. -->
  <option timestep="0.001" gravity="0 0 -9.81"/>

  <statistic center="0.2 0 1.2" extent="2.2"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="150" elevation="-15" offwidth="1280" offheight="720"/>
    <quality shadowsize="1024" offsamples="0"/>
  </visual>

  <default>
    <!-- Environment: contype 1 (props touch the floor and each other), conaffinity 1|2
         (2 = the robot's contype bit; clear it to make a prop pass through the robot). -->
    <default class="env">
      <geom contype="1" conaffinity="3" condim="3"/>
    </default>
    <!-- The stand is scenery: it neither touches the robot nor the props. -->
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

    <!-- Stand: base plate, column behind the robot, bar to the back of the pelvis. -->
    <geom name="stand_base" class="stand" type="box" size="0.25 0.25 0.015" pos="-0.45 0 0.015"/>
    <geom name="stand_column" class="stand" type="cylinder" size="0.04 0.55" pos="-0.45 0 0.58"/>
    <geom name="stand_bar" class="stand" type="box" size="0.175 0.04 0.04" pos="-0.275 0 1.12"/>

    <!-- Named cameras; each looks at its target with the world's z up. -->
    <camera name="front" pos="3.2 0 1.4" xyaxes="0 1 0 -0.03123 0 0.9995" fovy="45"/>
    <camera name="side" pos="0 -3.2 1.4" xyaxes="1 0 0 0 0.03123 0.9995" fovy="45"/>
    <camera name="three_quarter" pos="2.4 -2.2 1.9" xyaxes="0.6829 0.7305 0 -0.1368 0.1278 0.9823"
      fovy="45"/>
    <!-- Aimed at the right arm's reaching workspace (the 5 x 5 grid 0.65 m in front of the
         right shoulder). -->
    <camera name="closeup_right" pos="1.606 -1.894 1.935"
      xyaxes="0.8192 0.5736 0 -0.0996 0.1422 0.9848" fovy="45"/>
  </worldbody>
</mujoco>
