<mujoco model="mecanum4_motor">
  <compiler angle="degree"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" noslip_iterations="4"/>
  <default>
    <default class="roller">
      <joint type="hinge" axis="0 0 1"/>
      <geom type="ellipsoid" contype="2" conaffinity="1" condim="3" friction="1 0 0" solref="0.002 1" solimp="0.1 0.99 0.0001 0.5 2" rgba="0.1 0.1 0.1 1"/>
    </default>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 0.05" contype="1" conaffinity="2" friction="1 0 0" solref="0.002 1" solimp="0.1 0.99 0.0001 0.5 2"/>
    <body name="chassis" pos="0 0 0.05">
      <freejoint/>
      <inertial pos="-0.03 0 0" mass="8" diaginertia="0.12 0.25 0.35"/>
      <geom type="box" size="0.2 0.112 0.01" pos="-0.03 0 0.03" contype="0" conaffinity="0" mass="0" rgba="0.2 0.45 0.8 1"/>
      <body name="wheel_fr" pos="0.17 -0.16 0" euler="90 0 0">
        <joint name="axle_fr" type="hinge" axis="0 0 1" damping="0.05"/>
        <inertial pos="0 0 0" mass="0.15" diaginertia="2.34375e-05 2.34375e-05 4.6875e-05"/>
        <geom type="cylinder" size="0.025 0.00625" contype="0" conaffinity="0" mass="0"/>
        <body pos="0 -0.025 -1.530808499e-18" zaxis="0.7071067812 4.329780281e-17 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.0125 -0.02165063509 -1.530808499e-18" zaxis="0.6123724357 0.3535533906 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.02165063509 -0.0125 -1.530808499e-18" zaxis="0.3535533906 0.6123724357 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.025 -1.530808499e-18 -1.530808499e-18" zaxis="3.015735691e-33 0.7071067812 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.02165063509 0.0125 -1.530808499e-18" zaxis="-0.3535533906 0.6123724357 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.0125 0.02165063509 -1.530808499e-18" zaxis="-0.6123724357 0.3535533906 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="3.061616998e-18 0.025 -1.530808499e-18" zaxis="-0.7071067812 4.329780281e-17 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.0125 0.02165063509 -1.530808499e-18" zaxis="-0.6123724357 -0.3535533906 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.02165063509 0.0125 -1.530808499e-18" zaxis="-0.3535533906 -0.6123724357 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.025 4.592425497e-18 -1.530808499e-18" zaxis="-8.659560562e-17 -0.7071067812 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.02165063509 -0.0125 -1.530808499e-18" zaxis="0.3535533906 -0.6123724357 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.0125 -0.02165063509 -1.530808499e-18" zaxis="0.6123724357 -0.3535533906 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
      </body>
      <body name="wheel_rl" pos="-0.23 0.16 0" euler="-90 0 0">
        <joint name="axle_rl" type="hinge" axis="0 0 1" damping="0.05"/>
        <inertial pos="0 0 0" mass="0.15" diaginertia="2.34375e-05 2.34375e-05 4.6875e-05"/>
        <geom type="cylinder" size="0.025 0.00625" contype="0" conaffinity="0" mass="0"/>
        <body pos="0 0.025 -1.530808499e-18" zaxis="0.7071067812 4.329780281e-17 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.0125 0.02165063509 -1.530808499e-18" zaxis="0.6123724357 0.3535533906 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.02165063509 0.0125 -1.530808499e-18" zaxis="0.3535533906 0.6123724357 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.025 1.530808499e-18 -1.530808499e-18" zaxis="3.015735691e-33 0.7071067812 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.02165063509 -0.0125 -1.530808499e-18" zaxis="-0.3535533906 0.6123724357 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.0125 -0.02165063509 -1.530808499e-18" zaxis="-0.6123724357 0.3535533906 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-3.061616998e-18 -0.025 -1.530808499e-18" zaxis="-0.7071067812 4.329780281e-17 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.0125 -0.02165063509 -1.530808499e-18" zaxis="-0.6123724357 -0.3535533906 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.02165063509 -0.0125 -1.530808499e-18" zaxis="-0.3535533906 -0.6123724357 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.025 -4.592425497e-18 -1.530808499e-18" zaxis="-8.659560562e-17 -0.7071067812 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.02165063509 0.0125 -1.530808499e-18" zaxis="0.3535533906 -0.6123724357 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.0125 0.02165063509 -1.530808499e-18" zaxis="0.6123724357 -0.3535533906 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
      </body>
      <body name="wheel_fl" pos="0.17 0.16 0" euler="-90 0 0">
        <joint name="axle_fl" type="hinge" axis="0 0 1" damping="0.05"/>
        <inertial pos="0 0 0" mass="0.15" diaginertia="2.34375e-05 2.34375e-05 4.6875e-05"/>
        <geom type="cylinder" size="0.025 0.00625" contype="0" conaffinity="0" mass="0"/>
        <body pos="0 0.025 -1.530808499e-18" zaxis="0.7071067812 -4.329780281e-17 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.0125 0.02165063509 -1.530808499e-18" zaxis="0.6123724357 0.3535533906 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.02165063509 0.0125 -1.530808499e-18" zaxis="0.3535533906 0.6123724357 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.025 1.530808499e-18 -1.530808499e-18" zaxis="8.659560562e-17 0.7071067812 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.02165063509 -0.0125 -1.530808499e-18" zaxis="-0.3535533906 0.6123724357 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.0125 -0.02165063509 -1.530808499e-18" zaxis="-0.6123724357 0.3535533906 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-3.061616998e-18 -0.025 -1.530808499e-18" zaxis="-0.7071067812 1.298934084e-16 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.0125 -0.02165063509 -1.530808499e-18" zaxis="-0.6123724357 -0.3535533906 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.02165063509 -0.0125 -1.530808499e-18" zaxis="-0.3535533906 -0.6123724357 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.025 -4.592425497e-18 -1.530808499e-18" zaxis="-1.731912112e-16 -0.7071067812 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.02165063509 0.0125 -1.530808499e-18" zaxis="0.3535533906 -0.6123724357 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.0125 0.02165063509 -1.530808499e-18" zaxis="0.6123724357 -0.3535533906 -0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
      </body>
      <body name="wheel_rr" pos="-0.23 -0.16 0" euler="90 0 0">
        <joint name="axle_rr" type="hinge" axis="0 0 1" damping="0.05"/>
        <inertial pos="0 0 0" mass="0.15" diaginertia="2.34375e-05 2.34375e-05 4.6875e-05"/>
        <geom type="cylinder" size="0.025 0.00625" contype="0" conaffinity="0" mass="0"/>
        <body pos="0 -0.025 -1.530808499e-18" zaxis="0.7071067812 -4.329780281e-17 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.0125 -0.02165063509 -1.530808499e-18" zaxis="0.6123724357 0.3535533906 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.02165063509 -0.0125 -1.530808499e-18" zaxis="0.3535533906 0.6123724357 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.025 -1.530808499e-18 -1.530808499e-18" zaxis="8.659560562e-17 0.7071067812 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.02165063509 0.0125 -1.530808499e-18" zaxis="-0.3535533906 0.6123724357 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="0.0125 0.02165063509 -1.530808499e-18" zaxis="-0.6123724357 0.3535533906 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="3.061616998e-18 0.025 -1.530808499e-18" zaxis="-0.7071067812 1.298934084e-16 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.0125 0.02165063509 -1.530808499e-18" zaxis="-0.6123724357 -0.3535533906 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.02165063509 0.0125 -1.530808499e-18" zaxis="-0.3535533906 -0.6123724357 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.025 4.592425497e-18 -1.530808499e-18" zaxis="-1.731912112e-16 -0.7071067812 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.02165063509 -0.0125 -1.530808499e-18" zaxis="0.3535533906 -0.6123724357 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
        <body pos="-0.0125 -0.02165063509 -1.530808499e-18" zaxis="0.6123724357 -0.3535533906 0.7071067812">
          <joint class="roller"/>
          <inertial pos="0 0 0" mass="0.008333333333" diaginertia="4.166666667e-06 4.166666667e-06 2.083333333e-06"/>
          <geom class="roller" size="0.025 0.025 0.04330127019" mass="0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="drive_fr" joint="axle_fr" gear="2" ctrllimited="true" ctrlrange="-0.5 0.5"/>
    <motor name="drive_rl" joint="axle_rl" gear="2" ctrllimited="true" ctrlrange="-0.5 0.5"/>
    <motor name="drive_fl" joint="axle_fl" gear="2" ctrllimited="true" ctrlrange="-0.5 0.5"/>
    <motor name="drive_rr" joint="axle_rr" gear="2" ctrllimited="true" ctrlrange="-0.5 0.5"/>
  </actuator>
</mujoco>
