<mujoco model="omni3_motor">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" noslip_iterations="4"/>
  <default>
    <default class="roller">
      <joint type="hinge" axis="1 0 0" frictionloss="0" armature="0"/>
      <geom type="ellipsoid" contype="2" conaffinity="1" condim="3" friction="1 0 0" solref="0.002 1" solimp="0.1 0.99 0.0001 0.5 2" rgba="0.1 0.1 0.1 1"/>
    </default>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 0.05" contype="1" conaffinity="2" friction="1 0 0" solref="0.002 1" solimp="0.1 0.99 0.0001 0.5 2"/>
    <body name="chassis" pos="0 0 0.02">
      <freejoint/>
      <inertial pos="0.002742651299 0.004271426319 0" mass="0.4925" diaginertia="0.0009434382868 0.0009434382868 0.001572397145"/>
      <geom type="cylinder" size="0.048 0.002" pos="0 0 0.01" contype="0" conaffinity="0" mass="0" rgba="0.2 0.45 0.8 1"/>
      <body name="front_wheel" pos="0.06 0 0" xyaxes="-0 1 0 0 0 1">
        <joint name="front_axle" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="0.0015" diaginertia="3.75e-08 3.75e-08 7.5e-08"/>
        <geom type="cylinder" size="0.01 0.0025" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.01 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.005 -0.008660254038 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.008660254038 -0.005 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.01 -6.123233996e-19 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.008660254038 0.005 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.005 0.008660254038 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="1.224646799e-18 0.01 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.005 0.008660254038 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.008660254038 0.005 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.01 1.836970199e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.008660254038 -0.005 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.005 -0.008660254038 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
      </body>
      <body name="left_wheel" pos="-0.03 -0.05196152423 0" xyaxes="0.8660254038 -0.5 0 0 0 1">
        <joint name="left_axle" type="hinge" axis="0 0 -1"/>
        <inertial pos="0 0 0" mass="0.0015" diaginertia="3.75e-08 3.75e-08 7.5e-08"/>
        <geom type="cylinder" size="0.01 0.0025" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.01 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.005 -0.008660254038 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.008660254038 -0.005 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.01 -6.123233996e-19 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.008660254038 0.005 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.005 0.008660254038 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="1.224646799e-18 0.01 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.005 0.008660254038 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.008660254038 0.005 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.01 1.836970199e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.008660254038 -0.005 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.005 -0.008660254038 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
      </body>
      <body name="right_wheel" pos="-0.03 0.05196152423 0" xyaxes="-0.8660254038 -0.5 0 0 0 1">
        <joint name="right_axle" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="0.0015" diaginertia="3.75e-08 3.75e-08 7.5e-08"/>
        <geom type="cylinder" size="0.01 0.0025" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.01 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.005 -0.008660254038 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.008660254038 -0.005 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.01 -6.123233996e-19 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.008660254038 0.005 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="0.005 0.008660254038 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="1.224646799e-18 0.01 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.005 0.008660254038 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.008660254038 0.005 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.01 1.836970199e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.008660254038 -0.005 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
        <body pos="-0.005 -0.008660254038 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="8.333333333e-05" diaginertia="3.333333333e-09 5e-09 5e-09"/>
          <geom class="roller" size="0.01414213562 0.01 0.01" mass="0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="front_drive" joint="front_axle" gear="1" ctrllimited="true" ctrlrange="-0.02 0.02"/>
    <motor name="left_drive" joint="left_axle" gear="1" ctrllimited="true" ctrlrange="-0.02 0.02"/>
    <motor name="right_drive" joint="right_axle" gear="1" ctrllimited="true" ctrlrange="-0.02 0.02"/>
  </actuator>
</mujoco>
