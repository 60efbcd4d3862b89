"""Super-twisting sliding-mode observer of task-space velocity and external force.

Daly & Wang, eqs. 5-12 (same form at master and slave; SPEC.md, "Observer"). Inputs: the
measured joint position q (rad), mapped to the measured task position X1 = fk(q) (m,
base frame), and the site's own commanded task force F (N). Per task axis i:

    e      = X1 - X1hat
    z1_i   = lambda_i |e_i|^(1/2) sgn(e_i)                                  (eq. 7)
    z2_i   = alpha_i sgn(e_i)                                               (eq. 8)
    X1hat' = X2hat + z1                                                     (eq. 5)
    X2hat' = Mbar^-1(X1) (-hbar(X1, X2hat) + F) + z2                        (eq. 6)
    z2eq   = LPF(z2)              (the equivalent output injection)
    Fh_hat = Mbar_m(X1) z2eq_m  (eq. 9),   Fe_hat = -Mbar_s(X1) z2eq_s     (eq. 12)

The model is evaluated at the measured position and the estimated velocity (SPEC.md:
equal to eq. 6 once X1hat = X1, which the observer reaches in finite time).
``sgn`` is the sign function, or the saturation ``sat(e / phi)`` when a boundary layer
``phi > 0`` (m) is set (the paper's practical form, section VI); inside the layer
``|e|^(1/2)`` is replaced by ``phi^(1/2)``, so both injections are linear there
(gains ``lambda / sqrt(phi)`` and ``alpha / phi``; the discrete observer needs
``h lambda / sqrt(phi) < 2``) and continuous at ``|e| = phi``.

Discretisation at the control period h: the injections are evaluated from the current
error, the controller computes its command F_k, then the estimate advances by explicit
Euler with that command held over the period (the command is what the robot gets):

    X1hat_{k+1} = X1hat_k + h (X2hat_k + z1_k)
    X2hat_{k+1} = X2hat_k + h (Mbar^-1(-hbar + F_k) + z2_k)

The model's acceleration ``Mbar^-1(-hbar + F) = J M^-1 (J^T F - h) + Jdot q'`` is
evaluated in joint space, q' = J^-1 X2hat.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from teleop_mj.dynamics import (
    jacobian,
    jdot_qdot,
    joint_bias,
    joint_mass_matrix,
    matvec,
    matvec_t,
    solve_small,
)
from teleop_mj.filters import lowpass_step

# Observer gain vector layout (per axis arrays are passed separately)
#   gains[0] = boundary layer phi (m), 0 = pure sign function


@njit(cache=True)
def switch(e: float, phi: float) -> float:
    """sgn(e), or sat(e / phi) inside a boundary layer of width phi > 0."""
    if phi > 0.0:
        r = e / phi
        if r > 1.0:
            return 1.0
        if r < -1.0:
            return -1.0
        return r
    if e > 0.0:
        return 1.0
    if e < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def injections(
    x1: np.ndarray,
    x1_hat: np.ndarray,
    lam: np.ndarray,
    alpha: np.ndarray,
    phi: float,
    z1: np.ndarray,
    z2: np.ndarray,
) -> None:
    """Output injections z1, z2 of eqs. 7-8 from the measured task position x1."""
    for i in range(x1.shape[0]):
        e = x1[i] - x1_hat[i]
        sw = switch(e, phi)
        # inside a boundary layer |e|^(1/2) is held at phi^(1/2): z1 is then linear in e
        # (gain lambda / sqrt(phi)) instead of ~|e|^(3/2), whose zero slope at e = 0 leaves
        # the discrete error dynamics undamped (explicit Euler then amplifies rounding)
        z1[i] = lam[i] * math.sqrt(max(abs(e), phi)) * sw
        z2[i] = alpha[i] * sw


@njit(cache=True)
def equivalent_injection(
    z2: np.ndarray, coef: np.ndarray, filt_state: np.ndarray, z2eq: np.ndarray
) -> None:
    """z2eq = LPF(z2), one filter section per axis (filt_state: (n, 2))."""
    for i in range(z2.shape[0]):
        z2eq[i] = lowpass_step(coef, filt_state[i], z2[i])


@njit(cache=True)
def model_acceleration(dyn, q, x2_hat, f_cmd, J, M, qd, tmp, tmp2, out) -> None:
    """Mbar^-1(q) (-hbar(q, X2hat) + F) = J M^-1 (J^T F - h(q, qd)) + Jdot qd, qd = J^-1 X2hat."""
    n = q.shape[0]
    jacobian(dyn, q, J)
    joint_mass_matrix(dyn, q, M)
    solve_small(J, x2_hat, qd)
    joint_bias(dyn, q, qd, tmp)
    matvec_t(J, f_cmd, tmp2)
    for i in range(n):
        tmp2[i] -= tmp[i]
    solve_small(M, tmp2, tmp)  # qdd
    matvec(J, tmp, out)
    jdot_qdot(dyn, q, qd, tmp)
    for i in range(n):
        out[i] += tmp[i]


@njit(cache=True)
def advance(
    x1_hat: np.ndarray,
    x2_hat: np.ndarray,
    z1: np.ndarray,
    z2: np.ndarray,
    acc_model: np.ndarray,
    h: float,
) -> None:
    """Explicit-Euler step of eqs. 5-6 over one control period h (s)."""
    for i in range(x1_hat.shape[0]):
        x1_new = x1_hat[i] + h * (x2_hat[i] + z1[i])
        x2_hat[i] = x2_hat[i] + h * (acc_model[i] + z2[i])
        x1_hat[i] = x1_new
