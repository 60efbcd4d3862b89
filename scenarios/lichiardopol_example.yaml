# Lichiardopol, van de Wouw & Nijmeijer, section 4 (Figs. 4-5): identical 1-DOF master and
# slave, inertia m known to the controller only as [0.1, 10] kg; the "human" of eq. 47 moves
# the master from 0 to 0.25 m while a 0.5 N, 1 Hz sinusoidal force disturbs the slave.
#
# Choices the paper leaves open (each one stated here):
# - true mass: the paper does not say which m in [0.1, 10] kg its figures use; 1 kg, the
#   geometric middle of the range (lichiardopol_mass_min / _max run the ends).
#   The master has the same m (identical robots, sect. 2; eqs. 1-2 use one m for both).
# - duration 20 s: with the paper's gains the slave moves only during phase 2, starting from
#   rest (phase 1's damper stops it every cycle), so it closes on the master with the slow
#   mode of Q(m) (eq. 14): rho(Q(1 kg)) = 0.9975 per 10 ms cycle, e-folding in about 4 s.
#   20 s lets the second half (where tracking is scored) show the settled behaviour of Fig. 5.
# - target: a step to 0.25 m at t = 0 (one waypoint; the filter starts at rest with zero
#   error). H(s) has a high-frequency gain of 5000 N/m, so the operator force saturates at
#   +-100 N at once and the step is effectively a bounded push.
# - control.period 1e-4 s: the controller's sample period (T0 = 50 samples, T = 100); the
#   physics runs 10 steps of 1e-5 s per sample so the operator, the disturbance and the
#   engine damper are resolved finer than the controller.
# - integrator implicitfast: the phase-1 damper -K0 x_S' (K0/m up to 1e6 1/s) is an engine
#   actuator whose velocity derivative MuJoCo integrates implicitly (backward Euler); see
#   teleop_mj/schemes/lichiardopol.py.
# - velocity estimator: backward difference (Savitzky-Golay window 2, order 1), the only FIR
#   differentiator whose running sum telescopes, so the phase-1 impulse the master receives
#   equals K0 times the slave's displacement, as in eq. 1.
name: lichiardopol_example
description: Lichiardopol et al. sect. 4, Figs. 4-5; m = 1 kg in [0.1, 10] kg, T = 10 ms, T0 = 5 ms
scheme: lichiardopol
duration: 20.0
physics: {timestep: 1.0e-5, integrator: implicitfast}
control:
  period: 1.0e-4        # s, controller sample period
  T: 0.01               # s, cycle period (sect. 4)
  T0: 0.005             # s, force-estimation phase, T/2 (sect. 4)
  K0: 1.0e5             # N s/m, eq. 1
  K1: 200.0             # N/m, eq. 2
  K2: 1.0               # N s/m, eq. 2
  mass_range: [0.1, 10.0]   # kg, [M_min, M_max] (sect. 4)
  velocity_estimator: {window: 2, polyorder: 1}
plant:
  mass: 1.0             # kg, true m of the slave (cart + load); unknown to the controller
  master_mass: null     # null = identical robots (the master has the same m)
operator:               # eq. 47: H(s) = K_d (T_d s + 1) / (T_pls s + 1), saturated
  K_d: 500.0
  T_d: 1.0
  T_pls: 0.1
  saturation: 100.0     # N
  target:
    - [0.0, 0.25]       # [t (s), x_d (m)]: step from 0 to 0.25 m at t = 0
environment:
  disturbance: {amplitude: 0.5, freq_hz: 1.0, phase: 0.0, offset: 0.0}   # N, Hz, rad, N
divergence_limit: 10.0  # m
