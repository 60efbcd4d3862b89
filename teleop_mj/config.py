"""Scenario files: a strict, typed, defaulted schema loaded from YAML.

Unknown keys, wrong types and out-of-range values are errors that name the field
(:class:`ScenarioError`, one line). ``--set dotted.key=value`` overrides are applied to
the raw mapping before validation, values parsed as YAML scalars.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

PROJECT_ROOT = Path(__file__).resolve().parent.parent
MODELS_DIR = PROJECT_ROOT / "models"

Pos = Annotated[float, Field(ge=0.0)]
StrictPos = Annotated[float, Field(gt=0.0)]


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the offending field."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False, validate_default=True)


class Physics(_Strict):
    timestep: StrictPos = 1e-5  # s
    integrator: Literal["euler", "implicitfast"] = "euler"


class Control(_Strict):
    period: StrictPos = 1e-5  # s, a whole multiple of physics.timestep


class Channel(_Strict):
    T1: Pos = 0.25  # s, master -> slave
    T2: Pos = 0.25  # s, slave -> master (at least one control period: master runs first)


class Impedance(_Strict):
    """Desired diagonal impedance Mt X'' + Bt X' + Kt X (per task axis)."""

    M: list[StrictPos]  # kg
    B: list[Pos]  # N s/m
    K: list[Pos]  # N/m


class LowPass(_Strict):
    order: Literal[1, 2] = 1
    cutoff_hz: StrictPos = 30.0


class Observer(_Strict):
    """Super-twisting observer gains (eqs. 7-8) and the bounds they are checked against."""

    alpha: list[StrictPos]  # m/s^2
    lam: list[StrictPos]  # m^(1/2)/s
    boundary_layer: Pos = 0.0  # m; 0 = sign function
    filter: LowPass = LowPass()
    f_plus: list[Pos] | None = None  # bound on the unknown input acceleration, eq. 39 (m/s^2)
    p: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.5  # eq. 40


class ModelSpec(_Strict):
    """The controller's model of one robot (Pinocchio from the arm MJCF)."""

    mass_scale: StrictPos = 1.0
    damping: list[Pos] = []
    coulomb: list[Pos] = []


class PlantArm(_Strict):
    """Differences of the engine's robot from the arm MJCF (unknown to the controllers)."""

    payload_kg: Pos = 0.0  # point mass at the tip


class Site(_Strict):
    impedance: Impedance
    observer: Observer
    model: ModelSpec = ModelSpec()
    plant: PlantArm = PlantArm()


class SlaveSite(Site):
    k_g: StrictPos = 300.0  # sliding-mode gain, eq. 21 (m/s^2)
    sliding_boundary_layer: Pos = 0.0  # sat(s / phi) in place of sign(s); 0 = sign
    command_filter: LowPass | None = None  # low-pass on the slave joint torque command


class Wall(_Strict):
    """Spring-damper wall of eq. 22 in front of the slave: F_e = K_e p + B_e v (p >= 0)."""

    enabled: bool = True
    x: float = 0.3  # task x of the tip centre at first touch (m; one joint: contact angle, rad)
    K_e: StrictPos = 2000.0  # N/m
    B_e: Pos = 20.0  # N s/m


class Spring(_Strict):
    """Bilateral spring-damper on the slave tip, F_e = K_e (X - x) + B_e X' on every axis.

    Realised in the engine by tendons (teleop_mj/plant.py); contact is never lost, which
    is what a delay-margin experiment needs while an oscillation grows.
    """

    enabled: bool = False
    x: list[float] = [0.0, 0.0]  # rest position in task coordinates (m, or rad for one joint)
    K_e: StrictPos = 1000.0  # N/m
    B_e: Pos = 5.0  # N s/m


class Environment(_Strict):
    wall: Wall = Wall()
    spring: Spring = Spring()


class Sine(_Strict):
    axis: Annotated[int, Field(ge=0)] = 0
    amplitude: float
    freq_hz: StrictPos
    phase: float = 0.0  # rad
    start: Pos = 0.0  # s
    stop: float | None = None  # s; None = never


class Profile(_Strict):
    """Piecewise-smooth signal: waypoints joined by cosine ramps (holds where equal), plus sines.

    ``waypoints`` rows are ``[t, v_1, ..., v_n]``; between two waypoints the value moves
    from one to the next along ``(1 - cos(pi s)) / 2`` (zero velocity at both ends).
    """

    waypoints: list[list[float]]
    sines: list[Sine] = []


class Operator(_Strict):
    """The human at the master: a scripted force, or an impedance pulling to a target."""

    kind: Literal["scripted", "impedance"] = "impedance"
    profile: Profile  # force (N) for scripted; target task position (m) for impedance
    K: list[Pos] = [200.0, 200.0]  # N/m, impedance operator only
    B: list[Pos] = [20.0, 20.0]  # N s/m
    saturation: StrictPos = 1e9  # N, per axis


class Arms(_Strict):
    file: str = "arm2.xml"  # in models/
    scene: str = "scene_daly2013.xml"  # in models/
    q0: list[float] = [-1.0471975511965976, 2.0943951023931957]  # rad, both arms
    elbow: Literal[-1, 1] = 1


