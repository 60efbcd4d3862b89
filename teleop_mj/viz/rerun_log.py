"""Rerun recording of a teleoperation trace: scalar plots, arm poses, forces and the wall.

The run loop creates a stream with `open_stream`, then a `RerunSink`; it calls
`RerunSink.start()` once, `RerunSink.send(trace, k0, k1)` every few thousand ticks (so a
live viewer follows the run) and `RerunSink.finish()` at the end. `log_trace` does all
three for a finished trace.

Everything is on the duration timeline ``sim_time`` (seconds of simulated time, stored by
Rerun as integer nanoseconds; ``t`` is rounded to the nearest nanosecond). Scalars are sent
at every tick, bit-exact in float64; 3-D poses are decimated to ``pose_rate_hz``.

Entity paths (``<ax>`` is each of ``meta["axis_names"]``, ``<arm>`` is master or slave,
``<j>`` is ``q1 .. q<nq>``)::

    plots/tracking/<ax>/{master, slave, master_hat_at_slave}   x_master, x_slave,
                                                               x_master_hat_at_slave
    plots/position/<arm>/<ax>/{true, hat}                      x_<arm>, x_<arm>_hat
    plots/velocity/<arm>/<ax>/{true, hat}                      v_<arm>, v_<arm>_hat
    plots/f_human/<ax>/{true, hat}                             f_human, f_human_hat
    plots/f_env/<ax>/{true, hat, hat_at_master}                f_env, f_env_hat,
                                                               f_env_hat_at_master
    plots/error/position/<arm>/<ax>                            x_<arm>_hat - x_<arm>
    plots/error/velocity/<arm>/<ax>                            v_<arm>_hat - v_<arm>
    plots/error/f_human/<ax>                                   f_human_hat - f_human
    plots/error/f_env/<ax>                                     f_env_hat - f_env
    plots/contact/in_contact                                   in_contact (0.0 / 1.0)
    plots/torque/<arm>/<j>                                     tau_<arm>[:, j]
    plots/joint/<arm>/<j>                                      q_<arm>[:, j]

    world                        view coordinates (right-handed, z up)
    world/wall                   Boxes3D (static)
    world/<arm>/rail             LineStrips3D (static, prismatic arms only)
    world/<arm>/links            LineStrips3D base .. end effector (planar revolute arms)
    world/<arm>/cart             Boxes3D (prismatic arms)
    world/<arm>/joints           Points3D base and joint positions (planar revolute arms)
    world/<arm>/end_effector     Points3D true end effector
    world/<arm>/end_effector_hat Points3D estimated end effector
    world/master/f_human         Arrows3D at the master end effector (and f_human_hat)
    world/slave/f_env            Arrows3D at the slave end effector (and f_env_hat)

Each time-series view of the default blueprint has one (signal, axis) node as its origin,
so an estimate is always drawn over its ground truth.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

TIMELINE = "sim_time"
ARMS = ("master", "slave")
ARM_KINDS = ("planar_revolute", "revolute", "prismatic")

# RGB colours: ground truth of each arm, estimates, and channel outputs.
_ARM_COLOR = {"master": (31, 119, 180), "slave": (255, 127, 14)}
_HAT_COLOR = (214, 39, 40)
_DELAYED_COLOR = (44, 160, 44)
_WALL_COLOR = (140, 140, 140, 160)
_AXIS_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (148, 103, 189))
_CART_HALF_SIZE = (0.08, 0.06, 0.04)  # m, drawing size of a prismatic cart


def open_stream(
    app_id: str, save: str | None, spawn: bool, connect: str | None
) -> rr.RecordingStream:
    """Create an explicit recording stream (never the global one) with the requested sinks.

    ``save`` writes an .rrd file, ``spawn`` starts a local viewer and streams to it, and
    ``connect`` streams to a viewer at a gRPC URL (``""`` means Rerun's default URL). Sinks
    combine; at least one must be requested.
    """
    stream = rr.RecordingStream(app_id)
    sinks: list[Any] = []
    if save:
        sinks.append(rr.FileSink(save))
    if spawn:
        rr.spawn(connect=False)  # the spawned viewer listens on the default URL
    if spawn or connect == "":
        sinks.append(rr.GrpcSink())
    if connect:
        sinks.append(rr.GrpcSink(connect))
    if not sinks:
        raise ValueError("open_stream: give at least one of save, spawn or connect")
    stream.set_sinks(*sinks)
    return stream


@dataclass(frozen=True)
class _Series:
    """One scalar entity: ``trace[key][:, col]``, minus ``trace[minus][:, col]`` if given."""

    path: str
    name: str
    color: tuple[int, int, int]
    key: str
    col: int | None = None
    minus: str | None = None

    def values(self, trace: Mapping[str, np.ndarray], k0: int, k1: int) -> np.ndarray:
        """The float64 samples [k0, k1) of this series."""
        a = trace[self.key]
        v = a[k0:k1] if self.col is None else a[k0:k1, self.col]
        if self.minus is not None:
            b = trace[self.minus]
            v = v - (b[k0:k1] if self.col is None else b[k0:k1, self.col])
        return np.ascontiguousarray(v, dtype=np.float64)

    def keys(self) -> tuple[str, ...]:
        """Trace keys this series reads."""
        return (self.key,) if self.minus is None else (self.key, self.minus)


def scalar_series(meta: Mapping[str, Any]) -> list[_Series]:
    """Every scalar entity the sink records for a trace with this meta, in send order."""
    axes = list(meta["axis_names"])
    nq = int(meta["nq"])
    out: list[_Series] = []
    for i, ax in enumerate(axes):
        out += [
            _Series(
                f"plots/tracking/{ax}/master", f"master {ax}", _ARM_COLOR["master"], "x_master", i
            ),
            _Series(f"plots/tracking/{ax}/slave", f"slave {ax}", _ARM_COLOR["slave"], "x_slave", i),
            _Series(
                f"plots/tracking/{ax}/master_hat_at_slave",
                f"master {ax} at slave",
                _DELAYED_COLOR,
                "x_master_hat_at_slave",
                i,
            ),
        ]
        for arm in ARMS:
            c = _ARM_COLOR[arm]
            for sig, sym in (("position", "x"), ("velocity", "v")):
                base = f"plots/{sig}/{arm}/{ax}"
                out += [
                    _Series(f"{base}/true", f"{sym}_{arm} {ax}", c, f"{sym}_{arm}", i),
                    _Series(
                        f"{base}/hat", f"{sym}_{arm}_hat {ax}", _HAT_COLOR, f"{sym}_{arm}_hat", i
                    ),
                ]
        out += [
            _Series(
                f"plots/f_human/{ax}/true", f"f_human {ax}", _ARM_COLOR["master"], "f_human", i
            ),
            _Series(f"plots/f_human/{ax}/hat", f"f_human_hat {ax}", _HAT_COLOR, "f_human_hat", i),
            _Series(f"plots/f_env/{ax}/true", f"f_env {ax}", _ARM_COLOR["slave"], "f_env", i),
            _Series(f"plots/f_env/{ax}/hat", f"f_env_hat {ax}", _HAT_COLOR, "f_env_hat", i),
            _Series(
                f"plots/f_env/{ax}/hat_at_master",
                f"f_env_hat {ax} at master",
                _DELAYED_COLOR,
                "f_env_hat_at_master",
                i,
            ),
        ]
        for arm in ARMS:
            c = _ARM_COLOR[arm]
            out += [
                _Series(
                    f"plots/error/position/{arm}/{ax}",
                    f"x_{arm} error {ax}",
                    c,
                    f"x_{arm}_hat",
                    i,
                    f"x_{arm}",
                ),
                _Series(
                    f"plots/error/velocity/{arm}/{ax}",
                    f"v_{arm} error {ax}",
                    c,
                    f"v_{arm}_hat",
                    i,
                    f"v_{arm}",
                ),
            ]
        out += [
            _Series(
                f"plots/error/f_human/{ax}",
                f"f_human error {ax}",
                _ARM_COLOR["master"],
                "f_human_hat",
                i,
                "f_human",
            ),
            _Series(
                f"plots/error/f_env/{ax}",
                f"f_env error {ax}",
                _ARM_COLOR["slave"],
                "f_env_hat",
                i,
                "f_env",
            ),
        ]
    out.append(_Series("plots/contact/in_contact", "in contact", (0, 0, 0), "in_contact"))
    for arm in ARMS:
        for j in range(nq):
            c = _AXIS_COLORS[j % len(_AXIS_COLORS)]
            out += [
                _Series(f"plots/torque/{arm}/q{j + 1}", f"tau_{arm} q{j + 1}", c, f"tau_{arm}", j),
                _Series(f"plots/joint/{arm}/q{j + 1}", f"q_{arm} q{j + 1}", c, f"q_{arm}", j),
            ]
    return out


def _arm_kind(arm: Mapping[str, Any]) -> str:
    kind = str(arm.get("kind", ""))
    if kind not in ARM_KINDS:
        raise ValueError(f"unknown arm kind {kind!r}; valid kinds: {', '.join(ARM_KINDS)}")
    return kind


def arm_points(arm: Mapping[str, Any], q: np.ndarray) -> np.ndarray:
    """World positions (M, P, 3) of base, joints and end effector for joint positions (M, nq).

    Planar revolute chain in the base x-y plane (base frame = world orientation); a
    prismatic arm is a cart on the world x axis at base + (q, 0, 0), returned as (M, 1, 3).
    """
    base = np.asarray(arm["base_world"], dtype=np.float64)
    q = np.asarray(q, dtype=np.float64).reshape(len(q), -1)
    m = q.shape[0]
    if _arm_kind(arm) == "prismatic":
        pts = np.tile(base, (m, 1, 1))
        pts[:, 0, 0] += q[:, 0]
        return pts
    lengths = list(arm["link_lengths"])
    pts = np.empty((m, len(lengths) + 1, 3))
    pts[:, 0] = base
    angle = np.zeros(m)
    for i, ln in enumerate(lengths):
        angle = angle + q[:, i]
        pts[:, i + 1, 0] = pts[:, i, 0] + ln * np.cos(angle)
        pts[:, i + 1, 1] = pts[:, i, 1] + ln * np.sin(angle)
        pts[:, i + 1, 2] = pts[:, i, 2]
    return pts


def task_vectors_world(arm: Mapping[str, Any], q: np.ndarray, f: np.ndarray, n: int) -> np.ndarray:
    """World force vectors (M, 3) for task-space forces f (M, n) on an arm at q (M, nq).

    n = 2: (fx, fy, 0). Prismatic: (f, 0, 0). 1-DOF revolute: f is a joint torque, drawn as
    the tip force tau / l tangent to the tip circle.
    """
    f = np.asarray(f, dtype=np.float64).reshape(len(f), -1)
    out = np.zeros((f.shape[0], 3))
    if _arm_kind(arm) == "prismatic":
        out[:, 0] = f[:, 0]
    elif n >= 2:
        out[:, :2] = f[:, :2]
    else:
        qa = np.asarray(q, dtype=np.float64).reshape(len(q), -1)[:, 0]
        mag = f[:, 0] / float(arm["link_lengths"][0])
        out[:, 0] = -mag * np.sin(qa)
        out[:, 1] = mag * np.cos(qa)
    return out


def _wall_box(wall: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half size of the wall box (world-axis aligned).

    ``point_world`` lies on the contact face whose outward normal is ``normal_world``; the
    box extends behind that face by its half size along the normal.
    """
    p = np.asarray(wall["point_world"], dtype=np.float64)
    nrm = np.asarray(wall["normal_world"], dtype=np.float64)
    nrm = nrm / np.linalg.norm(nrm)
    half = np.asarray(wall["half_size"], dtype=np.float64)
    return p - nrm * float(np.abs(nrm) @ half), half


def _send_or_log(
    stream: rr.RecordingStream,
    path: str,
    archetype: type,
    times_ns: np.ndarray,
    fields: Mapping[str, Any],
    lengths: Sequence[int] | None = None,
) -> None:
    """Send one archetype's columns; per-frame ``log`` if it has no ``columns``."""
    if hasattr(archetype, "columns"):
        cols = archetype.columns(**fields)
        if lengths is not None:
            cols = cols.partition(lengths)
        stream.send_columns(
            path, indexes=[rr.TimeColumn(TIMELINE, duration=times_ns)], columns=cols
        )
        return
    offsets = np.concatenate([[0], np.cumsum(lengths)]) if lengths is not None else None
    for r, tn in enumerate(times_ns):
        stream.set_time(TIMELINE, duration=tn)
        if offsets is None:
            row = {k: v[r : r + 1] for k, v in fields.items()}
        else:
            row = {k: v[offsets[r] : offsets[r + 1]] for k, v in fields.items()}
        stream.log(path, archetype(**row))


def _to_ns(t: np.ndarray) -> np.ndarray:
    """Seconds -> timedelta64[ns], rounded to the nearest nanosecond."""
    return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64).view("m8[ns]")


