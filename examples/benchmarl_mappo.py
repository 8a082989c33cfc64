"""MAPPO (or IPPO) with BenchMARL on ``multi_4x2`` (4 robots, 2 sources), through
``odor_marl.integrations.benchmarl.odor_search_task``: no task class to write.

BenchMARL 1.5.2 needs torchrl 0.11, so it runs in a venv of its own (``.venv-benchmarl``, made by
``scripts/test_benchmarl.sh``):

    bash scripts/test_benchmarl.sh                                   # make .venv-benchmarl, smoke-train
    .venv-benchmarl/bin/python examples/benchmarl_mappo.py --frames 40000 --frames-per-batch 2000   # minutes
    .venv-benchmarl/bin/python examples/benchmarl_mappo.py --algo ippo

BenchMARL's experiment as it is: its MAPPO / IPPO config from its yaml files, an MLP policy shared by the robots,
a critic that reads the global ``"state"`` (MAPPO) or each robot's observation (IPPO), ``--envs`` copies of the
env stepped in a ``SerialEnv``. Frames are world-steps (one world, all its robots). Robots that have finished stay
in the batch, masked by the env (zero reward, their actions ignored); BenchMARL's losses do not read the mask.
Its csv logs and json files go to a temporary folder, deleted at the end; no checkpoints, no evaluation rollouts
unless ``--eval-episodes`` is set.

Prints per iteration the episodes that ended, BenchMARL's mean return (the episode reward, mean over the robots,
over the episodes that ended) and the mean losses; exits 1 if a loss or a weight is not finite or no episode ended.
"""

from __future__ import annotations

# first: importing odor_marl pins numpy's and torch's numeric code paths before they load (odor_marl.numerics)
from odor_marl.integrations.benchmarl import odor_search_task

# isort: split
import argparse
import logging
import math
import sys
import tempfile
import time

import benchmarl
import torch
from benchmarl.algorithms import IppoConfig, MappoConfig
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.experiment.callback import Callback
from benchmarl.models.mlp import MlpConfig
from torch import nn
from tqdm import tqdm

LOSSES = ("loss_objective", "loss_critic", "loss_entropy")


class Report(Callback):
    """Prints one line per iteration and keeps what the exit status needs."""

    def __init__(self) -> None:
        super().__init__()
        self.iteration = 0
        self.episodes = 0
        self.bad: list[str] = []
        self._done = 0

    def on_batch_collected(self, batch) -> None:
        self._done = int(batch.get(("next", "done")).sum())
        self.episodes += self._done

    def on_train_end(self, training_td, group: str) -> None:
        self.iteration += 1
        losses = {k: float(training_td.get(k).mean()) for k in LOSSES if k in training_td.keys()}
        if not losses:
            self.bad.append(f"iteration {self.iteration}: no loss reported")
        self.bad += [f"iteration {self.iteration}: {k} = {v}" for k, v in losses.items() if not math.isfinite(v)]
        ret = self.experiment.mean_return  # NaN when no episode ended in this batch
        # tqdm.write: a line of its own next to BenchMARL's progress bar (on stderr)
        tqdm.write(f"iter {self.iteration:3d}  frames {self.experiment.total_frames:6d}  episodes {self._done:3d}  "
                   f"mean return {ret:9.3f}  " + "  ".join(f"{k} {v:.4g}" for k, v in losses.items()),
                   file=sys.stdout)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", choices=("mappo", "ippo"), default="mappo", help="mappo: centralised critic")
    parser.add_argument("--config", default="multi_4x2", help="odor-marl preset or config file")
    parser.add_argument("--frames", type=int, default=1200, help="world-steps to train on")
    parser.add_argument("--frames-per-batch", type=int, default=400, help="world-steps per iteration")
    parser.add_argument("--envs", type=int, default=2, help="env copies stepped in turn")
    parser.add_argument("--minibatch", type=int, default=200, help="world-steps per gradient step")
    parser.add_argument("--epochs", type=int, default=2, help="passes over each batch")
    parser.add_argument("--lr", type=float, default=3e-4)
    parser.add_argument("--eval-episodes", type=int, default=0, help="evaluation episodes after the first "
                        "iteration (0: none)")  # fmt: skip
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    start = time.perf_counter()
    logging.getLogger("torchrl").setLevel(logging.WARNING)  # not TorchRL's INFO lines on stdout
    task = odor_search_task(args.config)
    algorithm = (MappoConfig if args.algo == "mappo" else IppoConfig).get_from_yaml()
    model = MlpConfig(num_cells=[64, 64], layer_class=nn.Linear, activation_class=nn.Tanh)
    report = Report()
    with tempfile.TemporaryDirectory(prefix="benchmarl-") as folder:
        config = ExperimentConfig.get_from_yaml()
        config.max_n_frames = args.frames
        config.on_policy_collected_frames_per_batch = args.frames_per_batch
        config.on_policy_n_envs_per_worker = args.envs
        config.on_policy_minibatch_size = args.minibatch
        config.on_policy_n_minibatch_iters = args.epochs * max(1, args.frames_per_batch // args.minibatch)
        config.lr = args.lr
        config.evaluation = args.eval_episodes > 0
        config.evaluation_episodes = max(1, args.eval_episodes)
        config.evaluation_interval = args.frames_per_batch * 10**6  # only BenchMARL's first-iteration evaluation
        config.render = False
        config.loggers = ["csv"]
        config.create_json = False
        config.save_folder = folder
        config.checkpoint_interval = 0
        config.checkpoint_at_end = False
        experiment = Experiment(task=task, algorithm_config=algorithm, model_config=model, seed=args.seed,
                                config=config, callbacks=[report])  # fmt: skip
        print(f"BenchMARL {benchmarl.__version__} {args.algo.upper()} on {args.config}, group "
              f"{experiment.group_map}, {args.frames} frames, seed {args.seed}", flush=True)  # fmt: skip
        experiment.run()
    bad = report.bad + [f"weights {group}/{name}" for group, loss in experiment.losses.items()  # actor and critic
                        for name, p in loss.named_parameters() if not torch.isfinite(p).all()]  # fmt: skip
    print(f"{report.episodes} episodes in {time.perf_counter() - start:.0f} s")
    if bad:
        print("FAILED: not finite: " + "; ".join(bad))
        return 1
    if report.iteration == 0:
        print("FAILED: no iteration ran; raise --frames")
        return 1
    if report.episodes == 0:
        print("FAILED: no episode ended; raise --frames")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
