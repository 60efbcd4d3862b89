# Daly & Wang (2013), section V, case A: the slave in free motion.
#
# Paper parameters as in daly2013_contact.yaml (impedances, 30 Hz first-order filters,
# T1 = T2 = 0.25 s, 1e-5 s steps); no wall. The operator (impedance, K_h = 200 N/m,
# B_h = 20 N s/m) moves the master along a smooth planar path (sines on x and y);
# the slave should follow the master delayed by T1.
name: daly2013_free_motion
description: Daly-Wang section V case A, slave in free motion, T1 = T2 = 0.25 s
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
  wall: {enabled: false}
operator:
  kind: impedance
  K: [200.0, 200.0]
  B: [20.0, 20.0]
  profile:
    waypoints:
      - [0.0, 0.0, 0.0]
    sines:
      - {axis: 0, amplitude: 0.3, freq_hz: 0.3}
      - {axis: 1, amplitude: 0.25, freq_hz: 0.5}
