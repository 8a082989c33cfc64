"""``odor-marl study multi``: the framework beyond the paper, for N robots and K sources.

Each cell (N, K) is the paper's world (``paper_calibrated`` by default) with N robots and K sources on a
line across the wind at x = 5 m (``LAYOUTS``), the start rectangle widened by the sources' spread, and
60 K steps; the N = K = 1 cell is exactly the reproduction's world. Per cell and seed (a *unit*): the
teacher drives every robot to give the behaviour-cloning data; one MCOTSK is cloned from it (the paper's
two-input actor, shared by all robots); it is then trained with independent DDPG with parameter sharing,
with one actor per robot, and with a centralised critic (MADDPG); an RL-only actor (grid start) is
trained too. All methods, and the classic controllers, are tested on the cell's test trials with common
random numbers. Units are independent: they run in turn, or on Ray (``backend: ray``; ``ray.init()`` on
this machine, a cluster through ``address``), with the same cache and resume either way and the same
results.
"""

from __future__ import annotations

import json
import time
from argparse import Namespace
from dataclasses import asdict, dataclass
from pathlib import Path

from baselines import CONTROLLERS, FuzzyLevyTaxis
from experiments import executor
from experiments.cache import cached_unit
from experiments.judging import BLIND, judge_odour, with_masked_twins
from experiments.settings import Tree, to_dict
from experiments.study import study_tree
from experiments.training import initial_actor, method_file
from mcofis.config import DDPGConfig, SupervisedConfig, TrainConfig
from mcofis.controller import ActorController
from mcofis.supervised import train_supervised
from mcofis.trainer import Trainer
from odor_marl import numerics
from odor_marl.checks import check_choice, check_int, coerce_numbers
from odor_marl.evaluation.datasets import collect_pairs
from odor_marl.evaluation.monte_carlo import evaluate
from odor_marl.io import write_json
from odor_marl.world.config import SearchConfig, make_config

LAYOUTS = {1: ((5.0, 0.0),), 2: ((5.0, -3.0), (5.0, 3.0)), 3: ((5.0, -5.0), (5.0, 0.0), (5.0, 5.0))}
BASELINES = ("teacher", "upwind", "straight", "surge_cast")
#: Learned method -> (initial actor, algorithm, sharing); "bc" is the clone itself.
TRAINED = {"bc + iddpg (shared)": ("bc", "ddpg", "shared"), "bc + iddpg (per robot)": ("bc", "ddpg", "per_agent"),
           "bc + maddpg": ("bc", "maddpg", "shared"), "rl only": ("grid", "ddpg", "shared")}  # fmt: skip
METHODS = (*BASELINES, "bc", *TRAINED)


