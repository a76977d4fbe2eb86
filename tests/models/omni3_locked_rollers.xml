<mujoco model="omni3_velocity">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" noslip_iterations="4"/>
  <default>
    <default class="roller">
      <joint type="hinge" axis="1 0 0" frictionloss="0.5" armature="0.001"/>
      <geom type="ellipsoid" contype="2" conaffinity="1" condim="3" friction="1 0 0" solref="0.002 1" solimp="0.1 0.99 0.0001 0.5 2" rgba="0.1 0.1 0.1 1"/>
    </default>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 0.05" contype="1" conaffinity="2" friction="1 0 0" solref="0.002 1" solimp="0.1 0.99 0.0001 0.5 2"/>
    <body name="chassis" pos="0 0 0.04">
      <freejoint/>
      <inertial pos="0 -3.522281169e-19 0" mass="3.94" diaginertia="0.07118208 0.07118208 0.1186368"/>
      <geom type="cylinder" size="0.12 0.004" pos="0 0 0.02" contype="0" conaffinity="0" mass="0" rgba="0.2 0.45 0.8 1"/>
      <body name="front_wheel" pos="9.184850994e-18 0.15 0" xyaxes="-1 6.123233996e-17 0 0 0 1">
        <joint name="front_axle" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="0.012" diaginertia="1.2e-06 1.2e-06 2.4e-06"/>
        <geom type="cylinder" size="0.02 0.005" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.02 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01 -0.01732050808 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01732050808 -0.01 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.02 -1.224646799e-18 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01732050808 0.01 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01 0.01732050808 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="2.449293598e-18 0.02 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01 0.01732050808 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01732050808 0.01 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.02 3.673940397e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01732050808 -0.01 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01 -0.01732050808 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
      </body>
      <body name="left_wheel" pos="-0.1299038106 -0.075 0" xyaxes="0.5 -0.8660254038 0 0 0 1">
        <joint name="left_axle" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="0.012" diaginertia="1.2e-06 1.2e-06 2.4e-06"/>
        <geom type="cylinder" size="0.02 0.005" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.02 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01 -0.01732050808 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01732050808 -0.01 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.02 -1.224646799e-18 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01732050808 0.01 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01 0.01732050808 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="2.449293598e-18 0.02 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01 0.01732050808 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01732050808 0.01 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.02 3.673940397e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01732050808 -0.01 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01 -0.01732050808 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
      </body>
      <body name="right_wheel" pos="0.1299038106 -0.075 0" xyaxes="0.5 0.8660254038 0 0 0 1">
        <joint name="right_axle" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="0.012" diaginertia="1.2e-06 1.2e-06 2.4e-06"/>
        <geom type="cylinder" size="0.02 0.005" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.02 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01 -0.01732050808 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01732050808 -0.01 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.02 -1.224646799e-18 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01732050808 0.01 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="0.01 0.01732050808 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="2.449293598e-18 0.02 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01 0.01732050808 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01732050808 0.01 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.02 3.673940397e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01732050808 -0.01 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
        <body pos="-0.01 -0.01732050808 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0006666666667" diaginertia="1.066666667e-07 1.6e-07 1.6e-07"/>
          <geom class="roller" size="0.02828427125 0.02 0.02" mass="0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="front_drive" joint="front_axle" kv="0.05" ctrllimited="true" ctrlrange="-10 10"/>
    <velocity name="left_drive" joint="left_axle" kv="0.05" ctrllimited="true" ctrlrange="-10 10"/>
    <velocity name="right_drive" joint="right_axle" kv="0.05" ctrllimited="true" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