class RerunSink:
    """Streams a growing trace into a recording stream, chunk by chunk.

    ``meta`` is the trace's meta dict (see the trace format). ``pose_rate_hz`` caps the
    sim-time rate of 3-D poses (ticks with ``k % stride == 0``, so chunking does not change
    which ticks are drawn); ``force_scale`` is the arrow length per newton (m/N).
    """

    def __init__(
        self,
        stream: rr.RecordingStream,
        meta: Mapping[str, Any],
        *,
        pose_rate_hz: float = 60.0,
        force_scale: float = 0.05,
    ) -> None:
        self.stream = stream
        self.meta = dict(meta)
        self.n = int(meta["n"])
        self.nq = int(meta["nq"])
        self.axis_names = list(meta["axis_names"])
        self.arms = {a: dict(meta["arms"][a]) for a in ARMS}
        for arm in self.arms.values():
            _arm_kind(arm)
        period = float(meta.get("control_period") or meta["dt"])
        if pose_rate_hz <= 0:
            raise ValueError(f"pose_rate_hz must be positive, got {pose_rate_hz}")
        self.pose_stride = max(1, math.ceil(1.0 / (pose_rate_hz * period) - 1e-9))
        self.force_scale = float(force_scale)
        self.series = scalar_series(meta)
        self._sent_until = 0

    # -- static content -------------------------------------------------------------

    def blueprint(self) -> rrb.Blueprint:
        """Default layout: the 3-D scene on the left, tabs of time series on the right."""
        axes = self.axis_names
        pu = self.meta.get("position_unit", "")
        fu = self.meta.get("force_unit", "")

        def ts(origin: str, name: str) -> rrb.TimeSeriesView:
            return rrb.TimeSeriesView(
                origin=origin, name=name, plot_legend=rrb.PlotLegend(visible=True)
            )

        n_ax = len(axes)
        overview = rrb.Grid(
            *[ts(f"plots/tracking/{ax}", f"tracking {ax} [{pu}]") for ax in axes],
            *[ts(f"plots/f_human/{ax}", f"f_human {ax} [{fu}]") for ax in axes],
            *[ts(f"plots/f_env/{ax}", f"f_env {ax} [{fu}]") for ax in axes],
            grid_columns=n_ax,
            name="Tracking & forces",
        )
        estimates = rrb.Grid(
            *[
                ts(f"plots/{sig}/{arm}/{ax}", f"{sym}_{arm} {ax} [{unit}]")
                for sig, sym, unit in (("position", "x", pu), ("velocity", "v", f"{pu}/s"))
                for arm in ARMS
                for ax in axes
            ],
            grid_columns=n_ax * 2,
            name="Observers",
        )
        errors = rrb.Grid(
            *[
                ts(f"plots/error/position/{arm}/{ax}", f"x_{arm} error {ax} [{pu}]")
                for arm in ARMS
                for ax in axes
            ],
            *[
                ts(f"plots/error/velocity/{arm}/{ax}", f"v_{arm} error {ax} [{pu}/s]")
                for arm in ARMS
                for ax in axes
            ],
            *[
                ts(f"plots/error/{f}/{ax}", f"{f} error {ax} [{fu}]")
                for f in ("f_human", "f_env")
                for ax in axes
            ],
            grid_columns=n_ax * 2,
            name="Estimation errors",
        )
        joints = rrb.Grid(
            *[ts(f"plots/torque/{arm}", f"tau_{arm} [N m]") for arm in ARMS],
            *[ts(f"plots/joint/{arm}", f"q_{arm} [rad]") for arm in ARMS],
            ts("plots/contact", "in contact"),
            grid_columns=2,
            name="Joints & contact",
        )
        bases = np.array([self.arms[a]["base_world"] for a in ARMS], dtype=np.float64)
        reach = max(sum(self.arms[a].get("link_lengths", [1.0])) for a in ARMS)
        center = bases.mean(axis=0)
        span = float(np.ptp(bases[:, 0])) + 2.0 * reach
        eye = rrb.EyeControls3D(
            position=center + np.array([0.0, -0.6 * span, 0.9 * span]),
            look_target=center,
            eye_up=(0.0, 0.0, 1.0),
        )
        scene = rrb.Spatial3DView(origin="world", name="Arms", eye_controls=eye)
        right = rrb.Tabs(overview, estimates, errors, joints, active_tab=0)
        return rrb.Blueprint(
            rrb.Horizontal(scene, right, column_shares=[2, 3]), collapse_panels=False
        )

    def start(self) -> None:
        """Log static styling, the wall and the arm colours, and send the default blueprint."""
        s = self.stream
        s.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for ser in self.series:
            s.log(
                ser.path, rr.SeriesLines(names=ser.name, colors=ser.color, widths=1.5), static=True
            )
        wall = self.meta.get("wall")
        if wall:
            center, half = _wall_box(wall)
            s.log(
                "world/wall",
                rr.Boxes3D(
                    centers=[center], half_sizes=[half], colors=[_WALL_COLOR], fill_mode="solid"
                ),
                static=True,
            )
        for name, arm in self.arms.items():
            c = _ARM_COLOR[name]
            root = f"world/{name}"
            if _arm_kind(arm) == "prismatic":
                base = np.asarray(arm["base_world"], dtype=np.float64)
                reach = float(sum(arm.get("link_lengths", [1.0])))
                rail = [base - [reach, 0, 0], base + [reach, 0, 0]]
                s.log(
                    f"{root}/rail",
                    rr.LineStrips3D([rail], colors=[(90, 90, 90)], radii=0.005),
                    static=True,
                )
                s.log(
                    f"{root}/cart",
                    rr.Boxes3D.from_fields(
                        half_sizes=[_CART_HALF_SIZE], colors=[c], fill_mode="solid"
                    ),
                    static=True,
                )
            else:
                s.log(
                    f"{root}/links",
                    rr.LineStrips3D.from_fields(colors=[c], radii=0.02),
                    static=True,
                )
                s.log(
                    f"{root}/joints", rr.Points3D.from_fields(colors=[c], radii=0.035), static=True
                )
            s.log(
                f"{root}/end_effector", rr.Points3D.from_fields(colors=[c], radii=0.04), static=True
            )
            s.log(
                f"{root}/end_effector_hat",
                rr.Points3D.from_fields(colors=[_HAT_COLOR], radii=0.025),
                static=True,
            )
        for path, color in (
            ("world/master/f_human", _ARM_COLOR["master"]),
            ("world/master/f_human_hat", _HAT_COLOR),
            ("world/slave/f_env", _ARM_COLOR["slave"]),
            ("world/slave/f_env_hat", _HAT_COLOR),
        ):
            s.log(path, rr.Arrows3D.from_fields(colors=[color], radii=0.01), static=True)
        s.send_blueprint(self.blueprint())

    # -- data ---------------------------------------------------------------------------

    def send(self, trace: Mapping[str, np.ndarray], k0: int, k1: int) -> None:
        """Send samples [k0, k1) of every trace signal (columnar, on ``sim_time``).

        Scalars go out at every tick; poses and force arrows at ticks divisible by the pose
        stride. Chunks must not overlap earlier ones (no sample is recorded twice); keys
        missing from the trace are skipped.
        """
        if not 0 <= k0 <= k1 <= len(trace["t"]):
            raise ValueError(f"bad sample range [{k0}, {k1}) for {len(trace['t'])} ticks")
        if k0 < self._sent_until:
            raise ValueError(
                f"samples [{k0}, {k1}) overlap samples already sent (up to {self._sent_until})"
            )
        if k1 == k0:
            return
        s = self.stream
        times = rr.TimeColumn(TIMELINE, duration=_to_ns(trace["t"][k0:k1]))
        for ser in self.series:
            if all(key in trace for key in ser.keys()):
                s.send_columns(
                    ser.path,
                    indexes=[times],
                    columns=rr.Scalars.columns(scalars=ser.values(trace, k0, k1)),
                )
        first = k0 + (-k0) % self.pose_stride
        idx = np.arange(first, k1, self.pose_stride)
        if len(idx):
            self._send_poses(trace, idx)
        self._sent_until = k1

    def _send_poses(self, trace: Mapping[str, np.ndarray], idx: np.ndarray) -> None:
        """Arm poses, end effectors and force arrows at the ticks idx."""
        s = self.stream
        tn = _to_ns(trace["t"][idx])
        m = len(idx)
        forces = {"master": ("f_human", "f_human_hat"), "slave": ("f_env", "f_env_hat")}
        for name, arm in self.arms.items():
            qk = f"q_{name}"
            if qk not in trace:
                continue
            q = np.asarray(trace[qk])[idx]
            pts = arm_points(arm, q)
            tip = pts[:, -1]
            root = f"world/{name}"
            if _arm_kind(arm) == "prismatic":
                _send_or_log(s, f"{root}/cart", rr.Boxes3D, tn, {"centers": tip})
            else:
                p = pts.shape[1]
                _send_or_log(s, f"{root}/links", rr.LineStrips3D, tn, {"strips": pts}, [1] * m)
                _send_or_log(
                    s,
                    f"{root}/joints",
                    rr.Points3D,
                    tn,
                    {"positions": pts[:, :-1].reshape(-1, 3)},
                    [p - 1] * m,
                )
            _send_or_log(s, f"{root}/end_effector", rr.Points3D, tn, {"positions": tip})
            xk, xh = f"x_{name}", f"x_{name}_hat"
            if xk in trace and xh in trace:
                # The estimate's offset from the true task position, applied at the true
                # configuration: exact for the task-origin convention of every arm kind.
                dx = np.asarray(trace[xh])[idx] - np.asarray(trace[xk])[idx]
                if self.n >= 2 or _arm_kind(arm) == "prismatic":
                    hat = tip.copy()
                    hat[:, : min(self.n, 2)] += dx[:, :2]
                else:
                    hat = arm_points(arm, q + dx[:, :1])[:, -1]
                _send_or_log(s, f"{root}/end_effector_hat", rr.Points3D, tn, {"positions": hat})
            for key in forces[name]:
                if key in trace:
                    vec = task_vectors_world(arm, q, np.asarray(trace[key])[idx], self.n)
                    _send_or_log(
                        s,
                        f"{root}/{key}",
                        rr.Arrows3D,
                        tn,
                        {"vectors": vec * self.force_scale, "origins": tip},
                    )

    def finish(self) -> None:
        """Flush everything sent so far and close the stream's sinks."""
        self.stream.flush()
        self.stream.disconnect()


def log_trace(
    stream: rr.RecordingStream,
    trace: Mapping[str, np.ndarray],
    meta: Mapping[str, Any],
    **sink_kwargs: Any,
) -> RerunSink:
    """Record a whole finished trace: start, send(0, N), finish."""
    sink = RerunSink(stream, meta, **sink_kwargs)
    sink.start()
    sink.send(trace, 0, len(trace["t"]))
    sink.finish()
    return sink
