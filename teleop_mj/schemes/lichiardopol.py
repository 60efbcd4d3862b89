"""Lichiardopol, van de Wouw & Nijmeijer: cyclic switching between force estimation and tracking.

Identical 1-DOF master and slave (carts, ``models/slider1.xml``) of inertia ``m``; the slave
carries a load, so ``m`` is known to the controller only as ``[M_min, M_max]``
(``control.mass_range``). Only positions are measured. Every cycle ``k`` of period ``T``:

* **Phase 1**, ``kT <= t < kT + T0`` (force estimation, eq. 1)::

      m x_M'' = F_H + K0 x_S'        m x_S'' = F_E - K0 x_S'

  The slave's input is the damper ``u = -K0 x_S'``; the estimate is ``Fe_hat = K0 x_S'`` and
  the master receives it live. Its error obeys ``e_F' = -(K0/m) e_F - F_E'`` (eq. 3).
* **Phase 2**, ``kT + T0 <= t < (k+1)T`` (tracking, eq. 2)::

      m x_M'' = F_H + Fe_hat(kT + T0)
      m x_S'' = F_E + K1 (x_M - x_S) + K2 (x_M' - x_S')

  The value of the estimate at ``kT + T0`` is held (the "Memory" block of Fig. 3) and is
  what the master receives for the whole of phase 2 (eq. 2; ``e_F' = -F_E'``, eq. 4). The
  slave runs PD tracking of the master.

Signs: ``F_E`` (trace ``f_env``) is the external force acting **on** the slave along +x, and
the master receives ``+Fe_hat`` along its own +x, so the operator feels the force the slave
feels (eqs. 1-2). This differs from the Daly-Wang traces, where ``f_env`` is the force the
slave applies to the wall.

Phase 1 in the engine (the stiffness choice)
--------------------------------------------
``K0 / m`` reaches ``1e6 1/s`` at ``m = 0.1 kg``. A sampled damping command ``-K0 v`` is
explicit Euler with multiplier ``1 - K0 h / m``: ``-99`` at ``h = 1e-4 s`` and ``-9`` at
``h = 1e-5 s``, so it diverges at any practical control rate (explicit stability needs
``h < 2 m / K0 = 2 us``). The slave's phase-1 input ``u = -K0 x_S'`` is therefore realised
**in the engine**, as the scene's actuator ``damper`` (affine gain: force
``= ctrl * (-K0) * x_S'``), switched by the controller: ``ctrl = 1`` from the control sample at
``kT`` to the one at ``kT + T0``, ``0`` otherwise. MuJoCo's ``implicitfast`` (and ``implicit``)
integrator puts the actuator's velocity derivative ``D = -K0 ctrl`` into ``qDeriv`` and steps
``(M - h D) (v+ - v) = h f(v)``: backward Euler on the damper,
``v+ = (v + h F / m) / (1 + h K0 / m)`` (``F`` every other force), unconditionally stable, with
the exact fixed point ``F / K0``. Checked, not assumed: one step from ``v0`` at
``h = 1e-4 s``, ``m = 0.1 kg`` gives ``v0 / 101`` to rounding with ``implicitfast`` and
``-99 v0`` with ``Euler`` (``tests/test_lichiardopol.py``). Physically the damper stands for
a fast analog velocity loop of the slave drive; the controller switches it but never reads the
engine's velocity.

The estimate still comes from positions. The controller's velocity estimate is the causal
Savitzky-Golay differentiator below; with its default window of 2 it is the backward
difference ``(x(t_j) - x(t_{j-1})) / h``, which for MuJoCo's position update
``x+ = x + dt v+`` is exactly the mean engine velocity over the last control period. In
phase 1 ``Fe_hat(t_j) = K0 v_hat_S(t_j)`` is formed only from positions measured inside the
current phase (from the sample at ``kT`` on); until the window fits, the master keeps the
previous held value. The backward difference's running sum telescopes, so the impulse the
master receives in phase 1, ``sum K0 (x_S(t_j) - x_S(t_{j-1}))``, equals ``K0`` times the slave's
displacement, which is the damper's impulse on the slave under backward Euler: eq. 1's exchange
(the controller's forces cancel; the slave's momentum at ``kT`` passes to the master) is kept
exactly, one control sample late. The held value is ``Fe_hat(kT + T0) = K0 v_hat_S`` at the
sample ``kT + T0``, i.e. ``K0`` times the mean slave velocity over the last phase-1 sample.

What the paper's gains do (see also ``analysis_report``)
--------------------------------------------------------
Phase 1 stops the slave within ``~5 m / K0`` (at most 0.5 ms) every cycle and its momentum
passes to the master, so the slave closes on the master only during phase 2, from rest:
about ``K1 e (T - T0)^2 / (2 m)`` per cycle. The sampled tracking error e-folds in
``4 m / K2`` (``rho(Q(m)) = exp(-K2 (T - T0) / (2 m))``, eq. 14): 0.4 s at 0.1 kg, 4 s at 1 kg,
40 s at 10 kg. At the start of each phase 1 ``Fe_hat`` jumps from the held value to
``K0 x_S'(kT)`` (eqs. 3-4 treat ``e_F`` as continuous there); the master receives that
transient, i.e. the slave's momentum, which adds to its overshoot (1 kg: peak 0.47 m, against
0.35 m for the master driven by the saturated operator alone).

The velocity estimator (positions only)
---------------------------------------
``v_hat(t_j) = sum_i c_i x(t_{j-w+1+i})`` with ``c = scipy.signal.savgol_coeffs(w, p, deriv=1,
delta=h, pos=w-1, use="dot")``: the slope at the newest sample of the degree-``p`` least-squares
polynomial through the last ``w`` positions (default ``w = 2, p = 1``: backward difference; it
lags the true velocity by ``h/2``). Both sites use it; ``v_hat_M, v_hat_S`` feed the PD term
``K2 (x_M' - x_S')`` of eq. 2 and the trace.

Operator and disturbance (sect. 4)
----------------------------------
The human is ``H(s) = K_d (T_d s + 1) / (T_pls s + 1) = 500 (1 + s) / (0.1 s + 1)`` (eq. 47)
acting on ``x_d(t) - x_M`` with ``x_d`` the operator's target (0 -> 0.25 m), output saturated at
``+-100 N``. It is discretised at the physics step with ``scipy.signal.cont2discrete``
(bilinear) and run per physics step on the **true** master position (the human is physical, not
an estimator), starting at rest. The external force on the slave is
``F_E(t) = offset + A sin(2 pi f t + phase)`` (paper: ``A = 0.5 N``, ``f = 1 Hz``), also per
physics step. Both are engine actuators; the trace records the forces the engine applied
(``actuatorfrc`` sensors).

One control tick of ``r = control.period / physics.timestep`` physics steps::

    for each physics step:
      mj_step1                    positions, velocities, clock at t
      human, F_E                  from the true master position and t; applied at once
      on the first step only (the control sample t_j):
        measure x_M, x_S          joint positions: the only plant output the controller sees
        estimate v_hat_M, v_hat_S differentiator over the last w samples
        phase, Fe_hat, commands   eqs. 1-2 (held for the tick); damper switch
      mj_step2                    forces at t (sensors), integrate to t + dt
      on the first step: record the tick (ground truth at t beside the estimates at t)

Trace (``trace.npz``; vectors are (N, 1), ``t``, ``in_contact``, ``phase`` are (N,)): see
:data:`TRACE_DOC`. ``f_human_hat`` is NaN: the scheme estimates no operator force.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from scipy import signal
from scipy.linalg import expm

from teleop_mj import plant as P
from teleop_mj.analysis.lichiardopol import SwitchingParams, analyze
from teleop_mj.filters import lowpass_step
from teleop_mj.loop import (
    ST_LIMIT,
    ST_NONFINITE,
    ST_RESET,
    RunResult,
    run_chunked,
    save_trace,
)
from teleop_mj.metrics import json_clean
from teleop_mj.operator import profile_eval
from teleop_mj.schemes import lichiardopol_plant as LP
from teleop_mj.schemes.lichiardopol_config import (
    LichiardopolScenario,
    dump_lichiardopol,
    load_lichiardopol,
    validate_lichiardopol,
)
from teleop_mj.schemes.lichiardopol_plant import SliderPlant

__all__ = [
    "TRACE_DOC",
    "TRACE_FIELDS",
    "LichiardopolScenario",
    "Setup",
    "analysis_report",
    "build",
    "compute_metrics",
    "controller_step",
    "design_differentiator",
    "design_human",
    "dump_lichiardopol",
    "load_lichiardopol",
    "run",
    "run_scenario",
    "trace_views",
    "unpack_trace",
    "validate_lichiardopol",
]

EXIT_DIVERGED = 1

# Trace layout, in recording order: (name, 1-D?). Every field is one column.
TRACE_FIELDS: tuple[tuple[str, bool], ...] = (
    ("t", True),
    ("x_master", False),
    ("x_slave", False),
    ("x_master_hat", False),
    ("x_slave_hat", False),
    ("v_master", False),
    ("v_slave", False),
    ("v_master_hat", False),
    ("v_slave_hat", False),
    ("f_human", False),
    ("f_human_hat", False),
    ("f_env", False),
    ("f_env_hat", False),
    ("in_contact", True),
    ("tau_master", False),
    ("tau_slave", False),
    ("q_master", False),
    ("q_slave", False),
    ("phase", True),
    ("f_env_hat_live", False),
    ("x_target", False),
)
COL = {name: i for i, (name, _) in enumerate(TRACE_FIELDS)}

TRACE_DOC: dict[str, str] = {
    "t": "sim time of the control sample (s)",
    "x_master": "true master cart position (m, jointpos sensor)",
    "x_slave": "true slave cart position (m)",
    "x_master_hat": "master position the controller uses: the measurement itself (m)",
    "x_slave_hat": "slave position the controller uses: the measurement itself (m)",
    "v_master": "true master velocity (m/s, jointvel sensor)",
    "v_slave": "true slave velocity (m/s)",
    "v_master_hat": "master velocity estimate from positions (m/s, differentiator)",
    "v_slave_hat": "slave velocity estimate from positions (m/s)",
    "f_human": "operator force applied to the master along +x (N, eq. 47)",
    "f_human_hat": "NaN: the scheme estimates no operator force",
    "f_env": "external force applied to the slave along +x (N; on the slave, eqs. 1-2)",
    "f_env_hat": "held estimate Fe_hat(kT + T0) of the latest finished phase 1 (N; eq. 2)",
    "in_contact": "always False: no contact in this scheme's scene",
    "tau_master": "master motor force: +K0 v_hat_S live in phase 1 (eq. 1), else held (N)",
    "tau_slave": "slave motor force: PD of eq. 2 in phase 2, 0 in phase 1 (the damper acts)",
    "q_master": "master joint position (m; equals x_master)",
    "q_slave": "slave joint position (m; equals x_slave)",
    "phase": "1 = force estimation (damper on), 2 = tracking",
    "f_env_hat_live": "K0 v_hat_S from positions inside the current phase 1 (N); NaN elsewhere",
    "x_target": "operator's target x_d(t) (m)",
}

# controller state vector
C_MEM = 0  # held estimate Fe_hat(kT + T0) (N)
C_LIVE = 1  # live phase-1 estimate K0 v_hat_S (N) or NaN
C_VM = 2  # v_hat_M (m/s)
C_VS = 3  # v_hat_S (m/s)
C_UM = 4  # master motor command (N)
C_US = 5  # slave motor command (N)
C_DAMP = 6  # damper switch (0 or 1)
C_PHASE = 7  # 1 or 2
N_CST = 8
# controller parameters
P_K0, P_K1, P_K2, P_NCYCLE, P_N0 = 0, 1, 2, 3, 4


def design_differentiator(window: int, polyorder: int, period: float) -> np.ndarray:
    """Coefficients ``c`` (1/s) of the causal Savitzky-Golay differentiator.

    ``v_hat(t_j) = sum_i c_i x(t_{j-window+1+i})`` (chronological order) is the slope at the
    newest sample of the least-squares polynomial of degree ``polyorder`` through the last
    ``window`` positions sampled every ``period`` s (``scipy.signal.savgol_coeffs``,
    ``pos = window - 1``). ``window = 2, polyorder = 1`` gives ``[-1/h, 1/h]``.
    """
    if window < 2 or not 1 <= polyorder < window:
        raise ValueError(f"need window >= 2 and 1 <= polyorder < window, got {window}, {polyorder}")
    return np.asarray(
        signal.savgol_coeffs(window, polyorder, deriv=1, delta=period, pos=window - 1, use="dot"),
        dtype=float,
    )


def design_human(k_d: float, t_d: float, t_pls: float, dt: float) -> np.ndarray:
    """``H(s) = K_d (T_d s + 1) / (T_pls s + 1)`` (eq. 47) discretised at ``dt`` (bilinear).

    Returns ``[b0, b1, 0, a1, 0]``, the layout of :func:`teleop_mj.filters.lowpass_step`
    (transposed direct form II, one state pair): input the position error (m), output N.
    """
    b, a, _ = signal.cont2discrete(([k_d * t_d, k_d], [t_pls, 1.0]), dt, method="bilinear")
    b = np.ravel(b)
    a = np.ravel(a)
    return np.array([b[0], b[1], 0.0, a[1], 0.0])


@njit(cache=True)
def controller_step(k, x_m, x_s, cpar, sg, hist, cst) -> None:
    """One control sample ``t_k = k h`` of the switching controller (eqs. 1-2).

    Inputs: measured positions ``x_m, x_s`` (m); ``cpar = [K0, K1, K2, N, N0]`` (``N = T/h``,
    ``N0 = T0/h`` samples); ``sg`` the differentiator (1/s); ``hist`` (2, w) the last ``w``
    positions of master and slave (updated here). Writes into ``cst`` the velocity estimates,
    the phase, the damper switch, the held and live estimates and the motor commands (N).
    """
    w = sg.shape[0]
    for i in range(w - 1):
        hist[0, i] = hist[0, i + 1]
        hist[1, i] = hist[1, i + 1]
    hist[0, w - 1] = x_m
    hist[1, w - 1] = x_s
    # differences to the newest sample: the coefficients sum to zero, so this is the same
    # estimate without the cancellation of two large products
    v_m = 0.0
    v_s = 0.0
    for i in range(w - 1):
        v_m += sg[i] * (hist[0, i] - x_m)
        v_s += sg[i] * (hist[1, i] - x_s)
    k0 = cpar[P_K0]
    j = k % int(cpar[P_NCYCLE])
    n0 = int(cpar[P_N0])
    if j < n0:
        # phase 1 (eq. 1): slave damped by the engine damper, master gets +K0 x_S' live,
        # estimated only from positions measured since kT
        cst[C_PHASE] = 1.0
        cst[C_DAMP] = 1.0
        cst[C_US] = 0.0
        if j >= w - 1:
            cst[C_LIVE] = k0 * v_s
            cst[C_UM] = cst[C_LIVE]
        else:
            cst[C_LIVE] = math.nan
            cst[C_UM] = cst[C_MEM]
    else:
        # phase 2 (eq. 2): hold Fe_hat(kT + T0) for the master, PD tracking on the slave
        if j == n0:
            cst[C_MEM] = k0 * v_s
        cst[C_PHASE] = 2.0
        cst[C_DAMP] = 0.0
        cst[C_LIVE] = math.nan
        cst[C_US] = cpar[P_K1] * (x_m - x_s) + cpar[P_K2] * (v_m - v_s)
        cst[C_UM] = cst[C_MEM]
    cst[C_VM] = v_m
    cst[C_VS] = v_s


@njit(cache=True)
def run_ticks(
    k0, k1, r, mp, dp, qpos, ctrl, sens, idx, cpar, sg, hist, cst,
    hcoef, hstate, sat, wp, sines, epar, work, tr, limit, status,
):  # fmt: skip
    """Advance control ticks k0 .. k1-1; return the first tick not completed.

    ``epar = [amplitude, freq_hz, phase, offset]`` of ``F_E``; ``work`` rows: 0 target value,
    1 its derivative, 2 last sim time.
    """
    val, dval = work[0, :1], work[1, :1]
    nan = math.nan
    x_m = qpos[idx[LP.IDX_QPOS_M]]
    x_s = qpos[idx[LP.IDX_QPOS_S]]
    for k in range(k0, k1):
        for sub in range(r):
            P.mj_step1_c(mp, dp)
            t = sens[idx[LP.IDX_S_TIME]]
            if t < work[2, 0]:
                status[0] = ST_RESET
                status[1] = work[2, 0]
                return k
            work[2, 0] = t
            # the physical world: operator (eq. 47) on the true master position, F_E(t)
            profile_eval(wp, sines, t, val, dval)
            fh = lowpass_step(hcoef, hstate, val[0] - sens[idx[LP.IDX_S_XM]])
            ctrl[idx[LP.IDX_CTRL_H]] = min(sat, max(-sat, fh))
            ctrl[idx[LP.IDX_CTRL_E]] = epar[3] + epar[0] * math.sin(
                2.0 * math.pi * epar[1] * t + epar[2]
            )
            if sub == 0:
                # measure (positions only), estimate, control; commands held for the tick
                x_m = qpos[idx[LP.IDX_QPOS_M]]
                x_s = qpos[idx[LP.IDX_QPOS_S]]
                controller_step(k, x_m, x_s, cpar, sg, hist, cst)
                ctrl[idx[LP.IDX_CTRL_M]] = cst[C_UM]
                ctrl[idx[LP.IDX_CTRL_S]] = cst[C_US]
                ctrl[idx[LP.IDX_CTRL_D]] = cst[C_DAMP]
            P.mj_step2_c(mp, dp)
            if sub == 0:
                # columns in TRACE_FIELDS order (the reference-twin test compares by name)
                row = tr[k]
                row[0] = t
                row[1] = sens[idx[LP.IDX_S_XM]]
                row[2] = sens[idx[LP.IDX_S_XS]]
                row[3] = x_m
                row[4] = x_s
                row[5] = sens[idx[LP.IDX_S_VM]]
                row[6] = sens[idx[LP.IDX_S_VS]]
                row[7] = cst[C_VM]
                row[8] = cst[C_VS]
                row[9] = sens[idx[LP.IDX_S_FH]]
                row[10] = nan
                row[11] = sens[idx[LP.IDX_S_FE]]
                row[12] = cst[C_MEM]
                row[13] = 0.0
                row[14] = sens[idx[LP.IDX_S_UM]]
                row[15] = sens[idx[LP.IDX_S_US]]
                row[16] = x_m
                row[17] = x_s
                row[18] = cst[C_PHASE]
                row[19] = cst[C_LIVE]
                row[20] = val[0]
                ok = True
                for c in (C_MEM, C_VM, C_VS, C_UM, C_US):
                    if not math.isfinite(cst[c]):
                        ok = False
                if not ok:
                    status[0] = ST_NONFINITE
                    status[1] = t
                    return k + 1
                if abs(x_m) > limit or abs(x_s) > limit:
                    status[0] = ST_LIMIT
                    status[1] = t
                    return k + 1
    return k1


@dataclass
class Setup:
    """Everything a run needs, built once from a scenario by :func:`build`."""

    scenario: LichiardopolScenario
    plant: SliderPlant
    ticks: int
    steps_per_tick: int
    cpar: np.ndarray
    sg: np.ndarray
    hist: np.ndarray
    cst: np.ndarray
    hcoef: np.ndarray
    hstate: np.ndarray
    wp: np.ndarray
    sines: np.ndarray
    epar: np.ndarray
    work: np.ndarray
    trace: np.ndarray
    status: np.ndarray
    next_tick: int = 0

    @property
    def meta(self) -> dict[str, Any]:
        """Trace metadata (the layout of :attr:`teleop_mj.loop.Setup.meta`, plus the cycle)."""
        sc = self.scenario
        c = sc.control
        d = sc.environment.disturbance
        meta: dict[str, Any] = {
            "scenario": sc.name,
            "scheme": sc.scheme,
            "n": 1,
            "nq": 1,
            "dt": sc.physics.timestep,
            "control_period": c.period,
            "T1": 0.0,
            "T2": 0.0,
            "axis_names": ["x"],
            "position_unit": "m",
            "force_unit": "N",
            "seed": sc.seed,
            "duration_s": sc.duration,
            "integrator": sc.physics.integrator,
            "cycle": {"T": c.T, "T0": c.T0, "K0": c.K0, "K1": c.K1, "K2": c.K2},
            "mass_range_kg": list(c.mass_range),
            "mass_kg": sc.plant.mass,
            "master_mass_kg": sc.master_mass,
            "stroke_m": sc.stroke,
            "velocity_estimator": {
                "kind": "savitzky_golay_causal",
                "window": c.velocity_estimator.window,
                "polyorder": c.velocity_estimator.order,
                "coefficients_per_s": self.sg.tolist(),
            },
            "operator": sc.operator.model_dump(mode="json"),
            "disturbance": d.model_dump(mode="json"),
            "f_env_sign": "force acting on the slave along +x; the master receives +f_env_hat",
            "trace_doc": TRACE_DOC,
        }
        meta.update(self.plant.meta)
        return meta


def build(sc: LichiardopolScenario) -> Setup:
    """Plant, controller, operator and trace storage for a scenario."""
    plant = SliderPlant.from_scenario(sc)
    c = sc.control
    h = c.period
    r = int(round(h / sc.physics.timestep))
    ticks = max(1, int(round(sc.duration / h)))
    cpar = np.array([c.K0, c.K1, c.K2, round(c.T / h), round(c.T0 / h)], dtype=float)
    est = c.velocity_estimator
    sg = design_differentiator(est.window, est.order, h)
    x_m, x_s = plant.measure()
    hist = np.empty((2, est.window))
    hist[0], hist[1] = x_m, x_s  # at rest before t = 0
    cst = np.zeros(N_CST)  # Fe_hat held = 0 before the first phase 1 ends
    op = sc.operator
    hcoef = design_human(op.K_d, op.T_d, op.T_pls, sc.physics.timestep)
    wp = np.asarray(op.target, dtype=float).reshape(-1, 2)
    dist = sc.environment.disturbance
    epar = np.array([dist.amplitude, dist.freq_hz, dist.phase, dist.offset])
    work = np.zeros((3, 1))
    work[2, 0] = -math.inf
    trace = np.full((ticks, len(TRACE_FIELDS)), math.nan)
    return Setup(
        scenario=sc,
        plant=plant,
        ticks=ticks,
        steps_per_tick=r,
        cpar=cpar,
        sg=sg,
        hist=hist,
        cst=cst,
        hcoef=hcoef,
        hstate=np.zeros(2),
        wp=wp,
        sines=np.zeros((0, 6)),
        epar=epar,
        work=work,
        trace=trace,
        status=np.zeros(2),
    )


def advance(setup: Setup, k1: int) -> int:
    """Run ticks up to ``k1`` (exclusive) or until divergence; return the next tick."""
    pl = setup.plant
    mp, dp = pl.pointers
    k = run_ticks(
        setup.next_tick, k1, setup.steps_per_tick, mp, dp,
        pl.data.qpos, pl.data.ctrl, pl.data.sensordata, pl.idx,
        setup.cpar, setup.sg, setup.hist, setup.cst,
        setup.hcoef, setup.hstate, setup.scenario.operator.saturation,
        setup.wp, setup.sines, setup.epar, setup.work, setup.trace,
        setup.scenario.divergence_limit, setup.status,
    )  # fmt: skip
    setup.next_tick = k
    return k


def unpack_trace(setup: Setup, ticks: int) -> dict[str, np.ndarray]:
    """Named arrays of the first ``ticks`` rows: vectors (N, 1); t, in_contact, phase (N,)."""
    out: dict[str, np.ndarray] = {}
    for name, flat in TRACE_FIELDS:
        col = setup.trace[:ticks, COL[name]]
        out[name] = col.copy() if flat else col.reshape(-1, 1).copy()
    out["in_contact"] = out["in_contact"].astype(bool)
    out["phase"] = out["phase"].astype(np.int64)
    return out


def trace_views(setup: Setup) -> dict[str, np.ndarray]:
    """Named views (no copies) of the whole packed trace, for live sinks; float64 throughout."""
    return {
        name: setup.trace[:, COL[name]] if flat else setup.trace[:, COL[name] : COL[name] + 1]
        for name, flat in TRACE_FIELDS
    }


def run(
    setup: Setup,
    chunk_ticks: int = 20000,
    on_chunk: Callable[[Setup, int, int], None] | None = None,
) -> RunResult:
    """Run the whole scenario in chunks; stop at divergence or engine warnings."""
    return run_chunked(setup, advance, unpack_trace, chunk_ticks, on_chunk)


# --------------------------------------------------------------------------------------------
# Figures of merit and the runner
# --------------------------------------------------------------------------------------------


def _rms(a: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(np.square(a)))) if a.size else None


def compute_metrics(
    trace: dict[str, np.ndarray], meta: dict[str, Any], t_settle: float = 0.1
) -> dict[str, Any]:
    """Figures of merit of a finished run (JSON-ready; undefined values are None).

    * ``f_env``: RMS of ``f_env_hat - f_env`` (held estimate vs the true external force) over
      ``t >= t_settle``, relative to the amplitude of ``f_env`` there (its peak ``|f_env|``:
      0.5 N for the paper's sinusoid);
    * ``tracking``: RMS of ``x_slave - x_master`` over the second half of the planned duration,
      relative to the operator's stroke (``meta["stroke_m"]``, 0.25 m in the paper);
    * ``velocity_rms_m_s``: RMS of ``v_hat - v`` per site over phase-2 samples after
      ``t_settle`` (phase 1 starts with the damper stopping the slave within ``m/K0``, which no
      sampled estimate resolves; that transient is excluded, not hidden: see ``_all``);
    * the phase-1 live estimate ``f_env_hat_live`` at the end of each phase vs ``f_env``.
    """
    t = trace["t"]
    out: dict[str, Any] = {"ticks": int(t.size), "sim_time_s": float(t[-1]) if t.size else 0.0}
    late = t >= t_settle
    fe_err = trace["f_env_hat"][late, 0] - trace["f_env"][late, 0]
    amp = float(np.max(np.abs(trace["f_env"][late, 0]))) if late.any() else 0.0
    rms = _rms(fe_err)
    out["f_env"] = {
        "rms_N": rms,
        "amplitude_N": amp,
        "rel": rms / amp if rms is not None and amp > 1e-12 else None,
        "max_abs_err_N": float(np.max(np.abs(fe_err))) if fe_err.size else None,
        "t_from_s": t_settle,
    }
    duration = float(meta.get("duration_s", t[-1] if t.size else 0.0))
    half = t >= duration / 2.0
    err = trace["x_slave"][half, 0] - trace["x_master"][half, 0]
    stroke = float(meta["stroke_m"])
    rms = _rms(err)
    out["tracking"] = {
        "rms_m": rms,
        "stroke_m": stroke,
        "rel": rms / stroke if rms is not None and stroke > 0 else None,
        "max_abs_err_m": float(np.max(np.abs(err))) if err.size else None,
        "t_from_s": duration / 2.0,
    }
    ph2 = late & (trace["phase"] == 2)
    vel: dict[str, Any] = {}
    for site in ("master", "slave"):
        dv = trace[f"v_{site}_hat"][:, 0] - trace[f"v_{site}"][:, 0]
        vel[site] = _rms(dv[ph2])
        vel[f"{site}_all"] = _rms(dv[late])
    out["velocity_rms_m_s"] = vel
    ends = np.flatnonzero(np.diff(trace["phase"]) == 1)  # last phase-1 sample of each cycle
    ends = ends[t[ends] >= t_settle]
    live = trace["f_env_hat_live"][ends, 0] - trace["f_env"][ends, 0]
    out["f_env_live_end_rms_N"] = _rms(live)
    out["final"] = {
        "x_master_m": float(trace["x_master"][-1, 0]) if t.size else None,
        "x_slave_m": float(trace["x_slave"][-1, 0]) if t.size else None,
    }
    out["max_abs_position_m"] = (
        float(max(np.max(np.abs(trace["x_master"])), np.max(np.abs(trace["x_slave"]))))
        if t.size
        else None
    )
    return json_clean(out)


def summary(metrics: dict[str, Any], result: RunResult, wall: float) -> str:
    """A few lines for the terminal."""
    fe, tr = metrics["f_env"], metrics["tracking"]

    def pct(v: float | None) -> str:
        return "n/a" if v is None else f"{100 * v:.2f} %"

    def num(v: float | None, unit: str) -> str:
        return "n/a" if v is None else f"{v:.4g} {unit}"

    vel = metrics["velocity_rms_m_s"]
    return "\n".join(
        [
            f"ran {result.ticks_done}/{result.ticks_planned} ticks "
            f"({metrics['sim_time_s']:.3f} s sim) in {wall:.2f} s wall",
            f"  f_env: rms(held Fe_hat - F_E) = {num(fe['rms_N'], 'N')} ({pct(fe['rel'])} of "
            f"{fe['amplitude_N']:.3g} N) after t = {fe['t_from_s']:g} s",
            f"  tracking: rms(x_S - x_M) = {num(tr['rms_m'], 'm')} ({pct(tr['rel'])} of the "
            f"{tr['stroke_m']:.3g} m stroke) after t = {tr['t_from_s']:g} s",
            f"  velocity estimate (phase 2): rms err master {num(vel['master'], 'm/s')}, "
            f"slave {num(vel['slave'], 'm/s')}",
        ]
    )


def run_scenario(
    path: str | Path,
    overrides: list[str] | None,
    out_dir: str | Path,
    quiet: bool = False,
    *,
    chunk_ticks: int = 20000,
    rerun: str | None = None,
    spawn: bool = False,
    connect: str | None = None,
) -> int:
    """Load, run and record a scenario: ``out_dir/{trace.npz, metrics.json, scenario.yaml}``.

    Bad input raises :class:`teleop_mj.config.ScenarioError` before anything is written.
    ``rerun`` / ``spawn`` / ``connect`` are the Rerun sinks of ``teleop-mj run``.

    Returns:
        0 on success, 1 if the run diverged (the trace up to there is written).
    """
    from teleop_mj.viz.progress import Progress

    sc = load_lichiardopol(path, overrides)
    setup = build(sc)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.yaml").write_text(dump_lichiardopol(sc))

    sink = None
    if rerun or spawn or connect is not None:
        from teleop_mj.viz.rerun_log import RerunSink, open_stream

        sink = RerunSink(open_stream(f"teleop_mj/{sc.name}", rerun, spawn, connect), setup.meta)
        sink.start()
    progress = Progress(sc.duration, quiet=quiet)

    def on_chunk(s: Setup, k0: int, k1: int) -> None:
        if k1 > k0:
            progress.update(float(s.trace[k1 - 1, 0]))
            if sink is not None:
                sink.send(trace_views(s), k0, k1)

    t0 = time.perf_counter()
    with progress:
        result = run(setup, chunk_ticks=chunk_ticks, on_chunk=on_chunk)
    wall = time.perf_counter() - t0
    if sink is not None:
        sink.finish()
    save_trace(out / "trace.npz", result.trace, result.meta)
    metrics = compute_metrics(result.trace, result.meta)
    metrics.update(
        wall_time_s=wall,
        us_per_tick=1e6 * wall / max(1, result.ticks_done),
        diverged=result.diverged,
        message=result.message,
    )
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    if not quiet:
        print(summary(metrics, result, wall))
        print(f"wrote {out / 'trace.npz'}, {out / 'metrics.json'}, {out / 'scenario.yaml'}")
    if result.diverged:
        print(f"error: {result.message}; trace up to there written to {out}", file=sys.stderr)
        return EXIT_DIVERGED
    return 0


def analysis_report(sc: LichiardopolScenario) -> dict[str, Any]:
    """Sect. 3.2 analysis of the scenario's design (``teleop_mj.analysis.lichiardopol.analyze``).

    Everything ``analyze`` returns (``q_spectral_radius_max``, ``lmi_feasible``, ``lmi_omega``,
    ``lmi_zeta``, ``truncation_N``, ``truncation_bound``, ``force_contraction_max``, ``notes``,
    ...) for ``m in control.mass_range``, plus the same figures at the scenario's true mass:
    ``q_spectral_radius_at_mass`` (``rho(Q(m))``, eq. 14), ``tracking_time_constant_s``
    (``-T / ln rho``: the e-folding time of the sampled tracking error) and
    ``force_contraction_at_mass`` (``exp(-K0 T0 / m)``, eq. 9).
    """
    c = sc.control
    p = SwitchingParams(
        m_min=c.mass_range[0], m_max=c.mass_range[1], T=c.T, T0=c.T0, K0=c.K0, K1=c.K1, K2=c.K2
    )
    rep = analyze(p)
    m = sc.plant.mass
    a2 = np.array([[0.0, 1.0], [-c.K1 / m, -c.K2 / m]])
    q = expm(a2 * (c.T - c.T0)) @ np.array([[1.0, c.T0], [0.0, 1.0]])
    rho = float(np.max(np.abs(np.linalg.eigvals(q))))
    rep["mass_kg"] = m
    rep["q_spectral_radius_at_mass"] = rho
    rep["tracking_time_constant_s"] = -c.T / math.log(rho) if 0.0 < rho < 1.0 else math.inf
    rep["force_contraction_at_mass"] = math.exp(-c.K0 * c.T0 / m)
    rep["notes"] = [
        *rep["notes"],
        f"at the true mass {m:g} kg: rho(Q) = {rho:.9g}, tracking error e-folds in "
        f"{rep['tracking_time_constant_s']:.4g} s",
    ]
    return rep
