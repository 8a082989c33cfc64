"""The search task: N robots, K sources, one plume. ``SearchConfig`` plus the named presets.

``make_config("paper", n_robots=4)`` takes a preset name, a ``SearchConfig``, a dict, or a path to a
YAML/JSON file, then applies overrides; an override may name a ``SearchConfig`` field or a
``PlumeConfig`` field (the two sets do not overlap).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from odor_marl.checks import (
    check_bool,
    check_choice,
    check_int,
    check_number,
    coerce_numbers,
    did_you_mean,
    load_yaml,  # fmt: skip
)
from odor_marl.plume.config import PlumeConfig, steps
from odor_marl.plume.factory import check_model
from odor_marl.seeds import TEST_OFFSET
from odor_marl.world.actions import ACTION_MODELS, LEVY_BOUNDS
from odor_marl.world.observations import FEATURES
from odor_marl.world.tasks import benchmark_presets

#: The robots' sensor drops each puff beyond 3 puff radii, as pompy's ConcentrationArrayGenerator
#: (``kernel_rad_mult=3``) does, from whose arrays the authors' robots read. The exact Gaussian sum
#: (``conc_cutoff=None``, pompy's point sampler) also carries tails down to 1e-300 that no sensor
#: detects; a controller keyed to the sign of dC learns to follow them (``scripts/sensor_tails.py``;
#: README, "Calibrating the teacher"), so the task's default is the authors' truncation.
SENSOR_CUTOFF = 3.0


def task_plume(**fields: Any) -> PlumeConfig:
    """A ``PlumeConfig`` with the search task's sensor cut-off (``SENSOR_CUTOFF``) unless ``fields`` set one."""
    return PlumeConfig(**({"conc_cutoff": SENSOR_CUTOFF} | fields))


#: ``SearchConfig.reward``: Eq. 14, the authors' code of it, ours without the shaping term (the compiled step's codes
#: are the indices).
REWARDS = ("paper", "authors", "no shaping")


