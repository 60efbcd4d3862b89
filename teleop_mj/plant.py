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
IDX_CTRL_H = 8  # 2 slots: operator force actuators (one per task axis)
IDX_S_TIME = 10  # sensordata address of the clock
IDX_S_XM = 11  # master task position (planar: tip position in the base frame; one joint: angle)
IDX_S_VM = 12  # master task velocity
IDX_S_XS = 13
IDX_S_VS = 14
IDX_S_CONTACT = 15  # contact sensor: found, force (3, contact frame), normal (3); -1: none
IDX_QVEL_M = 16  # 2 slots
IDX_QVEL_S = 18
IDX_S_TIP = 20  # slave tip position in its base frame (lever arm of the contact force)
IDX_ENV = 21  # environment kind (ENV_*)
IDX_ARM = 22  # arm kind (ARM_*)
IDX_S_SPRING = 23  # 2 slots: sensordata of tendonpos, then tendonvel, per task axis (spring)
IDX_SIZE = 25

ENV_NONE = 0
ENV_WALL = 1
ENV_SPRING = 2
ARM_PLANAR2 = 0
ARM_REVOLUTE1 = 1

# far-away anchor of the environment spring's tendons: the tendon direction stays within
# (workspace / anchor distance) = 1e-3 rad of the task axis
SPRING_ANCHOR_DISTANCE = 1000.0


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


