<mujoco model="omni3_general">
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
    <body name="chassis" pos="0 0 0.1">
      <freejoint/>
      <inertial pos="-0.01689936392 -0.03692578383 0" mass="49.25" diaginertia="1.743525286 1.743525286 2.905875476"/>
      <geom type="cylinder" size="0.28 0.01" pos="0 0 0.05" contype="0" conaffinity="0" mass="0" rgba="0.2 0.45 0.8 1"/>
      <body name="front_wheel" pos="0.3031088913 0.175 0" xyaxes="-0.5 0.8660254038 0 0 0 1">
        <joint name="front_axle" type="hinge" axis="0 0 -1"/>
        <inertial pos="0 0 0" mass="0.15" diaginertia="9.375e-05 9.375e-05 0.0001875"/>
        <geom type="cylinder" size="0.05 0.0125" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.05 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.025 -0.04330127019 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.04330127019 -0.025 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.05 -3.061616998e-18 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.04330127019 0.025 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.025 0.04330127019 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="6.123233996e-18 0.05 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.025 0.04330127019 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.04330127019 0.025 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.05 9.184850994e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.04330127019 -0.025 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.025 -0.04330127019 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
      </body>
      <body name="left_wheel" pos="-0.3031088913 0.175 0" xyaxes="-0.5 -0.8660254038 0 0 0 1">
        <joint name="left_axle" type="hinge" axis="0 0 -1"/>
        <inertial pos="0 0 0" mass="0.15" diaginertia="9.375e-05 9.375e-05 0.0001875"/>
        <geom type="cylinder" size="0.05 0.0125" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.05 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.025 -0.04330127019 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.04330127019 -0.025 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.05 -3.061616998e-18 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.04330127019 0.025 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.025 0.04330127019 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="6.123233996e-18 0.05 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.025 0.04330127019 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.04330127019 0.025 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.05 9.184850994e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.04330127019 -0.025 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.025 -0.04330127019 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
      </body>
      <body name="right_wheel" pos="2.143131899e-17 -0.35 0" xyaxes="1 6.123233996e-17 0 0 0 1">
        <joint name="right_axle" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="0.15" diaginertia="9.375e-05 9.375e-05 0.0001875"/>
        <geom type="cylinder" size="0.05 0.0125" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body pos="0 -0.05 0" quat="1 0 0 0">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.025 -0.04330127019 0" quat="0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.04330127019 -0.025 0" quat="0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.05 -3.061616998e-18 0" quat="0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.04330127019 0.025 0" quat="0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="0.025 0.04330127019 0" quat="0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="6.123233996e-18 0.05 0" quat="6.123233996e-17 0 0 1">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.025 0.04330127019 0" quat="-0.2588190451 0 0 0.9659258263">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.04330127019 0.025 0" quat="-0.5 0 0 0.8660254038">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.05 9.184850994e-18 0" quat="-0.7071067812 0 0 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.04330127019 -0.025 0" quat="-0.8660254038 0 0 0.5">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
        <body pos="-0.025 -0.04330127019 0" quat="-0.9659258263 0 0 0.2588190451">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="8.333333333e-06 1.25e-05 1.25e-05"/>
          <geom class="roller" size="0.07071067812 0.05 0.05" mass="0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="front_drive" joint="front_axle" gainprm="0.5" biastype="affine" biasprm="0 0 -0.4" ctrllimited="true" ctrlrange="-24 24"/>
    <general name="left_drive" joint="left_axle" gainprm="0.5" biastype="affine" biasprm="0 0 -0.4" ctrllimited="true" ctrlrange="-24 24"/>
    <general name="right_drive" joint="right_axle" gainprm="0.5" biastype="affine" biasprm="0 0 -0.4" ctrllimited="true" ctrlrange="-24 24"/>
  </actuator>
</mujoco>
