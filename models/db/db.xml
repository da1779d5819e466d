<mujoco model="db">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="db">
      <joint type="hinge" limited="true"/>
      <motor ctrllimited="true"/>
      <site group="4" size="0.01" rgba="1 0.3 0.1 1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" rgba="0.75 0.77 0.8 1"/>
        <default class="visual_joint">
          <geom type="sphere" rgba="0.25 0.27 0.3 1"/>
        </default>
        <default class="visual_eye">
          <geom type="sphere" rgba="0.95 0.95 0.95 1"/>
        </default>
      </default>
      <default class="collision">
        <geom contype="2" conaffinity="0" group="3" density="0" condim="3" rgba="0.4 0.55 0.8 0.5"/>
      </default>
      <default class="B_TFE">
        <joint range="-0.5 1" armature="0.05" damping="2"/>
        <motor ctrlrange="-300 300"/>
      </default>
      <default class="B_TAA">
        <joint range="-0.5 0.5" armature="0.05" damping="2"/>
        <motor ctrlrange="-300 300"/>
      </default>
      <default class="B_TR">
        <joint range="-0.8 0.8" armature="0.05" damping="2"/>
        <motor ctrlrange="-150 150"/>
      </default>
      <default class="B_HN">
        <joint range="-0.9 0.9" armature="0.005" damping="0.2"/>
        <motor ctrlrange="-40 40"/>
      </default>
      <default class="B_HT">
        <joint range="-0.6 0.6" armature="0.005" damping="0.2"/>
        <motor ctrlrange="-40 40"/>
      </default>
      <default class="B_HR">
        <joint range="-1.2 1.2" armature="0.005" damping="0.2"/>
        <motor ctrlrange="-20 20"/>
      </default>
      <default class="EP">
        <joint range="-0.8 0.8" armature="0.0001" damping="0.002"/>
        <motor ctrlrange="-1 1"/>
      </default>
      <default class="ET">
        <joint range="-0.6 0.6" armature="0.0001" damping="0.002"/>
        <motor ctrlrange="-1 1"/>
      </default>
      <default class="SFE">
        <joint range="-1 3.1" armature="0.02" damping="0.5"/>
        <motor ctrlrange="-150 150"/>
      </default>
      <default class="SAA">
        <joint range="-0.9 3" armature="0.02" damping="0.5"/>
        <motor ctrlrange="-150 150"/>
      </default>
      <default class="HR">
        <joint range="-1.6 1.6" armature="0.01" damping="0.3"/>
        <motor ctrlrange="-80 80"/>
      </default>
      <default class="EB">
        <joint range="0 2.6" armature="0.01" damping="0.3"/>
        <motor ctrlrange="-80 80"/>
      </default>
      <default class="WR">
        <joint range="-1.6 1.6" armature="0.002" damping="0.05"/>
        <motor ctrlrange="-20 20"/>
      </default>
      <default class="WFE">
        <joint range="-1.2 1.2" armature="0.002" damping="0.05"/>
        <motor ctrlrange="-20 20"/>
      </default>
      <default class="WAA">
        <joint range="-0.4 0.6" armature="0.002" damping="0.05"/>
        <motor ctrlrange="-20 20"/>
      </default>
      <default class="HFE">
        <joint range="-0.5 2" armature="0.05" damping="2"/>
        <motor ctrlrange="-300 300"/>
      </default>
      <default class="HAA">
        <joint range="-0.5 0.8" armature="0.05" damping="2"/>
        <motor ctrlrange="-300 300"/>
      </default>
      <default class="KFE">
        <joint range="0 2.4" armature="0.03" damping="1"/>
        <motor ctrlrange="-200 200"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="pelvis" childclass="db" pos="0 0 1.04791">
      <inertial pos="0 0 0.0650252" mass="8.936" diaginertia="0.0946836 0.0760025 0.0862583"/>
      <geom class="visual" type="box" size="0.1 0.161091 0.103688" pos="0 0 0.0836875"/>
      <geom class="collision" type="box" size="0.1 0.161091 0.103688" pos="0 0 0.0836875"/>
      <body name="torso_fe" pos="0 0 0.167375">
        <inertial pos="0 0 0" mass="0.3" diaginertia="0.000432 0.000432 0.000432"/>
        <joint name="B_TFE" class="B_TFE" axis="0 1 0"/>
        <geom class="visual_joint" size="0.06"/>
        <body name="torso_aa" pos="0 0 0">
          <inertial pos="0 0 0" mass="0.3" diaginertia="0.000432 0.000432 0.000432"/>
          <joint name="B_TAA" class="B_TAA" axis="1 0 0"/>
          <geom class="visual_joint" size="0.06"/>
          <body name="torso">
            <inertial pos="0 0 0.25902" mass="25.232" diaginertia="0.817721 0.603522 0.379866"/>
            <joint name="B_TR" class="B_TR" axis="0 0 1"/>
            <geom class="visual" type="box" size="0.12 0.181034 0.262837" pos="0 0 0.262837"/>
            <geom class="collision" type="box" size="0.12 0.181034 0.262837" pos="0 0 0.262837"/>
            <body name="neck_fe" pos="0 0 0.525675">
              <inertial pos="0 0 0" mass="0.1" diaginertia="6.4e-05 6.4e-05 6.4e-05"/>
              <joint name="B_HN" class="B_HN" axis="0 1 0"/>
              <geom class="visual_joint" size="0.04"/>
              <body name="neck_aa" pos="0 0 0">
                <inertial pos="0 0 0" mass="0.1" diaginertia="6.4e-05 6.4e-05 6.4e-05"/>
                <joint name="B_HT" class="B_HT" axis="1 0 0"/>
                <geom class="visual_joint" size="0.04"/>
                <body name="head">
                  <inertial pos="0 0 0.112284" mass="5.292" diaginertia="0.0539951 0.0582523 0.0401094"/>
                  <joint name="B_HR" class="B_HR" axis="0 0 1"/>
                  <geom class="visual" type="capsule" size="0.055" fromto="0 0 0 0 0 0.0689259"/>
                  <geom class="visual" type="ellipsoid" size="0.1 0.085 0.12" pos="0 0 0.159035"/>
                  <geom class="collision" type="sphere" size="0.11" pos="0 0 0.159035"/>
                  <body name="r_eye_pan" pos="0.105 -0.0325 0.165">
                    <inertial pos="0 0 0" mass="0.01" diaginertia="5.76e-07 5.76e-07 5.76e-07"/>
                    <joint name="R_EP" class="EP" axis="0 0 1"/>
                    <geom class="visual_joint" size="0.012"/>
                    <body name="r_eye">
                      <inertial pos="0 0 0" mass="0.02" diaginertia="1.8e-06 1.8e-06 1.8e-06"/>
                      <joint name="R_ET" class="ET" axis="0 -1 0"/>
                      <geom class="visual_eye" size="0.015"/>
                      <geom class="visual" type="cylinder" size="0.007 0.002" pos="0.0145 0 0" zaxis="1 0 0" rgba="0.05 0.05 0.05 1"/>
                      <camera name="r_eye_cam" pos="0.016 0 0" xyaxes="0 -1 0 0 0 1" fovy="60"/>
                    </body>
                  </body>
                  <body name="l_eye_pan" pos="0.105 0.0325 0.165">
                    <inertial pos="0 0 0" mass="0.01" diaginertia="5.76e-07 5.76e-07 5.76e-07"/>
                    <joint name="L_EP" class="EP" axis="0 0 1"/>
                    <geom class="visual_joint" size="0.012"/>
                    <body name="l_eye">
                      <inertial pos="0 0 0" mass="0.02" diaginertia="1.8e-06 1.8e-06 1.8e-06"/>
                      <joint name="L_ET" class="ET" axis="0 -1 0"/>
                      <geom class="visual_eye" size="0.015"/>
                      <geom class="visual" type="cylinder" size="0.007 0.002" pos="0.0145 0 0" zaxis="1 0 0" rgba="0.05 0.05 0.05 1"/>
                      <camera name="l_eye_cam" pos="0.016 0 0" xyaxes="0 -1 0 0 0 1" fovy="60"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
            <body name="r_shoulder_fe" pos="0 -0.201034 0.410798">
              <inertial pos="0 0 0" mass="0.15" diaginertia="0.00015 0.00015 0.00015"/>
              <joint name="R_SFE" class="SFE" axis="0 -1 0"/>
              <geom class="visual_joint" size="0.05"/>
              <site name="r_shoulder_site" size="0.02"/>
              <body name="r_shoulder_aa" pos="0 0 0">
                <inertial pos="0 0 0" mass="0.15" diaginertia="0.00015 0.00015 0.00015"/>
                <joint name="R_SAA" class="SAA" axis="-1 0 0"/>
                <geom class="visual_joint" size="0.05"/>
                <body name="r_upper_arm">
                  <inertial pos="0 0 -0.201729" mass="1.868" diaginertia="0.0185332 0.0165107 0.00569606"/>
                  <joint name="R_HR" class="HR" axis="0 0 -1"/>
                  <geom class="visual" type="capsule" size="0.045" fromto="0 0 -0.04 0 0 -0.319496"/>
                  <geom class="collision" type="capsule" size="0.045" fromto="0 0 -0.04 0 0 -0.319496"/>
                  <body name="r_forearm" pos="0 0 -0.349496">
                    <inertial pos="0 0 -0.152596" mass="1.196" diaginertia="0.0101401 0.00934791 0.00194892"/>
                    <joint name="R_EB" class="EB" axis="0 -1 0"/>
                    <geom class="visual_joint" size="0.045"/>
                    <geom class="visual" type="capsule" size="0.037" fromto="0 0 -0.02 0 0 -0.313615"/>
                    <geom class="collision" type="capsule" size="0.037" fromto="0 0 -0.02 0 0 -0.313615"/>
                    <body name="r_wrist_rot" pos="0 0 -0.333615">
                      <inertial pos="0 0 0" mass="0.05" diaginertia="1.8e-05 1.8e-05 1.8e-05"/>
                      <joint name="R_WR" class="WR" axis="0 0 -1"/>
                      <geom class="visual_joint" size="0.03"/>
                      <body name="r_wrist_fe" pos="0 0 0">
                        <inertial pos="0 0 0" mass="0.05" diaginertia="1.8e-05 1.8e-05 1.8e-05"/>
                        <joint name="R_WFE" class="WFE" axis="1 0 0"/>
                        <geom class="visual_joint" size="0.03"/>
                        <body name="r_hand">
                          <inertial pos="0 0 -0.0782286" mass="0.488" diaginertia="0.00188719 0.00125931 0.000769459"/>
                          <joint name="R_WAA" class="WAA" axis="0 -1 0"/>
                          <geom class="visual" type="box" size="0.045 0.015 0.0545118" pos="0 0 -0.0545118"/>
                          <geom class="visual" type="box" size="0.04 0.01 0.0534882" pos="0 0 -0.162512"/>
                          <geom class="collision" type="box" size="0.045 0.015 0.0545118" pos="0 0 -0.0545118"/>
                          <geom class="collision" type="box" size="0.04 0.01 0.0534882" pos="0 0 -0.162512"/>
                          <site name="r_palm_site" pos="0 0.016 -0.0545118"/>
                          <site name="r_fingertip_site" pos="0 0 -0.216"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
            <body name="l_shoulder_fe" pos="0 0.201034 0.410798">
              <inertial pos="0 0 0" mass="0.15" diaginertia="0.00015 0.00015 0.00015"/>
              <joint name="L_SFE" class="SFE" axis="0 -1 0"/>
              <geom class="visual_joint" size="0.05"/>
              <site name="l_shoulder_site" size="0.02"/>
              <body name="l_shoulder_aa" pos="0 0 0">
                <inertial pos="0 0 0" mass="0.15" diaginertia="0.00015 0.00015 0.00015"/>
                <joint name="L_SAA" class="SAA" axis="1 0 0"/>
                <geom class="visual_joint" size="0.05"/>
                <body name="l_upper_arm">
                  <inertial pos="0 0 -0.201729" mass="1.868" diaginertia="0.0185332 0.0165107 0.00569606"/>
                  <joint name="L_HR" class="HR" axis="0 0 1"/>
                  <geom class="visual" type="capsule" size="0.045" fromto="0 0 -0.04 0 0 -0.319496"/>
                  <geom class="collision" type="capsule" size="0.045" fromto="0 0 -0.04 0 0 -0.319496"/>
                  <body name="l_forearm" pos="0 0 -0.349496">
                    <inertial pos="0 0 -0.152596" mass="1.196" diaginertia="0.0101401 0.00934791 0.00194892"/>
                    <joint name="L_EB" class="EB" axis="0 -1 0"/>
                    <geom class="visual_joint" size="0.045"/>
                    <geom class="visual" type="capsule" size="0.037" fromto="0 0 -0.02 0 0 -0.313615"/>
                    <geom class="collision" type="capsule" size="0.037" fromto="0 0 -0.02 0 0 -0.313615"/>
                    <body name="l_wrist_rot" pos="0 0 -0.333615">
                      <inertial pos="0 0 0" mass="0.05" diaginertia="1.8e-05 1.8e-05 1.8e-05"/>
                      <joint name="L_WR" class="WR" axis="0 0 1"/>
                      <geom class="visual_joint" size="0.03"/>
                      <body name="l_wrist_fe" pos="0 0 0">
                        <inertial pos="0 0 0" mass="0.05" diaginertia="1.8e-05 1.8e-05 1.8e-05"/>
                        <joint name="L_WFE" class="WFE" axis="-1 0 0"/>
                        <geom class="visual_joint" size="0.03"/>
                        <body name="l_hand">
                          <inertial pos="0 0 -0.0782286" mass="0.488" diaginertia="0.00188719 0.00125931 0.000769459"/>
                          <joint name="L_WAA" class="WAA" axis="0 -1 0"/>
                          <geom class="visual" type="box" size="0.045 0.015 0.0545118" pos="0 0 -0.0545118"/>
                          <geom class="visual" type="box" size="0.04 0.01 0.0534882" pos="0 0 -0.162512"/>
                          <geom class="collision" type="box" size="0.045 0.015 0.0545118" pos="0 0 -0.0545118"/>
                          <geom class="collision" type="box" size="0.04 0.01 0.0534882" pos="0 0 -0.162512"/>
                          <site name="l_palm_site" pos="0 -0.016 -0.0545118"/>
                          <site name="l_fingertip_site" pos="0 0 -0.216"/>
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
      <body name="r_hip_fe" pos="0 -0.101091 0">
        <inertial pos="0 0 0" mass="0.3" diaginertia="0.000588 0.000588 0.000588"/>
        <joint name="R_HFE" class="HFE" axis="0 -1 0"/>
        <geom class="visual_joint" size="0.07"/>
        <body name="r_thigh">
          <inertial pos="0 0 -0.198611" mass="11.028" diaginertia="0.280794 0.280794 0.0575928"/>
          <joint name="R_HAA" class="HAA" axis="-1 0 0"/>
          <geom class="visual" type="capsule" size="0.07" fromto="0 0 -0.07 0 0 -0.445009"/>
          <geom class="collision" type="capsule" size="0.07" fromto="0 0 -0.07 0 0 -0.445009"/>
          <body name="r_shank" pos="0 0 -0.485009">
            <inertial pos="0.0136469 0 -0.294037" mass="4.56" diaginertia="0.131617 0.136 0.0181826"/>
            <joint name="R_KFE" class="KFE" axis="0 1 0"/>
            <geom class="visual_joint" size="0.065"/>
            <geom class="visual" type="capsule" size="0.055" fromto="0 0 -0.03 0 0 -0.468564"/>
            <geom class="visual" type="box" size="0.148248 0.05 0.0321712" pos="0.0741241 0 -0.510735"/>
            <geom class="collision" type="capsule" size="0.055" fromto="0 0 -0.03 0 0 -0.468564"/>
            <geom class="collision" type="box" size="0.148248 0.05 0.0321712" pos="0.0741241 0 -0.510735"/>
          </body>
        </body>
      </body>
      <body name="l_hip_fe" pos="0 0.101091 0">
        <inertial pos="0 0 0" mass="0.3" diaginertia="0.000588 0.000588 0.000588"/>
        <joint name="L_HFE" class="HFE" axis="0 -1 0"/>
        <geom class="visual_joint" size="0.07"/>
        <body name="l_thigh">
          <inertial pos="0 0 -0.198611" mass="11.028" diaginertia="0.280794 0.280794 0.0575928"/>
          <joint name="L_HAA" class="HAA" axis="1 0 0"/>
          <geom class="visual" type="capsule" size="0.07" fromto="0 0 -0.07 0 0 -0.445009"/>
          <geom class="collision" type="capsule" size="0.07" fromto="0 0 -0.07 0 0 -0.445009"/>
          <body name="l_shank" pos="0 0 -0.485009">
            <inertial pos="0.0136469 0 -0.294037" mass="4.56" diaginertia="0.131617 0.136 0.0181826"/>
            <joint name="L_KFE" class="KFE" axis="0 1 0"/>
            <geom class="visual_joint" size="0.065"/>
            <geom class="visual" type="capsule" size="0.055" fromto="0 0 -0.03 0 0 -0.468564"/>
            <geom class="visual" type="box" size="0.148248 0.05 0.0321712" pos="0.0741241 0 -0.510735"/>
            <geom class="collision" type="capsule" size="0.055" fromto="0 0 -0.03 0 0 -0.468564"/>
            <geom class="collision" type="box" size="0.148248 0.05 0.0321712" pos="0.0741241 0 -0.510735"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="B_TFE" class="B_TFE" joint="B_TFE"/>
    <motor name="B_TAA" class="B_TAA" joint="B_TAA"/>
    <motor name="B_TR" class="B_TR" joint="B_TR"/>
    <motor name="B_HN" class="B_HN" joint="B_HN"/>
    <motor name="B_HT" class="B_HT" joint="B_HT"/>
    <motor name="B_HR" class="B_HR" joint="B_HR"/>
    <motor name="R_EP" class="EP" joint="R_EP"/>
    <motor name="R_ET" class="ET" joint="R_ET"/>
    <motor name="L_EP" class="EP" joint="L_EP"/>
    <motor name="L_ET" class="ET" joint="L_ET"/>
    <motor name="R_SFE" class="SFE" joint="R_SFE"/>
    <motor name="R_SAA" class="SAA" joint="R_SAA"/>
    <motor name="R_HR" class="HR" joint="R_HR"/>
    <motor name="R_EB" class="EB" joint="R_EB"/>
    <motor name="R_WR" class="WR" joint="R_WR"/>
    <motor name="R_WFE" class="WFE" joint="R_WFE"/>
    <motor name="R_WAA" class="WAA" joint="R_WAA"/>
    <motor name="L_SFE" class="SFE" joint="L_SFE"/>
    <motor name="L_SAA" class="SAA" joint="L_SAA"/>
    <motor name="L_HR" class="HR" joint="L_HR"/>
    <motor name="L_EB" class="EB" joint="L_EB"/>
    <motor name="L_WR" class="WR" joint="L_WR"/>
    <motor name="L_WFE" class="WFE" joint="L_WFE"/>
    <motor name="L_WAA" class="WAA" joint="L_WAA"/>
    <motor name="R_HFE" class="HFE" joint="R_HFE"/>
    <motor name="R_HAA" class="HAA" joint="R_HAA"/>
    <motor name="R_KFE" class="KFE" joint="R_KFE"/>
    <motor name="L_HFE" class="HFE" joint="L_HFE"/>
    <motor name="L_HAA" class="HAA" joint="L_HAA"/>
    <motor name="L_KFE" class="KFE" joint="L_KFE"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0 0 0 0 0 0 0 0 0 0.1 0 0.25 0 0 0 0 0.1 0 0.25 0 0 0 0 0 0.1 0 0 0.1"/>
  </keyframe>
</mujoco>