class Scenario(_Strict):
    name: str
    description: str = ""
    scheme: Literal["daly2013"] = "daly2013"
    duration: StrictPos = 5.0  # s
    seed: int = 0
    physics: Physics = Physics()
    control: Control = Control()
    channel: Channel = Channel()
    arms: Arms = Arms()
    master: Site
    slave: SlaveSite
    environment: Environment = Environment()
    operator: Operator
    divergence_limit: StrictPos = 1e3  # |task position| (m) above which the run is stopped

    @model_validator(mode="after")
    def _consistency(self) -> Scenario:
        n = len(self.arms.q0)
        dt = self.physics.timestep
        ratio = self.control.period / dt
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ValueError(
                f"control.period: {self.control.period} s is not a whole multiple of "
                f"physics.timestep {dt} s"
            )
        for key in ("T1", "T2"):
            val = getattr(self.channel, key)
            ticks = val / self.control.period
            if abs(ticks - round(ticks)) > 1e-9 * max(1.0, ticks):
                raise ValueError(
                    f"channel.{key}: {val} s is not a whole number of control periods "
                    f"({self.control.period} s)"
                )
        if round(self.channel.T2 / self.control.period) < 1:
            raise ValueError(
                "channel.T2: must be at least one control period (the master runs before "
                "the slave in each tick)"
            )
        for site_name in ("master", "slave"):
            site = getattr(self, site_name)
            for grp, obj, keys in (
                ("impedance", site.impedance, ("M", "B", "K")),
                ("observer", site.observer, ("alpha", "lam")),
            ):
                for key in keys:
                    if len(getattr(obj, key)) != n:
                        raise ValueError(
                            f"{site_name}.{grp}.{key}: needs {n} values (one per axis)"
                        )
        if self.environment.spring.enabled and len(self.environment.spring.x) != n:
            raise ValueError(f"environment.spring.x: needs {n} values (one per axis)")
        if self.operator.kind == "impedance":
            for key in ("K", "B"):
                if len(getattr(self.operator, key)) != n:
                    raise ValueError(f"operator.{key}: needs {n} values (one per axis)")
        wps = self.operator.profile.waypoints
        if not wps:
            raise ValueError("operator.profile.waypoints: needs at least one waypoint")
        for i, row in enumerate(wps):
            if len(row) != n + 1:
                raise ValueError(
                    f"operator.profile.waypoints[{i}]: needs {n + 1} numbers [t, value per axis]"
                )
            if i and row[0] <= wps[i - 1][0]:
                raise ValueError(f"operator.profile.waypoints[{i}]: times must increase")
        for i, sine in enumerate(self.operator.profile.sines):
            if sine.axis >= n:
                raise ValueError(f"operator.profile.sines[{i}].axis: must be < {n}")
        for name in (self.arms.file, self.arms.scene):
            if not (MODELS_DIR / name).is_file():
                raise ValueError(f"arms: model file not found: {MODELS_DIR / name}")
        return self

    @property
    def n(self) -> int:
        return len(self.arms.q0)


def format_validation_error(err: ValidationError) -> str:
    """One line naming the first offending field of a pydantic validation error."""
    first = err.errors()[0]
    loc = ".".join(str(p) for p in first["loc"])
    msg = first["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    if "input" in first and first["type"] not in ("value_error",):
        return f"{loc}: {msg} (got {first['input']!r})" if loc else msg
    return f"{loc}: {msg}" if loc and not msg.startswith(loc) else msg


def apply_overrides(raw: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Apply ``dotted.key=value`` overrides (values parsed as YAML) to a raw mapping."""
    for item in overrides:
        if "=" not in item:
            raise ScenarioError(f"--set {item!r}: expected dotted.key=value")
        key, text = item.split("=", 1)
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ScenarioError(f"--set {key}: cannot parse value {text!r}") from exc
        node: Any = raw
        parts = key.split(".")
        for part in parts[:-1]:
            if isinstance(node, list):
                node = node[int(part)]
                continue
            if part not in node or node[part] is None:
                node[part] = {}
            node = node[part]
            if not isinstance(node, dict | list):
                raise ScenarioError(f"--set {key}: {part} is not a mapping")
        last = parts[-1]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return raw


def read_scenario_mapping(path: str | Path, overrides: list[str] | None = None) -> dict[str, Any]:
    """The raw mapping of a scenario file with ``--set`` overrides applied (any scheme)."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file not found: {path}")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from exc
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path}: a scenario is a mapping of keys")
    return apply_overrides(raw, overrides or [])


def load_scenario(path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Read, override and validate a scenario; raise :class:`ScenarioError` with one line."""
    raw = read_scenario_mapping(path, overrides)
    try:
        return Scenario.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(format_validation_error(exc)) from None


def dump_scenario(sc: Scenario) -> str:
    """The resolved scenario as YAML (every default written out)."""
    return yaml.safe_dump(sc.model_dump(mode="json"), sort_keys=False)
