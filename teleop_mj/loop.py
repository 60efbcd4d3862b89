"""The bilateral loop: measure, receive, estimate, control, send, apply, step, record.

:func:`build` turns a validated scenario into the plant and every preallocated array the
loop needs; :func:`run` advances it in chunks of control ticks through the compiled
:func:`run_ticks`, which calls MuJoCo's ``mj_step1``/``mj_step2`` itself (through the C
library) so that no Python runs per step. One control tick of ``r`` physics steps
(``r = control.period / physics.timestep``):

  for each physics step of the tick:
    mj_step1                      kinematics and position/velocity sensors at time t
    operator force                from the TRUE master tip state (the human is physical)
    on the first step only (the control instant):
      measure q_m, q_s            joint positions: the only plant output a site sees
      master: recv Fe_hat^d2, observer output, eqs. 9, 13-14, send packet
      slave:  recv master packet^d1 and Fe_hat^dd, eqs. 12, 19-20, send Fe_hat
      apply tau_m, tau_s          held (zero-order hold) for the whole tick
    mj_step2                      constraint forces (contact sensor) at t, integrate to t+dt
    on the first step: record the tick (ground truth at t beside the estimates at t),
      then advance both observers over the control period with the applied commands

The packet a site sends in tick k carries its estimates at tick k (before they advance).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from teleop_mj import controllers as C
from teleop_mj import plant as P
from teleop_mj.channel import line_recv, line_send, make_line
from teleop_mj.config import MODELS_DIR, Scenario
from teleop_mj.controllers import master_control, observer_advance, slave_control
from teleop_mj.dynamics import ControllerModel, ModelPerturbation, forward_kinematics
from teleop_mj.filters import design_lowpass
from teleop_mj.operator import operator_arrays, operator_force

# Trace layout: (name, width key) in recording order; widths: "1", "n" or "nq".
TRACE_FIELDS: tuple[tuple[str, str], ...] = (
    ("t", "1"),
    ("x_master", "n"),
    ("x_slave", "n"),
    ("x_master_hat", "n"),
    ("x_slave_hat", "n"),
    ("v_master", "n"),
    ("v_slave", "n"),
    ("v_master_hat", "n"),
    ("v_slave_hat", "n"),
    ("f_human", "n"),
    ("f_human_hat", "n"),
    ("f_env", "n"),
    ("f_env_hat", "n"),
    ("in_contact", "1"),
    ("tau_master", "nq"),
    ("tau_slave", "nq"),
    ("q_master", "nq"),
    ("q_slave", "nq"),
    ("x_master_hat_at_slave", "n"),
    ("f_env_hat_at_master", "n"),
    ("s_slave", "n"),
)

TRACE_DOC: dict[str, str] = {
    "t": "sim time of the control tick (s)",
    "x_master": "true master tip position, task frame (m)",
    "x_slave": "true slave tip position, task frame (m)",
    "x_master_hat": "master observer position estimate (m)",
    "x_slave_hat": "slave observer position estimate (m)",
    "v_master": "true master tip velocity (m/s)",
    "v_slave": "true slave tip velocity (m/s)",
    "v_master_hat": "master observer velocity estimate (m/s)",
    "v_slave_hat": "slave observer velocity estimate (m/s)",
    "f_human": "operator force applied to the master tip (N)",
    "f_human_hat": "its estimate Fh_hat, eq. 9 (N)",
    "f_env": "engine contact force the slave applies to the wall (N; paper's sign)",
    "f_env_hat": "its estimate Fe_hat, eq. 12 (N)",
    "in_contact": "slave tip touching the wall (bool)",
    "tau_master": "master joint torque command (N m)",
    "tau_slave": "slave joint torque command, as applied (N m)",
    "q_master": "true master joint angles (rad)",
    "q_slave": "true slave joint angles (rad)",
    "x_master_hat_at_slave": "X1hat_m as received at the slave, delayed by T1 (m)",
    "f_env_hat_at_master": "Fe_hat as received at the master, delayed by T2 (N)",
    "s_slave": "sliding variable s of eq. 19 (m/s)",
}

# status codes of run_ticks
ST_OK = 0
ST_NONFINITE = 1
ST_RESET = 2
ST_LIMIT = 3
STATUS_TEXT = {
    ST_NONFINITE: "an estimate or command became NaN/inf",
    ST_RESET: "the engine reset the state (MuJoCo instability: bad accelerations)",
    ST_LIMIT: "a task position left the divergence limit",
}


def trace_columns(n: int, nq: int) -> dict[str, slice]:
    """Column slices of each trace field in the packed (ticks, columns) array."""
    widths = {"1": 1, "n": n, "nq": nq}
    cols: dict[str, slice] = {}
    c = 0
    for name, w in TRACE_FIELDS:
        cols[name] = slice(c, c + widths[w])
        c += widths[w]
    return cols


@njit(cache=True)
def _finite_rows(vec, rows) -> bool:
    for r in rows:
        for i in range(vec.shape[1]):
            if not math.isfinite(vec[r, i]):
                return False
    return True


@njit(cache=True)
def env_force(sens, idx, envp, out) -> bool:
    """True environment force (the slave on the environment, paper's sign) into ``out``.

    Wall: the contact sensor's normal force times the normal (tip -> wall), N; for a
    one-joint robot the generalised force (r x F)_z about the joint, N m. Spring: the
    tendons' force K_e (L - L0) + B_e L' along each axis (always "in contact").
    Returns whether the slave touches the environment.
    """
    n = out.shape[0]
    for i in range(n):
        out[i] = 0.0
    kind = idx[P.IDX_ENV]
    if kind == P.ENV_NONE:
        return False
    fx = 0.0
    fy = 0.0
    touching = False
    if kind == P.ENV_WALL:
        c = idx[P.IDX_S_CONTACT]
        if sens[c] > 0.0:
            touching = True
            fx = sens[c + 1] * sens[c + 4]
            fy = sens[c + 1] * sens[c + 5]
    else:
        touching = True
        for a in range(n):
            length = sens[idx[P.IDX_S_SPRING] + 2 * a] if n == 2 else sens[idx[P.IDX_S_SPRING]]
            rate = (
                sens[idx[P.IDX_S_SPRING] + 2 * a + 1] if n == 2 else sens[idx[P.IDX_S_SPRING] + 1]
            )
            f = envp[0] * (length - envp[2]) + envp[1] * rate
            fx += f * envp[3 + 2 * a]
            fy += f * envp[4 + 2 * a]
    if idx[P.IDX_ARM] == P.ARM_PLANAR2:
        out[0] = fx
        out[1] = fy
    else:
        tip = idx[P.IDX_S_TIP]
        out[0] = sens[tip] * fy - sens[tip + 1] * fx
    return touching


@njit(cache=True, nogil=True)
def run_ticks(
    k0,
    k1,
    r,
    mp,
    dp,
    qpos,
    ctrl,
    sens,
    idx,
    origin,
    dyn_m,
    vm,
    mm,
    pm,
    scm,
    zcm,
    zsm,
    dyn_s,
    vs,
    ms,
    ps,
    scs,
    zcs,
    zss,
    ccs,
    css,
    ring_ms,
    init_ms,
    pk_ms,
    ring_sm,
    init_sm,
    pk_sm,
    ring_dd,
    init_dd,
    pk_dd,
    op_par,
    op_wp,
    op_sines,
    envp,
    work,
    tr,
    col,
    limit,
    status,
):
    """Advance control ticks k0 .. k1-1; return the first tick not completed.

    ``work`` rows: 0 true master x, 1 true master v, 2 operator value, 3 its derivative,
    4 operator force, 5 q_m, 6 q_s, 7 last sim time, 8 true environment force.
    """
    n = vm.shape[1]
    xm_true, vm_true, op_val, op_dval, fh = (
        work[0, :n],
        work[1, :n],
        work[2, :n],
        work[3, :n],
        work[4, :n],
    )
    q_m, q_s = work[5, :n], work[6, :n]
    fe_true = work[8, :n]
    checks = np.array([C.X1HAT, C.X2HAT, C.FHAT, C.TAU])
    for k in range(k0, k1):
        for sub in range(r):
            P.mj_step1_c(mp, dp)
            t = sens[idx[P.IDX_S_TIME]]
            if t < work[7, 0]:
                status[0] = ST_RESET
                status[1] = work[7, 0]
                return k
            work[7, 0] = t
            for i in range(n):
                xm_true[i] = sens[idx[P.IDX_S_XM] + i] - origin[0, i]
                vm_true[i] = sens[idx[P.IDX_S_VM] + i]
            operator_force(op_par, op_wp, op_sines, t, xm_true, vm_true, op_val, op_dval, fh)
            for i in range(n):
                ctrl[idx[P.IDX_CTRL_H + i]] = fh[i]
            if sub == 0:
                # measure: joint positions only
                for i in range(n):
                    q_m[i] = qpos[idx[P.IDX_QPOS_M + i]]
                    q_s[i] = qpos[idx[P.IDX_QPOS_S + i]]
                # master: receive Fe_hat^d2, control, send its packet
                line_recv(ring_sm, k, init_sm, pk_sm)
                for i in range(n):
                    vm[C.FE_RX, i] = pk_sm[i]
                master_control(dyn_m, q_m, vm, mm, pm, scm, zcm, zsm)
                for i in range(n):
                    pk_ms[i] = vm[C.X1HAT, i]
                    pk_ms[n + i] = vm[C.X2HAT, i]
                    pk_ms[2 * n + i] = vm[C.FHAT, i]
                    pk_ms[3 * n + i] = vm[C.Z2EQ, i]
                line_send(ring_ms, k, pk_ms)
                # slave: receive the master packet^d1 and its own Fe_hat^dd
                line_recv(ring_ms, k, init_ms, pk_ms)
                line_recv(ring_dd, k, init_dd, pk_dd)
                for i in range(n):
                    vs[C.XM1, i] = pk_ms[i]
                    vs[C.XM2, i] = pk_ms[n + i]
                    vs[C.FHM, i] = pk_ms[2 * n + i]
                    vs[C.Z2EQM, i] = pk_ms[3 * n + i]
                    vs[C.FE_DD, i] = pk_dd[i]
                slave_control(dyn_s, dyn_m, q_s, vs, ms, ps, scs, zcs, zss, ccs, css, k == 0)
                line_send(ring_sm, k, vs[C.FHAT])
                line_send(ring_dd, k, vs[C.FHAT])
                # apply (held for the tick)
                for i in range(n):
                    ctrl[idx[P.IDX_CTRL_M + i]] = vm[C.TAU, i]
                    ctrl[idx[P.IDX_CTRL_S + i]] = vs[C.TAU, i]
            P.mj_step2_c(mp, dp)
            if sub == 0:
                row = tr[k]
                row[col[0]] = t
                found = env_force(sens, idx, envp, fe_true)
                row[col[13]] = 1.0 if found else 0.0
                for i in range(n):
                    row[col[1] + i] = xm_true[i]
                    row[col[2] + i] = sens[idx[P.IDX_S_XS] + i] - origin[1, i]
                    row[col[3] + i] = vm[C.X1HAT, i]
                    row[col[4] + i] = vs[C.X1HAT, i]
                    row[col[5] + i] = vm_true[i]
                    row[col[6] + i] = sens[idx[P.IDX_S_VS] + i]
                    row[col[7] + i] = vm[C.X2HAT, i]
                    row[col[8] + i] = vs[C.X2HAT, i]
                    row[col[9] + i] = fh[i]
                    row[col[10] + i] = vm[C.FHAT, i]
                    row[col[11] + i] = fe_true[i]
                    row[col[12] + i] = vs[C.FHAT, i]
                    row[col[14] + i] = vm[C.TAU, i]
                    row[col[15] + i] = vs[C.TAU, i]
                    row[col[16] + i] = q_m[i]
                    row[col[17] + i] = q_s[i]
                    row[col[18] + i] = vs[C.XM1, i]
                    row[col[19] + i] = vm[C.FE_RX, i]
                    row[col[20] + i] = vs[C.S, i]
                if not (_finite_rows(vm, checks) and _finite_rows(vs, checks)):
                    status[0] = ST_NONFINITE
                    status[1] = t
                    return k + 1
                for i in range(n):
                    if abs(vm[C.X1HAT, i]) > limit or abs(vs[C.X1HAT, i]) > limit:
                        status[0] = ST_LIMIT
                        status[1] = t
                        return k + 1
                observer_advance(dyn_m, q_m, vm, mm, scm)
                observer_advance(dyn_s, q_s, vs, ms, scs)
    return k1


@dataclass
class Site:
    """Preallocated arrays of one site (master or slave)."""

    model: ControllerModel
    vec: np.ndarray
    mat: np.ndarray
    par: np.ndarray
    sc: np.ndarray
    zcoef: np.ndarray
    zstate: np.ndarray
    ccoef: np.ndarray
    cstate: np.ndarray


@dataclass
class Setup:
    """Everything a run needs, built once from a scenario."""

    scenario: Scenario
    plant: P.Plant
    master: Site
    slave: Site
    ticks: int
    steps_per_tick: int
    delay_ticks: tuple[int, int]
    lines: dict[str, np.ndarray]
    op: tuple[np.ndarray, np.ndarray, np.ndarray]
    work: np.ndarray
    trace: np.ndarray
    cols: dict[str, slice]
    col_start: np.ndarray
    origin: np.ndarray
    status: np.ndarray
    envp: np.ndarray
    warnings: list[str] = field(default_factory=list)
    next_tick: int = 0

    @property
    def meta(self) -> dict[str, Any]:
        sc = self.scenario
        meta = {
            "scenario": sc.name,
            "scheme": sc.scheme,
            "n": sc.n,
            "nq": sc.n,
            "dt": sc.physics.timestep,
            "control_period": sc.control.period,
            "T1": sc.channel.T1,
            "T2": sc.channel.T2,
            "axis_names": ["x", "y"][: sc.n],
            "position_unit": "m",
            "force_unit": "N",
            "seed": sc.seed,
        }
        meta.update(self.plant.meta)
        return meta


def _site(sc: Scenario, which: str, origin: np.ndarray, h: float) -> Site:
    cfg = getattr(sc, which)
    n = sc.n
    pert = ModelPerturbation(
        mass_scale=cfg.model.mass_scale,
        damping=tuple(cfg.model.damping),
        coulomb=tuple(cfg.model.coulomb),
    )
    model = ControllerModel(MODELS_DIR / sc.arms.file, origin, sc.arms.elbow, pert)
    vec = np.zeros((C.N_VEC, n))
    mat = np.zeros((C.N_MAT, n, n))
    par = np.zeros((C.N_PAR, n))
    par[C.P_LAM] = cfg.observer.lam
    par[C.P_ALPHA] = cfg.observer.alpha
    par[C.P_MT] = cfg.impedance.M
    par[C.P_BT] = cfg.impedance.B
    par[C.P_KT] = cfg.impedance.K
    par[C.P_MTM] = sc.master.impedance.M
    par[C.P_BTM] = sc.master.impedance.B
    par[C.P_KTM] = sc.master.impedance.K
    scal = np.zeros(C.N_SC)
    scal[C.S_H] = h
    scal[C.S_PHI] = cfg.observer.boundary_layer
    zcoef = design_lowpass(cfg.observer.filter.order, cfg.observer.filter.cutoff_hz, h)
    ccoef = design_lowpass(0, 1.0, h)
    if which == "slave":
        scal[C.S_KG] = cfg.k_g
        scal[C.S_PHI_S] = cfg.sliding_boundary_layer
        if cfg.command_filter is not None:
            scal[C.S_CMD_FILTER] = 1.0
            ccoef = design_lowpass(cfg.command_filter.order, cfg.command_filter.cutoff_hz, h)
    return Site(model, vec, mat, par, scal, zcoef, np.zeros((n, 2)), ccoef, np.zeros((n, 2)))


def build(sc: Scenario) -> Setup:
    """Plant, models, channel lines, operator and trace storage for a scenario."""
    plant = P.Plant.from_scenario(sc)
    n = sc.n
    h = sc.control.period
    r = int(round(sc.control.period / sc.physics.timestep))
    ticks = int(round(sc.duration / h))
    d1 = int(round(sc.channel.T1 / h))
    d2 = int(round(sc.channel.T2 / h))
    master = _site(sc, "master", plant.task_origin_master, h)
    slave = _site(sc, "slave", plant.task_origin_slave, h)
    # initial state: X1hat(0) = X1(0) measured, X2hat(0) = 0 (SPEC.md)
    q_m, q_s = plant.measure()
    forward_kinematics(master.model.dyn, np.array(q_m), master.vec[C.X1HAT])
    forward_kinematics(slave.model.dyn, np.array(q_s), slave.vec[C.X1HAT])
    lines = {
        "ring_ms": make_line(d1, 4 * n),
        "init_ms": np.concatenate([master.vec[C.X1HAT], np.zeros(3 * n)]),
        "pk_ms": np.zeros(4 * n),
        "ring_sm": make_line(d2, n),
        "init_sm": np.zeros(n),
        "pk_sm": np.zeros(n),
        "ring_dd": make_line(d1 + d2, n),
        "init_dd": np.zeros(n),
        "pk_dd": np.zeros(n),
    }
    op = operator_arrays(sc.operator, n)
    cols = trace_columns(n, n)
    ncols = max(s.stop for s in cols.values())
    trace = np.zeros((ticks, ncols))
    col_start = np.array([cols[name].start for name, _ in TRACE_FIELDS], dtype=np.int64)
    work = np.zeros((9, max(n, 2)))
    work[7, 0] = -math.inf
    origin = np.vstack([plant.task_origin_master, plant.task_origin_slave])
    return Setup(
        sc,
        plant,
        master,
        slave,
        ticks,
        r,
        (d1, d2),
        lines,
        op,
        work,
        trace,
        cols,
        col_start,
        origin,
        np.zeros(2),
        plant.env_params(sc),
    )


def advance(setup: Setup, k1: int) -> int:
    """Run ticks up to k1 (exclusive) or until divergence; return the next tick."""
    pl = setup.plant
    mp, dp = pl.pointers
    m, s, L = setup.master, setup.slave, setup.lines
    k = run_ticks(
        setup.next_tick,
        k1,
        setup.steps_per_tick,
        mp,
        dp,
        pl.data.qpos,
        pl.data.ctrl,
        pl.data.sensordata,
        pl.idx,
        setup.origin,
        m.model.dyn,
        m.vec,
        m.mat,
        m.par,
        m.sc,
        m.zcoef,
        m.zstate,
        s.model.dyn,
        s.vec,
        s.mat,
        s.par,
        s.sc,
        s.zcoef,
        s.zstate,
        s.ccoef,
        s.cstate,
        L["ring_ms"],
        L["init_ms"],
        L["pk_ms"],
        L["ring_sm"],
        L["init_sm"],
        L["pk_sm"],
        L["ring_dd"],
        L["init_dd"],
        L["pk_dd"],
        setup.op[0],
        setup.op[1],
        setup.op[2],
        setup.envp,
        setup.work,
        setup.trace,
        setup.col_start,
        setup.scenario.divergence_limit,
        setup.status,
    )
    setup.next_tick = k
    return k


@dataclass
class RunResult:
    trace: dict[str, np.ndarray]
    meta: dict[str, Any]
    ticks_done: int
    ticks_planned: int
    diverged: bool
    message: str


def run(
    setup: Setup,
    chunk_ticks: int = 5000,
    on_chunk: Callable[[Setup, int, int], None] | None = None,
) -> RunResult:
    """Run the whole scenario in chunks; stop at divergence or engine warnings."""
    return run_chunked(setup, advance, unpack_trace, chunk_ticks, on_chunk)


def run_chunked(
    setup: Any,
    advance_to: Callable[[Any, int], int],
    unpack: Callable[[Any, int], dict[str, np.ndarray]],
    chunk_ticks: int,
    on_chunk: Callable[[Any, int, int], None] | None = None,
) -> RunResult:
    """Advance ``setup`` chunk by chunk until done, a status code, or an engine warning.

    Shared by every scheme: ``setup`` has ``next_tick``, ``ticks``, ``status`` (code, sim
    time), ``trace`` (time in column 0), ``plant.warnings()`` and ``meta``.
    """
    message = ""
    diverged = False
    while setup.next_tick < setup.ticks:
        k0 = setup.next_tick
        k = advance_to(setup, min(setup.ticks, k0 + chunk_ticks))
        if on_chunk is not None:
            on_chunk(setup, k0, k)
        code = int(setup.status[0])
        warn = setup.plant.warnings()
        if code != ST_OK:
            diverged = True
            message = f"diverged at t = {setup.status[1]:.6f} s: {STATUS_TEXT[code]}"
            if warn:
                message += f"; engine warnings: {', '.join(warn)}"
            break
        if warn:
            diverged = True
            t_last = setup.trace[k - 1, 0] if k > 0 else 0.0
            message = f"stopped at t = {t_last:.6f} s: engine warnings: {', '.join(warn)}"
            break
    done = setup.next_tick
    return RunResult(unpack(setup, done), setup.meta, done, setup.ticks, diverged, message)


def unpack_trace(setup: Setup, ticks: int) -> dict[str, np.ndarray]:
    """Named arrays of the first ``ticks`` rows of the packed trace."""
    out: dict[str, np.ndarray] = {}
    for name, sl in setup.cols.items():
        arr = setup.trace[:ticks, sl]
        if name in ("t", "in_contact"):
            arr = arr[:, 0]
        out[name] = arr.astype(bool) if name == "in_contact" else arr.copy()
    return out


def save_trace(path, trace: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Write trace.npz (arrays + a JSON ``meta`` string), uncompressed.

    Compression costs more than the run itself on paper-length traces (8.6 s against the
    loop's 4.8 s for 6e5 ticks); the uncompressed write takes well under a second.
    """
    np.savez(path, meta=np.array(json.dumps(meta)), **trace)
