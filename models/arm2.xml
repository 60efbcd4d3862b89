<!--
  Planar 2-link arm of the Daly-Wang simulation (section V): link masses 1 kg,
  lengths 1 m, uniform rods (centre of mass at mid-link, I_zz = m l^2 / 12).
  Joints rotate about the base z axis; the arm moves in the base x-y plane, so
  gravity (along -z) does no work on it. The same file is the master and the
  slave (attached twice by the scene) and the controller-side Pinocchio model.
  Link geoms are visual only (contype = conaffinity = 0); the scene decides
  which tip collides with what. Units: SI (m, kg, s, rad).
-->
<mujoco model="arm2">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <geom contype="0" conaffinity="0" mass="0" rgba="0.6 0.6 0.7 1"/>
    <joint type="hinge" axis="0 0 1" damping="0" armature="0"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="j1"/>
      <inertial pos="0.5 0 0" mass="1" diaginertia="1e-6 0.083333333333333333 0.083333333333333333"/>
      <geom name="link1" type="capsule" fromto="0 0 0 1 0 0" size="0.03"/>
      <body name="link2" pos="1 0 0">
        <joint name="j2"/>
        <inertial pos="0.5 0 0" mass="1" diaginertia="1e-6 0.083333333333333333 0.083333333333333333"/>
        <geom name="link2" type="capsule" fromto="0 0 0 1 0 0" size="0.025"/>
        <body name="tip" pos="1 0 0">
          <site name="ee" size="0.01"/>
          <geom name="tip" type="sphere" size="0.02" rgba="0.9 0.3 0.2 1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="j1" joint="j1"/>
    <motor name="j2" joint="j2"/>
  </actuator>
</mujoco>