@dataclass(frozen=True)
class SearchConfig:
    """Robots, actions, observations and rewards. Lengths in m, angles in rad, times in s.

    Task: ``n_robots`` robots start uniformly in the box ``start_x`` x ``start_y`` with heading
    ``start_heading`` (None: uniform), reflected across y = 0 with probability 1/2 if ``start_mirror``
    (a box on one side of the plume's axis becomes a start on either side); each step lasts
    ``step_duration`` s of plume time; a robot succeeds within ``success_radius`` of a source, fails when
    it leaves the area, and is truncated after ``max_steps`` steps. ``seed_offset`` is added to every
    episode seed (so ``paper_test`` draws plumes and starts no training seed gives). With
    ``end_when_all_found`` the episode ends once every source is found (each source can be found once;
    robots reaching it in the same step all get the reward).

    Action models (actions are Box(-1, 1), clipped): ``levy`` (the paper, Eqs. 11-13): 3 numbers
    rescaled linearly to mu in ``mu_bounds``, alpha in ``alpha_bounds``, beta in ``beta_bounds``; step
    M_l = ``levy_min_step`` * rnd^(1 / (1 - mu)) capped at ``max_step``. ``direct``: 2 numbers, the
    turn in [-max_turn, max_turn] and the step in [0, max_step]. ``wind`` (ours): 2 numbers, the new
    heading as an offset in [-max_turn, max_turn] from the local upwind direction (0: upwind, +-pi/2:
    across the wind) and the step in [0, max_step], so surging and casting are constant actions.

    Observations: the features named in ``observations`` (``odor_marl.world.observations.FEATURES``), concatenated;
    readings are clipped to [0, reading_max], wind to +-wind_max; ``n_neighbours`` nearest other robots for the
    "neighbours" feature. Memory features (``odor_marl.world.observations``): a detection is a reading above
    ``memory_threshold``; the time since the last one (or the start) is capped at ``memory_horizon`` s; the trace of
    readings decays with time constant ``trace_tau`` s. The "belief" feature (``odor_marl.world.belief``): the
    Bayesian belief over the source position that infotaxis keeps, on the world's stored detection map with a
    hit being a reading above ``belief_threshold`` (one of the map's thresholds), one belief per team
    (``belief_team``) or per robot, summarised in the robot's frame.

    Reward (Eq. 14): ``success_reward`` at a source, ``boundary_penalty`` on leaving the area, else
    ``step_penalty`` + C / ``reward_c0`` * cos(theta_u - theta_a) ("paper"), or with the step length as
    an extra factor, the authors' code ("authors"), or ``step_penalty`` alone ("no shaping", ours: success
    and leaving as in Eq. 14, no pay for heading upwind in odour). Sensor: the plume's concentration without the puffs
    beyond ``plume.conc_cutoff`` radii (default ``SENSOR_CUTOFF``, see ``task_plume``), additive Gaussian noise of std
    ``sensor_noise`` (reading units), then readings below ``detection_threshold`` read 0.

    ``frozen_agents``: finished robots stay in ``agents`` as frozen, zero-reward agents until the episode
    ends (for libraries that need every agent every step); otherwise they leave, as PettingZoo asks.

    ``source_region`` (ours; None, the paper's fixed source, by default): (x_lo, x_hi, y_lo, y_hi) in the area,
    where each episode draws the first source uniformly (the others keep their offsets from it), so that a robot's
    position tells nothing about where the source is. The world moves the plume with it: the plume is simulated
    on ``plume_domain`` (``plume``'s area grown by whole wind-grid cells so that every drawn plume covers the
    area) with its own sources, and a robot at r reads it at r - d, d being the episode's offset of the drawn
    source from ``plume.sources[0]``.
    """

    plume: PlumeConfig = field(default_factory=task_plume)
    n_robots: int = 1
    start_x: tuple[float, float] = (23.0, 27.0)
    start_y: tuple[float, float] = (-2.0, 2.0)
    start_heading: float | None = math.pi
    start_mirror: bool = False
    seed_offset: int = 0
    max_steps: int = 60
    step_duration: float = 1.0
    success_radius: float = 2.0
    end_when_all_found: bool = True
    action_model: str = "levy"
    mu_bounds: tuple[float, float] = LEVY_BOUNDS[0]
    alpha_bounds: tuple[float, float] = LEVY_BOUNDS[1]
    beta_bounds: tuple[float, float] = LEVY_BOUNDS[2]
    levy_min_step: float = 0.5
    max_step: float = 1.0
    max_turn: float = math.pi
    observations: tuple[str, ...] = ("concentration", "concentration_change")
    n_neighbours: int = 0
    memory_threshold: float = 0.1
    memory_horizon: float = 60.0
    trace_tau: float = 5.0
    belief_threshold: float = 0.1
    belief_team: bool = True
    reading_max: float = 1e4
    wind_max: float = 50.0
    reward: str = "paper"
    reward_c0: float = 30.0
    success_reward: float = 20.0
    boundary_penalty: float = -10.0
    step_penalty: float = -1.0
    sensor_noise: float = 0.0
    detection_threshold: float = 0.0
    frozen_agents: bool = False
    source_region: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        coerce_numbers(self)
        if isinstance(self.plume, dict):
            object.__setattr__(self, "plume", task_plume(**self.plume))
        if not isinstance(self.plume, PlumeConfig):
            raise ValueError(f"plume must be a PlumeConfig or a dict of its fields, got {type(self.plume).__name__}")
        check_model(self.plume.model)  # an unknown plume model is refused here, naming the field
        if isinstance(self.observations, str):  # "concentration,concentration_change" from a command line
            names = tuple(o.strip() for o in self.observations.split(",") if o.strip())
            object.__setattr__(self, "observations", names)
        if self.source_region is not None:
            if not isinstance(self.source_region, list | tuple) or len(self.source_region) != 4:
                raise ValueError(f"source_region must be (x_lo, x_hi, y_lo, y_hi) or None, got {self.source_region!r}")
            object.__setattr__(self, "source_region", tuple(self.source_region))
        for name in ("start_x", "start_y", "mu_bounds", "alpha_bounds", "beta_bounds", "observations"):
            value = getattr(self, name)
            if not isinstance(value, list | tuple):
                raise ValueError(f"{name} must be a sequence, got {value!r}")
            object.__setattr__(self, name, tuple(value))
        p = self.plume
        check_int("n_robots", self.n_robots, 1, 10_000)
        _check_interval("start_x", self.start_x, p.x_min, p.x_max)
        _check_interval("start_y", self.start_y, p.y_min, p.y_max)
        if self.start_heading is not None:
            check_number("start_heading", self.start_heading, -2 * math.pi, 2 * math.pi)
        check_int("seed_offset", self.seed_offset, 0, 2**61)
        check_int("max_steps", self.max_steps, 1, 10**6)
        check_number("step_duration", self.step_duration, p.puff_dt, 3600.0)
        steps("step_duration", self.step_duration, "puff_dt", p.puff_dt)
        check_number("success_radius", self.success_radius, 0.0, low_open=True)
        check_bool("start_mirror", self.start_mirror)
        if self.start_mirror:
            _check_interval("start_y (mirrored)", (-self.start_y[1], -self.start_y[0]), p.y_min, p.y_max)
        if self.source_region is not None:
            x_lo, x_hi, y_lo, y_hi = self.source_region
            _check_interval("source_region (x)", (x_lo, x_hi), p.x_min, p.x_max)
            _check_interval("source_region (y)", (y_lo, y_hi), p.y_min, p.y_max)
        boxes = [self.start_y, (-self.start_y[1], -self.start_y[0])] if self.start_mirror else [self.start_y]
        for k, (bx_lo, bx_hi, by_lo, by_hi) in enumerate(self.source_boxes):
            if self.source_region is not None and not (p.x_min < bx_lo and bx_hi < p.x_max and p.y_min < by_lo
                                                       and by_hi < p.y_max):  # fmt: skip
                raise ValueError(f"source_region={self.source_region} puts source {k} outside the area (it keeps its "
                                 f"offset from source 0): it may lie anywhere in x in [{bx_lo}, {bx_hi}], y in "
                                 f"[{by_lo}, {by_hi}]")  # fmt: skip
            for box in boxes:
                gap = math.hypot(max(self.start_x[0] - bx_hi, 0.0, bx_lo - self.start_x[1]),
                                 max(box[0] - by_hi, 0.0, by_lo - box[1]))  # fmt: skip
                if gap <= self.success_radius:
                    where = (f"at {(bx_lo, by_lo)}" if self.source_region is None else
                             f"(drawn in x in [{bx_lo}, {bx_hi}], y in [{by_lo}, {by_hi}])")  # fmt: skip
                    raise ValueError(
                        f"start box start_x={self.start_x}, start_y={box} comes within success_radius="
                        f"{self.success_radius} of source {k} {where}: robots could start at the source"
                    )
        check_choice("action_model", self.action_model, tuple(ACTION_MODELS))
        _check_interval("mu_bounds", self.mu_bounds, 1.0, 100.0, open_low=True)
        _check_interval("alpha_bounds", self.alpha_bounds, 0.0, 1.0)
        _check_interval("beta_bounds", self.beta_bounds, 0.0, 1.0)
        check_number("levy_min_step", self.levy_min_step, 0.0, 1000.0, low_open=True)
        check_number("max_step", self.max_step, self.levy_min_step if self.action_model == "levy" else 0.0, 1000.0,
                     low_open=True)  # fmt: skip
        check_number("max_turn", self.max_turn, 0.0, math.pi)
        if not self.observations:
            raise ValueError(f"observations must name at least one of {list(FEATURES)}")
        for name in self.observations:
            check_choice("observations", name, tuple(FEATURES))
        if len(set(self.observations)) != len(self.observations):
            raise ValueError(f"observations lists a feature twice: {self.observations}")
        check_int("n_neighbours", self.n_neighbours, 0, self.n_robots - 1)
        if ("neighbours" in self.observations) != (self.n_neighbours > 0):
            raise ValueError("the 'neighbours' observation needs n_neighbours >= 1, and n_neighbours needs it")
        check_number("memory_threshold", self.memory_threshold, 0.0, 1e12)
        check_number("memory_horizon", self.memory_horizon, self.step_duration, 1e7)
        check_number("trace_tau", self.trace_tau, 0.0, 1e7, low_open=True)
        check_number("belief_threshold", self.belief_threshold, 0.0, 1e12, low_open=True)
        check_bool("belief_team", self.belief_team)
        check_number("reading_max", self.reading_max, 0.0, 1e12, low_open=True)
        check_number("wind_max", self.wind_max, 0.0, 1e3, low_open=True)
        check_choice("reward", self.reward, REWARDS)
        check_number("reward_c0", self.reward_c0, 1e-6, 1e12)
        for name in ("success_reward", "boundary_penalty", "step_penalty"):
            check_number(name, getattr(self, name), -1e6, 1e6)
        check_number("sensor_noise", self.sensor_noise, 0.0, 1e6)
        check_number("detection_threshold", self.detection_threshold, 0.0, 1e12)
        check_bool("end_when_all_found", self.end_when_all_found)
        check_bool("frozen_agents", self.frozen_agents)

    @property
    def source_boxes(self) -> tuple[tuple[float, float, float, float], ...]:
        """Where each source can be, (x_lo, x_hi, y_lo, y_hi) per source (m): a point without ``source_region``."""
        s0 = self.plume.sources[0]
        if self.source_region is None:
            return tuple((sx, sx, sy, sy) for sx, sy in self.plume.sources)
        x_lo, x_hi, y_lo, y_hi = self.source_region
        return tuple((x_lo + sx - s0[0], x_hi + sx - s0[0], y_lo + sy - s0[1], y_hi + sy - s0[1])
                     for sx, sy in self.plume.sources)  # fmt: skip

    @property
    def plume_domain(self) -> PlumeConfig:
        """The plume the world simulates: ``plume`` itself, or with ``source_region`` its area grown by whole cells
        of its wind grid (the spacing, hence the wind scheme's stability, unchanged) until the plume read at r - d
        covers the area for every offset d of the region, and its grid with them."""
        p = self.plume
        if self.source_region is None:
            return p
        (dx, dy), (s0x, s0y) = p.grid_spacing, p.sources[0]
        x_lo, x_hi, y_lo, y_hi = self.source_region
        grow = [math.ceil(max(extent, 0.0) / h - 1e-9) for extent, h in
                ((x_hi - s0x, dx), (s0x - x_lo, dx), (y_hi - s0y, dy), (s0y - y_lo, dy))]  # fmt: skip
        return replace(p, x_min=p.x_min - grow[0] * dx, x_max=p.x_max + grow[1] * dx, y_min=p.y_min - grow[2] * dy,
                       y_max=p.y_max + grow[3] * dy,
                       wind_grid=(p.wind_grid[0] + grow[0] + grow[1], p.wind_grid[1] + grow[2] + grow[3]))  # fmt: skip

    @property
    def action_size(self) -> int:
        return len(ACTION_MODELS[self.action_model].names)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON/YAML friendly) that ``make_config`` accepts back."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "plume"}
        if d["source_region"] is None:  # absent from a v0 config's dict, so its digests and stored configs stay
            del d["source_region"]
        return {"plume": self.plume.to_dict(), **json.loads(json.dumps(d))}


