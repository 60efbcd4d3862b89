<!--
  Master and slave of the Lichiardopol et al. example (sect. 4): two copies of
  models/slider1.xml, prefixed "master/" and "slave/", on separate parallel rails along
  world x (master at y = +0.3 m, slave at y = -0.3 m; cart position 0 at world x = 0).
  The loader (teleop_mj/schemes/lichiardopol_plant.py) sets each payload mass from the
  scenario (the slave's load is unknown to the controller), the integrator and time step,
  and the damper gain.
  Actuators besides the two motors (all forces in N along +x of the rail):
    human        operator force on the master (eq. 47), computed per physics step;
    disturbance  external force F_E on the slave (sect. 4: 0.5 N, 1 Hz), per physics step;
    damper       the phase-1 slave input u = -K0 x_S' (eq. 1) as an engine actuator:
                 affine gain, force = ctrl * gainprm[2] * x_S' with gainprm[2] = -K0 set by
                 the loader; ctrl in [0, 1] is 1 in phase 1 and 0 in phase 2. Its velocity
                 derivative -K0 ctrl enters the implicit(fast) integrator's qDeriv, so the
                 stiff damping (K0/m up to 1e6 1/s) is integrated by backward Euler.
  Sensors: ground truth for the trace only (the controller reads joint positions).
-->
<mujoco model="lichiardopol_scene">
  <compiler angle="radian"/>
  <option timestep="1e-5" integrator="implicitfast"/>
  <asset>
    <model name="slider" file="slider1.xml"/>
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="master_rail" type="capsule" fromto="-1 0.3 -0.05 1 0.3 -0.05" size="0.01"
          contype="0" conaffinity="0" rgba="0.5 0.5 0.5 1"/>
    <geom name="slave_rail" type="capsule" fromto="-1 -0.3 -0.05 1 -0.3 -0.05" size="0.01"
          contype="0" conaffinity="0" rgba="0.5 0.5 0.5 1"/>
    <frame name="master_base" pos="0 0.3 0">
      <site name="master_base" size="0.01"/>
      <attach model="slider" body="cart" prefix="master/"/>
    </frame>
    <frame name="slave_base" pos="0 -0.3 0">
      <site name="slave_base" size="0.01"/>
      <attach model="slider" body="cart" prefix="slave/"/>
    </frame>
  </worldbody>
  <actuator>
    <general name="human" joint="master/x" gear="1"/>
    <general name="disturbance" joint="slave/x" gear="1"/>
    <general name="damper" joint="slave/x" gear="1" gaintype="affine" gainprm="0 0 -1e5"
             biastype="none" ctrllimited="true" ctrlrange="0 1"/>
  </actuator>
  <sensor>
    <clock name="time"/>
    <jointpos name="master_pos" joint="master/x"/>
    <jointpos name="slave_pos" joint="slave/x"/>
    <jointvel name="master_vel" joint="master/x"/>
    <jointvel name="slave_vel" joint="slave/x"/>
    <actuatorfrc name="human_frc" actuator="human"/>
    <actuatorfrc name="disturbance_frc" actuator="disturbance"/>
    <actuatorfrc name="master_motor_frc" actuator="master/motor"/>
    <actuatorfrc name="slave_motor_frc" actuator="slave/motor"/>
  </sensor>
</mujoco>
