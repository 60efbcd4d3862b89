"""The MuJoCo plant: the only holder of engine state.

:class:`Plant` compiles the scene of a scenario (arms, wall, operator actuators, ground
truth sensors), owns ``MjModel``/``MjData`` and exposes to the loop exactly:

* the measured joint positions of each arm (``qpos`` addresses) — what controllers see;
* the actuator inputs (joint torques of each arm, operator force on the master tip);
* ground truth for the trace (tip positions and velocities in each base frame, the
  wall's contact force, sim time), from sensors, never handed to an estimator.

Task frames: x, y of the arm's base frame (world-aligned), origin at the tip position of
the initial configuration ``q0``.
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass, field
from typing import Any

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import types

from teleop_mj.config import MODELS_DIR, Scenario

# Layout of the integer index vector the compiled loop reads (addresses into MjData).
IDX_QPOS_M = 0  # 2 slots: qpos addresses of master joints
IDX_QPOS_S = 2
IDX_CTRL_M = 4  # 2 slots: actuator indices of master joint motors
IDX_CTRL_S = 6
IDX_CTRL_H = 8  # 2 slots: operator force actuators (task x, y)
IDX_S_TIME = 10  # sensordata address of the clock
IDX_S_XM = 11  # master tip position (3)
IDX_S_VM = 12  # master tip velocity (3)
IDX_S_XS = 13
IDX_S_VS = 14
IDX_S_CONTACT = 15  # contact sensor: found, force (3, contact frame), normal (3)
IDX_QVEL_M = 16  # 2 slots
IDX_QVEL_S = 18
IDX_SIZE = 20


def _libmujoco_path() -> str:
    pkg = os.path.dirname(mujoco.__file__)
    libs = sorted(glob.glob(os.path.join(pkg, "libmujoco.so*")))
    libs += sorted(glob.glob(os.path.join(pkg, "libmujoco*.dylib")))
    if not libs:
        raise RuntimeError(f"libmujoco not found in {pkg}")
    return libs[0]


# The compiled loop calls MuJoCo's C API directly: the library the Python bindings use is
# loaded into the JIT's symbol table and its functions declared by name (cacheable).
llvm.load_library_permanently(_libmujoco_path())
_STEP_SIG = types.void(types.voidptr, types.voidptr)
mj_step1_c = types.ExternalFunction("mj_step1", _STEP_SIG)
mj_step2_c = types.ExternalFunction("mj_step2", _STEP_SIG)
mj_step_c = types.ExternalFunction("mj_step", _STEP_SIG)


def planar_fk(q: np.ndarray, l1: float, l2: float) -> np.ndarray:
    """Tip position of a planar two-link arm in its base frame."""
    return np.array(
        [l1 * np.cos(q[0]) + l2 * np.cos(q[0] + q[1]), l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1])]
    )


@dataclass
class Plant:
    """Compiled scene + state. Build with :meth:`from_scenario`."""

    model: mujoco.MjModel
    data: mujoco.MjData
    idx: np.ndarray
    task_origin_master: np.ndarray
    task_origin_slave: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_scenario(cls, sc: Scenario) -> Plant:
        spec = mujoco.MjSpec.from_file(str(MODELS_DIR / sc.arms.scene))
        spec.option.timestep = sc.physics.timestep
        spec.option.integrator = {
            "euler": mujoco.mjtIntegrator.mjINT_EULER,
            "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
        }[sc.physics.integrator]
        q0 = np.asarray(sc.arms.q0, float)
        arm_len = cls._link_lengths(spec)
        origin = planar_fk(q0, *arm_len)
        for prefix, site in (("master/", sc.master), ("slave/", sc.slave)):
            if site.plant.payload_kg > 0:
                tip = spec.body(prefix + "tip")
                tip.mass = site.plant.payload_kg
                tip.ipos = [0.0, 0.0, 0.0]
                tip.inertia = [1e-9, 1e-9, 1e-9]
                tip.explicitinertial = True
        wall = sc.environment.wall
        tip_radius = float(spec.geom("slave/tip").size[0])
        wall_geom = spec.geom("wall")
        half_x = float(wall_geom.size[0])
        slave_base = cls._frame_pos(spec, "slave_base")
        master_base = cls._frame_pos(spec, "master_base")
        face_x = origin[0] + wall.x + tip_radius  # wall face in the slave base frame
        spec.body("wall").pos = [slave_base[0] + face_x + half_x, slave_base[1] + origin[1], 0.0]
        if not wall.enabled:
            spec.delete(spec.pair("slave_wall"))
        model = spec.compile()
        data = mujoco.MjData(model)

        if wall.enabled:
            # STACK_NOTES.md: f = K_e p + B_e v needs solref = -(K_e, B_e) * A0, with A0 the
            # contacting bodies' translational invweight0 (the wall is static: 0).
            a0 = float(model.body_invweight0[model.body("slave/tip").id, 0])
            a0 += float(model.body_invweight0[model.body("wall").id, 0])
            model.pair_solref[0] = [-wall.K_e * a0, -wall.B_e * a0]

        idx = np.zeros(IDX_SIZE, dtype=np.int64)
        for k, prefix in ((IDX_QPOS_M, "master/"), (IDX_QPOS_S, "slave/")):
            for j in range(2):
                jnt = model.joint(f"{prefix}j{j + 1}")
                idx[k + j] = model.jnt_qposadr[jnt.id]
                idx[k + IDX_QVEL_M + j] = model.jnt_dofadr[jnt.id]
        for k, prefix in ((IDX_CTRL_M, "master/"), (IDX_CTRL_S, "slave/")):
            for j in range(2):
                idx[k + j] = model.actuator(f"{prefix}j{j + 1}").id
        idx[IDX_CTRL_H] = model.actuator("human_x").id
        idx[IDX_CTRL_H + 1] = model.actuator("human_y").id
        for k, name in (
            (IDX_S_TIME, "time"),
            (IDX_S_XM, "master_tip_pos"),
            (IDX_S_VM, "master_tip_vel"),
            (IDX_S_XS, "slave_tip_pos"),
            (IDX_S_VS, "slave_tip_vel"),
            (IDX_S_CONTACT, "wall_contact"),
        ):
            idx[k] = model.sensor_adr[model.sensor(name).id]

        plant = cls(model, data, idx, origin.copy(), origin.copy())
        plant.reset(q0)
        plant.meta = {
            "arms": {
                "master": {
                    "kind": "planar_revolute",
                    "base_world": master_base.tolist(),
                    "link_lengths": list(arm_len),
                    "task_origin": origin.tolist(),
                },
                "slave": {
                    "kind": "planar_revolute",
                    "base_world": slave_base.tolist(),
                    "link_lengths": list(arm_len),
                    "task_origin": origin.tolist(),
                },
            },
            "wall": (
                {
                    "point_world": [slave_base[0] + face_x, slave_base[1] + origin[1], 0.0],
                    "normal_world": [-1.0, 0.0, 0.0],
                    "half_size": [float(s) for s in wall_geom.size],
                    "K_e": wall.K_e,
                    "B_e": wall.B_e,
                }
                if wall.enabled
                else None
            ),
        }
        return plant

    @staticmethod
    def _frame_pos(spec: mujoco.MjSpec, name: str) -> np.ndarray:
        frame = spec.frame(name)
        return np.array(frame.pos, dtype=float)

    @staticmethod
    def _link_lengths(spec: mujoco.MjSpec) -> tuple[float, float]:
        l1 = float(spec.body("master/link2").pos[0])
        l2 = float(spec.body("master/tip").pos[0])
        return l1, l2

    def reset(self, q0: np.ndarray) -> None:
        """Both arms at rest at ``q0``; forward kinematics evaluated."""
        mujoco.mj_resetData(self.model, self.data)
        for k in (IDX_QPOS_M, IDX_QPOS_S):
            self.data.qpos[self.idx[k : k + 2]] = q0
        mujoco.mj_forward(self.model, self.data)

    # --- the positions-only interface -------------------------------------------------

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured joint positions (rad) of master and slave: all a controller may see."""
        d = self.data
        return d.qpos[self.idx[IDX_QPOS_M : IDX_QPOS_M + 2]], d.qpos[
            self.idx[IDX_QPOS_S : IDX_QPOS_S + 2]
        ]

    @property
    def pointers(self) -> tuple[int, int]:
        """Raw MjModel/MjData addresses for the compiled loop's mj_step1/mj_step2 calls."""
        return self.model._address, self.data._address

    def warnings(self) -> list[str]:
        """Engine warnings raised so far (instability, bad accelerations, ...)."""
        out = []
        for name in dir(mujoco.mjtWarning):
            if not name.startswith("mjWARN_"):
                continue
            info = self.data.warning[int(getattr(mujoco.mjtWarning, name))]
            if info.number > 0:
                out.append(f"{name} (x{info.number}, info {info.lastinfo})")
        return out