def _check_interval(name: str, value: tuple[float, float], low: float, high: float, open_low: bool = False) -> None:
    if len(value) != 2:
        raise ValueError(f"{name} must be a (low, high) pair, got {value!r}")
    check_number(f"{name}[0]", value[0], low, high, low_open=open_low)
    check_number(f"{name}[1]", value[1], value[0], high)


def _multi(n_robots: int, sources: tuple[tuple[float, float], ...], **plume: Any) -> dict[str, Any]:
    """Common settings of the multi-robot presets: local wind, heading and the nearest 3 neighbours."""
    return {
        "n_robots": n_robots,
        "observations": ("concentration", "concentration_change", "wind", "heading", "neighbours"),
        "n_neighbours": min(3, n_robots - 1),
        "plume": task_plume(sources=sources, **plume),
    }


#: The calibrated world's wind meander: the noise gain at which the teacher succeeds in ~85 % of the
#: faithful test's trials, as the paper's teacher did (``odor-marl study calibrate``; README, "Two worlds").
CALIBRATED_NOISE_GAIN = 1.8

#: Named configurations. ``paper``: the paper's training environment (the authors' code: starts in
#: x in [23, 27], y in [-2, 2], facing upwind). ``paper_test``: its test environment, faithful: the same
#: start rectangle (the paper tests from "the rectangle area shown in Figure 2"; the authors' code has
#: one) with other plume realisations (``odor_marl.seeds.TEST_OFFSET``). ``paper_wide_test``: a
#: generalisation test from a box 2.5 x wider and 1.5 x deeper, x in [20, 30], y in [-3, 3].
#: ``paper_calibrated`` / ``paper_calibrated_test``: the same pair with the wind meander calibrated.
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "paper_test": {"seed_offset": TEST_OFFSET},
    "paper_wide_test": {"start_x": (20.0, 30.0), "start_y": (-3.0, 3.0), "seed_offset": TEST_OFFSET},
    "paper_calibrated": {"plume": {"noise_gain": CALIBRATED_NOISE_GAIN}},
    "paper_calibrated_test": {"seed_offset": TEST_OFFSET, "plume": {"noise_gain": CALIBRATED_NOISE_GAIN}},
    "multi_4x2": {
        **_multi(4, ((5.0, -4.0), (5.0, 4.0))),
        "start_x": (25.0, 35.0),
        "start_y": (-6.0, 6.0),
        "max_steps": 100,
    },
    "multi_8x3": {
        **_multi(
            8,
            ((5.0, -8.0), (12.0, 0.0), (5.0, 8.0)),
            x_max=60.0,
            y_min=-15.0,
            y_max=15.0,
            wind_grid=(31, 16),
            max_puffs=2500,
        ),  # fmt: skip
        "start_x": (35.0, 50.0),
        "start_y": (-10.0, 10.0),
        "max_steps": 150,
    },
}

