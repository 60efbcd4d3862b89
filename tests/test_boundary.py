"""Positions only across the boundary: estimators and controllers never see engine state.

* The estimator/controller modules import nothing from MuJoCo or the plant wrapper.
* Their functions take no MuJoCo object and no argument named like a velocity or force
  reading from the engine.
* Behaviour: corrupting every engine quantity except joint positions between ticks leaves
  the estimates unchanged (they can only depend on q and their own state).
"""

from __future__ import annotations

import ast
import inspect

import numpy as np

from teleop_mj import channel, controllers, dynamics, filters, loop, observer
from teleop_mj import plant as plant_mod
from teleop_mj.config import PROJECT_ROOT, load_scenario

ESTIMATION_MODULES = [observer, controllers, dynamics, channel, filters]
FORBIDDEN_IMPORTS = {"mujoco", "teleop_mj.plant", "teleop_mj.loop"}
FORBIDDEN_ARGS = {"d", "data", "mjdata", "qvel", "sensordata", "m", "model_mj", "contact"}


def _imports(mod) -> set[str]:
    tree = ast.parse(inspect.getsource(mod))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_estimators_do_not_import_the_engine() -> None:
    for mod in ESTIMATION_MODULES:
        bad = {
            n
            for n in _imports(mod)
            if any(n == f or n.startswith(f + ".") for f in FORBIDDEN_IMPORTS)
        }
        assert not bad, f"{mod.__name__} imports {bad}"


def test_estimator_signatures_take_positions_only() -> None:
    for mod in ESTIMATION_MODULES:
        for name, fn in vars(mod).items():
            py = getattr(fn, "py_func", fn)
            if not inspect.isfunction(py) or py.__module__ != mod.__name__:
                continue
            params = set(inspect.signature(py).parameters)
            assert not params & FORBIDDEN_ARGS, (
                f"{mod.__name__}.{name} takes {params & FORBIDDEN_ARGS}"
            )


def test_estimates_depend_on_positions_only() -> None:
    sc = load_scenario(
        PROJECT_ROOT / "scenarios/daly2013_contact.yaml",
        ["duration=0.02", "environment.wall.x=0.0"],
    )
    a, b = loop.build(sc), loop.build(sc)
    rng = np.random.default_rng(0)
    for k in range(1, a.ticks):
        loop.advance(a, k)
        loop.advance(b, k)
        # between ticks, scramble everything in b's engine data that is not a position
        # and is recomputed by the engine anyway (sensors, contacts, accelerations)
        d = b.plant.data
        d.sensordata[:] = rng.normal(size=d.sensordata.shape) * 1e3
        d.qacc[:] = rng.normal(size=d.qacc.shape)
        d.qfrc_constraint[:] = rng.normal(size=d.qfrc_constraint.shape)
    for key in ("x_master_hat", "x_slave_hat", "v_slave_hat", "f_env_hat", "tau_slave"):
        sl = a.cols[key]
        assert np.array_equal(a.trace[: a.ticks - 1, sl], b.trace[: b.ticks - 1, sl]), key


def test_loop_hands_sites_joint_positions() -> None:
    src = inspect.getsource(loop.run_ticks.py_func)
    # the only engine arrays the controller calls receive are the q_m / q_s copies
    for call in ("master_control(", "slave_control("):
        line = next(ln for ln in src.splitlines() if call in ln)
        assert "qpos" not in line and "sens" not in line and "q_" in line
    assert "qvel" not in src
    assert plant_mod.IDX_QVEL_M  # velocities exist in the plant, for ground truth only
