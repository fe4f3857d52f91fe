<mujoco model="features">
  <compiler angle="degree" eulerseq="ZYX" autolimits="true" inertiagrouprange="0 3"/>
  <default>
    <joint axis="0 1 0" range="-90 90"/>
    <geom density="500"/>
    <default class="limb">
      <joint axis="1 0 0" damping="1"/>
      <geom type="capsule" size="0.03"/>
      <default class="tip">
        <site size="0.01"/>
        <geom type="box" size="0.02 0.03 0.04"/>
      </default>
    </default>
  </default>
  <worldbody>
    <geom type="plane" size="1 1 0.1"/>
    <body name="base" pos="0 0 1" euler="10 20 30">
      <freejoint name="root"/>
      <geom type="box" size="0.1 0.2 0.3" euler="5 0 0"/>
      <geom type="sphere" size="0.05" pos="0 0 0.3" mass="2"/>
      <geom type="sphere" size="0.5" group="4"/>
      <geom type="sphere" size="0.5" mass="0"/>
      <body name="a" pos="0.1 0 0" axisangle="1 1 0 30" childclass="limb">
        <joint name="a1" pos="0.05 0 0"/>
        <joint name="a2" axis="0 0 1" pos="0 0.02 0.01" ref="10"/>
        <geom fromto="0 0 0 0 0.1 -0.3"/>
        <body name="b" pos="0 0 -0.3" xyaxes="0 1 0 -1 0.2 0">
          <joint name="b1" type="slide" axis="0 0 1" range="-0.1 0.1" ref="0.02"/>
          <inertial pos="0 0 -0.1" mass="0.7"
                    fullinertia="0.02 0.025 0.03 0.001 0.002 0.003"/>
          <body name="c" pos="0 0 -0.2" zaxis="0 1 1" childclass="tip">
            <joint name="c1" class="limb" limited="false"/>
            <geom/>
            <geom type="cylinder" size="0.02 0.05" quat="1 1 0 0"/>
            <geom type="ellipsoid" size="0.01 0.02 0.03" pos="0 0 -0.02"/>
            <site name="c_site" pos="0 0 -0.05" euler="0 90 0"/>
            <body pos="0.1 0 0" euler="0 0 45">
              <geom type="sphere" size="0.02"/>
              <site name="tip_site" zaxis="0 0 -1"/>
            </body>
          </body>
        </body>
      </body>
      <body name="m" pos="-0.1 0 0">
        <joint name="m1" axis="0 1 0" range="-45 45" ref="5"/>
        <geom type="cylinder" fromto="0 0 0 0.2 0 0.1" size="0.02"/>
        <body name="m2body" pos="0.2 0 0">
          <joint name="m2" axis="1 0 0" range="-90 90" ref="-3"/>
          <geom size="0.03"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint joint1="m2" joint2="m1" polycoef="0.1 -0.5 0 0 0"/>
  </equality>
</mujoco>
