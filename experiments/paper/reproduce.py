"""``odor-marl reproduce``: the paper's whole protocol, one command, every stage cached and resumable.

Per seed, in a world (``paper``: the paper's literal settings; ``paper_calibrated``: the wind meander
calibrated so that the teacher reaches the paper's ~85 %): teacher data (50 trials of the teacher in the
training env) -> supervised MCOTSK -> DDPG for 360 episodes with a snapshot every 20 -> the RL-only arm
with the same budget -> the Monte Carlo test of the models (teacher; snapshots 0, 20, ..., 360;
RL-only) and the odour-blind Upwind null model in the test env, 200 trials each, common random numbers.
Protocol seed s collects teacher data on trials s * 50, ... and tests on trials s * 200, ..., so seeds see
disjoint data and test sets (``odor_marl.seeds``: training and calibration trials are disjoint too).
Every setting is one tree (``default_tree``; ``--set`` reaches any of it). Stages write into
``<out>/seed_<s>/``; a stage whose outputs exist for the same settings (``stage.json``) is skipped, and
the training stage resumes from its checkpoint.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from baselines import FuzzyLevyTaxis, Straight, Upwind
from experiments.cache import Stage
from experiments.executor import BACKENDS, RUNS_PER_PROCESS, Shared, run_units
from experiments.figures import plot_comparison, plot_diagnostics, plot_learning_curve, plot_trajectory
from experiments.judging import blind_policies, cached_blind_search
from experiments.learning_settings import WORLDS, ReproduceConfig, default_tree
from experiments.paper.report import summarise
from experiments.settings import Tree, to_dict
from experiments.training import Run, checkpoint_episode, load_history, run_trainings, save_supervised_run
from mcofis.config import DDPGConfig, TrainConfig
from mcofis.controller import ActorController
from mcofis.model import MCOTSK
from mcofis.supervised import train_supervised
from odor_marl import numerics
from odor_marl.checks import check_choice, check_int
from odor_marl.evaluation.controller import OdourBlind
from odor_marl.evaluation.datasets import collect_pairs, save_pairs
from odor_marl.evaluation.monte_carlo import evaluate, median_success_trial, record_plume, save_results
from odor_marl.io import atomic_path, write_json
from odor_marl.plume import FilamentPlume
from odor_marl.plume.render import save_snapshot
from odor_marl.seeds import check_test_trials, first_trial
from odor_marl.world.config import SearchConfig, make_config
from odor_marl.world.observations import feature_names, odour_columns

#: What the evaluation stage tests besides the snapshots (part of its cache key): a change reruns it.
EVALUATED = ["teacher", "upwind", "straight", "blind levy", "blind direct", "blind wind", "RL only",
             "odour-blind: teacher, snapshot 0, final, RL only"]  # fmt: skip


def envs(tree: Tree) -> tuple[SearchConfig, SearchConfig]:
    """The resolved training and test envs."""
    r = tree["reproduce"]
    return make_config(r.world, **tree["env"]), make_config(r.test_env_name, **tree["env"])


def arm_labels(tree: Tree) -> dict[str, str]:
    """Report label -> evaluated model name."""
    final = f"snapshot {tree['train'].episodes}"
    return {"teacher": "teacher", "supervised only": "snapshot 0", "supervised + RL": final, "RL only": "RL only",
            "Upwind": "upwind", "Straight": "straight"}  # fmt: skip


def snapshot_episodes(train: TrainConfig) -> list[int]:
    """The episodes at which the trainer saves actor snapshots: every ``snapshot_every`` and the last."""
    return sorted(set(range(0, train.episodes + 1, train.snapshot_every)) | {train.episodes})


ARMS = ("supervised_rl", "rl_only")  # supervised + RL (from the clone) and RL only (from the grid)


def run_seeds(out: Path, seeds: Sequence[int], tree: Tree, log: Callable[[str], None] = print,
              stacked: bool = False) -> dict[int, dict]:  # fmt: skip
    """All stages for ``seeds``, in this process, into ``out/seed_<s>/``: per seed its teacher data and clone;
    then the reinforced runs, two per seed, trained together in one ``Trainer`` when ``stacked`` (else one
    after another, each a ``Trainer`` of one run, the authors' lone loop bit for bit); then per seed the Monte
    Carlo test. Returns per seed the metrics of every evaluated model and their per-trial successes (``outcomes``)."""
    train_env, test_env = envs(tree)
    seeded = {}
    for seed in seeds:
        folder = out / f"seed_{seed}"
        t = {**tree, "supervised": replace(tree["supervised"], seed=seed), "train": replace(tree["train"], seed=seed)}
        # A stage is redone when any of these change, code defaults included (the resolved envs, the teacher).
        base = json.loads(json.dumps({"seed": seed, **to_dict(t), "train_env": train_env.to_dict(),
                                      "test_env": test_env.to_dict(),
                                      "teacher": FuzzyLevyTaxis().to_dict()}))  # fmt: skip
        inputs, targets = _teacher_data(folder / "teacher_data", base, t, train_env, seed)
        log(f"seed {seed}: teacher data, {len(inputs)} pairs")
        _supervised(folder / "supervised", base, t, train_env, inputs, targets)
        log(f"seed {seed}: supervised MCOTSK")
        seeded[seed] = (folder, t, {**base, **({"stacked": True} if stacked else {})})  # what learning stages key on
    _reinforced(seeded, train_env, tree["ddpg"], stacked, log)
    results = {}
    for seed, (folder, t, learned) in seeded.items():
        _evaluation(folder, learned, t, train_env, test_env, seed)
        log(f"seed {seed}: {len(snapshot_episodes(t['train'])) + 4} models evaluated")
        outcomes = json.loads((folder / "evaluation" / "outcomes.json").read_text())
        metrics = json.loads((folder / "evaluation" / "metrics.json").read_text())["metrics"]
        results[seed] = {"metrics": metrics, "outcomes": outcomes}
    return results


def _teacher_data(folder: Path, base: dict, tree: Tree, env: SearchConfig, seed: int):
    stage = Stage(folder, {**base, "stage": "teacher_data"}, ["teacher_data.npz"])
    if not stage.done:
        n = tree["reproduce"].teacher_trials
        pairs = collect_pairs(FuzzyLevyTaxis(), env, n, seed * n)  # disjoint trials per protocol seed
        save_pairs(folder / "teacher_data.npz", pairs, env)
        stage.finish()
    with np.load(folder / "teacher_data.npz") as d:
        return d["state"], d["action"]


def _supervised(folder: Path, base: dict, tree: Tree, env: SearchConfig, inputs, targets) -> None:
    stage = Stage(folder, {**base, "stage": "supervised"}, ["actor.pt"])
    if not stage.done:
        model = replace(tree["model"], n_inputs=inputs.shape[1], input_names=feature_names(env))
        actor, history = train_supervised(inputs, targets, model, tree["supervised"])
        save_supervised_run(folder, actor, history)
        stage.finish()


def _reinforced(seeded: dict, env: SearchConfig, ddpg: DDPGConfig, stacked: bool, log: Callable[[str], None]
                ) -> None:  # fmt: skip
    """Both arms of every seed: the unfinished ones one by one, or, ``stacked``, every arm of each seed with an
    unfinished arm in one stack (a stacked run is the same whatever its companions, so redoing one is exact)."""
    runs = {seed: [(Stage(folder / arm, {**learned, "stage": arm}, ["rewards.csv"]),
                    Run(folder / arm, folder / "supervised" / "actor.pt" if arm == "supervised_rl" else None,
                        t["train"], {**learned, "stage": arm})) for arm in ARMS]
            for seed, (folder, t, learned) in seeded.items()}  # fmt: skip
    if stacked:
        todo = [pair for pairs in runs.values() if not all(stage.done for stage, _ in pairs) for pair in pairs]
        groups = [todo] if todo else []
    else:
        groups = [[pair] for pairs in runs.values() for pair in pairs if not pair[0].done]
    for group in groups:
        _train(group, env, ddpg, stacked)
        log(f"trained: {', '.join(f'{run.out.parent.name}/{run.out.name}' for _, run in group)}")


def _train(group: list[tuple[Stage, Run]], env: SearchConfig, ddpg: DDPGConfig, vectorised: bool) -> None:
    """Train runs together; they resume when every one was started with these settings and their checkpoints
    stand at one episode, and start afresh otherwise."""
    def started(run: Run) -> bool:
        marker = run.out / "started.json"
        same = marker.exists() and json.loads(marker.read_text()) == run.resolved
        return same and (run.out / "checkpoint.pt").exists()

    runs = [run for _, run in group]
    resume = all(started(run) for run in runs) and len({checkpoint_episode(run.out) for run in runs}) == 1
    for run in runs:
        if not resume and run.out.exists():
            shutil.rmtree(run.out)
        write_json(run.out / "started.json", run.resolved)
    run_trainings(runs, env, ddpg, resume=resume, vectorised=vectorised)
    for stage, _ in group:
        stage.finish()


def _evaluation(out: Path, base: dict, tree: Tree, train_env: SearchConfig, test_env: SearchConfig, seed: int) -> None:
    folder, r, t = out / "evaluation", tree["reproduce"], tree["train"]
    test_seed = first_trial(r.trials, seed, r.test_trials)  # disjoint trials per protocol seed
    settings = {**base, "stage": "evaluation", "test_seed": test_seed, "models": EVALUATED}
    stage = Stage(folder, settings, ["metrics.json", "outcomes.json"])
    if stage.done:
        return
    # The blind ceiling's constant policies, chosen once per test env on its calibration trials (all seeds).
    blind = blind_policies(cached_blind_search(out.parent / "blind_search.json", test_env, r.ceiling_trials))
    policies = {"teacher": FuzzyLevyTaxis(), "upwind": Upwind(), "straight": Straight(),
                **{name: blind[name] for name in ("blind levy", "blind direct", "blind wind")}}
    for ep in snapshot_episodes(t):
        policies[f"snapshot {ep}"] = ActorController(MCOTSK.load(out / "supervised_rl" / "snapshots" /
                                                                f"actor_ep{ep:04d}.pt"))  # fmt: skip
    policies["RL only"] = ActorController(MCOTSK.load(out / "rl_only" / "snapshots" / f"actor_ep{t.episodes:04d}.pt"))
    for name in ("teacher", "snapshot 0", f"snapshot {t.episodes}", "RL only"):  # the same with odour masked
        policies[f"{name}, odour-blind"] = OdourBlind(policies[name], odour_columns(test_env))
    plume = record_plume(test_env, r.test_trials, test_seed)
    results, raw = evaluate(policies, test_env, r.test_trials, test_seed, False, record=True, plume=plume)
    save_results(folder, results, raw, test_env, test_seed)
    write_json(folder / "outcomes.json", {name: t.success.astype(int).tolist() for name, t in raw.items()})
    plot_comparison(results, raw, folder / "fig5_models.png")
    final = raw[f"snapshot {t.episodes}"]
    plot_trajectory(plume, final, test_env, median_success_trial(final), folder / "fig6_trajectory.png",
                    title=f"supervised + RL, {t.episodes} episodes")  # fmt: skip
    snapshot = FilamentPlume(train_env.plume)
    snapshot.reset(seed=seed)
    save_snapshot(snapshot, folder / "fig2_plume.png")
    stage.finish()


def _seeds_unit(out: str, seeds: tuple[int, ...], tree: Shared, stacked: bool) -> dict:
    """``run_seeds`` as a unit of ``experiments.executor`` (on a Ray worker its log would go nowhere)."""
    return run_seeds(Path(out), seeds, tree.value, lambda *_: None, stacked)


def reproduce(out: str | Path, seeds: int = 1, tree: Tree | None = None, log: Callable[[str], None] = print,
              backend: str = "sequential", address: str | None = None,
              runs_per_process: int = RUNS_PER_PROCESS) -> Path:  # fmt: skip
    """The protocol for seeds 0, ..., seeds - 1 into ``out``; returns the path of ``report.md``.

    Seeds go in groups of ``runs_per_process // 2`` (two training runs each), a group's runs stacked in one
    ``Trainer``; ``runs_per_process=1`` trains every run alone, as a ``Trainer`` of one run (the two give
    different numbers: stacked networks round differently, and a stacked run is the same in any group). The
    groups run in turn, or as units on Ray (``backend="ray"``: this machine, or the cluster at ``address``),
    with the same results and the same cache either way."""
    tree = tree or default_tree()
    check_choice("backend", backend, BACKENDS)
    check_int("seeds", seeds, 1, 10**4)
    check_int("runs_per_process", runs_per_process, 1, 10**4)
    check_test_trials(seeds, tree["reproduce"].test_trials)
    out = Path(out)
    train_env, test_env = envs(tree)
    write_json(out / "config.json", {**to_dict(tree), "seeds": list(range(seeds)), "train_env": train_env.to_dict(),
                                     "test_env": test_env.to_dict(), "numerics": numerics.record(),
                                     "backend": backend, "address": address,
                                     "runs_per_process": runs_per_process})  # fmt: skip
    stacked, size = runs_per_process > 1, max(1, runs_per_process // len(ARMS))
    groups = [tuple(range(first, min(first + size, seeds))) for first in range(0, seeds, size)]
    if backend == "sequential":
        per_seed = {s: r for g in groups for s, r in run_seeds(out, g, tree, log, stacked).items()}
    else:
        units = [(str(out), g, Shared(tree), stacked) for g in groups]
        done = run_units(_seeds_unit, units, backend, address, label=lambda u: f"seeds {list(u[1])}", log=log)
        per_seed = {s: r for result in done.values() for s, r in result.items()}
    per_seed = dict(sorted(per_seed.items()))
    summary, report = summarise(per_seed, tree, arm_labels(tree), stacked)
    write_json(out / "summary.json", summary)
    plot_learning_curve(summary["curve"], out / "fig_learning_curve.png", tree["reproduce"].world)
    for arm, label in (("supervised_rl", "supervised + RL"), ("rl_only", "RL only")):  # the learning diagnostics
        histories = {s: load_history(out / f"seed_{s}" / arm) for s in range(seeds)}
        histories = {s: h for s, h in histories.items() if h and h["action_mean"]}
        if histories:
            plot_diagnostics(histories, out / f"fig_diagnostics_{arm}.png", f"{label} ({tree['reproduce'].world})")
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(report)
    return out / "report.md"


__all__ = ["WORLDS", "ReproduceConfig", "arm_labels", "default_tree", "envs", "reproduce", "run_seeds"]
