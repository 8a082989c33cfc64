"""The bodies of the ``odor-marl`` sub-commands (``experiments.cli`` parses their arguments)."""

from __future__ import annotations

import argparse
import importlib
import time
from pathlib import Path

import numpy as np

from baselines import CONTROLLERS
from experiments import learning_settings, settings
from experiments.figures import plot_comparison, plot_memberships, plot_trajectory, trial_video
from experiments.study import STUDIES
from experiments.training import run_training, save_supervised_run
from mcofis.config import learner_section
from mcofis.controller import ActorController
from mcofis.model import MCOTSK
from mcofis.rules import belief_response, format_rules, loss_response
from mcofis.supervised import train_supervised
from odor_marl import numerics
from odor_marl.checks import did_you_mean
from odor_marl.evaluation.datasets import collect_pairs, save_pairs
from odor_marl.evaluation.monte_carlo import evaluate, median_success_trial, paired_test, record_plume, save_results
from odor_marl.io import write_json
from odor_marl.seeds import BENCHMARK_FIRST


def _search(args: argparse.Namespace):
    """The command's SearchConfig: ``--config`` plus ``--set``."""
    return settings.search_config(args.config, args.set)


def plume(args: argparse.Namespace) -> int:
    from odor_marl.plume.filament import FilamentPlume
    from odor_marl.plume.render import save_animation, save_snapshot

    config = settings.plume_config(args.noise, args.set)
    out = Path(args.out)
    write_json(out / "config.json", {"seed": args.seed, "plume": config.to_dict(), "numerics": numerics.record()})
    live = FilamentPlume(config)
    t0 = time.perf_counter()
    live.reset(seed=args.seed)
    print(f"warm-up of {config.warmup_time:.0f} s of plume: {time.perf_counter() - t0:.2f} s wall")
    print(f"wrote {save_snapshot(live, out / 'plume.png')} ({live.n_live[0]} live puffs)")
    if args.gif_seconds > 0:
        gif = save_animation(live, out / "plume.gif", seconds=args.gif_seconds)
        print(f"wrote {gif} ({args.gif_seconds:.0f} s of plume)")
    return 0


def plume_bank(args: argparse.Namespace) -> int:
    """A plume bank of the config's plume at its step duration; episode seed e replays realisation e mod M."""
    from odor_marl.plume.bank import write_bank

    config = _search(args)
    first = config.seed_offset if args.first_seed is None else args.first_seed
    n_steps = config.max_steps if args.steps is None else args.steps
    t0 = time.perf_counter()
    path = write_bank(args.out, config.plume_domain, args.realisations, n_steps, config.step_duration, first)
    mb = sum(f.stat().st_size for f in path.iterdir()) / 1e6
    print(f"wrote {path}: {args.realisations} realisations x {n_steps} steps of {config.step_duration:g} s, "
          f"{mb:.1f} MB ({mb / args.realisations:.2f} MB each) in {time.perf_counter() - t0:.1f} s; "
          f"select it with --set model=bank:{path}")  # fmt: skip
    return 0


def episode(args: argparse.Namespace) -> int:
    from odor_marl.envs.rendering import render_frame, save_video
    from odor_marl.evaluation.rollout import rollout
    from odor_marl.world.core import SearchCore

    config = _search(args)
    core = SearchCore(config)
    rng = np.random.default_rng(args.seed)
    frames, path = [], []

    def random_actions(obs: np.ndarray, _sensed) -> np.ndarray:
        path.append(core.pos[0].copy())
        frames.append(render_frame(core, np.array(path)))  # the state the robots act on
        return rng.uniform(-1, 1, (*obs.shape[:2], config.action_size))

    for _ in rollout(core, random_actions, args.seed):
        pass
    path.append(core.pos[0].copy())
    frames.append(render_frame(core, np.array(path)))
    found = int((core.found_by[0] >= 0).sum())
    written = save_video(frames, args.out)
    print(f"wrote {written}: {len(frames) - 1} steps, {found}/{len(core.sources)} sources found (random actions)")
    return 0


def policy(name: str):
    """A controller by name (``baselines.CONTROLLERS``) or a saved actor (a ``.pt`` path)."""
    if name.endswith(".pt"):
        return ActorController(MCOTSK.load(name))
    if name not in CONTROLLERS:
        raise ValueError(f"unknown policy {name!r}{did_you_mean(name, CONTROLLERS)}; choose from {sorted(CONTROLLERS)} "
                         "or give an actor file (.pt)")  # fmt: skip
    return CONTROLLERS[name]()


