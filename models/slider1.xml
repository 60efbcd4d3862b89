<!--
  A 1-DOF prismatic robot: a cart on a straight rail (Lichiardopol et al., sect. 4).
  Slide joint "x" along the body's x axis: position in m (0 at the body frame), velocity
  in m/s; no joint damping, friction, limits or armature, so the joint obeys m x'' = F
  exactly, with m the cart mass plus whatever the scene or loader welds to it.
  The cart's own inertial is explicit (0.05 kg, below the paper's m_min = 0.1 kg); the
  child body "payload" carries the load. Its mass is 0 here and is set by the loader
  (teleop_mj/schemes/lichiardopol_plant.py) so that cart + payload = the scenario's true m.
  Geoms are visual only (contype = conaffinity = 0): nothing collides.
  Actuator "motor": a force (N) along the rail, the controller's command (ctrl = force).
  Gravity acts along -z, perpendicular to the rail: it does no work on the joint.
-->
<mujoco model="slider1">
  <compiler angle="radian"/>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <body name="cart">
      <joint name="x" type="slide" axis="1 0 0" limited="false" damping="0" armature="0"/>
      <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
      <geom name="cart" type="box" size="0.08 0.06 0.04" mass="0" rgba="0.3 0.5 0.8 1"/>
      <body name="payload" pos="0 0 0.07">
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        <geom name="payload" type="box" size="0.04 0.04 0.03" mass="0" rgba="0.8 0.5 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor" joint="x" gear="1"/>
  </actuator>
</mujoco>
