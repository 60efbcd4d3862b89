"""Rerun recording of a teleoperation trace: scalar plots, arm poses, forces and the wall.

The run loop creates a stream with `open_stream`, then a `RerunSink`; it calls
`RerunSink.start()` once, `RerunSink.send(trace, k0, k1)` every few thousand ticks (so a
live viewer follows the run) and `RerunSink.finish()` at the end. `log_trace` does all
three for a finished trace.

Everything is on the duration timeline ``sim_time`` (seconds of simulated time, stored by
Rerun as integer nanoseconds; ``t`` is rounded to the nearest nanosecond). Scalars are sent
at every tick, bit-exact in float64; 3-D poses are decimated to ``pose_rate_hz``.

Scalar entities are grouped: one entity per plot, holding one float64 ``Scalars`` instance
per line (in the order listed; ``SeriesLines`` names and colours them). Rerun's cost is per
row of an entity, so a few multi-line entities cost much less than one entity per line.
``<ax>`` is each of ``meta["axis_names"]``, ``<arm>`` is master or slave, ``q<j>`` runs
over the joints::

    plots/tracking/<ax>            [x_master, x_slave, x_master_hat_at_slave]
    plots/position/<arm>/<ax>      [x_<arm>, x_<arm>_hat]
    plots/velocity/<arm>/<ax>      [v_<arm>, v_<arm>_hat]
    plots/f_human/<ax>             [f_human, f_human_hat]
    plots/f_env/<ax>               [f_env, f_env_hat, f_env_hat_at_master]
    plots/error/position/<ax>      [x_master_hat - x_master, x_slave_hat - x_slave]
    plots/error/velocity/<ax>      [v_master_hat - v_master, v_slave_hat - v_slave]
    plots/error/force/<ax>         [f_human_hat - f_human, f_env_hat - f_env]
    plots/torque/<arm>             [tau_<arm>[:, j] for each joint]
    plots/joint/<arm>              [q_<arm>[:, j] for each joint]
    plots/sliding                  [s_slave[:, i] for each axis]
    plots/contact                  [in_contact (0.0 / 1.0)]
    plots/other/<key>              [trace[key][:, c] for each column]: any other trace
                                   signal (e.g. a scheme's own), so none is left out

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

Each time-series view of the default blueprint shows one scalar entity, so an estimate is
always drawn over its ground truth. The blueprint goes out with the first data (or at
`finish`), once the trace's signals are known.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import sys
import threading
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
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
    app_id: str,
    save: str | None,
    spawn: bool,
    connect: str | None,
    *,
    background: bool = True,
) -> rr.RecordingStream:
    """Create an explicit recording stream (never the global one) with the requested sinks.

    ``save`` writes an .rrd file, ``spawn`` starts a local viewer and streams to it, and
    ``connect`` streams to a viewer at a gRPC URL (``""`` means Rerun's default URL). Sinks
    combine; at least one must be requested. Characters Rerun does not accept in an
    application id (``/``, ``.``, ...) become ``-``.

    With ``background`` the stream and its sinks are created on a short-lived thread of
    lowest CPU priority (`lower_thread_priority`), so the worker threads Rerun starts for
    them (batching, encoding, writing) inherit that priority and yield to a simulation
    running on the other cores.
    """
    if not (save or spawn or connect is not None):
        raise ValueError("open_stream: give at least one of save, spawn or connect")
    if spawn:
        rr.spawn(connect=False)  # the spawned viewer listens on the default URL
    if save:
        _discard_old_file(save)

    def create() -> rr.RecordingStream:
        stream = rr.RecordingStream(re.sub(r"[^A-Za-z0-9_\-]", "-", app_id))
        sinks: list[Any] = []
        if save:
            sinks.append(rr.FileSink(save))
        if spawn or connect == "":
            sinks.append(rr.GrpcSink())
        if connect:
            sinks.append(rr.GrpcSink(connect))
        stream.set_sinks(*sinks)
        return stream

    if not background:
        return create()
    with ThreadPoolExecutor(max_workers=1, initializer=lower_thread_priority) as ex:
        return ex.submit(create).result()


def _discard_old_file(path: str) -> None:
    """Move an existing file at ``path`` aside and delete it on a low-priority thread.

    Writing the new recording over the old file would truncate it, and ext4 then writes
    the whole new file out when it is closed (``auto_da_alloc``): ~0.15 s for 400 MB at the
    end of the run. Deleting a large file takes about as long, hence the thread.
    """
    if not os.path.isfile(path):
        return
    old = f"{path}.{os.getpid()}.old"
    try:
        os.replace(path, old)
    except OSError:
        return  # the sink truncates it instead

    def remove() -> None:
        lower_thread_priority()
        with contextlib.suppress(OSError):
            os.remove(old)

    threading.Thread(target=remove, name="rerun-old-rrd", daemon=False).start()


def lower_thread_priority(nice: int = 19) -> None:
    """Give the calling thread the lowest CPU priority (Linux, where nice is per thread).

    Threads it starts inherit the priority. Elsewhere nice applies to the whole process,
    so this does nothing there.
    """
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError):
        if os.getpriority(os.PRIO_PROCESS, 0) < nice:
            os.setpriority(os.PRIO_PROCESS, 0, nice)


@dataclass(frozen=True)
class _Line:
    """One line of a plot: ``trace[key][:, col]``, minus ``trace[minus][:, col]`` if given."""

    name: str
    color: tuple[int, int, int]
    key: str
    col: int | None = None
    minus: str | None = None

    def keys(self) -> tuple[str, ...]:
        """Trace keys this line reads."""
        return (self.key,) if self.minus is None else (self.key, self.minus)


@dataclass(frozen=True)
class _Series:
    """One scalar entity (one plot): a float64 instance per line at every tick."""

    path: str
    title: str
    lines: tuple[_Line, ...]

    def keys(self) -> tuple[str, ...]:
        """Trace keys this entity reads."""
        return tuple(dict.fromkeys(k for ln in self.lines for k in ln.keys()))

    def values(self, trace: Mapping[str, np.ndarray], k0: int, k1: int) -> np.ndarray:
        """The float64 samples [k0, k1) of this entity, shape (k1 - k0, number of lines)."""
        out = np.empty((k1 - k0, len(self.lines)))
        for j, ln in enumerate(self.lines):
            out[:, j] = _column(trace[ln.key], ln.col, k0, k1)
            if ln.minus is not None:
                out[:, j] -= _column(trace[ln.minus], ln.col, k0, k1)
        return out


def _column(a: np.ndarray, col: int | None, k0: int, k1: int) -> np.ndarray:
    a = np.asarray(a)
    return a[k0:k1] if col is None else a[k0:k1, col]


def scalar_series(meta: Mapping[str, Any]) -> list[_Series]:
    """Every scalar entity the sink records for a trace with this meta, in send order.

    Signals outside this layout (a scheme's own trace keys) are added by the sink as
    ``plots/other/<key>`` when it first sees them (see `other_series`).
    """
    axes = list(meta["axis_names"])
    nq = int(meta["nq"])
    pu = meta.get("position_unit", "")
    fu = meta.get("force_unit", "")
    units = {"x": pu, "v": f"{pu}/s"}
    cm, cs = _ARM_COLOR["master"], _ARM_COLOR["slave"]
    out: list[_Series] = []
    for i, ax in enumerate(axes):
        out.append(
            _Series(
                f"plots/tracking/{ax}",
                f"tracking {ax} [{pu}]",
                (
                    _Line(f"x_master {ax}", cm, "x_master", i),
                    _Line(f"x_slave {ax}", cs, "x_slave", i),
                    _Line(
                        f"x_master_hat {ax} at slave", _DELAYED_COLOR, "x_master_hat_at_slave", i
                    ),
                ),
            )
        )
        for sig, sym in (("position", "x"), ("velocity", "v")):
            for arm in ARMS:
                key = f"{sym}_{arm}"
                out.append(
                    _Series(
                        f"plots/{sig}/{arm}/{ax}",
                        f"{key} {ax} [{units[sym]}]",
                        (
                            _Line(f"{key} {ax}", _ARM_COLOR[arm], key, i),
                            _Line(f"{key}_hat {ax}", _HAT_COLOR, f"{key}_hat", i),
                        ),
                    )
                )
        out += [
            _Series(
                f"plots/f_human/{ax}",
                f"f_human {ax} [{fu}]",
                (
                    _Line(f"f_human {ax}", cm, "f_human", i),
                    _Line(f"f_human_hat {ax}", _HAT_COLOR, "f_human_hat", i),
                ),
            ),
            _Series(
                f"plots/f_env/{ax}",
                f"f_env {ax} [{fu}]",
                (
                    _Line(f"f_env {ax}", cs, "f_env", i),
                    _Line(f"f_env_hat {ax}", _HAT_COLOR, "f_env_hat", i),
                    _Line(f"f_env_hat {ax} at master", _DELAYED_COLOR, "f_env_hat_at_master", i),
                ),
            ),
        ]
        for sig, sym in (("position", "x"), ("velocity", "v")):
            out.append(
                _Series(
                    f"plots/error/{sig}/{ax}",
                    f"{sym} error {ax} [{units[sym]}]",
                    tuple(
                        _Line(
                            f"{sym}_{a} error {ax}",
                            _ARM_COLOR[a],
                            f"{sym}_{a}_hat",
                            i,
                            f"{sym}_{a}",
                        )
                        for a in ARMS
                    ),
                )
            )
        out.append(
            _Series(
                f"plots/error/force/{ax}",
                f"force error {ax} [{fu}]",
                (
                    _Line(f"f_human error {ax}", cm, "f_human_hat", i, "f_human"),
                    _Line(f"f_env error {ax}", cs, "f_env_hat", i, "f_env"),
                ),
            )
        )
    for arm in ARMS:
        for sig, sym in (("torque", "tau"), ("joint", "q")):
            out.append(
                _Series(
                    f"plots/{sig}/{arm}",
                    f"{sym}_{arm} [{_joint_unit(meta, arm, sym)}]",
                    tuple(
                        _Line(
                            f"{sym}_{arm} q{j + 1}",
                            _AXIS_COLORS[j % len(_AXIS_COLORS)],
                            f"{sym}_{arm}",
                            j,
                        )
                        for j in range(nq)
                    ),
                )
            )
    out.append(
        _Series(
            "plots/sliding",
            f"s_slave [{pu}/s]",
            tuple(
                _Line(f"s_slave {ax}", _AXIS_COLORS[i % len(_AXIS_COLORS)], "s_slave", i)
                for i, ax in enumerate(axes)
            ),
        )
    )
    out.append(
        _Series("plots/contact", "in contact", (_Line("in contact", (0, 0, 0), "in_contact"),))
    )
    return out


def _joint_unit(meta: Mapping[str, Any], arm: str, sym: str) -> str:
    prismatic = meta.get("arms", {}).get(arm, {}).get("kind") == "prismatic"
    if sym == "tau":
        return "N" if prismatic else "N m"
    return "m" if prismatic else "rad"


def other_series(
    trace: Mapping[str, np.ndarray], known: Sequence[_Series], skip: Sequence[str] = ("t", "meta")
) -> list[_Series]:
    """``plots/other/<key>`` entities for the per-tick trace signals the layout leaves out."""
    covered = {k for s in known for k in s.keys()} | set(skip)
    n = len(trace["t"])
    out: list[_Series] = []
    for key, a in trace.items():
        a = np.asarray(a)
        if key in covered or a.ndim not in (1, 2) or len(a) != n or a.dtype.kind not in "biuf":
            continue
        if a.ndim == 1:
            lines: tuple[_Line, ...] = (_Line(key, _AXIS_COLORS[0], key),)
        else:
            lines = tuple(
                _Line(f"{key}[{c}]", _AXIS_COLORS[c % len(_AXIS_COLORS)], key, c)
                for c in range(a.shape[1])
            )
        out.append(_Series(f"plots/other/{key}", key, lines))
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


@dataclass(frozen=True)
class _ArrowBatch:
    """A ready arrow array as a component batch (``as_arrow_array`` is all Rerun reads)."""

    array: pa.Array

    def as_arrow_array(self) -> pa.Array:
        return self.array


def _to_ns(t: np.ndarray) -> np.ndarray:
    """Seconds -> timedelta64[ns], rounded to the nearest nanosecond."""
    return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64).view("m8[ns]")


class RerunSink:
    """Streams a growing trace into a recording stream, chunk by chunk.

    ``meta`` is the trace's meta dict (see the trace format). ``pose_rate_hz`` caps the
    sim-time rate of 3-D poses (ticks with ``k % stride == 0``, so chunking does not change
    which ticks are drawn); ``force_scale`` is the arrow length per newton (m/N).

    The scalar layout is fixed by the keys of the first trace given to `send`: lines whose
    keys are missing are left out, and every other per-tick signal of the trace goes to
    ``plots/other/<key>``. Styles and the default blueprint go out with that first send.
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
        self.layout: list[_Series] | None = None  # set by the first send
        self._keys: list[str] = []  # trace keys the layout reads
        self._blueprint_sent = False
        self._sent_until = 0
        self._offsets: dict[tuple[int, int], pa.Array] = {}

    # -- static content -------------------------------------------------------------

    def blueprint(self) -> rrb.Blueprint:
        """Default layout: the 3-D scene on the left, tabs of time series on the right.

        One view per scalar entity of the layout (of the full default layout before the
        first send).
        """
        layout = self.layout if self.layout is not None else self.series
        n_ax = len(self.axis_names)

        def grid(name: str, prefixes: Sequence[str], columns: int) -> rrb.Grid | None:
            views = [
                rrb.TimeSeriesView(
                    origin=s.path, name=s.title, plot_legend=rrb.PlotLegend(visible=True)
                )
                for p in prefixes
                for s in layout
                if s.path == p or s.path.startswith(p + "/")
            ]
            return rrb.Grid(*views, grid_columns=columns, name=name) if views else None

        tabs = [
            grid("Tracking & forces", ["plots/tracking", "plots/f_human", "plots/f_env"], n_ax),
            grid(
                "Observers",
                [f"plots/{sig}/{arm}" for sig in ("position", "velocity") for arm in ARMS],
                n_ax * 2,
            ),
            grid("Estimation errors", ["plots/error"], 3 if n_ax > 1 else 1),
            grid(
                "Joints & contact",
                [f"plots/{sig}/{arm}" for sig in ("torque", "joint") for arm in ARMS]
                + ["plots/sliding", "plots/contact"],
                2,
            ),
            grid("Other signals", ["plots/other"], 2),
        ]
        bases = np.array([self.arms[a]["base_world"] for a in ARMS], dtype=np.float64)
        reach = max(sum(self.arms[a].get("link_lengths", [1.0])) for a in ARMS)
        center = bases.mean(axis=0)
        span = float(np.ptp(bases[:, 0])) + 2.0 * reach
        # from above and in front, far enough for both arms in a narrow view
        eye = rrb.EyeControls3D(
            position=center + np.array([0.0, -0.65 * span, 1.3 * span]),
            look_target=center,
            eye_up=(0.0, 0.0, 1.0),
        )
        scene = rrb.Spatial3DView(origin="world", name="Arms", eye_controls=eye)
        right = rrb.Tabs(*[t for t in tabs if t is not None], active_tab=0)
        return rrb.Blueprint(
            rrb.Horizontal(scene, right, column_shares=[2, 3]), collapse_panels=False
        )

    def start(self) -> None:
        """Log the static 3-D scene: view coordinates, the wall, rails and arm colours."""
        s = self.stream
        s.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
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

    def _set_layout(self, trace: Mapping[str, np.ndarray]) -> None:
        """Fix the scalar layout from the trace's keys; log its styles and the blueprint."""
        layout = []
        for ser in self.series:
            lines = tuple(ln for ln in ser.lines if all(k in trace for k in ln.keys()))
            if lines:
                layout.append(_Series(ser.path, ser.title, lines))
        self.layout = layout + other_series(trace, self.series)
        self._keys = list(dict.fromkeys(k for ser in self.layout for k in ser.keys()))
        for ser in self.layout:
            self.stream.log(
                ser.path,
                rr.SeriesLines(
                    names=[ln.name for ln in ser.lines],
                    colors=[ln.color for ln in ser.lines],
                    widths=[1.5] * len(ser.lines),
                ),
                static=True,
            )
        self._send_blueprint()

    def _send_blueprint(self) -> None:
        if not self._blueprint_sent:
            self.stream.send_blueprint(self.blueprint())
            self._blueprint_sent = True

    def _column(self, values: np.ndarray) -> rr.ComponentColumn:
        """A Scalars column of len(values) rows with values.shape[1] instances each.

        The arrow arrays wrap ``values`` without a copy (Rerun's own converters copy).
        """
        m, k = values.shape
        offsets = self._offsets.get((m, k))
        if offsets is None:
            offsets = pa.array(np.arange(0, m * k + 1, k, dtype=np.int32))
            self._offsets = {(m, k): offsets}  # chunks mostly have one size
        flat = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
        return rr.ComponentColumn(
            rr.Scalars.descriptor_scalars(), _ArrowBatch(pa.array(flat)), offsets=offsets
        )

    # -- data ---------------------------------------------------------------------------

    def send(self, trace: Mapping[str, np.ndarray], k0: int, k1: int) -> None:
        """Send samples [k0, k1) of every trace signal (columnar, on ``sim_time``).

        Scalars go out at every tick; poses and force arrows at ticks divisible by the pose
        stride. Chunks must not overlap earlier ones (no sample is recorded twice). The first
        call fixes the scalar layout from the trace's keys (see the class docstring).
        """
        if not 0 <= k0 <= k1 <= len(trace["t"]):
            raise ValueError(f"bad sample range [{k0}, {k1}) for {len(trace['t'])} ticks")
        if k0 < self._sent_until:
            raise ValueError(
                f"samples [{k0}, {k1}) overlap samples already sent (up to {self._sent_until})"
            )
        if k1 == k0:
            return
        if self.layout is None:
            self._set_layout(trace)
        assert self.layout is not None
        s = self.stream
        times = [rr.TimeColumn(TIMELINE, duration=_to_ns(trace["t"][k0:k1]))]
        # one contiguous copy of each signal's rows (the trace is often a strided view of a
        # row-major array), read by every entity that uses it
        rows = {k: np.array(trace[k][k0:k1], dtype=np.float64) for k in self._keys}
        m = k1 - k0
        for ser in self.layout:
            s.send_columns(ser.path, indexes=times, columns=[self._column(ser.values(rows, 0, m))])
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
        """Send the blueprint if no data did, flush everything and close the stream's sinks."""
        self._send_blueprint()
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