PRESETS.update(benchmark_presets())  # the benchmark's tasks (odor_marl.world.tasks), search_*_v0 and their tests

_SEARCH_FIELDS = {f.name for f in fields(SearchConfig)}
_PLUME_FIELDS = {f.name for f in fields(PlumeConfig) if f.init}


def make_config(config: str | Path | SearchConfig | dict | None = "paper", _bases: tuple[str, ...] = (),
                **overrides: Any) -> SearchConfig:  # fmt: skip
    """Resolve a preset name, a config, a dict of fields, or a YAML/JSON file, then apply ``overrides``.

    A file holds a mapping of fields, optionally ``base: <preset or file>`` and ``plume: {...}``.
    """
    if config is None:
        config = "paper"
    if isinstance(config, SearchConfig):
        base = config
    elif isinstance(config, dict):
        base = _from_dict(config, _bases)
    elif isinstance(config, str | Path) and str(config) in PRESETS:
        base = _from_dict(PRESETS[str(config)])
    elif isinstance(config, str | Path) and Path(config).suffix.lower() in (".json", ".yaml", ".yml"):
        path = Path(config)
        if not path.is_file():
            raise ValueError(f"config file {path} does not exist")
        if str(path.resolve()) in _bases:
            raise ValueError(f"config file {path} is its own base (base: chain {' -> '.join(_bases)})")
        text = path.read_text()
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            data = load_yaml(text)
        if not isinstance(data, dict):
            raise ValueError(f"config file {path} must hold a mapping of fields, got {type(data).__name__}")
        base = _from_dict(data, (*_bases, str(path.resolve())))
    else:
        raise ValueError(f"config {config!r} is not a preset{did_you_mean(config, PRESETS)} ({sorted(PRESETS)}), a "
                         "SearchConfig, a dict or a .json/.yaml path")  # fmt: skip
    return _apply(base, overrides)


