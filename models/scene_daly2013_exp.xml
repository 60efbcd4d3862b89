<!--
  Master, slave and stiff wall of the Daly-Wang experiment (section VI): two one-joint
  robots (models/arm1.xml). Task space = the joint angle (rad); forces are joint torques
  (N m). The loader (teleop_mj/plant.py) turns the wall so that the slave tip meets its
  face at the scenario's contact angle (about -0.27 rad) moving along the face normal,
  and calibrates the contact pair's solref so that the contact force at the tip is
  K_e p + B_e v (N/m, N s/m; the torque is that force times the 0.3 m lever).
  The operator's torque on the master joint enters through a motor; sensors are ground
  truth only (never given to an observer or controller).
-->
<mujoco model="daly2013_exp_scene">
  <compiler angle="radian"/>
  <option timestep="1e-4" integrator="implicitfast"/>
  <asset>
    <model name="arm" file="arm1.xml"/>
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <frame name="master_base" pos="-0.6 0 0">
      <site name="master_base" size="0.01"/>
      <attach model="arm" body="link1" prefix="master/"/>
    </frame>
    <frame name="slave_base" pos="0.6 0 0">
      <site name="slave_base" size="0.01"/>
      <attach model="arm" body="link1" prefix="slave/"/>
    </frame>
    <body name="wall" pos="0.9 -0.1 0">
      <geom name="wall" type="box" size="0.01 0.1 0.05" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 0.5"/>
    </body>
  </worldbody>
  <contact>
    <pair name="slave_wall" geom1="slave/tip" geom2="wall" condim="1"
          solimp="0.001 0.001 0.001 0.5 2" solref="-2000 -20"/>
  </contact>
  <actuator>
    <motor name="human_0" joint="master/j1"/>
  </actuator>
  <sensor>
    <clock name="time"/>
    <jointpos name="master_x" joint="master/j1"/>
    <jointvel name="master_v" joint="master/j1"/>
    <jointpos name="slave_x" joint="slave/j1"/>
    <jointvel name="slave_v" joint="slave/j1"/>
    <framepos name="slave_tip" objtype="site" objname="slave/ee" reftype="site" refname="slave_base"/>
    <contact name="wall_contact" geom1="slave/tip" geom2="wall" data="found force normal" num="1"/>
  </sensor>
</mujoco>
