"""The docs' page per preset and task (docs/env/presets/): what it is, how it differs from ``paper``, and a GIF of
its episode seed 0 driven by a controller that does well there (the teacher in the paper's worlds and the
multi-robot presets, infotaxis on the benchmark's tasks).

    python scripts/docs_presets.py            # the pages and the GIFs (~2 minutes)
    python scripts/docs_presets.py --check    # exit 1 if a page differs from what the presets say now (no GIFs)

The pages are generated from ``odor_marl.world.config.PRESETS`` and ``odor_marl.world.tasks.TASKS``, so a changed preset
shows up as a stale page (``tests/test_docs.py`` runs ``--check``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import odor_marl  # isort: skip  (first: it pins the numeric code paths)
from odor_marl.world.config import make_config
from odor_marl.world.tasks import TASKS

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "env" / "presets"
#: The training presets with a page; each page names its test preset(s) too.
PAGES = ("paper", "paper_calibrated", "multi_4x2", "multi_8x3", *[t for t in TASKS if t != "paper"])
WHAT = {
    "paper": "The paper's world, literally: one robot, one source at (5, 0) m, the robot starting in the "
    "rectangle x 23-27 m, y +-2 m facing the source, 60 steps of 1 s, the Levy action of Eqs. 11-13, "
    "observations C_t and dC_t, Eq. 14's reward. The wind meanders with Farrell's corner noise at gain 5 "
    "(~9 degrees).",
    "paper_calibrated": "The paper's world with the wind's meander calibrated (noise gain 1.8, ~3.3 degrees) so "
    "that the teacher succeeds in ~85 % of the tests, as the paper's does.",
    "multi_4x2": "Four robots, two sources 8 m apart across the wind; each robot also observes the wind in its "
    "frame, its heading and its three nearest neighbours.",
    "multi_8x3": "Eight robots, three sources, the large 60 x 30 m arena.",
}
#: One line per page for the index.
SHORT = {
    "paper": "the paper's world, literally (wind meander gain 5)",
    "paper_calibrated": "the paper's world with the meander calibrated (gain 1.8): the teacher at ~85 %",
    "multi_4x2": "four robots, two sources",
    "multi_8x3": "eight robots, three sources, the large arena",
    "search_lateral_v0": "benchmark: starts off the plume's axis, to either side",
    "search_meander_v0": "benchmark: lateral starts under the paper's meander",
    "search_sparse_v0": "benchmark: lateral starts, five times fewer puffs",
    "search_far_v0": "benchmark: the large arena, far lateral starts",
    "search_team_v0": "benchmark: two robots from far lateral starts",
    "search_two_sources_v0": "benchmark: three robots, two sources 16 m apart",
    "search_far_v1": "benchmark v1: the source drawn per episode in a 25 x 20 m region, the position observed",
    "search_meander_v1": "benchmark v1: search_far_v1 under the paper's meander",
    "search_team_v1": "benchmark v1: two robots in search_far_v1's world, 50 steps",
}
TESTS = {"paper": ("paper_test", "paper_wide_test"), "paper_calibrated": ("paper_calibrated_test",)}


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list | tuple):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    return str(value)


def differences(name: str) -> list[tuple[str, str, str]]:
    """(field, this preset's value, paper's value) for every field that differs from ``paper``."""
    this, ref = make_config(name).to_dict(), make_config("paper").to_dict()
    rows = [(k, _fmt(v), _fmt(ref.get(k))) for k, v in this.items() if k != "plume" and v != ref.get(k)]
    rows += [(f"plume.{k}", _fmt(v), _fmt(ref["plume"][k])) for k, v in this["plume"].items()
             if v != ref["plume"][k]]  # fmt: skip
    return rows


def page(name: str) -> str:
    config = make_config(name)
    task = TASKS.get(name) if name not in WHAT else None
    what = task.why if task is not None else WHAT[name]
    tests = TESTS.get(name, (f"{name}_test",) if f"{name}_test" in odor_marl.PRESETS else ())
    p = config.plume
    lines = [f"# `{name}`", "", what, ""]
    if task is not None:
        lines += ["A benchmark task ([Benchmark](../../benchmark.md)): its blind ceiling and every baseline's "
                  "success and odour share are on that page.", ""]  # fmt: skip
    lines += [
        "```python",
        "import odor_marl",
        "",
        f'env = odor_marl.parallel_env("{name}")',
        "observations, infos = env.reset(seed=0)",
        "```",
        "",
        f"![{name}, episode seed 0]({name}.gif)",
        "",
        "| | |",
        "|---|---|",
        f"| robots / sources | {config.n_robots} / {len(p.sources)} at {_fmt(p.sources)} m |" if config.source_region
        is None else f"| robots / sources | {config.n_robots} / {len(p.sources)}, drawn per episode in x "
        f"{_fmt(config.source_region[:2])} m, y {_fmt(config.source_region[2:])} m (`source_region`) |",
        f"| arena | x {_fmt(p.x_min)}-{_fmt(p.x_max)} m, y {_fmt(p.y_min)}-{_fmt(p.y_max)} m |",
        f"| starts | x {_fmt(config.start_x)} m, y {_fmt(config.start_y)} m"
        + (" (either side)" if config.start_mirror else "")
        + (", facing the source" if config.start_heading is not None else ", any heading") + " |",
        f"| steps | {config.max_steps} of {_fmt(config.step_duration)} s |",
        f"| observations | {', '.join(config.observations)} |",
        f"| action model | {config.action_model} |",
        f"| test preset | {', '.join(f'`{t}` (every seed + 10^6)' if t.endswith('_test') and t != 'paper_wide_test' else f'`{t}`' for t in tests) or '-'} |",  # noqa: E501
        "",
    ]
    diff = differences(name)
    if diff:
        lines += ["Fields that differ from `paper`:", "", "| field | here | `paper` |", "|---|---|---|"]
        lines += [f"| `{k}` | {v} | {r} |" for k, v, r in diff] + [""]
    lines += [f"The GIF: episode seed 0, driven by {controller_name(name)} (`python scripts/docs_presets.py`).", ""]
    return "\n".join(lines)


def controller_name(name: str) -> str:
    return "infotaxis (detection threshold 0.1)" if name not in WHAT else "the teacher (Fuzzy Levy Taxis)"


def controller(name: str):
    config = make_config(name)
    if name not in WHAT:
        from experiments.studies.benchmark import infotaxis_for
        from odor_marl.world.detection import stored_detection_map

        return infotaxis_for(config, stored_detection_map(config), 0.1, space_aware=False)
    from baselines import CONTROLLERS

    return CONTROLLERS["teacher"]()


def gif(name: str, path: Path) -> Path:
    """Episode seed 0 of ``name`` with its controller: at most 60 frames (every k-th step), small, for the site."""
    import numpy as np

    from odor_marl.envs.rendering import render_frame, save_video
    from odor_marl.evaluation.controller import env_actions

    policy = controller(name)
    env = odor_marl.parallel_env(name, action_model=policy.action_model)
    env.reset(seed=0)
    policy.reset(1, env.core.config.n_robots)
    every = -(-env.core.config.max_steps // 60)
    trajectory = [env.core.pos[0].copy()]
    frames = [render_frame(env.core, np.array(trajectory), dpi=40)]
    while env.agents:
        env.step(env_actions(env, policy))
        trajectory.append(env.core.pos[0].copy())
        if len(trajectory) % every == 1 or not env.agents:
            frames.append(render_frame(env.core, np.array(trajectory), dpi=40))
    return save_video(frames, path, fps=4.0)


def index() -> str:
    rows = ["# Presets and tasks", "",
            "Each preset is a `SearchConfig`; `odor_marl.parallel_env(NAME)` builds its env, `--config NAME` "
            "selects it on the command line. A `*_test` preset is its training preset with every plume and start "
            "seed shifted by 10^6, so tests never replay training episodes.", "",
            "| preset | robots / sources | steps | what |", "|---|---|---|---|"]  # fmt: skip
    for name in PAGES:
        c = make_config(name)
        sources = len(c.plume.sources)
        rows.append(f"| [`{name}`]({name}.md) | {c.n_robots} / {sources} | {c.max_steps} | {SHORT[name]} |")
    return "\n".join(rows) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="compare the pages with the presets; write nothing")
    args = parser.parse_args()
    pages = {OUT / f"{name}.md": page(name) for name in PAGES} | {OUT / "index.md": index()}
    if args.check:
        stale = [p.name for p, text in pages.items() if not p.is_file() or p.read_text() != text]
        if stale:
            print(f"stale preset pages: {', '.join(stale)}; run python scripts/docs_presets.py", file=sys.stderr)
            return 1
        print(f"{len(pages)} preset pages current")
        return 0
    OUT.mkdir(parents=True, exist_ok=True)
    for path, text in pages.items():
        path.write_text(text)
    from tqdm import tqdm

    for name in tqdm(PAGES, desc="GIFs"):
        out = gif(name, OUT / f"{name}.gif")
        print(f"wrote {out.relative_to(ROOT)} ({out.stat().st_size / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
