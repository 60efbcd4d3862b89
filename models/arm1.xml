<!--
  One-joint robot of the Daly-Wang experiment (section VI): a link rotating about the
  base z axis (horizontal plane: gravity does no work), a mass-damper with Coulomb
  friction. Engine-side viscous damping (joint damping 0.1 N m s/rad) and friction loss
  (Coulomb, 0.1 N m) act on the joint; the controller's Pinocchio model reads the
  inertia from this file and knows damping/friction only as the scenario says
  (model.damping, model.coulomb). Link: 0.3 m, 5 kg uniform rod (I about the joint =
  m l^2 / 3 = 0.15 kg m^2) plus a 0.35 kg m^2 rotor and gearing (armature): 0.5 kg m^2
  in all. Units: SI.
-->
<mujoco model="arm1">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <geom contype="0" conaffinity="0" mass="0" rgba="0.6 0.6 0.7 1"/>
    <joint type="hinge" axis="0 0 1" damping="0.1" frictionloss="0.1" armature="0.35"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="j1"/>
      <inertial pos="0.15 0 0" mass="5" diaginertia="1e-5 0.0375 0.0375"/>
      <geom name="link1" type="capsule" fromto="0 0 0 0.3 0 0" size="0.015"/>
      <body name="tip" pos="0.3 0 0">
        <site name="ee" size="0.01"/>
        <geom name="tip" type="sphere" size="0.01" rgba="0.9 0.3 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="j1" joint="j1"/>
  </actuator>
</mujoco>
