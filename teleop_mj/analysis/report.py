"""``teleop-mj analyze``: the stability report of a Daly-Wang scenario.

Maps the scenario onto the per-axis linear parameters of section IV (the desired
impedances of both sites; the wall's K_e, B_e on the task axis it acts along, 0 on the
others) and runs :func:`teleop_mj.analysis.daly.analyze`, with the force-estimate filter
of the slave observer for the filter-inclusive margin, plus the gain checks of eqs.
39-40 and 21. With ``--engine`` the margin is also searched in the engine
(:mod:`teleop_mj.analysis.engine_margin`) and compared with the filter-inclusive one.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from teleop_mj.analysis import daly
from teleop_mj.config import Scenario


def _tip_lever(sc: Scenario) -> float:
    """Joint-to-tip distance (m) of a one-joint arm, read from the scene."""
    import mujoco

    from teleop_mj.config import MODELS_DIR
    from teleop_mj.plant import Plant

    spec = mujoco.MjSpec.from_file(str(MODELS_DIR / sc.arms.scene))
    return float(Plant._link_lengths(spec, 1)[0])


def linear_params(sc: Scenario) -> daly.LinearParams:
    """Per-axis (Mm, Bm, Km, Ms, Bs, Ks, Ke, Be) of a scenario.

    Wall: K_e, B_e on the task axis it acts along (x), 0 on the others. Spring
    (``environment.spring``): K_e, B_e on every axis. For a one-joint arm the task is the
    joint angle and K_e, B_e act at the tip, so the axis sees ``K_e l^2`` (N m/rad) and
    ``B_e l^2`` (N m s/rad), ``l`` the joint-to-tip distance (0.3 m for models/arm1.xml).
    """
    n = sc.n
    wall = sc.environment.wall
    spring = sc.environment.spring
    ke = [0.0] * n
    be = [0.0] * n
    if spring.enabled:
        ke = [spring.K_e] * n
        be = [spring.B_e] * n
    elif wall.enabled:
        ke[0] = wall.K_e
        be[0] = wall.B_e
    if n == 1 and (spring.enabled or wall.enabled):
        lever2 = _tip_lever(sc) ** 2
        ke = [k * lever2 for k in ke]
        be = [b * lever2 for b in be]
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
    that axis is delay-independent whenever both impedances are stable.

    ``engine=True`` adds the delay margin measured in the engine (:func:`engine_report`:
    ``engine_margin_s``, ``engine_bracket_s``, ``engine_runtime_s``, ...)."""
    from teleop_mj.cli import gain_warnings

    filt = sc.slave.observer.filter
    fspec = {"order": filt.order, "cutoff_hz": filt.cutoff_hz}
    rep = daly.analyze(linear_params(sc), fspec)
    rep["scenario"] = sc.name
    rep["gain_warnings"] = gain_warnings(sc)
    if engine:
        rep.update(engine_report(sc))
    return json_ready(rep)


def engine_report(sc: Scenario, **kwargs: Any) -> dict[str, Any]:
    """The engine part of the report (:func:`teleop_mj.analysis.engine_margin.engine_margin`,
    ``kwargs`` passed on), compared with the filter-inclusive prediction of the set-up it
    runs (the scenario with the spring environment, :func:`engine_scenario`; for a
    scenario with a wall that is a spring of the wall's K_e, B_e on every axis, so the
    prediction can differ from ``delay_margin_with_filters_s``).

    Keys: ``engine_prediction_s`` (that prediction, ``None`` when delay-independent),
    ``engine_margin_s`` (``None`` when no instability was found), ``engine_bracket_s``,
    ``engine_margin_ratio`` (engine / prediction), ``engine_runtime_s`` (wall time, s) and
    ``engine`` (the whole search: runs, timing, excitation).
    """
    from teleop_mj.analysis.engine_margin import engine_margin, engine_scenario

    esc = engine_scenario(sc)
    filt = esc.slave.observer.filter
    fspec = {"order": filt.order, "cutoff_hz": filt.cutoff_hz}
    pred = daly.delay_margin_with_filters(linear_params(esc), fspec)
    finite = math.isfinite(pred) and pred > 0.0
    em = engine_margin(sc, pred if finite else None, **kwargs)
    margin = em["engine_margin_s"]
    return {
        "engine_environment": {
            "spring": esc.environment.spring.model_dump(mode="json"),
            "converted_from_wall": esc is not sc,
        },
        "engine_prediction_s": pred if finite else None,
        "engine_margin_s": margin,
        "engine_bracket_s": em["bracket_s"],
        "engine_margin_ratio": margin / pred if (finite and margin is not None) else None,
        "engine_runtime_s": em["runtime_s"],
        "engine": em,
    }