def _from_dict(data: dict[str, Any], bases: tuple[str, ...] = ()) -> SearchConfig:
    data = dict(data)
    preset = data.pop("base", None)
    base = SearchConfig() if preset is None else make_config(preset, bases)
    return _apply(base, data)


def _apply(base: SearchConfig, overrides: dict[str, Any]) -> SearchConfig:
    search, plume = {}, {}
    for key, value in overrides.items():
        if key == "plume" and isinstance(value, dict):
            for name in value:
                if name not in _PLUME_FIELDS:
                    raise ValueError(f"unknown plume field {name!r}{did_you_mean(name, _PLUME_FIELDS)}; PlumeConfig "
                                     f"fields: {sorted(_PLUME_FIELDS)}")  # fmt: skip
            plume.update(value)
        elif key in _SEARCH_FIELDS:
            search[key] = value
        elif key in _PLUME_FIELDS:
            plume[key] = value
        else:
            raise ValueError(f"unknown config field {key!r}{did_you_mean(key, _SEARCH_FIELDS | _PLUME_FIELDS)}; "
                             f"SearchConfig fields: {sorted(_SEARCH_FIELDS)}; PlumeConfig fields: "
                             f"{sorted(_PLUME_FIELDS)}")  # fmt: skip
    if "n_robots" in search and "n_neighbours" not in search:  # the neighbour count follows fewer robots down
        k = min(base.n_neighbours, int(search["n_robots"]) - 1) if isinstance(search["n_robots"], int) else None
        if k is not None and k != base.n_neighbours:
            search["n_neighbours"] = k
            if k == 0 and "observations" not in search:
                search["observations"] = tuple(o for o in base.observations if o != "neighbours")
    plume_cfg = search.pop("plume", base.plume)
    if plume:
        plume_cfg = replace(plume_cfg, **plume)
    return replace(base, plume=plume_cfg, **search)
