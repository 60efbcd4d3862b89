"""Control schemes beside the Daly-Wang loop (:mod:`teleop_mj.loop`), one module per paper.

Each scheme has its own strict scenario schema (selected by the scenario's ``scheme`` key),
loader, compiled loop and runner with the ``teleop-mj run`` contract (``trace.npz``,
``metrics.json``, ``scenario.yaml``; exit 0 ok, 1 diverged):

* ``lichiardopol`` — :mod:`teleop_mj.schemes.lichiardopol`: cyclic switching between force
  estimation and PD tracking for 1-DOF robots with an unknown load (Lichiardopol, van de Wouw
  & Nijmeijer).
"""

from __future__ import annotations

from pathlib import Path

import yaml

SCHEMES: tuple[str, ...] = ("lichiardopol",)
"""Scheme names handled in this package (``daly2013`` is :mod:`teleop_mj.loop`)."""


def scheme_of(path: str | Path, overrides: list[str] | None = None) -> str:
    """The ``scheme`` key of a scenario file (``daly2013`` when absent or unreadable).

    Only peeks: validation is the scheme loader's job, so a broken file falls through to
    the default loader, which reports the error. A ``scheme=...`` override wins.
    """
    for item in overrides or []:
        key, _, value = item.partition("=")
        if key.strip() == "scheme":
            return str(yaml.safe_load(value))
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError):
        return "daly2013"
    if isinstance(raw, dict) and isinstance(raw.get("scheme"), str):
        return raw["scheme"]
    return "daly2013"
