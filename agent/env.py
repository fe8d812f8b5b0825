"""A gymnasium environment over a co-simulation Master: the slope-trotting task.

The agent acts once per agent period (1 s of simulated time by default): its 8 actions
in [-1, 1] become the ellipse centres of the four toes, held while the master steps the
1 kHz controller and the plant. Observation, reward and termination follow the paper
(section III.A) and its reference implementation.

This module imports :mod:`cosim` only: the plant and controller arrive through a
scenario file or a factory returning a ready :class:`cosim.Master`.
"""

from __future__ import annotations

import importlib
import inspect
import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from cosim import Causality, ConfigurationError, Master, StepFailed, Variability
from cosim.scenario import Scenario, ScenarioError, read_scenario

from .resources import scenario_path
from .task import lateral_offset, path_distance, slope_distance

#: Paper toe numbering 1..4 = RH, RF, LF, LH (diagonal pairs RH+LF and RF+LH).
TOE_ORDER = ("RH", "RF", "LF", "LH")
#: The paper's observation: body attitude (rad) and angular rates (rad/s).
OBSERVED = ("roll", "pitch", "yaw", "wx", "wy", "wz")
#: What an observation may hold besides: ``y``, the lateral offset from the episode's
#: start (m, the quantity the drift reward and limit use), and ``vy``, the body's lateral
#: velocity (m/s).
OBSERVABLE = (*OBSERVED, "y", "vy")
_ANGLES = ("roll", "pitch", "yaw")
#: The start-pose offsets a task may draw per episode (:attr:`EnvConfig.start_height` ...):
#: the key, its unit and its bound (height >= 0, angles within +-pi/2).
START_OFFSETS = (("start_height", "m"), ("start_roll", "rad"), ("start_pitch", "rad"),
                 ("start_yaw", "rad"))

#: How a task measures the distance travelled (:attr:`EnvConfig.progress`).
PROGRESS_KINDS = ("slope", "path")
#: What ends a task's episode as a success (:attr:`EnvConfig.goal`).
GOAL_KINDS = ("distance", "end")
#: The plant terrains that are courses (their task measures progress along the path).
COURSE_TERRAINS = ("ramps", "steps")

#: The 10 deg up-ramp task, shipped with the project.
DEFAULT_SCENARIO = scenario_path("ramp_up_10")


def start_count(start_jitter: float, step_size: float) -> int:
    """Distinct starts of a task: 0 .. ``start_jitter / step_size`` master steps of neutral
    trotting (1 without jitter). ``start_jitter`` and ``step_size`` in s."""
    return 1 if start_jitter <= 0 else round(start_jitter / step_size) + 1


