"""Scenarios from TOML: the built-ins shipped in ``sim/scenarios/*.toml`` and any user file.

A file maps one to one onto :class:`sim.scenario.Scenario`::

    name = "my-scene"                 # default: the file's stem
    description = "..."
    duration_s = 60.0                 # also timing, control_dt_s, physics_dt_s,
                                      # arrival_tolerance_m, paper_mode, hold_after_arrival
    [field]                           # FieldSpec: x_min_m, y_min_m, x_max_m, y_max_m, walls, ...
    [obstacles]                       # segments = [[x1, y1, x2, y2], ...], circles = [[x, y, r]],
                                      # polygons = [[[x, y], ...], ...], segment_thickness_m
    [robot]                           # RobotParams overrides (wheel_angles_deg, ...)
    [sensors]                         # use_kalman_pose; [sensors.ir], [sensors.gps], [sensors.imu]
    [[robots]]
    id = "b1"
    start = [x_m, y_m]
    start_yaw_deg = 45.0              # default: facing the goal (or the mover's first motion)
    goal = [x_m, y_m]                 # a navigated robot needs a goal and a planner
    planner = "pfoa"                  # default "pfoa"
    team = "blue"                     # "blue" | "yellow" | "none"
    [robots.mover]                    # a scripted robot instead: kind, speed_mps, waypoints, loop,
                                      # heading_deg, turn_interval_s

Angles are written in degrees in keys ending ``_deg`` and stored in radians (``_rad``). Unknown
keys, wrong types and impossible values are rejected with a :class:`ScenarioError` that names the
file, the field (dotted path, list items as ``robots[2].start``) and the reason.
"""

from __future__ import annotations

import dataclasses as dc
import math
import re
import tomllib
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from pfoa.registry import planner_names
from pfoa.robot import RobotParams
from sim.scenario import (
    FieldSpec,
    GpsNoise,
    ImuNoise,
    IrNoise,
    MoverSpec,
    ObstacleSpec,
    RobotSpec,
    Scenario,
    SensorSpec,
)

__all__ = [
    "ScenarioError",
    "builtin_descriptions",
    "builtin_names",
    "builtin_path",
    "load_robot_params",
    "load_scenario",
    "parse_scenario",
]

_ID_RE = re.compile(r"^[a-z0-9_-]+$")


class ScenarioError(ValueError):
    """A scenario that cannot be used: ``file``, ``field`` (dotted path) and ``reason``."""

    def __init__(self, file: str, field: str, reason: str) -> None:
        self.file = file
        self.field = field
        self.reason = reason
        super().__init__(f"{file}: {field or '<top level>'}: {reason}")


# --------------------------------------------------------------------------------------------
# built-ins


def _builtin_dir() -> Any:
    return resources.files("sim").joinpath("scenarios")


def builtin_names() -> tuple[str, ...]:
    """Names of the scenarios shipped with the package, sorted."""
    names = [p.name[: -len(".toml")] for p in _builtin_dir().iterdir() if p.name.endswith(".toml")]
    return tuple(sorted(names))


def builtin_path(name: str) -> Path:
    """The file of built-in ``name`` (a :class:`ScenarioError` when there is none)."""
    if name not in builtin_names():
        raise ScenarioError(
            name, "", f"no built-in scenario {name!r}; built-ins: {', '.join(builtin_names())}"
        )
    return Path(str(_builtin_dir().joinpath(f"{name}.toml")))


def builtin_descriptions() -> tuple[tuple[str, str], ...]:
    """(name, description) of each built-in, sorted by name."""
    return tuple((n, load_scenario(n).description) for n in builtin_names())


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in by name, or a TOML file by path."""
    text_name = str(name_or_path)
    if isinstance(name_or_path, str) and text_name in builtin_names():
        path = builtin_path(text_name)
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise ScenarioError(
                text_name,
                "",
                "neither a built-in scenario nor a readable file; built-ins: "
                + ", ".join(builtin_names()),
            )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(path), "", f"cannot read: {exc}") from exc
    return parse_scenario(text, source=str(path), default_name=path.stem)


def parse_scenario(text: str, *, source: str = "<string>", default_name: str = "") -> Scenario:
    """Parse and validate TOML text (``source`` names it in errors)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "", f"not valid TOML: {exc}") from exc
    return _Loader(source).scenario(data, default_name)


