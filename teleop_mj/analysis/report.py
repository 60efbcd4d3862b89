"""``teleop-mj analyze``: the stability report of a Daly-Wang scenario.

Maps the scenario onto the per-axis linear parameters of section IV (the desired
impedances of both sites; the wall's K_e, B_e on the task axis it acts along, 0 on the
others) and runs :func:`teleop_mj.analysis.daly.analyze`, with the force-estimate filter
of the slave observer for the filter-inclusive margin, plus the gain checks of eqs.
39-40 and 21.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from teleop_mj.analysis import daly
from teleop_mj.config import Scenario


def linear_params(sc: Scenario) -> daly.LinearParams:
    """Per-axis (Mm, Bm, Km, Ms, Bs, Ks, Ke, Be) of a scenario; the wall acts along x."""
    n = sc.n
    wall = sc.environment.wall
    ke = [0.0] * n
    be = [0.0] * n
    if wall.enabled:
        ke[0] = wall.K_e
        be[0] = wall.B_e
    m, s = sc.master.impedance, sc.slave.impedance
    return daly.LinearParams(
        Mm=list(m.M), Bm=list(m.B), Km=list(m.K), Ms=list(s.M), Bs=list(s.B), Ks=list(s.K),
        Ke=ke, Be=be,
    )  # fmt: skip


def json_ready(obj: Any) -> Any:
    """``obj`` with NumPy scalars and arrays made plain Python and every non-finite float
    (an infinite margin or norm, NaN) replaced by ``None``, so that ``json.dumps`` writes
    strict JSON (no ``Infinity`` / ``NaN`` tokens)."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


def analyze_scenario(sc: Scenario, engine: bool = False) -> dict[str, Any]:
    """The report dictionary, JSON-ready (see :func:`json_ready`): the keys of
    :func:`teleop_mj.analysis.daly.analyze` (``small_gain_ok``, ``gs_hinf``, ``gm_hinf``,
    ``min_master_mass``, ``delay_margin_s``, ``delay_margin_roots_s``,
    ``delay_margin_with_filters_s``, ``filter_spec``, ``params``) plus ``scenario`` and
    ``gain_warnings``. Infinite values (a delay-independent margin, the norm of an
    unstable block) are ``None``. An axis the wall does not act on has ``K_e = B_e = 0``:
    the slave follows the master there without feeding a force back (``G_s = 0``), so
    that axis is delay-independent whenever both impedances are stable."""
    from teleop_mj.cli import gain_warnings

    if engine:
        raise NotImplementedError("--engine: the engine margin search is not implemented")
    filt = sc.slave.observer.filter
    rep = daly.analyze(linear_params(sc), {"order": filt.order, "cutoff_hz": filt.cutoff_hz})
    rep["scenario"] = sc.name
    rep["gain_warnings"] = gain_warnings(sc)
    return json_ready(rep)
