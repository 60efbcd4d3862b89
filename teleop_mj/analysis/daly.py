"""Stability of the Daly-Wang teleoperator in contact with a linear environment.

Daly & Wang (IEEE TCST 2013), section IV, per task axis with diagonal impedances. Pure
numerics (numpy / scipy); nothing here touches the engine.

With exact state and force estimates (Theorem 3.1) the closed loop is linear:

* master (eqs. 13-14): ``Mt_m Xm'' + Bt_m Xm' + Kt_m Xm = F_h - F_e(t - T2)``;
* slave (eq. 16): ``Mt_s e_r'' + Bt_s e_r' + Kt_s e_r + F_e = 0``, ``e_r = Xs - Xm(t - T1)``;
* environment (eq. 22): ``F_e = K_e (Xs - X_c) + B_e Xs'``.

Every matrix is diagonal, so each task axis is an independent 4-state loop. Two results
of the paper are evaluated:

* Theorem 4.1 (eqs. 24-29), delay-independent, small gain: ``||G_m||_inf ||G_s||_inf < 1``
  (:func:`small_gain`).
* Theorem 4.2 (eq. 30), delay-dependent, T1 = T2 = tau: the largest tau for which
  ``x' = A0 x + A1 x(t - tau) + A2 x(t - 2 tau)`` is stable (:func:`delay_margin_sweep`,
  Chen-Gu frequency sweep; :func:`delay_margin_roots`, an independent check by the
  rightmost characteristic roots).

Beyond the paper, :func:`delay_margin_with_filters` adds the low-pass filters through
which the force estimates are obtained (the filter that produces ``z2eq``, eqs. 9, 12).

A useful closed form, used by the tests as a third reference: per axis the determinant
of eq. 30 factors as

    det(sI - A0 - A1 z - A2 z^2) = D_s(s) P_m(s) / (mt_s m_m) * (1 + z^2 L(s)),
    L(s) = (k_e + b_e s)(mt_s s^2 + bt_s s + kt_s) / (D_s(s) P_m(s)) = G_s(s) G_m(s),

with ``D_s = mt_s s^2 + (bt_s + b_e) s + kt_s + k_e``, ``P_m = m_m s^2 + b_m s + k_m`` and
``z = exp(-s tau)``: the terms in ``z^1`` cancel, and the loop behaves like a single loop
``G_s G_m`` with the round-trip delay ``2 tau``.

Units: masses kg, dampings N s/m, stiffnesses N/m, delays s, frequencies rad/s unless
the name says Hz.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import scipy.linalg
import scipy.linalg.lapack
import scipy.optimize
import scipy.signal
from scipy.sparse.csgraph import connected_components

__all__ = [
    "EXAMPLE_SETS",
    "LinearParams",
    "analyze",
    "delay_margin_roots",
    "delay_margin_sweep",
    "delay_margin_with_filters",
    "filtered_rfde_matrices",
    "TUNED_MASTER_GAIN",
    "gm_axis_hinf",
    "gm_hinf",
    "gs_axis_hinf",
    "gs_hinf",
    "kg_check",
    "kg_min",
    "lambda_min",
    "observer_gain_check",
    "rfde_margin_roots",
    "rfde_margin_sweep",
    "rfde_matrices",
    "rfde_rightmost_roots",
    "small_gain",
]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]


# ---------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LinearParams:
    """Diagonal impedances of the linearised loop, one entry per task axis.

    ``Mm, Bm, Km``: desired master impedance Mt_m, Bt_m, Kt_m (kg, N s/m, N/m).
    ``Ms, Bs, Ks``: desired slave impedance Mt_s, Bt_s, Kt_s.
    ``Ke, Be``: environment stiffness and damping K_e, B_e (eq. 22).

    All eight lists have the same length n (the number of task axes). Masses must be
    positive, the other entries non-negative and finite.
    """

    Mm: list[float]
    Bm: list[float]
    Km: list[float]
    Ms: list[float]
    Bs: list[float]
    Ks: list[float]
    Ke: list[float]
    Be: list[float]

    def __post_init__(self) -> None:
        lengths = set()
        for f in fields(self):
            raw = getattr(self, f.name)
            if isinstance(raw, (str, bytes)) or not isinstance(raw, Sequence):
                raise TypeError(f"LinearParams.{f.name} must be a list of floats, got {raw!r}")
            values = [float(v) for v in raw]
            if not values:
                raise ValueError(f"LinearParams.{f.name} is empty")
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"LinearParams.{f.name} has a non-finite entry: {values}")
            if f.name in ("Mm", "Ms"):
                if min(values) <= 0.0:
                    raise ValueError(f"LinearParams.{f.name} must be > 0, got {values}")
            elif min(values) < 0.0:
                raise ValueError(f"LinearParams.{f.name} must be >= 0, got {values}")
            object.__setattr__(self, f.name, values)
            lengths.add(len(values))
        if len(lengths) != 1:
            sizes = {f.name: len(getattr(self, f.name)) for f in fields(self)}
            raise ValueError(f"LinearParams lists differ in length: {sizes}")

    @property
    def n(self) -> int:
        """Number of task axes."""
        return len(self.Mm)

    @classmethod
    def uniform(
        cls,
        n: int,
        *,
        Mm: float,
        Bm: float,
        Km: float,
        Ms: float,
        Bs: float,
        Ks: float,
        Ke: float,
        Be: float,
    ) -> LinearParams:
        """Identical impedances on all ``n`` axes."""
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        return cls(
            Mm=[Mm] * n, Bm=[Bm] * n, Km=[Km] * n, Ms=[Ms] * n,
            Bs=[Bs] * n, Ks=[Ks] * n, Ke=[Ke] * n, Be=[Be] * n,
        )  # fmt: skip

    def arrays(self) -> dict[str, FloatArray]:
        """The eight lists as float arrays."""
        return {f.name: np.asarray(getattr(self, f.name), dtype=float) for f in fields(self)}


# ---------------------------------------------------------------------------------------
# Theorem 4.1: small gain (eqs. 24-29)
# ---------------------------------------------------------------------------------------


def _sup_over_frequency(
    gain: Callable[[FloatArray], FloatArray],
    scales: Sequence[float],
    *,
    n_grid: int = 2000,
    decades: float = 5.0,
) -> float:
    """``sup_{w >= 0} gain(w)`` by a log-spaced grid plus a bounded local refinement.

    ``gain`` maps an array of frequencies (rad/s) to the largest singular value there.
    The grid spans ``decades`` decades below the smallest and above the largest of
    ``scales`` (the pole and zero magnitudes); the limits ``w = 0`` and ``w -> inf``
    (sampled far beyond the grid) are included, since a proper system may attain its
    supremum there.
    """
    lo = min(scales) * 10.0 ** (-decades)
    hi = max(scales) * 10.0**decades
    w = np.geomspace(lo, hi, n_grid)
    g = gain(w)
    k = int(np.argmax(g))
    ends = gain(np.array([0.0, hi * 1e6]))
    best = float(max(g[k], ends.max()))
    a = math.log(w[max(k - 1, 0)])
    b = math.log(w[min(k + 1, n_grid - 1)])
    res = scipy.optimize.minimize_scalar(
        lambda u: -float(gain(np.array([math.exp(u)]))[0]),
        bounds=(a, b),
        method="bounded",
        options={"xatol": 1e-12},
    )
    return max(best, -float(res.fun))


def _hurwitz2(m: float, b: float, k: float) -> bool:
    """``m s^2 + b s + k`` (m > 0) is Hurwitz iff b > 0 and k > 0."""
    return m > 0.0 and b > 0.0 and k > 0.0


def _quad_scales(m: float, b: float, k: float, extra: Sequence[float] = ()) -> list[float]:
    """Magnitudes of the roots of ``m s^2 + b s + k`` and of ``extra`` (zeros), nonzero."""
    mags = [abs(r) for r in np.roots([m, b, k])] + [abs(e) for e in extra]
    return [x for x in mags if x > 0.0] or [1.0]


def gs_axis_hinf(mt_s: float, bt_s: float, kt_s: float, k_e: float, b_e: float) -> float:
    """H-infinity norm of one axis of the slave + environment system G_s.

    From the delayed master output ``[X, X', X'']`` to ``Y_s = K_e X_s + B_e X_s'``:

        G_s(s) = (k_e + b_e s) / (mt_s s^2 + (bt_s + b_e) s + kt_s + k_e) [kt_s, bt_s, mt_s]

    a 1x3 row, whose largest singular value is its Euclidean norm. ``math.inf`` when the
    denominator is not Hurwitz.
    """
    den_b = bt_s + b_e
    den_k = kt_s + k_e
    if not _hurwitz2(mt_s, den_b, den_k):
        return math.inf
    row = np.array([kt_s, bt_s, mt_s])

    def gain(w: FloatArray) -> FloatArray:
        s = 1j * w
        h = (k_e + b_e * s) / (mt_s * s**2 + den_b * s + den_k)
        return np.linalg.norm(h[:, None] * row[None, :], axis=1)

    zeros = [k_e / b_e] if b_e > 0.0 else []
    return _sup_over_frequency(gain, _quad_scales(mt_s, den_b, den_k, zeros))


def gm_axis_hinf(m: float, b: float, k: float) -> float:
    """H-infinity norm of one axis of the master G_m (eqs. 24-27).

    From ``F_h - F_e^d2`` to ``[X, X', X'']``: ``G_m(s) = [1, s, s^2]^T / (m s^2 + b s + k)``,
    a 3x1 column, whose largest singular value is its Euclidean norm. ``math.inf`` when
    ``m s^2 + b s + k`` is not Hurwitz (e.g. ``k = 0``: the master drifts under a constant
    force).
    """
    if not _hurwitz2(m, b, k):
        return math.inf

    def gain(w: FloatArray) -> FloatArray:
        s = 1j * w
        col = np.stack([np.ones_like(s), s, s**2], axis=1)
        return np.linalg.norm(col / (m * s**2 + b * s + k)[:, None], axis=1)

    return _sup_over_frequency(gain, _quad_scales(m, b, k))


def gs_hinf(p: LinearParams) -> float:
    """``||G_s||_inf`` of the block-diagonal n-axis slave + environment (Theorem 4.1).

    The norm of a block-diagonal system is the largest of its blocks' norms:
    ``max_i sup_w sigma_max(G_s,i(jw))``, see :func:`gs_axis_hinf`.
    """
    return max(gs_axis_hinf(p.Ms[i], p.Bs[i], p.Ks[i], p.Ke[i], p.Be[i]) for i in range(p.n))


def gm_hinf(p: LinearParams) -> float:
    """``||G_m||_inf`` of the block-diagonal n-axis master (eqs. 24-27), see
    :func:`gm_axis_hinf`."""
    return max(gm_axis_hinf(p.Mm[i], p.Bm[i], p.Km[i]) for i in range(p.n))


#: ``||G_m||_inf * m_m`` under the tuning of eq. 29 (k_m = m_m, b_m = sqrt(2 k_m m_m)):
#: then ``|G_m(jw)|^2 = (1 + w^2 + w^4) / (m_m^2 (1 + w^4))``, largest at w = 1 rad/s.
TUNED_MASTER_GAIN = math.sqrt(1.5)


def small_gain(p: LinearParams) -> dict[str, Any]:
    """Delay-independent test of Theorem 4.1 (eq. 29).

    The loop ``G_m^{d1}`` / ``G_s^{d2}`` (eq. 28) is L2 stable for every T1, T2 when
    ``||G_m||_inf ||G_s||_inf < 1`` (small gain; delays have unit gain).

    Returns ``gs_hinf``, ``gm_hinf``, ``small_gain_ok`` (the product < 1) and
    ``min_master_mass``: the infimum of the master masses m_m that satisfy eq. 29 with the
    paper's tuning ``k_m = m_m, b_m = sqrt(2 k_m m_m)``. With that tuning
    ``||G_m||_inf = sqrt(3/2) / m_m`` exactly (checked numerically in the tests), so eq. 29
    reads ``m_m > sqrt(3/2) ||G_s||_inf``; the bound is strict. Note the tuning pins the
    master's natural frequency to 1 rad/s whatever m_m, because k_m = m_m is numerically,
    not dimensionally, an identity (k in N/m, m in kg).
    """
    g_s = gs_hinf(p)
    g_m = gm_hinf(p)
    return {
        "gs_hinf": g_s,
        "gm_hinf": g_m,
        "small_gain_ok": bool(g_s * g_m < 1.0),
        "min_master_mass": TUNED_MASTER_GAIN * g_s,
    }


# ---------------------------------------------------------------------------------------
# Theorem 4.2: the RFDE of eq. 30
# ---------------------------------------------------------------------------------------


def rfde_matrices(p: LinearParams) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(A0, A1, A2)`` of eq. 30, ``x' = A0 x + A1 x(t - tau) + A2 x(t - 2 tau)``.

    State ``x = [X_s1', X_s2, X_m1, X_m2]`` (4n), ``X_s1'`` the slave position shifted by
    eq. 23 so that constant terms (the wall position X_c, a constant human force) leave
    the homogeneous equation; they do not affect stability. Each block is n x n diagonal:

        A0 = [[0, I, 0, 0],
              [-Mt_s^-1 (Kt_s + K_e), -Mt_s^-1 (Bt_s + B_e), 0, 0],
              [0, 0, 0, I],
              [0, 0, -Mt_m^-1 Kt_m, -Mt_m^-1 Bt_m]]
        A1 = [[0, 0, 0, 0],
              [0, 0, Mt_s^-1 Kt_s - Mt_m^-1 Kt_m, Mt_s^-1 Bt_s - Mt_m^-1 Bt_m],
              [0, 0, 0, 0],
              [-Mt_m^-1 K_e, -Mt_m^-1 B_e, 0, 0]]
        A2 = [[0, 0, 0, 0],
              [-Mt_m^-1 K_e, -Mt_m^-1 B_e, 0, 0],
              [0, 0, 0, 0],
              [0, 0, 0, 0]]

    Derivation: the master (eqs. 13-14) gives ``Xm'' = -Mt_m^-1 (Kt_m Xm + Bt_m Xm' +
    F_e(t - tau))`` (A0 row 4, A1 row 4). The slave (eq. 16) gives ``Xs'' = Xm''(t - tau)
    - Mt_s^-1 (Bt_s e_r' + Kt_s e_r + F_e)``; substituting the delayed master equation,
    ``Xm''(t - tau)`` contributes ``-Mt_m^-1 (Kt_m, Bt_m)`` at ``t - tau`` (A1 row 2) and
    ``-Mt_m^-1 F_e(t - 2 tau)`` (A2), the round trip of the force through the master.
    """
    a = p.arrays()
    n = p.n
    Z = np.zeros((n, n))
    eye = np.eye(n)
    iMs = np.diag(1.0 / a["Ms"])
    iMm = np.diag(1.0 / a["Mm"])
    Ks, Bs, Km, Bm = (np.diag(a[k]) for k in ("Ks", "Bs", "Km", "Bm"))
    Ke, Be = np.diag(a["Ke"]), np.diag(a["Be"])
    A0 = np.block(
        [
            [Z, eye, Z, Z],
            [-iMs @ (Ks + Ke), -iMs @ (Bs + Be), Z, Z],
            [Z, Z, Z, eye],
            [Z, Z, -iMm @ Km, -iMm @ Bm],
        ]
    )
    A1 = np.block(
        [
            [Z, Z, Z, Z],
            [Z, Z, iMs @ Ks - iMm @ Km, iMs @ Bs - iMm @ Bm],
            [Z, Z, Z, Z],
            [-iMm @ Ke, -iMm @ Be, Z, Z],
        ]
    )
    A2 = np.block(
        [
            [Z, Z, Z, Z],
            [-iMm @ Ke, -iMm @ Be, Z, Z],
            [Z, Z, Z, Z],
            [Z, Z, Z, Z],
        ]
    )
    return A0, A1, A2


def _as_rfde(A: Sequence[npt.ArrayLike]) -> list[FloatArray]:
    """Validate ``[A0, A1, ..., Am]`` (m >= 1), all square of one size, real, finite."""
    mats = [np.asarray(M, dtype=float) for M in A]
    if len(mats) < 2:
        raise ValueError("an RFDE needs A0 and at least A1")
    d = mats[0].shape[0]
    for k, M in enumerate(mats):
        if M.shape != (d, d):
            raise ValueError(f"A{k} has shape {M.shape}, expected ({d}, {d})")
        if not np.all(np.isfinite(M)):
            raise ValueError(f"A{k} has non-finite entries")
    return mats


def _stable_at_zero(mats: Sequence[FloatArray]) -> bool:
    """Hurwitz test of ``A0 + A1 + ... + Am`` (the RFDE at tau = 0)."""
    S = np.sum(mats, axis=0)
    scale = max(1.0, float(np.linalg.norm(S, 2)))
    return bool(np.linalg.eigvals(S).real.max() < -1e-12 * scale)


def _decoupled_blocks(mats: Sequence[FloatArray]) -> list[list[FloatArray]]:
    """Split the RFDE into the subsystems whose characteristic determinants multiply.

    The strongly connected components of the directed graph with an edge j -> i where any
    ``A_k[i, j] != 0`` give a simultaneous permutation to block-triangular form (the
    condensation of the graph is acyclic); the characteristic determinant
    ``det(sI - sum_k A_k z^k)`` is then the product of the determinants of the diagonal
    blocks, so the delay margin is the minimum over blocks. This covers independent
    subsystems (e.g. the axes of eq. 30) and one-way couplings: a cascade through a delay
    (the slave following the master on an axis without environment, ``K_e = B_e = 0``)
    leaves no delayed term inside any block, and such a block is delay-independent.
    Identical blocks (identical axes) are returned once.
    """
    pattern = np.sum([np.abs(M) for M in mats], axis=0) > 0.0
    n_comp, labels = connected_components(pattern, directed=True, connection="strong")
    blocks: list[list[FloatArray]] = []
    seen: set[bytes] = set()
    for c in range(n_comp):
        idx = np.flatnonzero(labels == c)
        block = [M[np.ix_(idx, idx)] for M in mats]
        key = b"".join(B.tobytes() for B in block) + bytes(str(len(idx)), "ascii")
        if key not in seen:
            seen.add(key)
            blocks.append(block)
    return blocks


def _delay_free(mats: Sequence[FloatArray]) -> bool:
    """True when no delayed matrix ``A_1 ... A_m`` has a nonzero entry: the block is an
    ODE ``x' = A0 x`` and, stable at tau = 0, stable for every delay."""
    return all(not np.any(M) for M in mats[1:])


# --- Method 1: Chen-Gu frequency sweep (Theorem 4.2) -----------------------------------


def _pencil(mats: Sequence[FloatArray], w: float) -> tuple[ComplexArray, ComplexArray]:
    """The pencil ``(G(jw), H(jw))`` of Theorem 4.2 for ``m = len(mats) - 1`` delays.

        G(s) = [[0, I, ..., 0], ..., [0, 0, ..., I], [-(sI - A0), A1, ..., A_{m-1}]]
        H(s) = diag(I, ..., I, -A_m)

    Its generalized eigenvalues are the z with ``det(sI - A0 - sum_k A_k z^k) = 0``.
    """
    d = mats[0].shape[0]
    m = len(mats) - 1
    G = np.zeros((m * d, m * d), dtype=complex)
    H = np.eye(m * d, dtype=complex)
    for i in range(m - 1):
        G[i * d : (i + 1) * d, (i + 1) * d : (i + 2) * d] = np.eye(d)
    r = slice((m - 1) * d, m * d)
    G[r, 0:d] = -(1j * w * np.eye(d) - mats[0])
    for k in range(1, m):
        G[r, k * d : (k + 1) * d] = mats[k]
    H[r, r] = -mats[m]
    return G, H


class _PencilZ:
    """Generalized eigenvalues z of the pencil of Theorem 4.2 as a function of w.

    ``G(jw) = G(0) - jw E`` with E the selector of the ``-(sI - A0)`` block, so the pencil
    is assembled once and each evaluation is one QZ (LAPACK ``zggev``). Infinite
    eigenvalues (H is singular whenever A_m is) are returned as ``inf``.
    """

    def __init__(self, mats: Sequence[FloatArray]) -> None:
        d = mats[0].shape[0]
        m = len(mats) - 1
        self._g0, self._h = _pencil(mats, 0.0)
        self._rows = slice((m - 1) * d, m * d)
        self._eye = np.eye(d)

    def __call__(self, w: float) -> ComplexArray:
        G = self._g0.copy()
        G[self._rows, : self._eye.shape[0]] -= 1j * w * self._eye
        alpha, beta, _vl, _vr, _work, info = scipy.linalg.lapack.zggev(
            G, self._h, compute_vl=0, compute_vr=0
        )
        if info != 0:
            raise np.linalg.LinAlgError(f"QZ failed at w = {w:g} (zggev info = {info})")
        finite = np.abs(beta) > 1e-13 * np.maximum(np.abs(alpha), 1e-300)
        z = np.full(alpha.shape, complex(np.inf, 0.0))
        z[finite] = alpha[finite] / beta[finite]
        return z

    def sorted_moduli(self, w: float) -> FloatArray:
        return np.sort(np.abs(self(w)))


def _sweep_block(
    mats: Sequence[FloatArray], n_grid: int, w_min: float | None, w_max: float | None
) -> float:
    """Chen-Gu sweep for one decoupled block (stable at tau = 0 already checked)."""
    if _delay_free(mats):
        return math.inf
    # At a crossing, jw is an eigenvalue of A0 + sum_k A_k z^k with |z| = 1, so
    # |w| <= sum_k ||A_k||_2: no crossing lies above w_hi.
    w_hi = w_max if w_max is not None else 1.01 * sum(np.linalg.norm(M, 2) for M in mats)
    w_lo = w_min if w_min is not None else 1e-9 * w_hi
    grid = np.geomspace(w_lo, w_hi, n_grid)
    pencil_z = _PencilZ(mats)
    mod = np.array([pencil_z.sorted_moduli(w) for w in grid])  # (n_grid, m d)
    f = mod - 1.0

    crossings: list[float] = []
    finite = np.isfinite(f)
    change = finite[:-1] & finite[1:] & (np.sign(f[:-1]) * np.sign(f[1:]) <= 0.0)
    # Transversal crossings: the k-th smallest |z| (continuous in w) passes through 1.
    for k in range(f.shape[1]):
        fk = f[:, k]
        for i in np.flatnonzero(change[:, k]):
            if fk[i] == 0.0:
                crossings.append(float(grid[i]))
                continue
            if fk[i + 1] == 0.0:
                continue  # picked up as the left end of the next interval

            def fk_of(w: float, k: int = k) -> float:
                return float(pencil_z.sorted_moduli(w)[k] - 1.0)

            crossings.append(
                scipy.optimize.brentq(fk_of, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-13)
            )
    # Tangential touches (|z| reaches 1 without crossing, or two crossings within one grid
    # step): local minima of min_k ||z| - 1| away from the sign changes found above.
    dist = np.min(np.abs(np.where(finite, f, np.inf)), axis=1)
    near_change = change.any(axis=1)
    for i in range(1, n_grid - 1):
        if near_change[i - 1] or near_change[i]:
            continue
        if dist[i] < 1e-3 and dist[i] <= dist[i - 1] and dist[i] <= dist[i + 1]:
            res = scipy.optimize.minimize_scalar(
                lambda u: float(np.min(np.abs(pencil_z.sorted_moduli(math.exp(u)) - 1.0))),
                bounds=(math.log(grid[i - 1]), math.log(grid[i + 1])),
                method="bounded",
                options={"xatol": 1e-13},
            )
            if res.fun < 1e-9:
                crossings.append(math.exp(res.x))

    margin = math.inf
    for w in crossings:
        z = pencil_z(w)
        on_circle = z[np.isfinite(z) & (np.abs(np.abs(z) - 1.0) < 1e-6)]
        for zc in on_circle:
            theta = (-np.angle(zc)) % (2.0 * math.pi)  # z = exp(-j theta), theta in (0, 2pi]
            if theta < 1e-12:
                theta = 2.0 * math.pi
            margin = min(margin, theta / w)
    return margin


def rfde_margin_sweep(
    A: Sequence[npt.ArrayLike],
    *,
    n_grid: int = 4000,
    w_min: float | None = None,
    w_max: float | None = None,
) -> float:
    """Delay margin of ``x' = A0 x + sum_{k=1}^m A_k x(t - k tau)`` (eq. 30), Theorem 4.2.

    Chen-Gu frequency sweep. With ``z = exp(-j w tau)`` a characteristic root sits at
    ``s = jw`` when ``det(jw I - A0 - sum_k A_k z^k) = 0``, i.e. when z is a generalized
    eigenvalue of the pencil ``(G(jw), H(jw))`` of Theorem 4.2 (:func:`_pencil`). On a
    log-spaced grid of w in ``[w_min, w_max]`` (default ``w_max = 1.01 sum_k ||A_k||``,
    a bound on any crossing frequency, and ``w_min = 1e-9 w_max``) every w where some
    ``|z| = 1`` is located (sign change of the k-th smallest ``|z| - 1``, refined with
    ``brentq``; tangential touches by a bounded minimisation), and there
    ``tau = theta / w`` with ``z = exp(-j theta)``, ``theta`` in ``(0, 2 pi]``. The margin is
    the smallest such tau; ``math.inf`` when no |z| reaches 1 (delay-independent).

    Requires stability at tau = 0 (``A0 + ... + Am`` Hurwitz); returns ``0.0`` otherwise.
    Independent subsystems (e.g. the axes of eq. 30) and the diagonal blocks of a one-way
    coupling are swept separately (:func:`_decoupled_blocks`); a block without delayed
    terms, such as an axis with ``K_e = B_e = 0``, is delay-independent.
    """
    mats = _as_rfde(A)
    if not _stable_at_zero(mats):
        return 0.0
    return min(_sweep_block(b, n_grid, w_min, w_max) for b in _decoupled_blocks(mats))


# --- Method 2: spectral discretisation of the infinitesimal generator -------------------


def _cheb(N: int) -> tuple[FloatArray, FloatArray]:
    """Chebyshev extremal nodes ``x_j = cos(pi j / N)`` and differentiation matrix."""
    j = np.arange(N + 1)
    x = np.cos(np.pi * j / N)
    c = np.where((j == 0) | (j == N), 2.0, 1.0) * (-1.0) ** j
    dx = x[:, None] - x[None, :]
    D = np.outer(c, 1.0 / c) / (dx + np.eye(N + 1))
    D -= np.diag(D.sum(axis=1))
    return x, D


def _interp_row(x: FloatArray, xq: float) -> FloatArray:
    """Row of Lagrange basis values at ``xq`` on Chebyshev extremal nodes (barycentric)."""
    N = len(x) - 1
    hit = np.flatnonzero(np.abs(x - xq) < 1e-14)
    if hit.size:
        row = np.zeros(N + 1)
        row[hit[0]] = 1.0
        return row
    wts = (-1.0) ** np.arange(N + 1)
    wts[0] *= 0.5
    wts[-1] *= 0.5
    t = wts / (xq - x)
    return t / t.sum()


def _char_matrix(
    mats: Sequence[FloatArray], tau: float, s: complex
) -> tuple[ComplexArray, ComplexArray]:
    """``T(s) = sI - sum_k A_k exp(-k s tau)`` and ``dT/ds``."""
    d = mats[0].shape[0]
    T = s * np.eye(d) - mats[0].astype(complex)
    dT = np.eye(d, dtype=complex)
    for k in range(1, len(mats)):
        e = np.exp(-k * s * tau)
        T -= mats[k] * e
        dT += k * tau * mats[k] * e
    return T, dT


def _newton_root(
    mats: Sequence[FloatArray], tau: float, s0: complex, max_iter: int = 30
) -> complex | None:
    """Newton on the eigenvalue ``mu(s)`` of ``T(s)`` nearest 0: ``s <- s - mu / mu'`` with
    ``mu' = y^H T'(s) x / (y^H x)`` (x, y right and left eigenvectors). Quadratic also at
    semisimple multiple roots (identical axes), where Newton on ``det T`` is only linear.
    ``None`` if it does not converge or ``T(s)`` overflows.
    """
    s = complex(s0)
    for _ in range(max_iter):
        with np.errstate(over="ignore", invalid="ignore"):
            T, dT = _char_matrix(mats, tau, s)
        if not (np.all(np.isfinite(T)) and np.all(np.isfinite(dT))):
            return None  # wandered far left: exp(-s tau) overflows
        mu, vl, vr = scipy.linalg.eig(T, left=True, right=True)
        k = int(np.argmin(np.abs(mu)))
        x, y = vr[:, k], vl[:, k]
        denom = np.vdot(y, dT @ x)
        if denom == 0 or not np.isfinite(denom):
            return None
        step = mu[k] * np.vdot(y, x) / denom
        s -= step
        if not np.isfinite(s):
            return None
        if abs(step) <= 1e-12 * (1.0 + abs(s)):
            return s
    return None


def _generator_eigs(mats: Sequence[FloatArray], tau: float, n_nodes: int) -> ComplexArray:
    """Eigenvalues of the pseudospectral discretisation of the solution operator's
    infinitesimal generator (Breda, Maset, Vermiglio 2005).

    The state ``phi`` on ``[-m tau, 0]`` is represented by its values at the Chebyshev
    nodes ``theta_j = m tau (x_j - 1) / 2``; rows ``j >= 1`` are ``phi'(theta_j)`` by spectral
    differentiation, row 0 is the RFDE ``phi'(0) = sum_k A_k phi(-k tau)`` with
    ``phi(-k tau)`` interpolated.
    """
    d = mats[0].shape[0]
    m = len(mats) - 1
    if tau == 0.0:
        return np.linalg.eigvals(np.sum(mats, axis=0)).astype(complex)
    x, D = _cheb(n_nodes)
    D = D * (2.0 / (m * tau))
    big = np.kron(D, np.eye(d))
    big[:d, :] = 0.0
    for k in range(m + 1):
        row = _interp_row(x, 1.0 - 2.0 * k / m)
        big[:d, :] += np.kron(row[None, :], mats[k])
    return np.linalg.eigvals(big)


_MAX_CANDIDATES = 8


def _polish(mats: Sequence[FloatArray], tau: float, s0: complex) -> complex | None:
    """Newton-polished root near the discretised eigenvalue ``s0``, or ``None`` when the
    iteration fails or wanders off by more than 5 % (an artefact of the discretisation:
    a root too fast for the nodes to resolve)."""
    s = _newton_root(mats, tau, s0)
    if s is None or abs(s - s0) > 0.05 * (1.0 + abs(s0)):
        return None
    return s


def rfde_rightmost_roots(
    A: Sequence[npt.ArrayLike], tau: float, *, n_nodes: int = 14, count: int = 8
) -> ComplexArray:
    """The rightmost characteristic roots of ``det(sI - sum_k A_k exp(-k s tau)) = 0``.

    Eigenvalues of the spectral discretisation (:func:`_generator_eigs`), the ``count``
    rightmost ones with ``Im >= 0`` polished by Newton on the characteristic equation
    (:func:`_polish`; failures dropped). Sorted by decreasing real part.
    Roots with ``|s| m tau`` up to a few times ``n_nodes`` are resolved; faster ones are
    placed anywhere (in practice to the left) and are not to be trusted. The root that
    crosses the imaginary axis at the delay margin has ``|w| tau = theta <= 2 pi``: on the
    node interval it oscillates at most ``m`` times, and the default 14 nodes place it to
    about 1e-13 relative before polishing in :data:`EXAMPLE_SETS` (theta up to 1.1) and
    4e-10 for theta = 3 (checked by hand). Few nodes also keep the eigenvalue problem
    small: ``(n_nodes + 1) d`` square.
    """
    mats = _as_rfde(A)
    tau = float(tau)
    eigs = _generator_eigs(mats, tau, n_nodes)
    eigs = eigs[np.isfinite(eigs) & (eigs.imag >= -1e-9 * (1.0 + np.abs(eigs)))]
    cand = eigs[np.argsort(-eigs.real)][:count]
    if tau == 0.0:
        return cand
    roots = [s for s in (_polish(mats, tau, complex(s0)) for s0 in cand) if s is not None]
    out = np.array(roots, dtype=complex)
    return out[np.argsort(-out.real)]


#: How many times :func:`_spectral_abscissa` doubles the number of nodes when no
#: discretised eigenvalue polishes to a characteristic root.
_NODE_DOUBLINGS = 3


def _spectral_abscissa_at(mats: Sequence[FloatArray], tau: float, n_nodes: int) -> float:
    """``max Re s`` over the characteristic roots resolved with ``n_nodes`` nodes;
    ``-inf`` when none is.

    Candidates from the discretisation are polished in order of decreasing real part,
    stopping once the next candidate lies clearly left of the best root found (a
    resolved root moves by far less than the 5 % slack under polishing). The first
    :data:`_MAX_CANDIDATES` are tried; when none of them resolves (spurious eigenvalues of
    the discretisation right of every true root, e.g. a cluster near ``-c / tau`` from a
    delayed term that does not feed back), the rest are tried too.
    """
    eigs = _generator_eigs(mats, tau, n_nodes)
    eigs = eigs[np.isfinite(eigs) & (eigs.imag >= -1e-9 * (1.0 + np.abs(eigs)))]
    best = -math.inf
    for i, s0 in enumerate(eigs[np.argsort(-eigs.real)]):
        if i >= _MAX_CANDIDATES and best > -math.inf:
            break
        if s0.real < best - 0.05 * (1.0 + abs(s0)):
            break
        s = _polish(mats, tau, complex(s0))
        if s is not None:
            best = max(best, s.real)
    return best


def _spectral_abscissa(mats: Sequence[FloatArray], tau: float, n_nodes: int) -> float:
    """``max Re s`` over the characteristic roots at delay ``tau``.

    :func:`_spectral_abscissa_at` with ``n_nodes`` nodes, doubled up to
    :data:`_NODE_DOUBLINGS` times while no root is resolved. ``RuntimeError`` if none is
    even then.
    """
    if tau == 0.0 or _delay_free(mats):
        return float(np.linalg.eigvals(np.sum(mats, axis=0)).real.max())
    nodes = n_nodes
    for _ in range(_NODE_DOUBLINGS + 1):
        best = _spectral_abscissa_at(mats, tau, nodes)
        if best > -math.inf:
            return best
        nodes *= 2
    raise RuntimeError(
        f"no characteristic root resolved at tau = {tau:g} s with {n_nodes} to "
        f"{nodes // 2} nodes; raise n_nodes"
    )


def _roots_block(
    mats: Sequence[FloatArray], tau_max: float, tau_min: float, growth: float, n_nodes: int
) -> float:
    if _delay_free(mats):
        return math.inf  # stable at tau = 0 already checked

    def alpha(tau: float) -> float:
        return _spectral_abscissa(mats, tau, n_nodes)

    prev = 0.0
    tau = tau_min
    while prev < tau_max:
        tau = min(tau, tau_max)
        if alpha(tau) >= 0.0:
            return scipy.optimize.brentq(alpha, prev, tau, xtol=1e-13, rtol=1e-11)
        prev = tau
        tau *= growth
    return math.inf


def rfde_margin_roots(
    A: Sequence[npt.ArrayLike],
    *,
    tau_max: float = 10.0,
    tau_min: float = 1e-4,
    growth: float = 1.05,
    n_nodes: int = 14,
    decouple: bool = True,
) -> float:
    """Delay margin of eq. 30 from the rightmost characteristic roots (independent of the
    sweep).

    The spectral abscissa ``alpha(tau) = max Re s`` over the roots of
    ``det(sI - sum_k A_k exp(-k s tau)) = 0`` is computed by :func:`rfde_rightmost_roots`
    on the geometric grid ``tau_min, tau_min growth, ...`` up to ``tau_max``; the first
    grid point with ``alpha >= 0`` brackets the crossing, refined by ``brentq``. Returns
    ``math.inf`` when stable on the whole grid (stable up to ``tau_max``; a window of
    instability shorter than the grid ratio could be stepped over), ``0.0`` when unstable
    at tau = 0. ``decouple`` treats independent subsystems separately (same result,
    faster). A block without delayed terms (after the decoupling, see
    :func:`_decoupled_blocks`) is delay-independent and gives ``math.inf`` at once.
    """
    mats = _as_rfde(A)
    if not _stable_at_zero(mats):
        return 0.0
    if not (0.0 < tau_min < tau_max) or growth <= 1.0:
        raise ValueError("need 0 < tau_min < tau_max and growth > 1")
    blocks = _decoupled_blocks(mats) if decouple else [mats]
    return min(_roots_block(b, tau_max, tau_min, growth, n_nodes) for b in blocks)


def delay_margin_sweep(p: LinearParams, **kwargs: Any) -> float:
    """Delay margin (s) of the teleoperator, T1 = T2 = tau, by Theorem 4.2 (Chen-Gu sweep)
    on the RFDE of eq. 30. ``math.inf`` when delay-independent. See
    :func:`rfde_margin_sweep` for the options."""
    return rfde_margin_sweep(rfde_matrices(p), **kwargs)


def delay_margin_roots(p: LinearParams, **kwargs: Any) -> float:
    """Delay margin (s) of eq. 30 by the rightmost characteristic roots, the independent
    check of :func:`delay_margin_sweep`. ``math.inf`` when stable up to ``tau_max``
    (default 10 s). See :func:`rfde_margin_roots` for the options."""
    return rfde_margin_roots(rfde_matrices(p), **kwargs)


# ---------------------------------------------------------------------------------------
# Beyond the paper: filtered force estimates
# ---------------------------------------------------------------------------------------

_FILTER_KEYS = {"order", "cutoff_hz"}


def _force_filter(filter_spec: Mapping[str, Any]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """State-space ``(Af, Bf, Cf)`` of the force-estimate low-pass filter, one axis.

    ``{"order": 1, "cutoff_hz": f}``: ``1 / (T s + 1)``, ``T = 1 / (2 pi f)``.
    ``{"order": 2, "cutoff_hz": f}``: Butterworth ``w^2 / (s^2 + sqrt(2) w s + w^2)``,
    ``w = 2 pi f``. Unity DC gain, strictly proper. Built with ``scipy.signal.butter``
    (analog) and balanced.
    """
    unknown = set(filter_spec) - _FILTER_KEYS
    if unknown:
        raise ValueError(
            f"unknown filter_spec keys {sorted(unknown)}; valid: {sorted(_FILTER_KEYS)}"
        )
    missing = _FILTER_KEYS - set(filter_spec)
    if missing:
        raise ValueError(f"filter_spec lacks {sorted(missing)}")
    order = filter_spec["order"]
    if isinstance(order, bool) or order not in (1, 2):
        raise ValueError(f"filter_spec['order'] must be 1 or 2, got {order!r}")
    fc = float(filter_spec["cutoff_hz"])
    if not (math.isfinite(fc) and fc > 0.0):
        raise ValueError(f"filter_spec['cutoff_hz'] must be > 0, got {fc!r}")
    b, a = scipy.signal.butter(int(order), 2.0 * math.pi * fc, btype="low", analog=True)
    Af, Bf, Cf, Df = scipy.signal.tf2ss(b, a)
    if np.any(Df):
        raise AssertionError("a low-pass Butterworth filter is strictly proper")
    _, (scale, _perm) = scipy.linalg.matrix_balance(Af, permute=False, separate=True)
    Af = Af * (1.0 / scale)[:, None] * scale[None, :]
    return Af, Bf / scale[:, None], Cf * scale[None, :]


def filtered_rfde_matrices(
    p: LinearParams, filter_spec: Mapping[str, Any]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(A0, A1, A2)`` of eq. 30 with low-pass filtered force estimates.

    The observers recover the environment force through the filter ``F(s)`` that turns
    ``z2`` into ``z2eq`` (eqs. 9, 12), so with converged observers ``Fe_hat = F(s) F_e``,
    ``F_e = K_e X_s1' + B_e X_s2`` (eq. 22 after eq. 23). ``Fe_hat`` is what the loop uses:

    * master (eqs. 13-14): ``Mt_m Xm'' + Bt_m Xm' + Kt_m Xm = F_h - Fe_hat(t - tau)``;
    * slave: on ``s_hat = 0`` the estimated impedance error obeys eq. 18,
      ``Mt_s e_r'' + Bt_s e_r' + Kt_s e_r + Fe_hat = 0`` with ``e_r = Xs - Xm(t - tau)``
      (the mismatch ``z2 - z2eq`` is dominated by K_g, eq. 21). Hence
      ``Xs'' = -Mt_s^-1 (Kt_s Xs + Bt_s Xs' + Fe_hat) + (Mt_s^-1 Kt_s - Mt_m^-1 Kt_m) Xm1^d
      + (Mt_s^-1 Bt_s - Mt_m^-1 Bt_m) Xm2^d - Mt_m^-1 Fe_hat(t - 2 tau)``; the last term is
      the ``Mt_m^-1 Fe_hat^dd`` of the slave law (20), the slave's own filtered estimate
      delayed by T1 + T2.

    With the filter ``w' = Af w + Bf F_e``, ``Fe_hat = Cf w`` per axis, the state is
    ``x = [X_s1', X_s2, X_m1, X_m2, w]`` (``4n + r n``, r = filter order, w ordered axis by
    axis) and

        A0 = [[0, I, 0, 0, 0],
              [-Mt_s^-1 Kt_s, -Mt_s^-1 Bt_s, 0, 0, -Mt_s^-1 Cf],
              [0, 0, 0, I, 0],
              [0, 0, -Mt_m^-1 Kt_m, -Mt_m^-1 Bt_m, 0],
              [Bf K_e, Bf B_e, 0, 0, Af]]
        A1 = [[0, 0, 0, 0, 0],
              [0, 0, Mt_s^-1 Kt_s - Mt_m^-1 Kt_m, Mt_s^-1 Bt_s - Mt_m^-1 Bt_m, 0],
              [0, 0, 0, 0, 0],
              [0, 0, 0, 0, -Mt_m^-1 Cf],
              [0, 0, 0, 0, 0]]
        A2 = [[0, 0, 0, 0, 0],
              [0, 0, 0, 0, -Mt_m^-1 Cf],
              [0, 0, 0, 0, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0]]

    (``Af, Bf, Cf`` block-diagonal over axes.) Replacing ``Cf w`` by ``K_e X_s1' + B_e X_s2``
    gives back :func:`rfde_matrices`. The human-force estimate is filtered too, but F_h
    is an exogenous input and does not enter the homogeneous equation.
    """
    Af1, Bf1, Cf1 = _force_filter(filter_spec)
    a = p.arrays()
    n = p.n
    r = Af1.shape[0]
    eye_n = np.eye(n)
    Af = np.kron(eye_n, Af1)
    Bf = np.kron(eye_n, Bf1)  # (r n, n)
    Cf = np.kron(eye_n, Cf1)  # (n, r n)
    iMs = np.diag(1.0 / a["Ms"])
    iMm = np.diag(1.0 / a["Mm"])
    Ks, Bs, Km, Bm = (np.diag(a[k]) for k in ("Ks", "Bs", "Km", "Bm"))
    Ke, Be = np.diag(a["Ke"]), np.diag(a["Be"])
    Z = np.zeros((n, n))
    Znw = np.zeros((n, r * n))
    Zwn = np.zeros((r * n, n))
    Zww = np.zeros((r * n, r * n))
    A0 = np.block(
        [
            [Z, eye_n, Z, Z, Znw],
            [-iMs @ Ks, -iMs @ Bs, Z, Z, -iMs @ Cf],
            [Z, Z, Z, eye_n, Znw],
            [Z, Z, -iMm @ Km, -iMm @ Bm, Znw],
            [Bf @ Ke, Bf @ Be, Zwn, Zwn, Af],
        ]
    )
    A1 = np.block(
        [
            [Z, Z, Z, Z, Znw],
            [Z, Z, iMs @ Ks - iMm @ Km, iMs @ Bs - iMm @ Bm, Znw],
            [Z, Z, Z, Z, Znw],
            [Z, Z, Z, Z, -iMm @ Cf],
            [Zwn, Zwn, Zwn, Zwn, Zww],
        ]
    )
    A2 = np.zeros_like(A0)
    A2[n : 2 * n, 4 * n :] = -iMm @ Cf
    return A0, A1, A2


def delay_margin_with_filters(
    p: LinearParams,
    filter_spec: Mapping[str, Any],
    *,
    method: Literal["sweep", "roots"] = "sweep",
    **kwargs: Any,
) -> float:
    """Delay margin (s) with low-pass filtered force estimates (beyond the paper).

    The RFDE of :func:`filtered_rfde_matrices`, by the Chen-Gu sweep (``method="sweep"``,
    :func:`rfde_margin_sweep`) or the rightmost roots (``method="roots"``,
    :func:`rfde_margin_roots`); ``kwargs`` go to that routine. ``math.inf`` when no
    crossing (sweep) or stable up to ``tau_max`` (roots).
    """
    mats = filtered_rfde_matrices(p, filter_spec)
    if method == "sweep":
        return rfde_margin_sweep(mats, **kwargs)
    if method == "roots":
        return rfde_margin_roots(mats, **kwargs)
    raise ValueError(f"method must be 'sweep' or 'roots', got {method!r}")


# ---------------------------------------------------------------------------------------
# Observer and sliding-mode gains (eqs. 21, 38-40)
# ---------------------------------------------------------------------------------------


def _per_component(**values: float | Sequence[float]) -> tuple[int, dict[str, list[float]]]:
    """Broadcast scalars and equal-length lists to per-component lists."""
    lists: dict[str, list[float]] = {}
    n = 1
    for name, v in values.items():
        if isinstance(v, Sequence) and not isinstance(v, (str, bytes)):
            lists[name] = [float(x) for x in v]
            if len(lists[name]) != 1:
                if n != 1 and len(lists[name]) != n:
                    raise ValueError(f"{name} has {len(lists[name])} components, expected {n}")
                n = len(lists[name])
        else:
            lists[name] = [float(v)]
    return n, {k: (v * n if len(v) == 1 else v) for k, v in lists.items()}


def lambda_min(
    alpha: float | Sequence[float], f_plus: float | Sequence[float], p: float | Sequence[float]
) -> list[float]:
    """Per-component lower bound on lambda_i of eq. 40:

        lambda_i > sqrt(2 / (alpha_i - f_i^+)) (alpha_i + f_i^+) (1 + p_i) / (1 - p_i)

    ``math.inf`` where eq. 39 (``alpha_i > f_i^+``) fails; ``ValueError`` unless
    ``0 < p_i < 1``. Scalars broadcast.
    """
    n, v = _per_component(alpha=alpha, f_plus=f_plus, p=p)
    out = []
    for a, f, pi in zip(v["alpha"], v["f_plus"], v["p"], strict=True):
        if not 0.0 < pi < 1.0:
            raise ValueError(f"eq. 40 needs 0 < p_i < 1, got {pi:g}")
        out.append(math.inf if a <= f else math.sqrt(2.0 / (a - f)) * (a + f) * (1 + pi) / (1 - pi))
    return out


def observer_gain_check(
    alpha: float | Sequence[float],
    lam: float | Sequence[float],
    f_plus: float | Sequence[float],
    p_conv: float | Sequence[float],
) -> list[str]:
    """Violations of the super-twisting observer gain conditions, eqs. 38-40.

    For each component i, with ``f_i^+`` the bound of eq. 38 on the unknown input
    ``|F_i|`` and ``0 < p_i < 1`` (``p_conv``):

        eq. 39: alpha_i > f_i^+
        eq. 40: lambda_i > sqrt(2 / (alpha_i - f_i^+)) (alpha_i + f_i^+)(1 + p_i)/(1 - p_i)

    Returns one human-readable message per violation (empty when all hold).
    """
    n, v = _per_component(alpha=alpha, lam=lam, f_plus=f_plus, p=p_conv)
    msgs: list[str] = []
    for i in range(n):
        a, lm, f, pi = v["alpha"][i], v["lam"][i], v["f_plus"][i], v["p"][i]
        if f < 0.0:
            msgs.append(f"component {i}: eq. 38 bound f+ must be >= 0, got f+ = {f:g}")
        if not 0.0 < pi < 1.0:
            msgs.append(f"component {i}: eq. 40 needs 0 < p < 1, got p = {pi:g}")
            continue
        if a <= f:
            msgs.append(
                f"component {i}: eq. 39 requires alpha > f+, got alpha = {a:g} <= f+ = {f:g}"
            )
            continue
        bound = lambda_min(a, f, pi)[0]
        if not lm > bound:
            msgs.append(
                f"component {i}: eq. 40 requires lambda > {bound:.6g} "
                f"(alpha = {a:g}, f+ = {f:g}, p = {pi:g}), got lambda = {lm:g}"
            )
    return msgs


def kg_min(
    alpha_s: float | Sequence[float], alpha_m: float | Sequence[float], n: int, eps: float
) -> float:
    """Right side of eq. 21: ``2 sqrt(n) (max_i alpha_s,i + max_i alpha_m,i) + eps_g``."""
    a_s = max(np.atleast_1d(np.asarray(alpha_s, dtype=float)))
    a_m = max(np.atleast_1d(np.asarray(alpha_m, dtype=float)))
    return 2.0 * math.sqrt(n) * float(a_s + a_m) + float(eps)


def kg_check(
    k_g: float,
    alpha_s: float | Sequence[float],
    alpha_m: float | Sequence[float],
    n: int,
    eps: float,
) -> list[str]:
    """Violations of eq. 21, ``k_g >= 2 sqrt(n) (max alpha_s + max alpha_m) + eps_g`` with
    ``eps_g > 0``; empty when it holds."""
    msgs: list[str] = []
    if n < 1:
        msgs.append(f"eq. 21: n must be >= 1, got n = {n}")
        return msgs
    if not eps > 0.0:
        msgs.append(f"eq. 21 requires eps_g > 0, got eps_g = {eps:g}")
    bound = kg_min(alpha_s, alpha_m, n, eps)
    if not k_g >= bound:
        msgs.append(
            f"eq. 21 requires k_g >= 2 sqrt(n)(max alpha_s + max alpha_m) + eps_g = {bound:.6g} "
            f"(n = {n}, max alpha_s = {max(np.atleast_1d(alpha_s)):g}, "
            f"max alpha_m = {max(np.atleast_1d(alpha_m)):g}, eps_g = {eps:g}), got k_g = {k_g:g}"
        )
    return msgs


# ---------------------------------------------------------------------------------------
# Summary
# ---------------------------------------------------------------------------------------


def _none_if_inf(x: float) -> float | None:
    return None if math.isinf(x) else float(x)


def analyze(p: LinearParams, filter_spec: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """All of section IV for one parameter set.

    Keys: ``small_gain_ok``, ``gs_hinf``, ``gm_hinf``, ``min_master_mass`` (Theorem 4.1,
    :func:`small_gain`); ``delay_margin_s`` (Theorem 4.2 sweep) and
    ``delay_margin_roots_s`` (independent check), ``None`` when infinite;
    ``delay_margin_with_filters_s`` (sweep on the filtered RFDE), ``None`` when infinite
    or when no ``filter_spec`` is given; ``filter_spec`` (as given); ``params``
    (``asdict(p)``).
    """
    sg = small_gain(p)
    filtered = None
    if filter_spec is not None:
        filtered = _none_if_inf(delay_margin_with_filters(p, filter_spec))
    return {
        "small_gain_ok": sg["small_gain_ok"],
        "gs_hinf": sg["gs_hinf"],
        "gm_hinf": sg["gm_hinf"],
        "min_master_mass": sg["min_master_mass"],
        "delay_margin_s": _none_if_inf(delay_margin_sweep(p)),
        "delay_margin_roots_s": _none_if_inf(delay_margin_roots(p)),
        "delay_margin_with_filters_s": filtered,
        "filter_spec": dict(filter_spec) if filter_spec is not None else None,
        "params": asdict(p),
    }


def _two_axes(x: dict[str, float], y: dict[str, float]) -> LinearParams:
    return LinearParams(**{k: [x[k], y[k]] for k in x})


_PAPER_MASTER = {"Mm": 22.0, "Bm": 32.0, "Km": 22.0}
_PAPER_SLAVE = {"Ms": 1.0, "Bs": 4.0, "Ks": 4.0}

#: Parameter sets for the loop in contact (margins from :func:`delay_margin_sweep`,
#: confirmed by :func:`delay_margin_roots`; T1 = T2 = tau, tau the one-way delay).
EXAMPLE_SETS: dict[str, LinearParams] = {
    # Paper, section V (Mt_m = 22, Bt_m = 32, Kt_m = 22, Mt_s = 1, Bt_s = 4, Kt_s = 4) on a
    # 1000 N/m, 5 N s/m wall, both axes. Delay-independent (infinite margin) although the
    # small-gain test of eq. 29 fails here (||G_m|| ||G_s|| = 1.12): |G_s G_m| < 1 at every
    # frequency, which is what matters for the loop of eq. 30. The whole range
    # K_e = 100..5000 N/m, B_e = 0.5..50 N s/m is delay-independent too (max |G_s G_m| =
    # 0.71 at 5000 N/m, 0.5 N s/m). With 30 Hz first-order force filters (the paper's) it
    # stays delay-independent at this wall; with 30 Hz second-order Butterworth filters
    # the margin drops to about 0.0165 s. Beware stiffer, less damped walls: with the
    # 30 Hz first-order filters K_e = 2000 N/m, B_e <= 5 N s/m (or 1000 N/m, 1 N s/m) is
    # unstable even without delay, the filter lag undamping the slave's contact mode
    # (~45 rad/s).
    "paper_sim": LinearParams.uniform(2, **_PAPER_MASTER, **_PAPER_SLAVE, Ke=1000.0, Be=5.0),
    # Light, lightly damped master (1.5 kg, 4 N s/m, 4 N/m) with the paper's slave on a
    # soft 300 N/m, 10 N s/m wall: margin about 0.068 s; 30 Hz first-order force filters
    # cut it to about 0.047 s (the filter's lag matters at the ~30 rad/s crossing).
    "light_master": LinearParams.uniform(
        2, Mm=1.5, Bm=4.0, Km=4.0, **_PAPER_SLAVE, Ke=300.0, Be=10.0
    ),
    # Paper master; axis x: stiff, well-damped slave tracking impedance (1 kg, 20 N s/m,
    # 100 N/m) on a 1000 N/m, 5 N s/m wall; axis y: the paper's slave on 2000 N/m,
    # 10 N s/m (delay-independent). Margin set by axis x: about 0.275 s (0.2752 s with
    # 30 Hz first-order filters; unstable at zero delay with 30 Hz second-order ones).
    "stiff_slave_x": _two_axes(
        {**_PAPER_MASTER, "Ms": 1.0, "Bs": 20.0, "Ks": 100.0, "Ke": 1000.0, "Be": 5.0},
        {**_PAPER_MASTER, **_PAPER_SLAVE, "Ke": 2000.0, "Be": 10.0},
    ),
    # The impedances of the paper's delayed experiment (section VI, run 2: Mt_m = 22,
    # Bt_m = 32, Kt_m = 22, Mt_s = 7, Bt_s = 42, Kt_s = 63), one axis, on a 500 N/m,
    # 10 N s/m wall: margin about 0.488 s, just under the experiment's 0.5 s (0.4877 s
    # with 30 Hz first-order filters).
    "experiment_run2_wall500": LinearParams(
        Mm=[22.0], Bm=[32.0], Km=[22.0], Ms=[7.0], Bs=[42.0], Ks=[63.0], Ke=[500.0], Be=[10.0]
    ),
    # Master spring softer than the slave's (Kt_m = 2 < Kt_s = 4; 5 kg, critically
    # damped 2 sqrt(Kt_m Mt_m) = 6.325 N s/m) with the paper's slave on 1000 N/m, 5 N s/m:
    # the static loop gain Kt_s K_e / ((Kt_s + K_e) Kt_m) ~ 2 exceeds 1, the crossing is at
    # low frequency and the margin long, about 1.52 s, nearly independent of the wall.
    # Filtering the force estimates (30 Hz, first order) collapses it to about 0.0087 s:
    # the lag takes most of the damping of the slave's contact mode (34 rad/s, real part
    # -4.8 -> -1.6 1/s at zero delay) and a few milliseconds of delay do the rest.
    "soft_master_spring": LinearParams.uniform(
        2, Mm=5.0, Bm=2.0 * math.sqrt(10.0), Km=2.0, **_PAPER_SLAVE, Ke=1000.0, Be=5.0
    ),
}
