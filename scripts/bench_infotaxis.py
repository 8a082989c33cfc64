"""Infotaxis's cost per robot-step, batched over worlds as the benchmark runs it.

    OMP_NUM_THREADS=1 python scripts/bench_infotaxis.py        # ~1 minute on a 2-core machine

For each case (task, plain or space-aware, compiled scores or their numpy statement): ``--trials`` test
trials of the task on one recorded plume, the controller's own time (belief update and move choice, the
env's step excluded) divided by the robot-steps it decided; medians over ``--repeats``. The goal (the
benchmark issue): <= 2 ms per robot-step on this machine. Writes results/bench_infotaxis.json.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

from experiments.studies.benchmark import infotaxis_for
from odor_marl import make_config
from odor_marl.evaluation.monte_carlo import record_plume, run_trials
from odor_marl.io import write_json
from odor_marl.plume import compiled
from odor_marl.world.detection import stored_detection_map


class Timed:
    """A controller whose ``act`` time and decided robot-steps are counted."""

    def __init__(self, controller) -> None:
        self.controller, self.action_model = controller, controller.action_model
        self.seconds, self.robot_steps = 0.0, 0

    def reset(self, batch_size: int, n_robots: int) -> None:
        self.controller.reset(batch_size, n_robots)

    def act(self, obs, sensed):
        start = time.perf_counter()
        out = self.controller.act(obs, sensed)
        self.seconds += time.perf_counter() - start
        self.robot_steps += int(sensed.running.sum())
        return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=["search_lateral_v0", "search_two_sources_v0"])
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default="results/bench_infotaxis.json")
    args = parser.parse_args()
    rows = []
    for task in args.tasks:
        config = make_config(f"{task}_test")
        detection = stored_detection_map(config)
        plume = record_plume(config, args.trials, 0)
        for space_aware in (False, True):
            for numba in (True, False):
                compiled.USE_NUMBA = numba
                costs = []
                for _ in range(args.repeats):
                    timed = Timed(infotaxis_for(config, detection, 0.1, space_aware))
                    run_trials(timed, config, args.trials, 0, plume=plume)
                    costs.append(1e3 * timed.seconds / timed.robot_steps)
                compiled.USE_NUMBA = True
                row = {"task": task, "robots": config.n_robots, "space_aware": space_aware, "numba": numba,
                       "ms_per_robot_step": statistics.median(costs), "runs": costs}  # fmt: skip
                rows.append(row)
                print(f"{task} (N = {config.n_robots}), {'space-aware' if space_aware else 'plain'}, "
                      f"{'numba' if numba else 'numpy'}: {row['ms_per_robot_step']:.3f} ms per robot-step")
    machine = {"cpus": os.cpu_count(), "python": platform.python_version()}
    write_json(args.out, {"machine": machine, "trials": args.trials, "rows": rows})


if __name__ == "__main__":
    main()
