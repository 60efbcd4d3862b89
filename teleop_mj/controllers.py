"""Master computed-torque impedance controller and slave integral sliding-mode controller.

Daly & Wang, eqs. 13-14 and 19-20, as restated in SPEC.md. Both sites see only their
measured joint positions ``q`` (rad), their own past commands, their own model ``dyn``
(teleop_mj.dynamics) and what the channel delivers. Each site keeps its quantities in a
preallocated bank ``vec`` of task-space rows (n values each, SI: m, m/s, N) named by the
row constants below, and its matrices in ``mat``.

Master (eqs. 13-14), with Fe_hat^d2 the slave's force estimate received over T2:

    F_m = Mbar_m v_m + hbar_m(X1, X2hat_m) - Fh_hat
    v_m = Mt_m^-1 (-Bt_m X2hat_m - Kt_m X1hat_m + Fh_hat - Fe_hat^d2)
    tau_m = J_m^T F_m

Slave (eqs. 19-20), with the master packet received over T1
(X1hat_m^d1, X2hat_m^d1, Fh_hat^d1, z2eq_m^d1) and Fe_hat^dd its own estimate delayed
by T1 + T2:

    e_r1 = X1hat_s - X1hat_m^d1,   e_r2 = X2hat_s - X2hat_m^d1
    s    = e_r2 - e_r2(0) + int_0^t Mt_s^-1 (Bt_s e_r2 + Kt_s e_r1 + Fe_hat) dt      (eq. 19)
    F_s  = -Mbar_s [ Mt_s^-1 Kt_s X1hat_s + Mt_s^-1 Bt_s X2hat_s - Mbar_s^-1 hbar_s
                     + (Mt_m^-1 Kt_m - Mt_s^-1 Kt_s) X1hat_m^d1
                     + (Mt_m^-1 Bt_m - Mt_s^-1 Bt_s) X2hat_m^d1
                     - (Mt_m^-1 - Mbar_m^-1(X1hat_m^d1)) Fh_hat^d1
                     + Mt_m^-1 Fe_hat^dd + Mt_s^-1 Fe_hat
                     + z2eq_s - z2eq_m^d1 + K_g sgn(s) ]                            (eq. 20)
    tau_s = LPF(J_s^T F_s)     (optional command filter, paper section VI)

Mbar_m(X1hat_m^d1) is evaluated by the slave from the master's model at the inverse
kinematics of X1hat_m^d1 (the slave knows the master's model, SPEC.md). The integral of
eq. 19 is accumulated with the rectangle rule at the control period.
"""

from __future__ import annotations

from numba import njit

from teleop_mj.dynamics import (
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    joint_mass_matrix,
    matvec,
    matvec_t,
    solve_small,
    solve_small_t,
    task_terms,
)
from teleop_mj.filters import lowpass_step
from teleop_mj.observer import equivalent_injection, injections, switch

# --- rows of a site's vector bank (each row: n task-space values) -----------------------
X1 = 0  # measured task position fk(q) (m)
X1HAT = 1  # observer position estimate (m)
X2HAT = 2  # observer velocity estimate (m/s)
Z1 = 3  # injection z1 (m/s)
Z2 = 4  # injection z2 (m/s^2)
Z2EQ = 5  # filtered injection (m/s^2)
FHAT = 6  # external force estimate: Fh_hat (master) or Fe_hat (slave) (N)
FCMD = 7  # task force actually applied, J^-T tau (N)
FLAW = 8  # task force of the control law before any command filter (N)
ACC = 9  # model acceleration Mbar^-1 (-hbar + F) (m/s^2)
QD = 10  # joint velocity estimate J^-1 X2hat (rad/s)
JDQD = 11  # Jdot qd
TMP = 12
TMP2 = 13
HBAR = 14  # hbar (N)
TAU = 15  # joint torque command (N m)
FE_RX = 16  # master: Fe_hat^d2 as received (N)
XM1 = 17  # slave: X1hat_m^d1 as received
XM2 = 18  # slave: X2hat_m^d1
FHM = 19  # slave: Fh_hat^d1
Z2EQM = 20  # slave: z2eq_m^d1
FE_DD = 21  # slave: Fe_hat^dd (own estimate delayed by T1 + T2)
ER1 = 22
ER2 = 23
ER2_0 = 24  # e_r2(0)
SINT = 25  # integral term of eq. 19
S = 26  # sliding variable s
QM = 27  # slave: master joint angles from inverse kinematics of X1hat_m^d1
TAU_RAW = 28  # slave: J^T F_s before the command filter
V = 29  # master: v_m of eq. 14
N_VEC = 30