def load_robot_params(path: str | Path) -> RobotParams:
    """A robot-parameters file: TOML with one ``[robot]`` table, the keys of a scenario's
    ``[robot]`` (``radius_m``, ``wheel_angles_deg``, ``max_wheel_speed_radps``, ...); what a nav
    plans for when no simulator describes the robot."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(p), "", f"cannot read: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(p), "", f"not valid TOML: {exc}") from exc
    loader = _Loader(str(p))
    extra = sorted(set(data) - {"robot"})
    if extra or "robot" not in data:
        loader.fail(
            extra[0] if extra else "robot", "a robot-parameters file holds one [robot] table"
        )
    return loader.robot_params(data["robot"])


# --------------------------------------------------------------------------------------------
# conversion


_TOP_KEYS_SPECIAL = ("field", "obstacles", "robot", "sensors", "robots")


class _Loader:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, reason: str) -> typing.NoReturn:
        raise ScenarioError(self.source, path, reason)

    # -- generic values ----------------------------------------------------------------------

    def value(self, v: Any, hint: Any, path: str) -> Any:
        origin = typing.get_origin(hint)
        args = typing.get_args(hint)
        if hint is float:
            if isinstance(v, bool) or not isinstance(v, int | float):
                self.fail(path, f"expected a number, got {_tname(v)}")
            f = float(v)
            if not math.isfinite(f):
                self.fail(path, f"must be finite, got {f}")
            return f
        if hint is int:
            if isinstance(v, bool) or not isinstance(v, int):
                self.fail(path, f"expected an integer, got {_tname(v)}")
            return v
        if hint is bool:
            if not isinstance(v, bool):
                self.fail(path, f"expected true or false, got {_tname(v)}")
            return v
        if hint is str:
            if not isinstance(v, str):
                self.fail(path, f"expected a string, got {_tname(v)}")
            return v
        if origin is typing.Literal:
            if v not in args:
                self.fail(path, f"must be one of {', '.join(map(repr, args))}, got {v!r}")
            return v
        if origin in (types.UnionType, typing.Union):
            non_none = [a for a in args if a is not type(None)]
            if len(non_none) == 1:
                return self.value(v, non_none[0], path)
            raise TypeError(f"unsupported hint {hint!r}")  # pragma: no cover - programming error
        if origin is tuple:
            if not isinstance(v, list):
                self.fail(path, f"expected an array, got {_tname(v)}")
            if len(args) == 2 and args[1] is Ellipsis:
                return tuple(self.value(x, args[0], f"{path}[{i}]") for i, x in enumerate(v))
            if len(v) != len(args):
                self.fail(path, f"expected an array of {len(args)} items, got {len(v)}")
            return tuple(
                self.value(x, a, f"{path}[{i}]")
                for i, (x, a) in enumerate(zip(v, args, strict=True))
            )
        if isinstance(hint, type) and dc.is_dataclass(hint):
            return self.table(v, hint, path)
        raise TypeError(f"unsupported hint {hint!r}")  # pragma: no cover - programming error

    def table(self, v: Any, cls: type[Any], path: str) -> Any:
        """A TOML table → dataclass ``cls``."""
        return self.build(cls, self.table_kwargs(v, cls, path), path)

    def table_kwargs(
        self, v: Any, cls: type[Any], path: str, skip: tuple[str, ...] = ()
    ) -> dict[str, Any]:
        """A TOML table → keyword arguments of ``cls``; ``*_deg`` keys fill ``*_rad`` fields."""
        if not isinstance(v, dict):
            self.fail(path, f"expected a table, got {_tname(v)}")
        hints = typing.get_type_hints(cls)
        names = [f.name for f in dc.fields(cls) if f.init and f.name not in skip]
        kwargs: dict[str, Any] = {}
        for key, raw in v.items():
            sub = f"{path}.{key}" if path else key
            if key in names:
                if key in kwargs:
                    self.fail(sub, "given twice (once in degrees)")
                kwargs[key] = self.value(raw, hints[key], sub)
            elif key.endswith("_deg") and key[: -len("_deg")] + "_rad" in names:
                target = key[: -len("_deg")] + "_rad"
                if target in kwargs:
                    self.fail(sub, f"given twice (also as {target})")
                kwargs[target] = _radians(self.value(raw, hints[target], sub))
            else:
                allowed = sorted(_person_keys(names))
                self.fail(sub, f"unknown key {key!r}; allowed: {', '.join(allowed)}")
        return kwargs

    def build(self, cls: type[Any], kwargs: dict[str, Any], path: str) -> Any:
        try:
            return cls(**kwargs)
        except (TypeError, ValueError) as exc:
            msg = str(exc)
            m = re.search(rf"{cls.__name__}\.(\w+)", msg)
            field = f"{path}.{m.group(1)}" if m and path else path
            self.fail(field, msg)

    # -- the scenario ------------------------------------------------------------------------

    def scenario(self, data: dict[str, Any], default_name: str) -> Scenario:
        hints = typing.get_type_hints(Scenario)
        simple = {f.name for f in dc.fields(Scenario)} - set(_TOP_KEYS_SPECIAL)
        kwargs: dict[str, Any] = {}
        for key, raw in data.items():
            if key in simple:
                kwargs[key] = self.value(raw, hints[key], key)
            elif key not in _TOP_KEYS_SPECIAL:
                allowed = sorted(simple | set(_TOP_KEYS_SPECIAL))
                self.fail(key, f"unknown key {key!r}; allowed: {', '.join(allowed)}")
        kwargs.setdefault("name", default_name)
        if not kwargs["name"]:
            self.fail("name", "a scenario needs a name")
        field = self.table(data.get("field", {}), FieldSpec, "field")
        obstacles = self.table(data.get("obstacles", {}), ObstacleSpec, "obstacles")
        robot = self.robot_params(data.get("robot", {}))
        sensors = self.sensors(data.get("sensors", {}))
        raw_robots = data.get("robots", [])
        if not isinstance(raw_robots, list):
            self.fail(
                "robots", f"expected an array of tables ([[robots]]), got {_tname(raw_robots)}"
            )
        robots = tuple(self.robot_spec(r, f"robots[{i}]") for i, r in enumerate(raw_robots))
        sc: Scenario = self.build(
            Scenario,
            dict(
                kwargs,
                field=field,
                obstacles=obstacles,
                robot=robot,
                sensors=sensors,
                robots=robots,
            ),
            "",
        )
        self.check(sc)
        return sc

    def robot_params(self, v: Any) -> RobotParams:
        kwargs = self.table_kwargs(v, RobotParams, "robot")  # RobotParams checks every field
        rp: RobotParams = self.build(RobotParams, kwargs, "robot")
        return rp

    def sensors(self, v: Any) -> SensorSpec:
        if not isinstance(v, dict):
            self.fail("sensors", f"expected a table, got {_tname(v)}")
        sub = {"ir": IrNoise, "gps": GpsNoise, "imu": ImuNoise}
        kwargs: dict[str, Any] = {}
        rest: dict[str, Any] = {}
        for key, raw in v.items():
            if key in sub:
                kwargs[key] = self.table(raw, sub[key], f"sensors.{key}")
            else:
                rest[key] = raw
        top = self.table_kwargs(rest, SensorSpec, "sensors", skip=("ir", "gps", "imu"))
        spec: SensorSpec = self.build(SensorSpec, {**top, **kwargs}, "sensors")
        return spec

    def robot_spec(self, v: Any, path: str) -> RobotSpec:
        if not isinstance(v, dict):
            self.fail(path, f"expected a table, got {_tname(v)}")
        allowed = ("id", "start", "start_yaw_deg", "goal", "planner", "team", "mover")
        for key in v:
            if key not in allowed:
                self.fail(f"{path}.{key}", f"unknown key {key!r}; allowed: {', '.join(allowed)}")
        if "id" not in v:
            self.fail(f"{path}.id", "missing: every robot needs an id")
        rid = self.value(v["id"], str, f"{path}.id")
        if not _ID_RE.match(rid):
            self.fail(f"{path}.id", f"{rid!r} must match [a-z0-9_-]+")
        if "start" not in v:
            self.fail(f"{path}.start", "missing: every robot needs start = [x_m, y_m]")
        sx, sy = self.value(v["start"], tuple[float, float], f"{path}.start")
        goal = self.value(v["goal"], tuple[float, float], f"{path}.goal") if "goal" in v else None
        mover = self.table(v["mover"], MoverSpec, f"{path}.mover") if "mover" in v else None
        planner: str | None
        if mover is not None:
            if "planner" in v:
                self.fail(f"{path}.planner", "a scripted robot (mover) has no planner")
            if goal is not None:
                self.fail(f"{path}.goal", "a scripted robot (mover) has no goal")
            planner = None
        else:
            planner = self.value(v.get("planner", "pfoa"), str, f"{path}.planner")
            if planner not in planner_names():
                self.fail(
                    f"{path}.planner",
                    f"unknown planner {planner!r}; known: {', '.join(planner_names())}",
                )
        team = self.value(
            v.get("team", "none"), typing.get_type_hints(RobotSpec)["team"], f"{path}.team"
        )
        if "start_yaw_deg" in v:
            yaw = math.radians(self.value(v["start_yaw_deg"], float, f"{path}.start_yaw_deg"))
        else:
            yaw = _default_yaw((sx, sy), goal, mover)
        return RobotSpec(
            id=rid, start=(sx, sy, yaw), goal=goal, planner=planner, mover=mover, team=team
        )

    # -- semantic checks ---------------------------------------------------------------------

    def check(self, sc: Scenario) -> None:
        for name in ("duration_s", "control_dt_s", "physics_dt_s", "arrival_tolerance_m"):
            if not getattr(sc, name) > 0.0:
                self.fail(name, f"must be > 0, got {getattr(sc, name)}")
        if sc.physics_dt_s > sc.control_dt_s + 1e-12:
            self.fail("physics_dt_s", "must not exceed control_dt_s")
        ratio = sc.control_dt_s / sc.physics_dt_s
        if abs(ratio - round(ratio)) > 1e-6:
            self.fail(
                "physics_dt_s", f"control_dt_s / physics_dt_s must be a whole number, got {ratio:g}"
            )
        f = sc.field
        r = sc.robot.radius_m
        if f.x_max_m - f.x_min_m <= 2 * r or f.y_max_m - f.y_min_m <= 2 * r:
            self.fail("field", f"the field must be wider and longer than a robot ({2 * r} m)")
        if not f.wall_thickness_m > 0.0:
            self.fail("field.wall_thickness_m", f"must be > 0, got {f.wall_thickness_m}")
        ob = sc.obstacles
        if not ob.segment_thickness_m > 0.0:
            self.fail("obstacles.segment_thickness_m", f"must be > 0, got {ob.segment_thickness_m}")
        for i, (x1, y1, x2, y2) in enumerate(ob.segments):
            if math.hypot(x2 - x1, y2 - y1) <= 0.0:
                self.fail(f"obstacles.segments[{i}]", "a segment needs two distinct end points")
        for i, (_, _, cr) in enumerate(ob.circles):
            if not cr > 0.0:
                self.fail(f"obstacles.circles[{i}]", f"radius must be > 0, got {cr}")
        for i, poly in enumerate(ob.polygons):
            if len(poly) < 3:
                self.fail(
                    f"obstacles.polygons[{i}]", f"a polygon needs >= 3 vertices, got {len(poly)}"
                )
            if abs(_polygon_area(poly)) <= 1e-12:
                self.fail(f"obstacles.polygons[{i}]", "a polygon needs a non-zero area")
        self.check_sensors(sc.sensors)
        if not sc.robots:
            self.fail("robots", "a scenario needs at least one robot ([[robots]])")
        seen: dict[str, int] = {}
        for i, rb in enumerate(sc.robots):
            p = f"robots[{i}]"
            if rb.id in seen:
                self.fail(f"{p}.id", f"duplicate robot id {rb.id!r} (also robots[{seen[rb.id]}])")
            seen[rb.id] = i
            self.check_point(sc, rb.start[:2], f"{p}.start", f"robot {rb.id!r} starts")
            if rb.goal is not None:
                self.check_point(sc, rb.goal, f"{p}.goal", f"robot {rb.id!r}'s goal")
            if rb.mover is not None:
                self.check_mover(sc, rb.mover, f"{p}.mover")
        starts = np.array([rb.start[:2] for rb in sc.robots])
        for i in range(len(sc.robots)):
            for j in range(i):
                d = float(np.hypot(*(starts[i] - starts[j])))
                if d < 2 * r:
                    self.fail(
                        f"robots[{i}].start",
                        f"robot {sc.robots[i].id!r} overlaps robot {sc.robots[j].id!r} at the "
                        f"start (centres {d:.3f} m apart < {2 * r} m)",
                    )

    def check_point(self, sc: Scenario, pt: tuple[float, ...], path: str, what: str) -> None:
        from sim.metrics import obstacle_clearance_m, wall_clearance_m

        r = sc.robot.radius_m
        x, y = float(pt[0]), float(pt[1])
        wall = float(wall_clearance_m(np.array([[x, y]]), sc.field)[0])
        if wall < r:
            self.fail(
                path,
                f"{what} at ({x:g}, {y:g}), outside the field or overlapping its boundary "
                f"(clearance {wall:.3f} m < radius {r} m)",
            )
        obs = float(obstacle_clearance_m(np.array([[x, y]]), sc.obstacles)[0])
        if obs < r:
            self.fail(
                path,
                f"{what} at ({x:g}, {y:g}), inside or overlapping an obstacle "
                f"(clearance {obs:.3f} m < radius {r} m)",
            )

    def check_sensors(self, s: SensorSpec) -> None:
        nonneg = {
            "ir": ("sigma0_m", "sigma_k_per_m", "cone_half_angle_rad"),
            "gps": ("sigma_m",),
            "imu": ("yaw_sigma_rad", "yaw_rate_sigma_radps"),
        }
        for part, names in nonneg.items():
            for name in names:
                val = getattr(getattr(s, part), name)
                if val < 0.0:
                    self.fail(f"sensors.{part}.{name}", f"must be >= 0, got {val}")
        for part in ("ir", "gps"):
            rate = getattr(s, part).rate_hz
            if not rate > 0.0:
                self.fail(f"sensors.{part}.rate_hz", f"must be > 0, got {rate}")
        if not 0.0 <= s.ir.dropout_prob <= 1.0:
            self.fail("sensors.ir.dropout_prob", f"must be in [0, 1], got {s.ir.dropout_prob}")
        if s.ir.cone_rays < 1:
            self.fail("sensors.ir.cone_rays", f"must be >= 1, got {s.ir.cone_rays}")

    def check_mover(self, sc: Scenario, m: MoverSpec, path: str) -> None:
        if not m.speed_mps > 0.0:
            self.fail(f"{path}.speed_mps", f"must be > 0, got {m.speed_mps}")
        if not m.turn_interval_s > 0.0:
            self.fail(f"{path}.turn_interval_s", f"must be > 0, got {m.turn_interval_s}")
        if m.kind == "waypoints" and not m.waypoints:
            self.fail(f"{path}.waypoints", "a waypoints mover needs at least one waypoint")
        for k, wp in enumerate(m.waypoints):
            self.check_point(sc, wp, f"{path}.waypoints[{k}]", "waypoint")


def _default_yaw(
    start: tuple[float, float], goal: tuple[float, float] | None, mover: MoverSpec | None
) -> float:
    """Facing the goal; a mover faces its first waypoint or its heading; else +x."""
    target = goal
    if mover is not None:
        if mover.kind == "waypoints" and mover.waypoints:
            target = mover.waypoints[0]
        else:
            return mover.heading_rad
    if target is None or (target[0] == start[0] and target[1] == start[1]):
        return 0.0
    return math.atan2(target[1] - start[1], target[0] - start[0])


def _radians(v: Any) -> Any:
    if isinstance(v, tuple):
        return tuple(_radians(x) for x in v)
    return math.radians(v)


def _person_keys(names: list[str]) -> list[str]:
    """Keys as a person writes them: angles in degrees."""
    return [n[: -len("_rad")] + "_deg" if n.endswith("_rad") else n for n in names]


def _tname(v: Any) -> str:
    return {
        bool: "a boolean",
        int: "an integer",
        float: "a number",
        str: "a string",
        list: "an array",
        dict: "a table",
    }.get(type(v), type(v).__name__)


def _polygon_area(poly: tuple[tuple[float, float], ...]) -> float:
    pts = np.asarray(poly, dtype=np.float64)
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