def evaluate_command(args: argparse.Namespace) -> int:
    from experiments.judging import BLIND, blind_policies, cached_blind_search, ceiling, judge_odour, with_masked_twins

    config = _search(args)
    policies = {name: policy(name) for name in args.policies}
    if (Path(args.out) / "metrics.json").exists() and not args.overwrite:
        raise ValueError(f"{args.out} already holds an evaluation (metrics.json); use --overwrite, or another --out")
    first = BENCHMARK_FIRST
    if args.ceiling_trials and args.seed < first + args.ceiling_trials and first < args.seed + args.trials:
        raise ValueError(f"trials {args.seed}..{args.seed + args.trials - 1} overlap the blind ceiling's calibration "
                         f"trials {first}..{first + args.ceiling_trials - 1}; choose another --seed")  # fmt: skip
    t0 = time.perf_counter()
    blind = {"straight": CONTROLLERS["straight"](), "upwind": CONTROLLERS["upwind"]()}
    if args.ceiling_trials:
        blind = blind_policies(cached_blind_search(Path(args.out) / "blind_search.json", config, args.ceiling_trials))
    t_search = time.perf_counter() - t0
    plume = record_plume(config, args.trials, args.seed)
    t_plume = time.perf_counter() - t0 - t_search
    everything = {**with_masked_twins(policies, config), **{n: c for n, c in blind.items() if n not in policies}}
    results, raw = evaluate(everything, config, args.trials, args.seed, record=True, plume=plume)
    print(f"blind policies chosen in {t_search:.1f} s, plume recorded in {t_plume:.1f} s, then "
          f"{(time.perf_counter() - t0 - t_search - t_plume) / len(raw):.2f} s per policy")  # fmt: skip
    print(f"{args.trials} trials per policy on {args.config}, seeds {args.seed}..{args.seed + args.trials - 1}: "
          f"{time.perf_counter() - t0:.1f} s")  # fmt: skip
    shares, top = judge_odour({n: t.success for n, t in raw.items()}, policies, blind)
    print("| policy | success (95 % CI) | steps, median [q1, q3] | distance overhead, median [q1, q3] | masked success "
          "| odour share, McNemar p |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for name in [*policies, *(n for n in blind if n not in policies)]:
        m = results[name]
        lo, hi = m["success_ci"]
        st, ov = m["steps"], m["distance_overhead"]
        steps = f"{st['median']:.0f} [{st['q1']:.0f}, {st['q3']:.0f}]" if st["n"] else "- (no success)"
        overhead = f"{ov['median']:.2f} [{ov['q1']:.2f}, {ov['q3']:.2f}]" if ov["n"] else "-"
        s = shares.get(name)
        share = "- | - (blind)" if s is None else (f"{s['masked_success']:.1%} | {100 * s['odour_share']:+.1f} points, "
                                                   f"p = {s['odour_share_p']:.2g}{' (uses odour)' * s['uses_odour']}")
        print(f"| {name} | {m['success_rate']:.1%} ({lo:.1%}-{hi:.1%}) | {steps} | {overhead} | {share} |")
    named = ceiling({n: results[n]["success_rate"] for n in blind if n in BLIND})
    print(f"blind ceiling on these trials: {top['success']:.1%} ({top['policy']}); among {', '.join(blind)}: "
          f"{named['success']:.1%} ({named['policy']}). A policy uses odour when its share is > 0 at p < 0.05.")
    first = args.policies[0]
    for other in args.policies[1:]:
        test = paired_test(raw[first], raw[other])
        print(f"{first} vs {other}: McNemar p = {test['success_p_value']:.2g} ({test['only_first_succeeded']} trials "
              f"only {first}, {test['only_second_succeeded']} only {other})")  # fmt: skip
    folder = save_results(args.out, results, raw, config, args.seed)
    write_json(folder / "judging.json", {"odour_share": shares, "blind_ceiling": top, "named_blind_ceiling": named,
                                         "blind_policies": list(blind)})  # fmt: skip
    plot_comparison({n: results[n] for n in policies}, raw, folder / "fig5_comparison.png")
    trial = median_success_trial(raw[first])
    plot_trajectory(plume, raw[first], config, trial, folder / "fig6_trajectory.png", title=first)
    trial_video(plume, raw[first], config, trial, folder / "fig6_trajectory.gif", title=first)
    print(f"wrote {folder}/metrics.json, judging.json, trials.csv, sources.csv, fig5_comparison.png, "
          f"fig6_trajectory.png/.gif (trial {trial} of {first}, the successful one with median steps)")  # fmt: skip
    return 0


def collect(args: argparse.Namespace) -> int:
    config = _search(args)
    pairs = collect_pairs(policy(args.policy), config, args.trials, args.seed)
    path = save_pairs(args.out, pairs, config)
    print(f"{args.trials} trials of {args.policy} on {args.config}: {len(pairs['step'])} state-action pairs "
          f"(the paper: 1,816 from 50 trials) -> {path}")  # fmt: skip
    return 0


def bc(args: argparse.Namespace) -> int:
    tree, inputs, targets = learning_settings.bc_tree(args)
    t0 = time.perf_counter()
    actor, history = train_supervised(inputs, targets, tree["model"], tree["supervised"])
    out = save_supervised_run(args.out, actor, history, {"data": str(args.data), **settings.to_dict(tree)})
    const = float(((targets - targets.mean(0)) ** 2).mean())
    print(f"{len(inputs)} pairs, {len(history['train'])} epochs in {time.perf_counter() - t0:.1f} s: best validation "
          f"MSE {min(history['validation']):.2g} (a constant predictor: {const:.2g}) -> {out}/actor.pt")  # fmt: skip
    return 0


def train_command(args: argparse.Namespace) -> int:
    tree = learning_settings.train_tree(args)
    resolved = {**settings.to_dict(tree), "actor": args.actor}
    t0 = time.perf_counter()
    try:
        learner = tree[learner_section(tree["train"].algorithm)]
        trainer = run_training(args.out, tree["search"], args.actor, learner, tree["train"], args.resume,
                               args.tensorboard, resolved, args.overwrite)  # fmt: skip
    except KeyboardInterrupt:
        print(f"\ninterrupted: {args.out}/checkpoint.pt holds the last finished episode; add --resume to go on")
        return 130
    rewards = trainer.histories[0]["episode_reward"]
    print(f"{trainer.episode} episodes ({time.perf_counter() - t0:.0f} s this run); mean reward of the last 20: "
          f"{np.mean(rewards[-20:]):.2f} -> {args.out}")  # fmt: skip
    return 0


def reproduce_command(args: argparse.Namespace) -> int:
    from experiments.paper.reproduce import reproduce
    from experiments.settings import to_dict
    from experiments.study import claim_folder

    tree = learning_settings.reproduce_tree(args)
    claim_folder(args.out, to_dict(tree), args.overwrite)
    t0 = time.perf_counter()
    report = reproduce(args.out, args.seeds, tree, backend=args.backend, address=args.address,
                       runs_per_process=args.runs_per_process)  # fmt: skip
    print(report.read_text())
    print(f"done in {time.perf_counter() - t0:.0f} s -> {report}")
    return 0


def rules(args: argparse.Namespace) -> int:
    actor = MCOTSK.load(args.actor)
    print(format_rules(actor))
    response = loss_response(actor) or _belief_response(actor, args.task, args.threshold)
    if response is not None:
        print("\n" + response)
    if args.plot:
        print(f"wrote {plot_memberships(actor, args.plot)}")
    return 0


def _belief_response(actor: MCOTSK, name: str | None, threshold: float | None) -> str | None:
    """``belief_response`` on task ``name``'s belief (a hit above ``threshold``, the task's by default), the robot
    at the middle of the source's region (or the arena) facing upwind; a hint when an actor reads the belief but
    no task is named."""
    from odor_marl.world.belief import BELIEF_FEATURES, situations, world_belief
    from odor_marl.world.config import make_config

    if not set(BELIEF_FEATURES) <= set(actor.config.input_names):
        return None
    if name is None:
        return "(this actor reads the belief: add --task NAME to see what it does on hand-made beliefs)"
    config = make_config(name) if threshold is None else make_config(name, belief_threshold=threshold)
    p = config.plume
    x_lo, x_hi, y_lo, y_hi = config.source_region or (p.x_min, p.x_max, p.y_min, p.y_max)
    where = situations(world_belief(config), ((x_lo + x_hi) / 2, (y_lo + y_hi) / 2), p.wind_direction + np.pi)
    return belief_response(actor, where, BELIEF_FEATURES, 10 * config.belief_threshold, 10 * config.step_duration)


def study_command(args: argparse.Namespace) -> int:
    """A study of the registry (``experiments.study.STUDIES``): its ``run_study``, then what it returns."""
    module, function = STUDIES[args.study].run.split(":")
    print(getattr(importlib.import_module(module), function)(args))
    return 0
