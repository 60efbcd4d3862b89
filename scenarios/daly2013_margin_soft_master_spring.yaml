# Delay margin in the engine: Daly-Wang parameter set "soft_master_spring"
# (teleop_mj/analysis/daly.py EXAMPLE_SETS): a master spring softer than the slave's.
#
# Impedances (both task axes): Mt_m = 5, Bt_m = 2 sqrt(10) = 6.325 (critically damped),
# Kt_m = 2; the paper's slave Mt_s = 1, Bt_s = 4, Kt_s = 4.
# Environment: the bilateral spring-damper (engine tendons; contact is never lost)
# K_e = 1000 N/m, B_e = 5 N s/m on both axes, at rest at the start (the task origin).
# Theorem 4.2 margin (T1 = T2 = tau): 1.518 s (a slow crossing at 0.70 rad/s: the static
# loop gain ~2 exceeds 1). With the paper's first-order 30 Hz force filters it collapses
# to 0.0087 s (the filter lag takes most of the damping of the slave's contact mode,
# 34 rad/s), so this file uses first-order 100 Hz filters, which leave the contact mode
# its damping: filter-inclusive margin 1.518 s. The engine margin search (teleop-mj
# analyze --engine) brackets the filter-inclusive value.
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
name: daly2013_margin_soft_master_spring
description: Engine delay margin, soft master spring, 1000 N/m spring, 100 Hz force filters, T1 = T2 = 1.4 s
scheme: daly2013
duration: 100.0
physics: {timestep: 1.0e-4, integrator: euler}
control: {period: 1.0e-4}
channel: {T1: 1.4, T2: 1.4}
master:
  impedance: {M: [5.0, 5.0], B: [6.324555, 6.324555], K: [2.0, 2.0]}
  observer:
    alpha: [200.0, 200.0]
    lam: [28.28, 28.28]
    boundary_layer: 2.222e-5
    filter: {order: 1, cutoff_hz: 100.0}
    f_plus: [20.0, 20.0]
    p: 0.05
slave:
  impedance: {M: [1.0, 1.0], B: [4.0, 4.0], K: [4.0, 4.0]}
  observer:
    alpha: [60.0, 60.0]
    lam: [15.49, 15.49]
    boundary_layer: 6.667e-6
    filter: {order: 1, cutoff_hz: 100.0}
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
      - [0.1, 2.0, 1.0]
      - [0.15, 0.0, 0.0]
