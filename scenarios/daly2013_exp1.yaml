# Daly & Wang (2013), section VI, run 1: the experiment without delay.
#
# One actuated revolute joint per robot (models/arm1.xml: 0.3 m link + rotor, 0.5 kg m^2
# about the joint; engine-side viscous damping 0.1 N m s/rad and Coulomb friction
# 0.1 N m), a stiff wall on the slave side at -0.27 rad. Task space = the joint
# angle (rad), forces = joint torques (N m).
# Paper run 1: Mt_m = 7, Bt_m = 14, Kt_m = 0, Mt_s = 7, Bt_s = 14, Kt_s = 7, K_g = 3, slave
# command through a second-order 100 Hz low-pass, sample time 5e-4 s, boundary layers.
# Choices the paper leaves open (documented here):
# * "No delay": T1 = 0 and T2 = one control period (the master runs first in each tick).
# * Physics at 1e-4 s (5 steps per control period, commands held), implicitfast.
# * Wall: K_e = 2e4 N/m, B_e = 20 N s/m at the tip (about 1800 N m/rad about the joint).
# * The controllers' model knows the nominal inertia and damping, not the friction
#   (set slave.model.coulomb / master.model.coulomb to model it).
# * Observers: the unknown input acceleration (operator torque through 0.5 kg m^2 at the
#   master, up to ~50 rad/s^2; wall torque at the slave, ~20 rad/s^2) sets alpha and,
#   with eq. 40 (p = 0.05), lambda. At a 5e-4 s sample the super-twisting terms need
#   boundary layers: inside the layer the injections are linear with gains
#   lambda/sqrt(phi) and alpha/phi, which must stay well below 1/h for the discrete
#   observer to be stable (lambda h / sqrt(phi) ~ 0.5). Force estimates through 5 Hz
#   second-order filters. The paper's K_g = 3 is far below eq. 21's bound (the loader
#   warns); with the boundary layer 0.05 it acts as a high-gain linear term.
# * Operator: an impedance (30 N m/rad, 2 N m s/rad) pulling the master toward a target
#   that goes past the wall (-0.6 rad) in 4 s, holds 2.5 s, returns to 0 in 2 s and
#   rests 1 s, three times. A slow approach: with the paper's K_g = 3 a fast impact
#   (1.5 s approach) breaks the sliding mode (s jumps to ~0.5), the lagging 5 Hz force
#   estimate in eq. 19 then pulls the slave off the wall and it bounces once.
name: daly2013_exp1
description: Daly-Wang section VI run 1, one joint with friction, no delay, stiff wall
scheme: daly2013
duration: 29.0
physics: {timestep: 1.0e-4, integrator: implicitfast}
control: {period: 5.0e-4}
channel: {T1: 0.0, T2: 5.0e-4}
arms: {file: arm1.xml, scene: scene_daly2013_exp.xml, q0: [0.0]}
master:
  impedance: {M: [7.0], B: [14.0], K: [0.0]}
  observer:
    alpha: [100.0]
    lam: [35.0]
    boundary_layer: 1.5e-3
    filter: {order: 2, cutoff_hz: 5.0}
    f_plus: [48.0]
    p: 0.05
  model: {damping: [0.1]}
slave:
  impedance: {M: [7.0], B: [14.0], K: [7.0]}
  observer:
    alpha: [40.0]
    lam: [25.0]
    boundary_layer: 1.0e-3
    filter: {order: 2, cutoff_hz: 5.0}
    f_plus: [20.0]
    p: 0.05
  model: {damping: [0.1]}
  k_g: 3.0
  sliding_boundary_layer: 0.05
  command_filter: {order: 2, cutoff_hz: 100.0}
environment:
  wall: {enabled: true, x: -0.27, K_e: 20000.0, B_e: 20.0}
operator:
  kind: impedance
  K: [30.0]
  B: [2.0]
  profile:
    waypoints:
      - [0.0, 0.0]
      - [0.5, 0.0]
      - [4.5, -0.6]
      - [7.0, -0.6]
      - [9.0, 0.0]
      - [10.0, 0.0]
      - [14.0, -0.6]
      - [16.5, -0.6]
      - [18.5, 0.0]
      - [19.5, 0.0]
      - [23.5, -0.6]
      - [26.0, -0.6]
      - [28.0, 0.0]
      - [29.0, 0.0]