# --- matrices of a site ---
MJ = 0  # J
MM = 1  # joint M
MMBAR = 2  # Mbar
MJM = 3  # slave: master's J at QM
MMM = 4  # slave: master's M at QM
N_MAT = 5

# --- per-axis parameters ---
P_LAM = 0
P_ALPHA = 1
P_MT = 2  # own desired impedance
P_BT = 3
P_KT = 4
P_MTM = 5  # slave: the master's impedance
P_BTM = 6
P_KTM = 7
N_PAR = 8

# --- scalars ---
S_H = 0  # control period (s)
S_PHI = 1  # observer boundary layer (m), 0 = sign
S_KG = 2  # sliding gain k_g (m/s^2)
S_PHI_S = 3  # sliding boundary layer, 0 = sign
S_CMD_FILTER = 4  # 1 when the slave command is low-passed
N_SC = 5


@njit(cache=True)
def observe(dyn, q, vec, mat, par, sc, zcoef, zstate) -> None:
    """Observer output at the current tick: X1, injections z1, z2, z2eq, Mbar, hbar."""
    forward_kinematics(dyn, q, vec[X1])
    injections(vec[X1], vec[X1HAT], par[P_LAM], par[P_ALPHA], sc[S_PHI], vec[Z1], vec[Z2])
    equivalent_injection(vec[Z2], zcoef, zstate, vec[Z2EQ])
    task_terms(dyn, q, vec[X2HAT], mat[MJ], mat[MM], mat[MMBAR], vec[HBAR], vec[QD],
               vec[JDQD], vec[TMP], vec[TMP2])


@njit(cache=True)
def observer_advance(dyn, q, vec, mat, sc) -> None:
    """Explicit-Euler step of the observer (eqs. 5-6) with the applied command FCMD.

    The model term Mbar^-1 (-hbar + F) uses the Mbar and hbar that :func:`observe`
    evaluated at this tick's (q, X2hat) (the same point; tests check it against
    :func:`teleop_mj.observer.model_acceleration`).
    """
    n = q.shape[0]
    tmp = vec[TMP]
    for i in range(n):
        tmp[i] = vec[FCMD, i] - vec[HBAR, i]
    solve_small(mat[MMBAR], tmp, vec[ACC])
    h = sc[S_H]
    x1h, x2h, z1, z2, acc = vec[X1HAT], vec[X2HAT], vec[Z1], vec[Z2], vec[ACC]
    for i in range(x1h.shape[0]):
        x1_new = x1h[i] + h * (x2h[i] + z1[i])
        x2h[i] = x2h[i] + h * (acc[i] + z2[i])
        x1h[i] = x1_new


@njit(cache=True)
def master_control(dyn, q, vec, mat, par, sc, zcoef, zstate) -> None:
    """Master tick: observer output, Fh_hat (eq. 9), eqs. 13-14, tau_m = J^T F_m.

    Reads FE_RX (Fe_hat^d2 from the channel); writes FHAT, V, FLAW = FCMD, TAU.
    """
    observe(dyn, q, vec, mat, par, sc, zcoef, zstate)
    n = q.shape[0]
    fh = vec[FHAT]
    matvec(mat[MMBAR], vec[Z2EQ], fh)  # eq. 9: Fh_hat = Mbar_m z2eq_m
    v = vec[V]
    x1h, x2h, fe = vec[X1HAT], vec[X2HAT], vec[FE_RX]
    for i in range(n):  # eq. 14
        v[i] = (-par[P_BT, i] * x2h[i] - par[P_KT, i] * x1h[i] + fh[i] - fe[i]) / par[P_MT, i]
    f = vec[FLAW]
    matvec(mat[MMBAR], v, f)  # eq. 13
    for i in range(n):
        f[i] += vec[HBAR, i] - fh[i]
        vec[FCMD, i] = f[i]
    matvec_t(mat[MJ], f, vec[TAU])