@dataclass(frozen=True)
class MultiConfig:
    """The grid (``robots`` x ``sources``), ``seeds`` per cell, and the sizes of every unit: teacher trials,
    RL ``episodes`` (``worlds`` at once, ``updates_per_step`` learning steps per step), test trials."""

    robots: tuple[int, ...] = (1, 2, 4, 8)
    sources: tuple[int, ...] = (1, 2, 3)
    seeds: int = 3
    world: str = "paper_calibrated"
    methods: tuple[str, ...] = METHODS
    teacher_trials: int = 30
    episodes: int = 200
    worlds: int = 8
    updates_per_step: int = 2
    test_trials: int = 100
    backend: str = "sequential"
    address: str | None = None

    def __post_init__(self) -> None:
        coerce_numbers(self)
        for name in ("robots", "sources", "methods"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        for n in self.robots:
            check_int("robots", n, 1, 64)
        for k in self.sources:
            check_choice("sources", k, list(LAYOUTS))
        for m in self.methods:
            check_choice("methods", m, list(METHODS))
        check_int("seeds", self.seeds, 1, 100)
        check_choice("world", self.world, ("paper", "paper_calibrated"))
        check_choice("backend", self.backend, ("sequential", "ray"))
        check_int("test_trials", self.test_trials, 1, 5000)
        # TrainConfig's own checks (e.g. episodes a multiple of worlds)
        TrainConfig(episodes=self.episodes, snapshot_every=self.episodes, worlds=self.worlds,
                    updates_per_step=self.updates_per_step)  # fmt: skip


def cell_envs(cfg: MultiConfig, n: int, k: int) -> tuple[SearchConfig, SearchConfig]:
    """The training and test envs of cell (N, K)."""
    spread = max(abs(y) for _, y in LAYOUTS[k])
    fields = {"n_robots": n, "sources": LAYOUTS[k], "start_y": (-2.0 - spread, 2.0 + spread), "max_steps": 60 * k,
              "max_puffs": 1000 * k}  # fmt: skip
    return make_config(cfg.world, **fields), make_config(f"{cfg.world}_test", **fields)


def run_unit(out: str, cfg: MultiConfig, ddpg: DDPGConfig, n: int, k: int, seed: int) -> dict:
    """One cell and seed, cached in ``out/N{n}_K{k}/seed_{seed}``: metrics and per-trial successes per method."""
    folder = Path(out) / f"N{n}_K{k}" / f"seed_{seed}"
    train_env, test_env = cell_envs(cfg, n, k)
    settings = json.loads(json.dumps({"multi": {**asdict(cfg), "robots": n, "sources": k, "backend": None,
                                                "address": None}, "ddpg": asdict(ddpg), "seed": seed,
                                      "train_env": train_env.to_dict(), "test_env": test_env.to_dict(),
                                      "teacher": FuzzyLevyTaxis().to_dict(), "judged": True}))  # fmt: skip

    def compute() -> dict:
        began = time.perf_counter()
        pairs = collect_pairs(FuzzyLevyTaxis(), train_env, cfg.teacher_trials, seed * cfg.teacher_trials)
        clone, _ = train_supervised(pairs["state"], pairs["action"], config=SupervisedConfig(seed=seed))
        policies = {m: CONTROLLERS[m]() for m in BASELINES if m in cfg.methods}
        if "bc" in cfg.methods:
            policies["bc"] = ActorController(clone)
        for method, (start, algorithm, sharing) in TRAINED.items():
            if method in cfg.methods:
                actor = clone if start == "bc" else initial_actor(None)
                train = TrainConfig(episodes=cfg.episodes, snapshot_every=cfg.episodes, sharing=sharing,
                                    worlds=cfg.worlds, updates_per_step=cfg.updates_per_step, seed=seed,
                                    algorithm=algorithm)  # fmt: skip
                trainer = Trainer(actor, train_env, ddpg, train)
                while trainer.episode < cfg.episodes:
                    trainer.run_episodes()
                actors = trainer.actors()
                for i, trained in enumerate(actors):
                    trained.save(folder / "actors" / f"{method_file(method)}_{i}.pt")
                policies[method] = ActorController(actors if len(actors) > 1 else actors[0])
        everything = with_masked_twins(policies, test_env)
        results, raw = evaluate(everything, test_env, cfg.test_trials, seed * cfg.test_trials, progress=False)
        shares, blind_ceiling = judge_odour({m: t.success for m, t in raw.items()}, policies,
                                            [m for m in policies if m in BLIND])  # fmt: skip
        unit = {"metrics": {m: results[m] for m in policies},
                "outcomes": {m: raw[m].success.astype(int).tolist() for m in policies}, "odour_share": shares,
                "blind_ceiling": blind_ceiling, "teacher_pairs": int(len(pairs["step"])),
                "seconds": time.perf_counter() - began}  # fmt: skip
        return unit

    return cached_unit(folder, settings, compute)


def load_policy(folder: Path, method: str):
    """A trained method's controller from a unit's saved actors."""
    from mcofis.model import MCOTSK

    paths = sorted((folder / "actors").glob(f"{method_file(method)}_*.pt"), key=lambda p: int(p.stem.rsplit("_")[-1]))
    actors = [MCOTSK.load(p) for p in paths]
    return ActorController(actors if len(actors) > 1 else actors[0])


def run_units(out: str | Path, cfg: MultiConfig, ddpg: DDPGConfig, log=print) -> dict[tuple[int, int, int], dict]:
    """Every unit of the grid, in turn or on Ray; returns {(N, K, seed): unit}."""
    units = [(n, k, s) for n in cfg.robots for k in cfg.sources for s in range(cfg.seeds)]
    done = executor.run_units(run_unit, [(str(out), cfg, ddpg, *u) for u in units], cfg.backend, cfg.address,
                            label=lambda a: f"unit N={a[3]}, K={a[4]}, seed {a[5]}", log=log)  # fmt: skip
    return {u: done[(str(out), cfg, ddpg, *u)] for u in units}


def default_tree() -> Tree:
    return {"multi": MultiConfig(), "ddpg": DDPGConfig()}


def multi(out: str | Path, tree: Tree, log=print, reproduction: str | Path | None = None) -> dict:
    """Run (or resume) the study into ``out``: units, ``summary.json``, ``report.md`` and the figures;
    ``reproduction``: the folder of an ``odor-marl reproduce`` run in the same world, whose results the
    report sets beside the N = K = 1 cell."""
    from experiments.studies.multi_report import summarise_multi, write_outputs

    out = Path(out)
    cfg = tree["multi"]
    reference = None
    if reproduction is not None:
        path = Path(reproduction) / "summary.json"
        if not path.exists():
            raise ValueError(f"--reproduction: no summary.json in {reproduction} (run odor-marl reproduce first)")
        saved = json.loads((Path(reproduction) / "config.json").read_text())
        if saved["reproduce"]["world"] != cfg.world:
            raise ValueError(f"--reproduction: {reproduction} ran world {saved['reproduce']['world']!r}, this "
                             f"study {cfg.world!r}")  # fmt: skip
        reference = {"summary": json.loads(path.read_text()), "config": saved}
    write_json(out / "config.json", {**to_dict(tree), "numerics": numerics.record()})
    units = run_units(out, cfg, tree["ddpg"], log)
    summary = summarise_multi(units, cfg)
    write_outputs(out, summary, cfg, reference)
    typical_episode(out, cfg, summary)
    return summary


def typical_episode(out: Path, cfg: MultiConfig, summary: dict) -> Path | None:
    """A GIF of the median successful trial of the best learned method in the 4 x 2 cell (seed 0), or in the
    largest cell of the grid when it has no 4 x 2 one."""
    from experiments.figures import trial_video
    from odor_marl.evaluation.monte_carlo import median_success_trial, record_plume, run_trials

    n, k = (4, 2) if 4 in cfg.robots and 2 in cfg.sources else (max(cfg.robots), max(cfg.sources))
    learned = [m for m in summary["cells"][f"N{n}_K{k}"] if m not in BASELINES]
    if not learned:
        return None
    best = max(learned, key=lambda m: summary["cells"][f"N{n}_K{k}"][m]["success"]["mean"])
    folder = out / f"N{n}_K{k}" / "seed_0"
    train_env, test_env = cell_envs(cfg, n, k)
    if best == "bc":
        pairs = collect_pairs(FuzzyLevyTaxis(), train_env, cfg.teacher_trials, 0)
        policy = ActorController(train_supervised(pairs["state"], pairs["action"], config=SupervisedConfig(seed=0))[0])
    else:
        policy = load_policy(folder, best)
    plume = record_plume(test_env, cfg.test_trials, 0)
    trials = run_trials(policy, test_env, cfg.test_trials, 0, record=True, plume=plume)
    return trial_video(plume, trials, test_env, median_success_trial(trials), out / f"episode_N{n}_K{k}.gif",
                       title=f"{best}, N = {n}, K = {k}")  # fmt: skip


#: ``odor-marl study multi --quick``: a 2 x 2 grid at toy sizes.
QUICK = {"robots": [1, 2], "sources": [1, 2], "seeds": 1, "teacher_trials": 6, "episodes": 8, "worlds": 4,
         "test_trials": 12}  # fmt: skip


def run_study(args: Namespace) -> str:
    """``odor-marl study multi``: the grid into its folder; its report."""
    tree, out = study_tree(args, default_tree(), QUICK)
    t0 = time.perf_counter()
    multi(out, tree, reproduction=args.reproduction)
    return (Path(out) / "report.md").read_text() + f"\ndone in {time.perf_counter() - t0:.0f} s -> {out}"


__all__ = ["METHODS", "MultiConfig", "cell_envs", "default_tree", "load_policy", "multi", "run_unit", "run_units"]
