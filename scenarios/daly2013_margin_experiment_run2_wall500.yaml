# Delay margin in the engine: Daly-Wang parameter set "experiment_run2_wall500"
# (teleop_mj/analysis/daly.py EXAMPLE_SETS): the impedances of the paper's delayed
# experiment (section VI, run 2) on a softer environment.
#
# Impedances (both task axes): Mt_m = 22, Bt_m = 32, Kt_m = 22; Mt_s = 7, Bt_s = 42,
# Kt_s = 63. The paper ran them on one-joint robots (scenarios/daly2013_exp2.yaml, task =
# joint angle); here they act per axis of the frictionless planar 2-link arms
# (models/arm2.xml; units kg, N s/m, N/m), so that no unmodelled friction enters the loop.
# Environment: the bilateral spring-damper (engine tendons; contact is never lost)
# K_e = 500 N/m, B_e = 10 N s/m on both axes, at rest at the start (the task origin).
# Theorem 4.2 margin (T1 = T2 = tau): 0.4885 s, just under the experiment's 0.5 s; with
# the paper's first-order 30 Hz force filter 0.4877 s (crossing at ~1.8 rad/s). The
# engine margin search (teleop-mj analyze --engine) brackets the filter-inclusive value.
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
name: daly2013_margin_experiment_run2_wall500
description: Engine delay margin, experiment run 2 impedances on a 500 N/m spring, T1 = T2 = 0.45 s
scheme: daly2013
duration: 40.0
physics: {timestep: 1.0e-4, integrator: euler}
control: {period: 1.0e-4}
channel: {T1: 0.45, T2: 0.45}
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
  impedance: {M: [7.0, 7.0], B: [42.0, 42.0], K: [63.0, 63.0]}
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
  spring: {enabled: true, x: [0.0, 0.0], K_e: 500.0, B_e: 10.0}
operator:
  kind: scripted
  profile:
    waypoints:
      - [0.0, 0.0, 0.0]
      - [0.05, 0.0, 0.0]
      - [0.1, 8.8, 4.4]
      - [0.15, 0.0, 0.0]
