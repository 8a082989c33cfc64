"""The benchmark's tasks: search problems in which odour is indispensable, as versioned presets.

The paper's task cannot tell a controller that uses odour from one that does not: from its start
rectangle, facing the source, a robot that keeps its heading reaches it ~99 % of the time. Each task
here was chosen by measurement on calibration trials (``odor-marl benchmark``, README "Benchmark") so
that on its test trials

* the **blind ceiling**, the best odour-blind policy among Straight, Upwind and searches over constant
  Levy and direct actions, is at most 35 %, and
* the best odour-using baseline reaches at least 65 %.

A task is a preset pair: ``NAME`` (training, teacher data: episode seeds from 0) and ``NAME_test``
(the same world with ``odor_marl.seeds.TEST_OFFSET`` added to every seed). The version suffix changes
whenever a task's definition does, so published numbers keep their meaning. ``why`` says what makes
odour indispensable there. Each task's detection likelihood for infotaxis ships with the package
(``odor_marl.world.detection.stored_detection_map``, from ``python scripts/detection_maps.py``).

The v0 robots observe no absolute position (the tasks' observations are the readings, the wind in the
robot frame and the heading, plus neighbours for several robots); infotaxis keeps its own position
estimate, as a real robot's odometry would.

The v1 tasks (``suite == "v1"``, beside v0, whose definitions and tables stay) are where knowing one's position is
fair: the source is drawn per episode in a 25 x 20 m region of the large arena (``source_region``), so a position
tells nothing about it, and the robots observe their position in the arena besides the v0 features. Their blind
ceiling includes the position-aware blind policies (a lawnmower sweep and a wall-reflecting walk,
``baselines.sweep``), with the same rules; a 1 m success radius keeps a blind sweep's lanes 2 m apart (with 2 m,
a sweep covered too much of the region: ``python scripts/choose_v1.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from odor_marl.seeds import TEST_OFFSET

#: The calibrated wind meander of the paper's world (``odor_marl.world.config.CALIBRATED_NOISE_GAIN``).
_GAIN = 1.8
#: Observations of the single-robot tasks: the readings, the local wind in the robot frame, the heading.
_SINGLE = ("concentration", "concentration_change", "wind", "heading")
_MULTI = (*_SINGLE, "neighbours")


@dataclass(frozen=True)
class Task:
    """A benchmark task: its preset ``fields`` (``SearchConfig`` / ``PlumeConfig``, ``plume: {...}``) and
    ``why`` odour is indispensable in it. ``reference``: kept to show the bar, not to judge odour use."""

    name: str
    why: str
    fields: dict[str, Any] = field(default_factory=dict)
    reference: bool = False

    @property
    def suite(self) -> str:
        """The task's version, "v0" or "v1" (the reference task counts as v0)."""
        return "v1" if self.name.endswith("_v1") else "v0"

    @property
    def test(self) -> str:
        """The name of the task's test preset."""
        return f"{self.name}_test"



def _single(**fields: Any) -> dict[str, Any]:
    plume = {"noise_gain": _GAIN} | fields.pop("plume", {})
    return {"observations": _SINGLE, "start_heading": None, "start_mirror": True, "plume": plume} | fields


def _multi(n_robots: int, **fields: Any) -> dict[str, Any]:
    return _single(n_robots=n_robots, n_neighbours=n_robots - 1, observations=_MULTI, **fields)


#: The large arena: 60 x 30 m (the source 5 m from the upwind edge), its wind grid at the paper's 2 m spacing.
_LARGE = {"x_max": 60.0, "y_min": -15.0, "y_max": 15.0, "wind_grid": (31, 16), "max_puffs": 2500}
_SIDE = "4-9 m to one side of the plume's axis, either side,"


def _placed(**fields: Any) -> dict[str, Any]:
    """A v1 world: the large arena, the source drawn per episode in x in [5, 30], y in [-10, 10], robots starting
    in x in [40, 55], y in [-13, 13] facing anywhere and observing their position, a 1 m success radius."""
    plume = {**_LARGE, **fields.pop("plume", {})}
    return _single(**{"observations": (*_SINGLE, "position"), "source_region": (5.0, 30.0, -10.0, 10.0),
                      "start_x": (40.0, 55.0), "start_y": (-13.0, 13.0), "start_mirror": False, "success_radius": 1.0,
                      "plume": plume, **fields})  # fmt: skip


