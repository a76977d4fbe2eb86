<mujoco model="omni3_velocity">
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
    <body name="chassis" pos="0 0 0.035">
      <freejoint/>
      <inertial pos="0.01 -0.015 0" mass="0.65995" diaginertia="0.001580392322 0.001580392322 0.002633987203"/>
      <geom type="cylinder" size="0.064 0.0035" pos="0 0 0.0175" contype="0" conaffinity="0" mass="0" rgba="0.2 0.45 0.8 1"/>
      <body name="n_wheel" pos="-0.03517139787 0.05102684919 0" xyaxes="-0.8253356149 -0.5646424734 0 0 0 1">
        <joint name="n_axle" type="hinge" axis="0 0 -1" armature="0.004999035619"/>
        <inertial pos="0 0 0" mass="0.00201" diaginertia="1.53890625e-07 1.53890625e-07 3.0778125e-07"/>
        <geom type="cylinder" size="0.0175 0.004375" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.0175 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.00875 -0.01515544457 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.01515544457 -0.00875 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.0175 -1.071565949e-18 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.01515544457 0.00875 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.00875 0.01515544457 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="2.143131899e-18 0.0175 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.00875 0.01515544457 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.01515544457 0.00875 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.0175 3.214697848e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.01515544457 -0.00875 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.00875 -0.01515544457 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
      </body>
      <body name="se_wheel" pos="0.08976662767 -0.008893846515 0" xyaxes="-0.07632691856 0.9970828459 0 0 0 1">
        <joint name="se_axle" type="hinge" axis="0 0 1" armature="0.004999035619"/>
        <inertial pos="0 0 0" mass="0.00201" diaginertia="1.53890625e-07 1.53890625e-07 3.0778125e-07"/>
        <geom type="cylinder" size="0.0175 0.004375" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.0175 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.00875 -0.01515544457 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.01515544457 -0.00875 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.0175 -1.071565949e-18 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.01515544457 0.00875 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.00875 0.01515544457 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="2.143131899e-18 0.0175 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.00875 0.01515544457 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.01515544457 0.00875 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.0175 3.214697848e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.01515544457 -0.00875 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.00875 -0.01515544457 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
      </body>
      <body name="sw_wheel" pos="-0.0245952298 -0.08713300268 0" xyaxes="0.9016625335 -0.4324403725 0 0 0 1">
        <joint name="sw_axle" type="hinge" axis="0 0 -1" armature="0.004999035619"/>
        <inertial pos="0 0 0" mass="0.00201" diaginertia="1.53890625e-07 1.53890625e-07 3.0778125e-07"/>
        <geom type="cylinder" size="0.0175 0.004375" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.0175 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.00875 -0.01515544457 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.01515544457 -0.00875 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.0175 -1.071565949e-18 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.01515544457 0.00875 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="0.00875 0.01515544457 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="2.143131899e-18 0.0175 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.00875 0.01515544457 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.01515544457 0.00875 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.0175 3.214697848e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.01515544457 -0.00875 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
        <body pos="-0.00875 -0.01515544457 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.0001116666667" diaginertia="1.367916667e-08 2.051875e-08 2.051875e-08"/>
          <geom class="roller" size="0.02474873734 0.0175 0.0175" mass="0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="n_drive" joint="n_axle" kv="5" ctrllimited="true" ctrlrange="-16 16"/>
    <velocity name="se_drive" joint="se_axle" kv="5" ctrllimited="true" ctrlrange="-16 16"/>
    <velocity name="sw_drive" joint="sw_axle" kv="5" ctrllimited="true" ctrlrange="-16 16"/>
  </actuator>
</mujoco>
