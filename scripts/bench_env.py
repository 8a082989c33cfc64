"""Env speed: reset time, steps per second and whole episodes, for the paper preset and an 8-robot one.

    python scripts/bench_env.py            # ~1 minute on a 2-core machine

Episodes use random actions (and one row a robot that stands still, so every episode runs its full 60
steps); an episode's time includes its reset (the 45 s plume warm-up). Also the
batched core at B = 200 worlds, which the evaluator and trainers use. Medians over the repeats.
Writes results/bench_env.json.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import odor_marl  # noqa: F401  isort: skip  (first: it pins the numeric code paths before numpy loads)
import numpy as np

from odor_marl import SearchCore, make_config, parallel_env
from odor_marl.io import write_json


def bench_env(name: str, episodes: int, **overrides) -> dict:
    env = parallel_env(name, **overrides)
    rng = np.random.default_rng(0)
    size = env.config.action_size
    resets, episode_s, step_s, steps = [], [], [], []
    for ep in range(episodes):
        start = time.perf_counter()
        env.reset(seed=ep)
        resets.append(time.perf_counter() - start)
        n = 0
        t0 = time.perf_counter()
        while env.agents:
            if overrides:  # the full-length case: direct model, no turn, step 0 (the robot never leaves)
                env.step({a: np.array([0.0, -1.0]) for a in env.agents})
            else:
                env.step({a: rng.uniform(-1, 1, size) for a in env.agents})
            n += 1
        step_s.append((time.perf_counter() - t0) / n)
        episode_s.append(time.perf_counter() - start)
        steps.append(n)
    return {
        "preset": name,
        "robots": env.config.n_robots,
        "reset_s": statistics.median(resets),
        "steps_per_s": 1.0 / statistics.median(step_s),
        "episode_s": statistics.median(episode_s),
        "mean_episode_steps": float(np.mean(steps)),
    }


def bench_core(name: str, batch: int, n_steps: int) -> dict:
    core = SearchCore(make_config(name), batch_size=batch)
    start = time.perf_counter()
    core.reset(seed=0)
    reset_s = time.perf_counter() - start
    actions = np.random.default_rng(0).uniform(-1, 1, (batch, core.n_robots, 3))
    start = time.perf_counter()
    for _ in range(n_steps):
        core.step(actions)
    per_step = (time.perf_counter() - start) / n_steps
    return {"preset": name, "batch": batch, "reset_s": reset_s, "world_steps_per_s": batch / per_step}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--out", default="results/bench_env.json")
    args = parser.parse_args()
    envs = [bench_env(name, args.episodes) for name in ("paper", "multi_8x3")]
    envs.append({**bench_env("paper", args.episodes, action_model="direct"), "preset": "paper, 60 full steps"})
    core = bench_core("paper", 200, 20)
    print("| preset | robots | reset | env steps/s | episode incl. reset (median) | mean steps |")
    print("|---|---|---|---|---|---|")
    for r in envs:
        print(f"| {r['preset']} | {r['robots']} | {r['reset_s'] * 1e3:.0f} ms | {r['steps_per_s']:.0f} "
              f"| {r['episode_s']:.3f} s | {r['mean_episode_steps']:.0f} |")  # fmt: skip
    print(f"\nbatched core, {core['preset']}, B = {core['batch']}: reset {core['reset_s']:.2f} s, "
          f"{core['world_steps_per_s']:.0f} world-steps/s")  # fmt: skip
    machine = {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()}
    write_json(args.out, {"machine": machine, "envs": envs, "core": core})


if __name__ == "__main__":
    main()