@dataclass(frozen=True)
class EnvConfig:
    """Settings of the slope-trotting task (reference implementation's defaults).

    Parameters
    ----------
    ramp_angle_deg : float
        Slope of the ramp, deg (positive up); enters the reward and the pitch limit. A
        scenario's plant sets it (:meth:`from_scenario`, :func:`plant_ramp_angle_deg`).
    agent_period : float
        Simulated time each action is held, s.
    time_limit : float
        Episode time limit, s; reaching it *truncates* the episode.
    goal_distance : float
        Distance along the slope (``progress``) that ends the episode as a success, m
        (with ``goal = "distance"``).
    progress : {"slope", "path"}
        How the distance travelled is measured. ``"slope"`` (default, the paper's):
        ``|x - x0| / cos(ramp angle)``. ``"path"``: along a course, the length of the
        ground's path along world x at the start's y from the start x to the present x
        (the plant's terrain, :meth:`plant.terrain.Terrain.path_length`; negative behind
        the start). A scenario whose plant walks a course (terrain ``"ramps"`` or
        ``"steps"``, or a ramp turned by ``ramp_yaw_deg``) sets ``"path"`` unless its
        ``[task]`` says otherwise.
    goal : {"distance", "end"}
        What ends an episode as a success. ``"distance"`` (default): ``goal_distance`` of
        progress. ``"end"``: the body reaching the world x where the plant's course ends
        (its last ramp or stair; :meth:`plant.terrain.Terrain.course_end`, at the start's
        y). A course scenario sets ``"end"`` unless its ``[task]`` gives ``goal`` or
        ``goal_distance``.
    max_roll, max_pitch, max_yaw : float
        Termination limits, rad; the pitch limit is ``max_pitch + |ramp angle|``.
    max_lateral : float
        Termination limit on the lateral offset |y - y0|, m.
    w_forward, w_drift : float
        Reward weights of paper eq. 2.
    w_heading : float
        Weight of a heading term, 1/rad, >= 0: ``w_heading * d|yaw|`` is subtracted from
        each step's reward, as the drift term does for ``|y|``. Its sum over an episode
        is ``w_heading * (|yaw_start| - |yaw_end|)``, so it only shapes: it rewards turning
        back towards the slope's line and charges turning away. 0 (default) is the
        paper's reward.
    fall_penalty : float
        Subtracted from the reward of a step that ends the episode short of the goal (a
        fall, a limit, a plant failure), >= 0. 0 (default) is the paper's reward, in
        which such an end only costs the progress it forgoes.
    xc_range, yc_range : tuple of float
        Ellipse-centre ranges (m) that actions -1 .. 1 map to, linearly.
    start_jitter : float
        Seeded randomisation of the start, s: after the restore, the master runs a random
        0 .. ``start_jitter`` s with the neutral action (mid-range centres) before the
        episode begins, so episodes start at different gait phases and transients.
        0 (default) starts every episode from the same state.
    observe : tuple of str
        The observation, in order: names from :data:`OBSERVABLE`. Default: the paper's
        six (:data:`OBSERVED`).
    randomize_parameters : tuple of (str, float, float)
        Per-episode domain randomisation: ``(name, low, high)`` entries, each a tunable
        parameter of a component (``"plant.knee_torque_limit"``) that every reset sets
        to a uniform draw in [low, high] from the seeded generator, after the restore
        and before the start jitter. Empty (default): no randomisation. A scenario's
        ``[task.randomize_parameters]`` table gives them as
        ``"plant.knee_torque_limit" = [42, 50]``. The plants' payload
        (``plant.payload_mass``, kg; ``plant.payload_x/y/z``, m) is drawn this way, and
        on the minimal plant the slope of its single ramp (``plant.ramp_angle_deg``,
        deg), which then sets the episode's progress along the slope and pitch limit
        in place of :attr:`ramp_angle_deg`.
    obs_noise : tuple of (str, float)
        Sensor noise: ``(name, std)`` pairs, each an observed name (:attr:`observe`) and
        the standard deviation of the zero-mean Gaussian noise added to it in every
        observation, in its unit (rad, rad/s, m, m/s), >= 0; drawn from the episode's
        seeded generator. Empty (default): no noise. A scenario's ``obs_noise`` is an
        array of one std per observed value, in the order of ``observe``.
    obs_latency : float or (float, float)
        Sensor latency, s, >= 0, a whole multiple of the master's step: the observation
        at an agent-step boundary is the one of that long before it (before the episode's
        start: its first). ``(low, high)``: drawn per episode among the multiples of the
        step in [low, high]. 0 (default): the present state.
    start_height, start_roll, start_pitch, start_yaw : (float, float)
        Per-episode start pose, ``(low, high)`` ranges of uniform draws: the lowest toe's
        height above the terrain (m, >= 0) and the trunk's roll, pitch (about its own
        axes) and yaw (about the vertical) offsets (rad, within +-pi/2), set after the
        restore and the parameter draws, before the start jitter, through the plant's
        ``offset_pose`` (:meth:`plant.LaelapsPlant.offset_pose`). ``(0, 0)`` (default):
        the plant's own start.
    plant, controller : str
        Component names in the master.
    """

    ramp_angle_deg: float = 10.0
    agent_period: float = 1.0
    time_limit: float = 30.0
    goal_distance: float = 3.2
    progress: str = "slope"
    goal: str = "distance"
    max_roll: float = 0.3
    max_pitch: float = 0.3
    max_yaw: float = 0.2
    max_lateral: float = 0.2
    w_forward: float = 1.0
    w_drift: float = 2.0
    w_heading: float = 0.0
    fall_penalty: float = 0.0
    xc_range: tuple[float, float] = (-0.1, 0.1)
    yc_range: tuple[float, float] = (-0.55, -0.50)
    start_jitter: float = 0.0
    observe: tuple[str, ...] = OBSERVED
    randomize_parameters: tuple[tuple[str, float, float], ...] = ()
    obs_noise: tuple[tuple[str, float], ...] = ()
    obs_latency: float | tuple[float, float] = 0.0
    start_height: tuple[float, float] = (0.0, 0.0)
    start_roll: tuple[float, float] = (0.0, 0.0)
    start_pitch: tuple[float, float] = (0.0, 0.0)
    start_yaw: tuple[float, float] = (0.0, 0.0)
    plant: str = "plant"
    controller: str = "controller"
    extra_info: tuple[str, ...] = field(default=("body.z",))

    def __post_init__(self) -> None:
        for name in ("agent_period", "time_limit", "goal_distance", "max_roll", "max_pitch",
                     "max_yaw", "max_lateral"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigurationError(f"EnvConfig.{name} must be a number > 0, got {value!r}")
        for name, allowed in (("progress", PROGRESS_KINDS), ("goal", GOAL_KINDS)):
            if getattr(self, name) not in allowed:
                raise ConfigurationError(
                    f"EnvConfig.{name} must be one of {', '.join(map(repr, allowed))}, "
                    f"got {getattr(self, name)!r}")
        for name in ("fall_penalty", "w_heading"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"EnvConfig.{name} must be a number >= 0, got {value!r}")
        if not (math.isfinite(self.start_jitter) and self.start_jitter >= 0):
            raise ConfigurationError(
                f"EnvConfig.start_jitter must be a number >= 0 s, got {self.start_jitter!r}"
            )
        for name in ("xc_range", "yc_range"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ConfigurationError(f"EnvConfig.{name} must be (low, high) with low < high")
        for entry in self.randomize_parameters:
            ok = (isinstance(entry, tuple) and len(entry) == 3 and isinstance(entry[0], str)
                  and all(_is_kind(v, float) and math.isfinite(v) for v in entry[1:])
                  and entry[1] <= entry[2])
            if not ok:
                raise ConfigurationError(
                    f"EnvConfig.randomize_parameters entries must be (name, low, high) "
                    f"with finite low <= high, got {entry!r}")
        unknown = [n for n in self.observe if n not in OBSERVABLE]
        if not self.observe or unknown or len(set(self.observe)) != len(self.observe):
            raise ConfigurationError(
                f"EnvConfig.observe must be distinct names from {', '.join(OBSERVABLE)}, "
                f"got {list(self.observe)}"
            )
        self._check_sensors()
        for name, unit in START_OFFSETS:
            lo, hi = _pair(getattr(self, name))
            bound = (0.0, math.inf) if unit == "m" else (-0.5 * math.pi, 0.5 * math.pi)
            if not (math.isfinite(lo) and math.isfinite(hi)
                    and bound[0] <= lo <= hi <= bound[1]):
                want = ">= 0 m" if unit == "m" else "within +-pi/2 rad"
                raise ConfigurationError(
                    f"EnvConfig.{name} must be (low, high) with low <= high, {want}, "
                    f"got {getattr(self, name)!r}")

    def _check_sensors(self) -> None:
        """Refuse noise of an unobserved name or a negative std, and a negative latency."""
        for entry in self.obs_noise:
            ok = (isinstance(entry, tuple) and len(entry) == 2 and isinstance(entry[0], str)
                  and _is_kind(entry[1], float) and math.isfinite(entry[1]) and entry[1] >= 0)
            if not ok:
                raise ConfigurationError(
                    f"EnvConfig.obs_noise entries must be (name, std) with a finite std >= 0, "
                    f"got {entry!r}")
            if entry[0] not in self.observe:
                raise ConfigurationError(
                    f"EnvConfig.obs_noise: {entry[0]!r} is not observed; expected names from "
                    f"the observation: {', '.join(self.observe)}")
        lo, hi = self.latency_range
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
            raise ConfigurationError(
                f"EnvConfig.obs_latency must be a number >= 0 s or (low, high) with "
                f"0 <= low <= high, got {self.obs_latency!r}")

    @property
    def latency_range(self) -> tuple[float, float]:
        """:attr:`obs_latency` as a range (low, high), s."""
        value = self.obs_latency
        return (float(value), float(value)) if _is_kind(value, float) else _pair(value)

    @property
    def noise_std(self) -> np.ndarray:
        """Standard deviation of each observed value's noise, in the order of
        :attr:`observe` (0 where none), in its unit."""
        std = dict(self.obs_noise)
        return np.array([float(std.get(n, 0.0)) for n in self.observe])

    def latency_steps(self, step_size: float) -> tuple[int, int]:
        """:attr:`latency_range` in master steps of ``step_size`` s.

        Raises
        ------
        ConfigurationError
            A bound that is not a whole multiple of the step.
        """
        steps = []
        for value in self.latency_range:
            k = round(value / step_size)
            if abs(k * step_size - value) > 1e-9 * max(step_size, value):
                raise ConfigurationError(
                    f"task.obs_latency: {value!r} s is not a whole multiple of the step "
                    f"{step_size!r} s; expected 0, {step_size!r}, {2 * step_size!r}, ... s")
            steps.append(int(k))
        return steps[0], steps[1]

    @property
    def start_offsets(self) -> tuple[tuple[str, float, float], ...]:
        """The start-pose draws, ``(name, low, high)`` for each of ``height``, ``roll``,
        ``pitch``, ``yaw`` whose range is not (0, 0)."""
        out = []
        for name, _ in START_OFFSETS:
            lo, hi = _pair(getattr(self, name))
            if (lo, hi) != (0.0, 0.0):
                out.append((name.removeprefix("start_"), float(lo), float(hi)))
        return tuple(out)

    @classmethod
    def from_task(cls, task: Mapping[str, object], path: str | Path,
                  base: EnvConfig | None = None) -> EnvConfig:
        """The settings of a scenario file's ``[task]`` table over ``base`` (or the defaults).

        Parameters
        ----------
        task : mapping
            The table as read (:attr:`cosim.Scenario.task`); its keys are among
            :data:`TASK_KEYS`, arrays stand for the tuple fields.
        path : str or Path
            The scenario file, for messages.
        base : EnvConfig, optional
            Settings the table overrides.

        Raises
        ------
        ScenarioError
            An unknown key, a value of the wrong kind, or settings the config refuses.
        """
        defaults = {f.name: f.default for f in fields(cls)}
        values: dict[str, object] = {}
        for key, value in task.items():
            where = f"task.{key}"
            if key not in TASK_KEYS:
                raise ScenarioError(path, where, "unknown key; expected one of: "
                                    + ", ".join(TASK_KEYS))
            default = defaults[key]
            if key == "randomize_parameters":
                values[key] = _randomize_entries(value, path)
            elif key in _SENSOR_KEYS:
                continue                        # after observe: see _sensor_values
            elif isinstance(default, tuple):
                kind = str if key == "observe" else float
                if not isinstance(value, list) or not all(_is_kind(v, kind) for v in value) \
                        or (kind is float and len(value) != 2):
                    want = ("an array of names from " + ", ".join(OBSERVABLE) if kind is str
                            else "an array [low, high] of two numbers")
                    raise ScenarioError(path, where, f"got {value!r}, expected {want}")
                values[key] = tuple(float(v) if kind is float else v for v in value)
            elif isinstance(default, str):
                if not isinstance(value, str):
                    raise ScenarioError(path, where, f"got {value!r}, expected a string")
                values[key] = value
            elif _is_kind(value, float):
                values[key] = float(value)
            else:
                raise ScenarioError(path, where, f"got {value!r}, expected a number")
        observe = values.get("observe", (base or cls()).observe)
        values.update(_sensor_values(task, observe, path))
        try:
            return replace(base or cls(), **values)
        except ConfigurationError as exc:
            message = str(exc)
            key = next((k for k in _OWN_ERROR_KEYS if message.startswith(f"EnvConfig.{k}")),
                       None)
            raise ScenarioError(path, "task" if key is None else f"task.{key}",
                                message) from None

    @classmethod
    def from_scenario(cls, scenario: Scenario, base: EnvConfig | None = None) -> EnvConfig:
        """The task of a scenario: its ``[task]`` table and its plant's ramp angle.

        The one way a scenario becomes the env's settings: :class:`LaelapsEnv` without a
        ``config``, :class:`ScenarioEnvFactory` and the CLI's ``laelaps train`` /
        ``evaluate`` all use it.

        Parameters
        ----------
        scenario : Scenario
            The scenario as read, overlays and settings applied
            (:func:`cosim.scenario.read_scenario`).
        base : EnvConfig, optional
            Settings the table overrides (its component names say which component is
            the plant).

        Returns
        -------
        EnvConfig
            :meth:`from_task` of ``scenario.task``, with ``ramp_angle_deg`` (deg) that
            of the plant component (:func:`plant_ramp_angle_deg`); on a course
            (:func:`plant_walks_course`) ``progress = "path"`` and ``goal = "end"``
            where the table does not set them (or ``goal_distance``).

        Raises
        ------
        ScenarioError
            As :meth:`from_task`.
        """
        cfg = cls.from_task(scenario.task, scenario.path, base)
        try:
            cfg.latency_steps(scenario.step_size)
        except ConfigurationError as exc:
            raise ScenarioError(scenario.path, "task.obs_latency",
                                str(exc).removeprefix("task.obs_latency: ")) from None
        course: dict[str, str] = {}
        if plant_walks_course(scenario, cfg.plant):
            if "progress" not in scenario.task:
                course["progress"] = "path"
            if "goal" not in scenario.task and "goal_distance" not in scenario.task:
                course["goal"] = "end"
        return replace(cfg, ramp_angle_deg=plant_ramp_angle_deg(scenario, cfg.plant), **course)


#: The :class:`EnvConfig` fields a scenario's ``[task]`` table may set (the ramp angle
#: comes from the plant, the component names from the scenario itself).
TASK_KEYS = ("agent_period", "time_limit", "goal_distance", "progress", "goal", "max_roll",
             "max_pitch", "max_yaw",
             "max_lateral", "w_forward", "w_drift", "w_heading", "fall_penalty", "xc_range",
             "yc_range", "start_jitter", "observe", "randomize_parameters", "obs_noise",
             "obs_latency", "start_height", "start_roll", "start_pitch", "start_yaw")
#: Task keys read after the others (they depend on ``observe``).
_SENSOR_KEYS = ("obs_noise", "obs_latency")
#: Task keys whose refusal by :class:`EnvConfig` names the key itself.
_OWN_ERROR_KEYS = (*_SENSOR_KEYS, *(name for name, _ in START_OFFSETS), "progress", "goal")


def _sensor_values(task: Mapping[str, object], observe: Sequence[str], path: str | Path
                   ) -> dict[str, object]:
    """The ``obs_noise`` and ``obs_latency`` of a ``[task]`` table as :class:`EnvConfig`
    values (``obs_noise`` as ``(name, std)`` pairs in the order of ``observe``)."""
    values: dict[str, object] = {}
    if "obs_noise" in task:
        noise = task["obs_noise"]
        ok = (isinstance(noise, list) and len(noise) == len(observe)
              and all(_is_kind(v, float) and math.isfinite(v) and v >= 0 for v in noise))
        if not ok:
            raise ScenarioError(path, "task.obs_noise",
                                f"got {noise!r}, expected an array of {len(observe)} numbers "
                                f">= 0, the noise's standard deviation for each observed value "
                                f"({', '.join(observe)}) in its unit (rad, rad/s, m, m/s)")
        values["obs_noise"] = tuple((n, float(v)) for n, v in zip(observe, noise, strict=True))
    if "obs_latency" in task:
        latency = task["obs_latency"]
        if _is_kind(latency, float):
            values["obs_latency"] = float(latency)
        elif isinstance(latency, list) and len(latency) == 2 \
                and all(_is_kind(v, float) for v in latency):
            values["obs_latency"] = (float(latency[0]), float(latency[1]))
        else:
            raise ScenarioError(path, "task.obs_latency",
                                f"got {latency!r}, expected a number >= 0 (s) or an array "
                                "[low, high] of two")
    return values


def _plant_setting(scenario: Scenario, component: str) -> Callable[[str], Any] | None:
    """``setting(name)``: a plant option of the scenario's component (its ``options``
    entry, else its ``parameters`` entry, else its class's constructor default; None
    when none); None when the scenario has no such component."""
    spec = scenario.components.get(component)
    if spec is None:
        return None
    defaults: dict[str, Any] = {}

    def setting(name: str) -> Any:
        for table in (spec.options, spec.parameters):
            if name in table:
                return table[name]
        if not defaults and spec.fmu is None:   # imported only when an option is missing
            defaults.update(_constructor_defaults(spec.type))
        return defaults.get(name)

    return setting


def _number(value: Any) -> float | None:
    ok = _is_kind(value, float) and math.isfinite(value)
    return float(value) if ok else None


def plant_walks_course(scenario: Scenario, component: str = "plant") -> bool:
    """Whether a scenario's plant component walks a course: its ``terrain`` is
    ``"ramps"`` or ``"steps"``, or a ``"ramp"`` turned by a nonzero ``ramp_yaw_deg``
    (settings as :func:`plant_ramp_angle_deg` reads them)."""
    setting = _plant_setting(scenario, component)
    if setting is None:
        return False
    terrain = setting("terrain")
    if terrain in COURSE_TERRAINS:
        return True
    return terrain == "ramp" and (_number(setting("ramp_yaw_deg")) or 0.0) != 0.0


def plant_ramp_angle_deg(scenario: Scenario, component: str = "plant") -> float:
    """The slope (deg, positive up) a scenario's plant component starts on.

    Each setting is the component's scenario ``options`` entry, else its ``parameters``
    entry, else its class's constructor default. A ``terrain`` of ``"flat"`` or
    ``"steps"`` (level treads) is 0; of ``"ramps"``, the first of ``ramp_angles_deg``
    (when given); otherwise (``"ramp"``, or no terrain setting, as for an FMU)
    ``ramp_angle_deg``, or else the first of ``ramp_angles_deg``, or else 0.

    Parameters
    ----------
    scenario : Scenario
        The scenario as read.
    component : str
        The plant's component name.

    Returns
    -------
    float
        The angle, deg; 0 for flat ground or a component the scenario does not have.
    """
    setting = _plant_setting(scenario, component)
    if setting is None:
        return 0.0

    def first_of_many() -> float | None:
        angles = setting("ramp_angles_deg")
        return _number(angles[0]) if isinstance(angles, list | tuple) and angles else None

    terrain = setting("terrain")
    if terrain in ("flat", "steps"):
        return 0.0
    if terrain == "ramps" and (angle := first_of_many()) is not None:
        return angle
    angle = _number(setting("ramp_angle_deg"))
    if angle is None and terrain != "ramps":
        angle = first_of_many()
    return 0.0 if angle is None else angle


def _constructor_defaults(type_path: str | None) -> dict[str, Any]:
    """The keyword defaults of the component class at ``"module:Class"`` (empty when it
    cannot be imported: building the scenario reports that)."""
    module_name, _, attr = (type_path or "").partition(":")
    try:
        obj: Any = importlib.import_module(module_name)
        for part in attr.split("."):
            obj = getattr(obj, part)
        params = inspect.signature(obj).parameters.values()
    except Exception:  # noqa: BLE001 - any failure here is the build's to report
        return {}
    return {p.name: p.default for p in params if p.default is not p.empty}


def _randomize_entries(table: object, path: str | Path
                       ) -> tuple[tuple[str, float, float], ...]:
    """The ``[task.randomize_parameters]`` table as :attr:`EnvConfig.randomize_parameters`
    entries."""
    if not isinstance(table, Mapping):
        raise ScenarioError(path, "task.randomize_parameters",
                            f'got {table!r}, expected a table of "component.parameter" = '
                            '[low, high]')
    entries = []
    for name, bounds in table.items():
        ok = (isinstance(bounds, list) and len(bounds) == 2
              and all(_is_kind(v, float) and math.isfinite(v) for v in bounds)
              and bounds[0] <= bounds[1])
        if not ok:
            raise ScenarioError(path, f"task.randomize_parameters.{name}",
                                f"got {bounds!r}, expected [low, high], two numbers, low <= high")
        entries.append((str(name), float(bounds[0]), float(bounds[1])))
    return tuple(entries)


def _pair(value: object) -> tuple[float, float]:
    """``(low, high)`` of a two-number tuple or list; ``(nan, nan)`` (refused) otherwise."""
    if isinstance(value, tuple | list) and len(value) == 2 \
            and all(_is_kind(v, float) for v in value):
        return float(value[0]), float(value[1])
    return math.nan, math.nan


def _is_kind(value: object, kind: type) -> bool:
    if kind is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    return isinstance(value, kind)


class LaelapsEnv(gym.Env):
    """Trot Laelaps II along a slope; learn the toe-ellipse centres.

    Parameters
    ----------
    scenario : str or Path, optional
        Scenario file building the master (default: the 10 deg up-ramp task).
    master_factory : callable, optional
        Returns a ready (not yet initialised) :class:`cosim.Master`; overrides ``scenario``.
    config : EnvConfig, optional
        Task settings; keyword arguments override single fields. Without it, the
        scenario's ``[task]`` table (if any) sets them over the defaults and its plant
        the ramp angle (:meth:`EnvConfig.from_scenario`); with a ``master_factory``,
        the defaults.
    randomize : callable, optional
        ``randomize(master, rng)`` called after each reset's restore and the task's own
        draws (``config.randomize_parameters``, the start pose), with the environment's
        seeded generator.
    settings : mapping, optional
        Component options or parameters changed from the scenario file's,
        ``{"plant.rolling_toes": True, "controller.pid.d": 20.0}``
        (:meth:`cosim.scenario.Scenario.with_settings`; the CLI's ``--set``).
    overlays : sequence of path or mapping, optional
        Overlay files or tables merged over the scenario file before ``settings``
        (:func:`cosim.scenario.read_scenario`; the CLI's ``--plant``, ``--controller``).

    Notes
    -----
    Observation: roll, pitch, yaw (rad) and the body's angular rates wx, wy, wz (rad/s),
    float32, as the paper; ``config.observe`` may add the lateral offset ``y`` (m) and
    velocity ``vy`` (m/s); ``config.obs_latency`` delays it and ``config.obs_noise`` adds
    seeded Gaussian noise to it (the limits and the reward use the true state). Action:
    8 values in [-1, 1], ``xc1..xc4, yc1..yc4`` for toes RH, RF, LF, LH.
    Reward per agent step: ``w_f * d(|x - x0| / cos(ramp)) - w_d * d|y - y0|`` (paper eq. 2;
    on a course, ``config.progress = "path"``, the progress is the path length instead),
    less ``config.w_heading * d|yaw|`` and, on a step that ends the episode short of the
    goal, ``config.fall_penalty`` (both 0 by default).
    ``terminated`` on a fall, a drift, a plant failure or reaching the goal;
    ``truncated`` at the time limit.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: str | Path | None = None,
        master_factory: Callable[[], Master] | None = None,
        config: EnvConfig | None = None,
        randomize: Callable[[Master, np.random.Generator], None] | None = None,
        settings: Mapping[str, Any] | None = None,
        overlays: Sequence[str | Path | Mapping[str, Any]] = (),
        **overrides: Any,
    ) -> None:
        super().__init__()
        if master_factory is not None:
            if settings or overlays:
                raise ConfigurationError("LaelapsEnv: settings and overlays change a scenario "
                                         "file's components; a master_factory builds its own")
            self.master = master_factory()
        else:
            path = Path(scenario) if scenario is not None else DEFAULT_SCENARIO
            read = read_scenario(path, overlays).with_settings(settings or {})
            self.master = read.build()
            if config is None:
                config = EnvConfig.from_scenario(read)
        self.config = replace(config or EnvConfig(), **overrides)
        cfg = self.config
        self.scenario = scenario
        self._randomize = randomize
        m = self.master
        for comp in (cfg.plant, cfg.controller):
            if comp not in m.components:
                raise ConfigurationError(
                    f"LaelapsEnv needs a component {comp!r} in the master "
                    f"(it has {', '.join(m.components)})"
                )
        self._obs_names = [f"{cfg.plant}.body.{n}" for n in cfg.observe]
        self._obs_angles = np.array([n in _ANGLES for n in cfg.observe])
        self._obs_y = np.array([n == "y" for n in cfg.observe])
        self._angle_names = [f"{cfg.plant}.body.{n}" for n in _ANGLES]  # for the limits
        self._extra_info = [(n, f"{cfg.plant}.{n}") for n in cfg.extra_info
                            if m.variables(f"{cfg.plant}.{n}")]  # resolved once, not per step
        self._action_names = [f"{cfg.controller}.{leg}.toe.xc" for leg in TOE_ORDER] + [
            f"{cfg.controller}.{leg}.toe.yc" for leg in TOE_ORDER
        ]
        for name in [*self._obs_names, *self._action_names, *self._angle_names,
                     f"{cfg.plant}.body.x", f"{cfg.plant}.body.y"]:
            m.variable(name)
        lo = np.array([cfg.xc_range[0]] * 4 + [cfg.yc_range[0]] * 4)
        hi = np.array([cfg.xc_range[1]] * 4 + [cfg.yc_range[1]] * 4)
        self._centre_mid, self._centre_half = (hi + lo) / 2.0, (hi - lo) / 2.0
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(8,), dtype=np.float32)
        big = np.float32(np.finfo(np.float32).max)
        bound = np.where(self._obs_angles, np.float32(math.pi), big).astype(np.float32)
        self.observation_space = gym.spaces.Box(-bound, bound, dtype=np.float32)
        self._set_slope(cfg.ramp_angle_deg)
        self._course = self._course_terrain()
        self._goal_x = math.inf                          # world x of goal "end", m
        self._steps_per_action = max(1, round(cfg.agent_period / m.step_size))
        self._start_steps = 0
        m.initialize()
        self._randomized = self._check_randomize()
        self._latency_range = cfg.latency_steps(m.step_size)
        self._latency = self._latency_range[0]          # master steps, this episode's
        self._history: deque[np.ndarray] = deque(maxlen=1)
        self._noise_std = cfg.noise_std
        self._noisy = bool(np.any(self._noise_std > 0))
        self._offset_pose = self._check_start_offsets()
        self._drawn: dict[str, float] = {}
        self._initial = m.snapshot()
        self._x0 = self._y0 = 0.0
        self._episode_start = m.time
        self._progress = self._drift = self._heading = 0.0
        self._needs_reset = True

    # ------------------------------------------------------------------ helpers
    def _course_terrain(self) -> Any:
        """The plant's terrain when the task measures along it (``progress = "path"`` or
        ``goal = "end"``), else None."""
        cfg = self.config
        if cfg.progress != "path" and cfg.goal != "end":
            return None
        terrain = getattr(self.master.components[cfg.plant], "terrain", None)
        if not (callable(getattr(terrain, "path_length", None))
                and callable(getattr(terrain, "course_end", None))):
            key = "task.progress" if cfg.progress == "path" else "task.goal"
            raise ConfigurationError(
                f"{key}: the plant component {cfg.plant!r} has no terrain to measure along; "
                f"expected a plant such as plant:LaelapsPlant or plant:MinimalPlant, or "
                f'progress = "slope" and goal = "distance"')
        return terrain

    def _distance(self, x: float) -> float:
        """Progress of the body from the episode's start to world x, m (``progress``)."""
        if self._course is not None and self.config.progress == "path":
            return path_distance(self._course, self._x0, x, self._y0)
        return abs(slope_distance(x - self._x0, self._ramp))

    def _check_randomize(self) -> list[tuple[str, float, float]]:
        """The config's randomisation entries, each checked to be a tunable parameter."""
        m = self.master
        for name, _, _ in self.config.randomize_parameters:
            try:
                var = m.variable(name)
            except ConfigurationError as exc:
                raise ConfigurationError(
                    f"task.randomize_parameters: {exc}; expected a tunable parameter of a "
                    f"component (the minimal plant's single ramp has plant.ramp_angle_deg; "
                    f"an Exudyn plant builds its ground once)") from None
            if var.causality is not Causality.PARAMETER \
                    or var.variability is not Variability.TUNABLE:
                raise ConfigurationError(
                    f"task.randomize_parameters: {name} is a {var.variability.value} "
                    f"{var.causality.value}; expected a tunable parameter (one that may "
                    f"change between steps), e.g. plant.knee_torque_limit")
        return list(self.config.randomize_parameters)

    def _check_start_offsets(self) -> Callable[..., None] | None:
        """The plant's ``offset_pose`` when the task draws a start pose (else None)."""
        cfg = self.config
        if not cfg.start_offsets:
            return None
        comp = self.master.components[cfg.plant]
        offset = getattr(comp, "offset_pose", None)
        if not callable(offset):
            keys = ", ".join(f"task.start_{name}" for name, _, _ in cfg.start_offsets)
            raise ConfigurationError(
                f"{keys}: the plant component {cfg.plant!r} ({type(comp).__name__}) cannot "
                f"move its start pose (it has no offset_pose method); expected a plant such "
                f"as plant:LaelapsPlant or plant:MinimalPlant")
        return offset

    def _draw_episode(self) -> None:
        """The task's per-episode draws, in a fixed order from the seeded generator:
        the tunable parameters (set), the start pose (applied), the latency."""
        m, rng = self.master, self.np_random
        self._drawn = {name: float(rng.uniform(lo, hi)) for name, lo, hi in self._randomized}
        for name, value in self._drawn.items():
            m.set(name, value)
        slope = self._drawn.get(f"{self.config.plant}.ramp_angle_deg")
        if slope is not None:
            self._set_slope(slope)
            if self._course is not None:                 # measured along the new ground
                self._course = self._course_terrain()
        offsets = self.config.start_offsets
        if offsets and self._offset_pose is not None:
            pose = {name: float(rng.uniform(lo, hi)) for name, lo, hi in offsets}
            self._offset_pose(**pose)
            self._drawn.update({f"start.{name}": value for name, value in pose.items()})
        lo, hi = self._latency_range
        self._latency = lo if lo == hi else int(rng.integers(lo, hi + 1))
        if hi > 0:
            self._drawn["obs_latency"] = self._latency * m.step_size

    def _set_slope(self, angle_deg: float) -> None:
        """The slope the progress is measured along and the pitch limit widened by, deg:
        the task's, or an episode's drawn ``plant.ramp_angle_deg``."""
        self._ramp = math.radians(angle_deg)
        self._pitch_limit = self.config.max_pitch + abs(self._ramp)

    @property
    def observation_names(self) -> tuple[str, ...]:
        """What each observation entry holds, in order (see :data:`OBSERVABLE`)."""
        return self.config.observe

    @property
    def start_count(self) -> int:
        """How many distinct starts the start jitter draws from: 0 .. ``start_count - 1``
        master steps of neutral trotting (1 without jitter).

        Without ``randomize``, ``config.randomize_parameters``, a start-pose draw or sensor
        noise an episode of a deterministic policy depends on its start alone, so this
        many episodes are all the task has; ``reset(options={"start_steps": k})`` runs
        start k.
        """
        return start_count(self.config.start_jitter, self.master.step_size)

    def centres(self, action: np.ndarray) -> np.ndarray:
        """Ellipse centres (m) for an action in [-1, 1]: ``xc1..4, yc1..4``."""
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        return self._centre_mid + self._centre_half * a

    def apply_action(self, action: np.ndarray) -> None:
        """Set the controller's ellipse centres for ``action`` without stepping: for tools
        that step the master themselves, sample by sample."""
        for name, value in zip(self._action_names, self.centres(action), strict=True):
            self.master.set(name, float(value))

    def observe(self) -> np.ndarray:
        """The observation of the master's present state (float32, the task's order),
        without the task's sensor latency and noise."""
        return self._finish(self._measure(), noisy=False)

    def _measure(self) -> np.ndarray:
        """The observed values of the present state, as the plant gives them."""
        m = self.master
        return np.array([m.get(n) for n in self._obs_names])

    def _finish(self, values: np.ndarray, noisy: bool) -> np.ndarray:
        """An observation from measured values: ``y`` from the episode's start, the
        sensor noise when ``noisy``, angles clipped to +-pi, float32."""
        obs = values.copy()
        obs[self._obs_y] -= self._y0
        if noisy:
            obs += self._noise_std * self.np_random.standard_normal(len(obs))
        obs[self._obs_angles] = np.clip(obs[self._obs_angles], -math.pi, math.pi)
        return obs.astype(np.float32)

    def _observation(self) -> np.ndarray:
        """What the agent sees at an agent-step boundary: the measurement of
        ``obs_latency`` before it, with the sensor noise."""
        values = self._history[0] if self._latency else self._measure()
        return self._finish(values, self._noisy)

    def _position(self) -> tuple[float, float]:
        cfg = self.config
        return self.master.get(f"{cfg.plant}.body.x"), self.master.get(f"{cfg.plant}.body.y")

    def _info(self, **extra: Any) -> dict[str, Any]:
        x, y = self._position()
        info = {"time": self.master.time - self._episode_start, "distance": self._progress,
                "drift": y - self._y0, "x": x, "y": y, "start_steps": self._start_steps}
        for name, full in self._extra_info:
            info[name] = self.master.get(full)
        if self._drawn:
            info["randomized"] = dict(self._drawn)
        info.update(extra)
        return info

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Restore the initial snapshot (no re-instantiation) and return (obs, info).

        ``options={"start_steps": k}`` starts after k master steps of neutral trotting
        (0 <= k < :attr:`start_count`) instead of the seeded draw; ``info["start_steps"]``
        says which start an episode had.
        """
        super().reset(seed=seed)
        m = self.master
        chosen = self._chosen_start(options)
        m.restore(self._initial)
        self._draw_episode()
        if self._randomize is not None:
            self._randomize(m, self.np_random)
        n = 0
        if self.config.start_jitter > 0:
            self.apply_action(np.zeros(8))
            n = int(self.np_random.integers(0, self.start_count))
            n = n if chosen is None else chosen
            try:
                for _ in range(n):
                    m.step()
            except StepFailed as exc:
                raise RuntimeError(f"LaelapsEnv.reset(): the plant failed during the "
                                   f"start jitter: {exc}") from exc
        self._start_steps = n
        self._episode_start = m.time
        self._x0, self._y0 = self._position()
        if self._course is not None and self.config.goal == "end":
            self._goal_x = self._course.course_end(self._y0)
        self._progress, self._drift = 0.0, 0.0
        self._heading = abs(m.get(self._angle_names[2]))
        self._needs_reset = False
        if self._latency:
            first = self._measure()
            self._history = deque([first] * (self._latency + 1), maxlen=self._latency + 1)
        return self._observation(), self._info()

    def _chosen_start(self, options: dict | None) -> int | None:
        """The ``start_steps`` of reset's options, checked (None: draw it)."""
        if not options or options.get("start_steps") is None:
            return None
        k = options["start_steps"]
        count = self.start_count
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 0 <= k < count:
            raise ValueError(f"reset option start_steps must be an integer in 0..{count - 1} "
                             f"(the start jitter's steps), got {k!r}")
        return int(k)

    def step(self, action):
        """Hold the action for one agent period; return obs, reward, terminated, truncated, info."""
        if self._needs_reset:
            raise RuntimeError("LaelapsEnv.step() before reset() (or after the episode ended)")
        action = np.asarray(action, dtype=float).reshape(-1)
        if action.shape != (8,) or not np.all(np.isfinite(action)):
            raise ValueError(f"action must be 8 finite values in [-1, 1], got {action!r}")
        cfg, m = self.config, self.master
        self.apply_action(action)
        failure = None
        n, latency = self._steps_per_action, self._latency
        try:
            for i in range(n):
                m.step()
                if latency and i >= n - 1 - latency:   # the samples the boundary may need
                    self._history.append(self._measure())
        except StepFailed as exc:
            failure = str(exc)
        x, y = self._position()
        roll, pitch, yaw = (m.get(n) for n in self._angle_names)
        progress = self._distance(x)
        drift = abs(lateral_offset(y, self._y0))
        heading = abs(yaw)
        reward = (cfg.w_forward * (progress - self._progress) - cfg.w_drift * (drift - self._drift)
                  - cfg.w_heading * (heading - self._heading))
        self._progress, self._drift, self._heading = progress, drift, heading
        if failure is not None:
            obs = np.zeros(len(self._obs_names), dtype=np.float32)
            self._needs_reset = True
            reward -= cfg.fall_penalty
            return obs, float(reward), True, False, self._info(reason="plant failure",
                                                               failure=failure)
        obs = self._observation()
        reason = None
        if abs(roll) > cfg.max_roll:
            reason = "roll"
        elif abs(pitch) > self._pitch_limit:
            reason = "pitch"
        elif abs(yaw) > cfg.max_yaw:
            reason = "yaw"
        elif drift > cfg.max_lateral:
            reason = "lateral drift"
        elif (x >= self._goal_x) if cfg.goal == "end" else (progress >= cfg.goal_distance):
            reason = "goal"
        terminated = reason is not None
        if terminated and reason != "goal":
            reward -= cfg.fall_penalty
        elapsed = m.time - self._episode_start
        truncated = not terminated and elapsed >= cfg.time_limit - 0.5 * m.step_size
        self._needs_reset = terminated or truncated
        info = self._info(reason=reason or ("time limit" if truncated else None),
                          success=reason == "goal")
        return obs, float(reward), terminated, truncated, info

    def close(self) -> None:
        """Terminate the master's components."""
        self.master.terminate()


@dataclass(frozen=True)
class ScenarioEnvFactory:
    """A picklable ``() -> LaelapsEnv`` for a scenario file (for training workers).

    Parameters
    ----------
    scenario : str
        Path of the scenario file.
    config : EnvConfig, optional
        Task settings. None (default): the scenario's own
        (:meth:`EnvConfig.from_scenario`, with settings and overlays applied).
    settings : tuple of (name, value)
        Component options or parameters changed from the file's (``LaelapsEnv``'s
        ``settings``), as pairs so that the factory stays hashable.
    overlays : tuple of str or dict
        Overlay files (absolute paths) or tables merged over the scenario file before
        ``settings`` (``LaelapsEnv``'s ``overlays``).
    """

    scenario: str
    config: EnvConfig | None = None
    settings: tuple[tuple[str, Any], ...] = ()
    overlays: tuple[str | dict[str, Any], ...] = ()

    def __call__(self) -> LaelapsEnv:
        return LaelapsEnv(scenario=self.scenario, config=self.config,
                          settings=dict(self.settings), overlays=self.overlays)
