"""The MuJoCo plant of the Lichiardopol et al. scheme: two 1-DOF carts, the only holder of state.

:class:`SliderPlant` compiles ``models/scene_lichiardopol.xml`` for a scenario (payload masses,
time step, integrator, damper gain ``-K0``), owns ``MjModel``/``MjData`` and exposes to the loop

* the measured joint positions ``x_M, x_S`` (m, ``qpos``): all the controller may read;
* the actuator inputs: the two motors (N), the slave's phase-1 damper switch (ctrl 0/1), the
  operator force on the master and the external force on the slave (N, along +x);
* ground truth for the trace (positions, velocities, applied forces, sim time) from sensors,
  never handed to the controller.

Position 0 of each cart is its base frame (the master's at world ``(0, 0.3, 0)``, the slave's
at ``(0, -0.3, 0)``); positions, velocities and forces are along world +x.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from teleop_mj.config import MODELS_DIR
from teleop_mj.plant import engine_warnings
from teleop_mj.schemes.lichiardopol_config import CART_MASS_KG, LichiardopolScenario

# Layout of the integer index vector the compiled loop reads (addresses into MjData arrays).
IDX_QPOS_M = 0  # qpos address of the master joint
IDX_QPOS_S = 1
IDX_CTRL_M = 2  # actuator index: master motor
IDX_CTRL_S = 3  # slave motor
IDX_CTRL_D = 4  # slave damper (phase 1 switch)
IDX_CTRL_H = 5  # operator force on the master
IDX_CTRL_E = 6  # external force on the slave
IDX_S_TIME = 7  # sensordata addresses
IDX_S_XM = 8
IDX_S_XS = 9
IDX_S_VM = 10
IDX_S_VS = 11
IDX_S_FH = 12  # applied operator force
IDX_S_FE = 13  # applied external force
IDX_S_UM = 14  # master motor force
IDX_S_US = 15  # slave motor force
IDX_SIZE = 16

_INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
}


@dataclass
class SliderPlant:
    """Compiled scene + state. Build with :meth:`from_scenario`."""

    model: mujoco.MjModel
    data: mujoco.MjData
    idx: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_scenario(cls, sc: LichiardopolScenario) -> SliderPlant:
        spec = mujoco.MjSpec.from_file(str(MODELS_DIR / sc.scene))
        spec.option.timestep = sc.physics.timestep
        spec.option.integrator = _INTEGRATORS[sc.physics.integrator]
        for prefix, mass in (("master/", sc.master_mass), ("slave/", sc.plant.mass)):
            payload = spec.body(prefix + "payload")
            payload.mass = mass - CART_MASS_KG
            payload.ipos = [0.0, 0.0, 0.0]
            payload.inertia = [1e-9, 1e-9, 1e-9]
            payload.explicitinertial = True
        bases = {
            name: np.array(spec.frame(f"{name}_base").pos, dtype=float)
            for name in ("master", "slave")
        }
        model = spec.compile()
        data = mujoco.MjData(model)
        damper = model.actuator("damper").id
        model.actuator_gainprm[damper, :3] = [0.0, 0.0, -sc.control.K0]

        idx = np.zeros(IDX_SIZE, dtype=np.int64)
        idx[IDX_QPOS_M] = model.jnt_qposadr[model.joint("master/x").id]
        idx[IDX_QPOS_S] = model.jnt_qposadr[model.joint("slave/x").id]
        for k, name in (
            (IDX_CTRL_M, "master/motor"),
            (IDX_CTRL_S, "slave/motor"),
            (IDX_CTRL_D, "damper"),
            (IDX_CTRL_H, "human"),
            (IDX_CTRL_E, "disturbance"),
        ):
            idx[k] = model.actuator(name).id
        for k, name in (
            (IDX_S_TIME, "time"),
            (IDX_S_XM, "master_pos"),
            (IDX_S_XS, "slave_pos"),
            (IDX_S_VM, "master_vel"),
            (IDX_S_VS, "slave_vel"),
            (IDX_S_FH, "human_frc"),
            (IDX_S_FE, "disturbance_frc"),
            (IDX_S_UM, "master_motor_frc"),
            (IDX_S_US, "slave_motor_frc"),
        ):
            idx[k] = model.sensor_adr[model.sensor(name).id]

        plant = cls(model, data, idx)
        plant.reset()
        rail = float(model.geom("master_rail").size[1])
        plant.meta = {
            "arms": {
                name: {
                    "kind": "prismatic",
                    "base_world": bases[name].tolist(),
                    "axis_world": [1.0, 0.0, 0.0],
                    "task_origin": [0.0],
                    "link_lengths": [rail],
                    "mass_kg": float(model.body_subtreemass[model.body(f"{name}/cart").id]),
                }
                for name in ("master", "slave")
            },
            "wall": None,
        }
        return plant

    def reset(self) -> None:
        """Both carts at rest at position 0, all inputs off; kinematics evaluated."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)

    # --- the positions-only interface -------------------------------------------------

    def measure(self) -> tuple[float, float]:
        """Measured cart positions ``(x_M, x_S)`` (m): all the controller may see."""
        q = self.data.qpos
        return float(q[self.idx[IDX_QPOS_M]]), float(q[self.idx[IDX_QPOS_S]])

    @property
    def pointers(self) -> tuple[int, int]:
        """Raw MjModel/MjData addresses for the compiled loop's mj_step1/mj_step2 calls."""
        return self.model._address, self.data._address

    def warnings(self) -> list[str]:
        """Engine warnings raised so far (instability, bad accelerations, ...)."""
        return engine_warnings(self.data)