@njit(cache=True)
def slave_control(dyn, dyn_m, q, vec, mat, par, sc, zcoef, zstate, ccoef, cstate,
                  first_tick) -> None:
    """Slave tick: observer output, Fe_hat (eq. 12), s (eq. 19), F_s (eq. 20), tau_s.

    Reads the received master packet (XM1, XM2, FHM, Z2EQM) and FE_DD; writes FHAT, S,
    FLAW, TAU_RAW, TAU (after the optional command filter) and FCMD = J^-T TAU.
    """
    observe(dyn, q, vec, mat, par, sc, zcoef, zstate)
    n = q.shape[0]
    mbar = mat[MMBAR]
    fe = vec[FHAT]
    matvec(mbar, vec[Z2EQ], fe)  # eq. 12: Fe_hat = -Mbar_s z2eq_s
    for i in range(n):
        fe[i] = -fe[i]
    x1h, x2h = vec[X1HAT], vec[X2HAT]
    xm1, xm2, fhm = vec[XM1], vec[XM2], vec[FHM]
    er1, er2 = vec[ER1], vec[ER2]
    for i in range(n):
        er1[i] = x1h[i] - xm1[i]
        er2[i] = x2h[i] - xm2[i]
        if first_tick:
            vec[ER2_0, i] = er2[i]
    h = sc[S_H]
    for i in range(n):  # eq. 19, integral by the rectangle rule
        vec[S, i] = er2[i] - vec[ER2_0, i] + vec[SINT, i]
        vec[SINT, i] += h * (par[P_BT, i] * er2[i] + par[P_KT, i] * er1[i] + fe[i]) / par[P_MT, i]
    # Mbar_m^-1(X1hat_m^d1) Fh_hat^d1 = J_m M_m^-1 J_m^T Fh_hat^d1 at the master's IK
    qm = vec[QM]
    inverse_kinematics(dyn_m, xm1, qm)
    jacobian(dyn_m, qm, mat[MJM])
    joint_mass_matrix(dyn_m, qm, mat[MMM])
    tmp, tmp2 = vec[TMP], vec[TMP2]
    matvec_t(mat[MJM], fhm, tmp)
    solve_small(mat[MMM], tmp, tmp2)
    matvec(mat[MJM], tmp2, tmp)  # tmp = Mbar_m^-1 Fh_hat^d1
    # Mbar_s^-1 hbar_s
    solve_small(mbar, vec[HBAR], tmp2)
    br = vec[ACC]  # the bracket of eq. 20 (ACC is recomputed in observer_advance)
    for i in range(n):
        ms, bs, ks = par[P_MT, i], par[P_BT, i], par[P_KT, i]
        mm, bm, km = par[P_MTM, i], par[P_BTM, i], par[P_KTM, i]
        br[i] = (
            ks / ms * x1h[i]
            + bs / ms * x2h[i]
            - tmp2[i]
            + (km / mm - ks / ms) * xm1[i]
            + (bm / mm - bs / ms) * xm2[i]
            - (fhm[i] / mm - tmp[i])
            + vec[FE_DD, i] / mm
            + fe[i] / ms
            + vec[Z2EQ, i]
            - vec[Z2EQM, i]
            + sc[S_KG] * switch(vec[S, i], sc[S_PHI_S])
        )
    f = vec[FLAW]
    matvec(mbar, br, f)
    for i in range(n):
        f[i] = -f[i]
    matvec_t(mat[MJ], f, vec[TAU_RAW])
    tau = vec[TAU]
    for i in range(n):
        if sc[S_CMD_FILTER] != 0.0:
            tau[i] = lowpass_step(ccoef, cstate[i], vec[TAU_RAW, i])
        else:
            tau[i] = vec[TAU_RAW, i]
    solve_small_t(mat[MJ], tau, vec[FCMD])
