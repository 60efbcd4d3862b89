# Delay margin in the engine: Daly-Wang parameter set "stiff_slave_x" (teleop_mj/analysis/
# daly.py EXAMPLE_SETS): the paper's master with a stiff, well-damped slave tracking
# impedance on task axis x.
#
# Impedances: master (both axes) Mt_m = 22, Bt_m = 32, Kt_m = 22 (the paper's); slave
# axis x Mt_s = 1, Bt_s = 20, Kt_s = 100, axis y the paper's Mt_s = 1, Bt_s = 4, Kt_s = 4.
# Environment: the bilateral spring-damper (engine tendons; contact is never lost)
# K_e = 1000 N/m, B_e = 5 N s/m on both axes, at rest at the start (the task origin).
# Theorem 4.2 margin (T1 = T2 = tau): 0.2755 s, set by axis x (axis y is
# delay-independent); with the paper's first-order 30 Hz force filter 0.2752 s (the
# crossing is at ~2 rad/s, where the filter's lag is negligible). The engine margin
# search (teleop-mj analyze --engine) brackets the filter-inclusive value.
#
# Choices for the margin search (shared by the daly2013_margin_*.yaml files):
# * physics.timestep = control.period = 1e-4 s (10x the paper's step), so that one run
#   of tens of seconds takes a few seconds of wall time; everything below is sized for it.
# * Observers: boundary layers inside which both injections are linear (z1 = lambda
#   e / sqrt(phi), z2 = alpha e / phi). lambda = 2 sqrt(alpha) makes the linear error
#   dynamics critically damped at w_o = sqrt(alpha / phi) = 3000 rad/s (w_o h = 0.3), so
#   the force estimate lags the true force by only ~2 / w_o = 0.7 ms besides the force
#   filter; |d| < alpha keeps the error inside the layer (alpha = 200 m/s^2 at the master,
#   60 m/s^2 at the slave, far above the accelerations of the small free oscillations).
#   f+ = alpha / 10 satisfies eqs. 39-40 with p = 0.05.
# * Slave: k_g = 750 m/s^2 (eq. 21) with a sliding boundary layer 0.15 m/s: inside it the
#   switching term is the linear gain k_g / phi = 5000 1/s (k_g h / phi = 0.5), which
#   holds s near 0 without the discrete chattering of sgn(s) at this step (with the pure
#   sign the chattering band ~k_g h biases the sliding dynamics and the loop is
#   measurably less stable than eq. 30 predicts).
# * Operator: the margin search replaces it by a force pulse then zero force (hands off);
#   the scripted pulse here is the same kind of excitation for a plain `teleop-mj run`.
name: daly2013_margin_stiff_slave_x
description: Engine delay margin, paper master / stiff slave on axis x, 1000 N/m spring, T1 = T2 = 0.25 s
scheme: daly2013
duration: 40.0
physics: {timestep: 1.0e-4, integrator: euler}
control: {period: 1.0e-4}
channel: {T1: 0.25, T2: 0.25}
master:
  impedance: {M: [22.0, 22.0], B: [32.0, 32.0], K: [22.0, 22.0]}
  observer:
    alpha: [200.0, 200.0]
    lam: [28.28, 28.28]
    boundary_layer: 2.222e-5
    filter: {order: 1, cutoff_hz: 30.0}
    f_plus: [20.0, 20.0]
    p: 0.05
slave:
  impedance: {M: [1.0, 1.0], B: [20.0, 4.0], K: [100.0, 4.0]}
  observer:
    alpha: [60.0, 60.0]
    lam: [15.49, 15.49]
    boundary_layer: 6.667e-6
    filter: {order: 1, cutoff_hz: 30.0}
    f_plus: [6.0, 6.0]
    p: 0.05
  k_g: 750.0
  sliding_boundary_layer: 0.15
environment:
  wall: {enabled: false}
  spring: {enabled: true, x: [0.0, 0.0], K_e: 1000.0, B_e: 5.0}
operator:
  kind: scripted
  profile:
    waypoints:
      - [0.0, 0.0, 0.0]
      - [0.05, 0.0, 0.0]
      - [0.1, 8.8, 4.4]
      - [0.15, 0.0, 0.0]
