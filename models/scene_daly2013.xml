<!--
  Master, slave and wall of the Daly-Wang simulation (SPEC.md, section V).
  Both arms are models/arm2.xml, attached with prefixes "master/" and "slave/" at their
  base frames; the sites master_base and slave_base are the task frames' orientation
  (world-aligned) and origin of the arm geometry.
  The only possible contact is the slave tip against the wall, through an explicit
  contact pair (every geom has contype = conaffinity = 0). The loader (teleop_mj/plant.py)
  places the wall from the scenario and sets the pair's solref so that the engine's
  contact force is F_e = K_e p + B_e v in N (negative solref scaled by the tip's
  body_invweight0, flat solimp: see STACK_NOTES.md), unilateral (F_e >= 0).
  The operator's force on the master tip enters through two site actuators whose gear
  axes are the master base frame's x and y (N, world-aligned).
  Sensors: ground truth for the trace only (never given to an observer or controller).
-->
<mujoco model="daly2013_scene">
  <compiler angle="radian"/>
  <option timestep="1e-5" integrator="Euler"/>
  <asset>
    <model name="arm" file="arm2.xml"/>
  </asset>
  <worldbody>
    <light pos="0 0 6" dir="0 0 -1"/>
    <frame name="master_base" pos="-2.5 0 0">
      <site name="master_base" size="0.02"/>
      <attach model="arm" body="link1" prefix="master/"/>
    </frame>
    <frame name="slave_base" pos="2.5 0 0">
      <site name="slave_base" size="0.02"/>
      <attach model="arm" body="link1" prefix="slave/"/>
    </frame>
    <body name="wall" pos="4.5 0 0">
      <geom name="wall" type="box" size="0.05 1 0.2" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 0.5"/>
    </body>
  </worldbody>
  <contact>
    <pair name="slave_wall" geom1="slave/tip" geom2="wall" condim="1"
          solimp="0.001 0.001 0.001 0.5 2" solref="-2000 -20"/>
  </contact>
  <actuator>
    <general name="human_0" site="master/ee" refsite="master_base" gear="1 0 0 0 0 0"/>
    <general name="human_1" site="master/ee" refsite="master_base" gear="0 1 0 0 0 0"/>
  </actuator>
  <sensor>
    <clock name="time"/>
    <framepos name="master_x" objtype="site" objname="master/ee" reftype="site" refname="master_base"/>
    <framelinvel name="master_v" objtype="site" objname="master/ee" reftype="site" refname="master_base"/>
    <framepos name="slave_x" objtype="site" objname="slave/ee" reftype="site" refname="slave_base"/>
    <framelinvel name="slave_v" objtype="site" objname="slave/ee" reftype="site" refname="slave_base"/>
    <framepos name="slave_tip" objtype="site" objname="slave/ee" reftype="site" refname="slave_base"/>
    <contact name="wall_contact" geom1="slave/tip" geom2="wall" data="found force normal" num="1"/>
  </sensor>
</mujoco>