def engine_warnings(data: mujoco.MjData) -> list[str]:
    """MuJoCo's warnings raised so far in ``data`` (instability, bad accelerations, ...)."""
    out = []
    for name in dir(mujoco.mjtWarning):
        if not name.startswith("mjWARN_"):
            continue
        info = data.warning[int(getattr(mujoco.mjtWarning, name))]
        if info.number > 0:
            out.append(f"{name} (x{info.number}, info {info.lastinfo})")
    return out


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
        n = sc.n
        arm_kind = ARM_PLANAR2 if n == 2 else ARM_REVOLUTE1
        names = [j.name for j in spec.joints if j.name.startswith("master/")]
        if len(names) != n:
            raise ValueError(f"arms.q0: {n} values for an arm with {len(names)} joints")
        q0 = np.asarray(sc.arms.q0, float)
        arm_len = cls._link_lengths(spec, n)
        # task origin: the initial tip position (planar arm); the joint angle itself (one joint)
        origin = planar_fk(q0, *arm_len) if arm_kind == ARM_PLANAR2 else np.zeros(1)
        for prefix, site in (("master/", sc.master), ("slave/", sc.slave)):
            if site.plant.payload_kg > 0:
                tip = spec.body(prefix + "tip")
                tip.mass = site.plant.payload_kg
                tip.ipos = [0.0, 0.0, 0.0]
                tip.inertia = [1e-9, 1e-9, 1e-9]
                tip.explicitinertial = True
        slave_base = cls._frame_pos(spec, "slave_base")
        master_base = cls._frame_pos(spec, "master_base")
        wall = sc.environment.wall
        spring = sc.environment.spring
        if wall.enabled and spring.enabled:
            raise ValueError("environment: enable either the wall or the spring, not both")
        wall_meta = cls._place_wall(spec, sc, arm_kind, arm_len, origin, slave_base, q0)
        if not wall.enabled:
            spec.delete(spec.pair("slave_wall"))
        spring_meta = (
            cls._add_spring(spec, sc, arm_kind, arm_len, origin) if spring.enabled else None
        )
        model = spec.compile()
        data = mujoco.MjData(model)

        if wall.enabled:
            # STACK_NOTES.md: f = K_e p + B_e v needs solref = -(K_e, B_e) * A0, with A0 the
            # contacting bodies' translational invweight0 (the wall is static: 0).
            a0 = float(model.body_invweight0[model.body("slave/tip").id, 0])
            a0 += float(model.body_invweight0[model.body("wall").id, 0])
            model.pair_solref[0] = [-wall.K_e * a0, -wall.B_e * a0]

        idx = np.full(IDX_SIZE, -1, dtype=np.int64)
        for k, prefix in ((IDX_QPOS_M, "master/"), (IDX_QPOS_S, "slave/")):
            for j in range(n):
                jnt = model.joint(f"{prefix}j{j + 1}")
                idx[k + j] = model.jnt_qposadr[jnt.id]
                idx[k + IDX_QVEL_M + j] = model.jnt_dofadr[jnt.id]
        for k, prefix in ((IDX_CTRL_M, "master/"), (IDX_CTRL_S, "slave/")):
            for j in range(n):
                idx[k + j] = model.actuator(f"{prefix}j{j + 1}").id
        for j in range(n):
            idx[IDX_CTRL_H + j] = model.actuator(f"human_{j}").id
        sensors = {
            IDX_S_TIME: "time",
            IDX_S_XM: "master_x",
            IDX_S_VM: "master_v",
            IDX_S_XS: "slave_x",
            IDX_S_VS: "slave_v",
            IDX_S_TIP: "slave_tip",
            IDX_S_CONTACT: "wall_contact",
        }
        for k, name in sensors.items():
            idx[k] = model.sensor_adr[model.sensor(name).id]
        idx[IDX_ENV] = ENV_WALL if wall.enabled else (ENV_SPRING if spring.enabled else ENV_NONE)
        idx[IDX_ARM] = arm_kind
        if spring.enabled:
            idx[IDX_S_SPRING] = model.sensor_adr[model.sensor("spring_len").id]
            idx[IDX_S_SPRING + 1] = model.sensor_adr[model.sensor("spring_vel").id]
            if n == 2:
                # the loop reads axis a's length and rate at IDX_S_SPRING + 2a (+1)
                assert model.sensor_adr[model.sensor("spring_len_1").id] == idx[IDX_S_SPRING] + 2

        plant = cls(model, data, idx, origin.copy(), origin.copy())
        plant.reset(q0)
        kind = "planar_revolute" if arm_kind == ARM_PLANAR2 else "revolute"
        plant.meta = {
            "arms": {
                name: {
                    "kind": kind,
                    "base_world": base.tolist(),
                    "link_lengths": list(arm_len),
                    "task_origin": origin.tolist(),
                }
                for name, base in (("master", master_base), ("slave", slave_base))
            },
            "wall": wall_meta if wall.enabled else None,
            "spring": spring_meta,
        }
        if arm_kind == ARM_REVOLUTE1:
            plant.meta.update(axis_names=["q"], position_unit="rad", force_unit="N m")
        return plant

    @staticmethod
    def _place_wall(spec, sc, arm_kind, arm_len, origin, slave_base, q0) -> dict[str, Any]:
        """Put the wall's face where the slave tip first touches it (task coordinate wall.x)."""
        wall = sc.environment.wall
        tip_radius = float(spec.geom("slave/tip").size[0])
        wall_geom = spec.geom("wall")
        half_x = float(wall_geom.size[0])
        body = spec.body("wall")
        if arm_kind == ARM_PLANAR2:
            direction = np.array([1.0, 0.0])  # the tip approaches along +x of the task frame
            touch = origin + np.array([wall.x, 0.0])
        else:
            qc = wall.x  # contact angle (rad)
            sense = 1.0 if qc >= q0[0] else -1.0
            direction = sense * np.array([-np.sin(qc), np.cos(qc)])
            touch = arm_len[0] * np.array([np.cos(qc), np.sin(qc)])
        face = touch + tip_radius * direction  # in the slave base frame
        centre = face + half_x * direction
        body.pos = [slave_base[0] + centre[0], slave_base[1] + centre[1], 0.0]
        yaw = float(np.arctan2(direction[1], direction[0]))
        body.quat = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        return {
            "point_world": [slave_base[0] + face[0], slave_base[1] + face[1], 0.0],
            "normal_world": [-direction[0], -direction[1], 0.0],
            "half_size": [float(v) for v in wall_geom.size],
            "K_e": wall.K_e,
            "B_e": wall.B_e,
        }

    @staticmethod
    def _add_spring(spec, sc, arm_kind, arm_len, origin) -> dict[str, Any]:
        """A bilateral spring-damper on the slave tip (eq. 22 without loss of contact).

        One spatial tendon per task axis from the slave tip to an anchor
        SPRING_ANCHOR_DISTANCE away along that axis, with the tendon's linear stiffness
        K_e, damping B_e and spring length equal to the anchor distance at the rest
        position ``spring.x``: the engine applies -(K_e (x - x_c) + B_e x') along the axis.
        For a one-joint robot the single tendon lies along the tip's direction of motion
        at the rest angle.
        """
        sp = sc.environment.spring
        base = spec.frame("slave_base").pos
        axes = []
        if arm_kind == ARM_PLANAR2:
            rest = origin + np.asarray(sp.x, float)
            for i in range(2):
                e = np.zeros(2)
                e[i] = 1.0
                axes.append((rest, e))
        else:
            qc = sp.x[0]
            rest = arm_len[0] * np.array([np.cos(qc), np.sin(qc)])
            axes.append((rest, np.array([-np.sin(qc), np.cos(qc)])))
        for i, (rest, e) in enumerate(axes):
            anchor = rest - SPRING_ANCHOR_DISTANCE * e
            site = spec.worldbody.add_site(name=f"spring_anchor_{i}", size=[0.01, 0, 0])
            site.pos = [base[0] + anchor[0], base[1] + anchor[1], 0.0]
            ten = spec.add_tendon(name=f"spring_{i}")
            ten.wrap_site("slave/ee")
            ten.wrap_site(f"spring_anchor_{i}")
            ten.stiffness = [sp.K_e, 0.0, 0.0]
            ten.damping = [sp.B_e, 0.0, 0.0]
            ten.springlength = [SPRING_ANCHOR_DISTANCE, SPRING_ANCHOR_DISTANCE]
        sen = spec.add_sensor(name="spring_len", type=mujoco.mjtSensor.mjSENS_TENDONPOS)
        sen.objtype = mujoco.mjtObj.mjOBJ_TENDON
        sen.objname = "spring_0"
        sen = spec.add_sensor(name="spring_vel", type=mujoco.mjtSensor.mjSENS_TENDONVEL)
        sen.objtype = mujoco.mjtObj.mjOBJ_TENDON
        sen.objname = "spring_0"
        if len(axes) > 1:
            for nm, typ in (
                ("spring_len_1", mujoco.mjtSensor.mjSENS_TENDONPOS),
                ("spring_vel_1", mujoco.mjtSensor.mjSENS_TENDONVEL),
            ):
                sen = spec.add_sensor(name=nm, type=typ)
                sen.objtype = mujoco.mjtObj.mjOBJ_TENDON
                sen.objname = "spring_1"
        return {"rest_task": list(sp.x), "K_e": sp.K_e, "B_e": sp.B_e}

    @staticmethod
    def _frame_pos(spec: mujoco.MjSpec, name: str) -> np.ndarray:
        frame = spec.frame(name)
        return np.array(frame.pos, dtype=float)

    @staticmethod
    def _link_lengths(spec: mujoco.MjSpec, n: int) -> tuple[float, ...]:
        if n == 2:
            return float(spec.body("master/link2").pos[0]), float(spec.body("master/tip").pos[0])
        return (float(spec.body("master/tip").pos[0]),)

    def reset(self, q0: np.ndarray) -> None:
        """Both arms at rest at ``q0``; forward kinematics evaluated."""
        mujoco.mj_resetData(self.model, self.data)
        n = len(q0)
        for k in (IDX_QPOS_M, IDX_QPOS_S):
            self.data.qpos[self.idx[k : k + n]] = q0
        mujoco.mj_forward(self.model, self.data)

    # --- the positions-only interface -------------------------------------------------

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured joint positions (rad) of master and slave: all a controller may see."""
        d, n = self.data, self.n
        return (
            d.qpos[self.idx[IDX_QPOS_M : IDX_QPOS_M + n]],
            d.qpos[self.idx[IDX_QPOS_S : IDX_QPOS_S + n]],
        )

    @property
    def n(self) -> int:
        """Joints per arm (= task dimension)."""
        return 2 if self.idx[IDX_ARM] == ARM_PLANAR2 else 1

    def env_params(self, sc: Scenario) -> np.ndarray:
        """[K_e, B_e, L0, e_0 (2), e_1 (2)] of the spring environment (zeros otherwise)."""
        out = np.zeros(7)
        sp = sc.environment.spring
        if sp.enabled:
            out[0], out[1], out[2] = sp.K_e, sp.B_e, SPRING_ANCHOR_DISTANCE
            if self.n == 2:
                out[3:7] = [1.0, 0.0, 0.0, 1.0]
            else:
                qc = sp.x[0]
                out[3:5] = [-np.sin(qc), np.cos(qc)]
        return out

    @property
    def pointers(self) -> tuple[int, int]:
        """Raw MjModel/MjData addresses for the compiled loop's mj_step1/mj_step2 calls."""
        return self.model._address, self.data._address

    def warnings(self) -> list[str]:
        """Engine warnings raised so far (instability, bad accelerations, ...)."""
        return engine_warnings(self.data)
