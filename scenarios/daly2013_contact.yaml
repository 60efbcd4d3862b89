# Daly & Wang (2013), section V, case B: the slave pushes a stiff wall.
#
# Paper parameters: 2-link arms (1 kg, 1 m links; models/arm2.xml), master = slave,
# Mt_m = 22, Bt_m = 32, Kt_m = 22, Mt_s = 1, Bt_s = 4, Kt_s = 4 (per task axis),
# first-order 30 Hz filters on the equivalent injections, T1 = T2 = 0.25 s, 1e-5 s steps.
#
# Choices the paper leaves open (documented here):
# * Environment: a frictionless wall normal to the slave's task x axis, 0.3 m ahead of
#   the start, K_e = 2000 N/m, B_e = 20 N s/m (eq. 22, realised in the engine; contact is
#   unilateral, so the force is K_e p + B_e v while touching and 0 otherwise).
# * Operator: an impedance (K_h = 200 N/m, B_h = 20 N s/m) pulling the master toward an
#   intended position that moves 0.8 m forward, holds, and comes back, with a slow
#   sideways motion in y; the master's impedance makes it settle at about 0.9 x_d in
#   free motion and the slave, pressed against the wall, pushes with about
#   Kt_s (X_m^d1 - X_s).
# * Arms start at q0 = (-pi/3, 2 pi/3): tip at (1, 0) m from the base = the task origin.
# * Observer gains from eqs. 39-40 with f+ (the largest unknown input acceleration
#   |Mbar^-1 F| expected) = 100 m/s^2 at the master (the operator pushes up to ~50 N
#   through a 0.3-2 kg task inertia) and 30 m/s^2 at the slave, p = 0.05; k_g from eq. 21.
# * A 0.3 um boundary layer in both observers: at a 1e-5 s Euler step the pure sign
#   function settles into a period-2 cycle whose asymmetric sqrt term biases the
#   velocity estimate by ~lambda^2 h (2 cm/s here), which the slave turns into a
#   tracking offset; the layer removes the cycle (README, "Discretisation").
name: daly2013_contact
description: Daly-Wang section V case B, slave against a stiff wall, T1 = T2 = 0.25 s
scheme: daly2013
duration: 6.0
physics: {timestep: 1.0e-5, integrator: euler}
control: {period: 1.0e-5}
channel: {T1: 0.25, T2: 0.25}
master:
  impedance: {M: [22.0, 22.0], B: [32.0, 32.0], K: [22.0, 22.0]}
  observer:
    alpha: [200.0, 200.0]
    lam: [50.0, 50.0]
    boundary_layer: 3.0e-7
    filter: {order: 1, cutoff_hz: 30.0}
    f_plus: [100.0, 100.0]
    p: 0.05
slave:
  impedance: {M: [1.0, 1.0], B: [4.0, 4.0], K: [4.0, 4.0]}
  observer:
    alpha: [60.0, 60.0]
    lam: [50.0, 50.0]
    boundary_layer: 3.0e-7
    filter: {order: 1, cutoff_hz: 30.0}
    f_plus: [30.0, 30.0]
    p: 0.05
  k_g: 750.0
  sliding_boundary_layer: 0.01  # m/s: > k_g h, so sgn(s) does not flip every step
environment:
  wall: {enabled: true, x: 0.3, K_e: 2000.0, B_e: 20.0}
operator:
  kind: impedance
  K: [200.0, 200.0]
  B: [20.0, 20.0]
  profile:
    waypoints:
      - [0.0, 0.0, 0.0]
      - [0.3, 0.0, 0.0]
      - [1.8, 0.8, 0.1]
      - [3.8, 0.8, -0.1]
      - [5.3, 0.0, 0.0]