TASKS: dict[str, Task] = {
    task.name: task
    for task in (
        Task("paper", "Reference, not a test of odour use: from the paper's start rectangle, facing the source, "
             "keeping the start heading reaches it (Straight ~99 %).", reference=True),  # fmt: skip
        Task("search_lateral_v0", f"The robot starts 10-30 m downwind and {_SIDE} facing anywhere: heading upwind "
             "never meets the source, and 80 steps leave no time to sweep the arena blind; the plume must be found "
             "by casting across the wind, towards a side only the odour tells.",
             _single(start_x=(15.0, 35.0), start_y=(4.0, 9.0), max_steps=80)),  # fmt: skip
        Task("search_meander_v0", f"The paper's own meander (noise gain 5: the wind swings ~9 degrees), from 15-30 m "
             f"downwind and {_SIDE} facing anywhere: the plume's axis wanders, so the source lies where the odour "
             "came from, not where the wind points now.",
             _single(start_x=(20.0, 35.0), start_y=(4.0, 9.0), max_steps=100, plume={"noise_gain": 5.0})),
        Task("search_sparse_v0", f"Five times fewer puffs (2 per s) and starts 10-30 m downwind and {_SIDE} facing "
             "anywhere: detections are rare and brief, so a robot must remember the last one to stay on the plume.",
             _single(start_x=(15.0, 35.0), start_y=(4.0, 9.0), max_steps=100, plume={"release_rate": 2.0})),
        Task("search_far_v0", "A 60 x 30 m arena, starts 20-45 m downwind and 6-13 m to either side, facing "
             "anywhere: far from the plume and too large to sweep blind in 150 steps.",
             _single(start_x=(25.0, 50.0), start_y=(6.0, 13.0), max_steps=150, plume=_LARGE)),  # fmt: skip
        Task("search_team_v0", "Two robots in the large arena, each starting 20-45 m downwind and 6-13 m to either "
             "side: either may find the source, but blind robots rarely do, even together.",
             _multi(2, start_x=(25.0, 50.0), start_y=(6.0, 13.0), max_steps=120, plume=_LARGE)),  # fmt: skip
        Task("search_two_sources_v0", "Three robots, two sources 16 m apart across the wind in the large arena: "
             "every source must be found, so the team must find a second plume after the first, and no source is "
             "upwind of the starts' centre.",
             _multi(3, start_x=(30.0, 50.0), start_y=(-12.0, 12.0), start_mirror=False, max_steps=150,
                    plume={**_LARGE, "sources": ((5.0, -8.0), (5.0, 8.0)), "max_puffs": 3000})),  # fmt: skip
        Task("search_far_v1", "The source anywhere in a 25 x 20 m region of the large arena, drawn per episode, the "
             "robot 10-50 m downwind of it knowing its position, 100 steps to come within 1 m: a blind sweep covers "
             "a quarter of the region, the plume leads to the source.", _placed(max_steps=100)),
        Task("search_meander_v1", "search_far_v1 in the paper's meander (noise gain 5): the plume's axis wanders, "
             "so the source lies where the odour came from, not where the wind points now.",
             _placed(max_steps=100, plume={"noise_gain": 5.0})),  # fmt: skip
        Task("search_team_v1", "Two robots in search_far_v1's world, each observing the other and its own "
             "position, 50 steps: together they sweep blind twice the area, so the time is shorter.",
             _placed(max_steps=50, n_robots=2, n_neighbours=1, observations=(*_MULTI, "position"))),  # fmt: skip
    )
}


def benchmark_presets() -> dict[str, dict[str, Any]]:
    """Every task's training and test preset (the reference task's are the paper's own)."""
    out = {}
    for task in TASKS.values():
        if not task.reference:
            out[task.name] = task.fields
            out[task.test] = {**task.fields, "seed_offset": TEST_OFFSET}
    return out


def task(name: str) -> Task:
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; tasks are {sorted(TASKS)}")
    return TASKS[name]


def gym_ids() -> dict[str, str]:
    """The Gymnasium id of every single-robot task and of the calibrated paper world -> its preset: the name in
    CamelCase with its version, ``odor_marl/SearchLateral-v0`` for ``search_lateral_v0``, ``odor_marl/Paper-v0``
    and ``odor_marl/PaperCalibrated-v0`` for the paper's presets (registered when ``odor_marl`` is imported)."""
    names = [t.name for t in TASKS.values() if t.fields.get("n_robots", 1) == 1] + ["paper_calibrated"]
    ids = {}
    for name in names:
        stem, version = (name.rsplit("_v", 1) if name.rsplit("_v", 1)[-1].isdigit() else (name, "0"))
        ids[f"odor_marl/{''.join(word.capitalize() for word in stem.split('_'))}-v{version}"] = name
    return ids
