"""The ``odor-marl`` command line."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict, fields, replace
from pathlib import Path

import numpy as np

from odor_marl.io import write_json
from odor_marl.plume.config import NOISE_INTEGRATIONS, PlumeConfig


def _plume(args: argparse.Namespace) -> int:
    from odor_marl.plume.filament import FilamentPlume
    from odor_marl.plume.render import save_animation, save_snapshot

    config = replace(PlumeConfig(), noise_integration=args.noise)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "config.json", {"seed": args.seed, "plume": config.to_dict()})
    plume = FilamentPlume(config)
    t0 = time.perf_counter()
    plume.reset(seed=args.seed)
    print(f"warm-up of {config.warmup_time:.0f} s of plume: {time.perf_counter() - t0:.2f} s wall")
    png = save_snapshot(plume, out / "plume.png")
    print(f"wrote {png} ({plume.n_live[0]} live puffs)")
    if args.gif_seconds > 0:
        gif = save_animation(plume, out / "plume.gif", seconds=args.gif_seconds)
        print(f"wrote {gif} ({args.gif_seconds:.0f} s of plume)")
    return 0


def _episode(args: argparse.Namespace) -> int:
    from odor_marl.config import make_config
    from odor_marl.env import OdorSearchEnv
    from odor_marl.rendering import save_video

    env = OdorSearchEnv(make_config(args.config), render_mode="rgb_array")
    env.reset(seed=args.seed)
    rng = np.random.default_rng(args.seed)
    frames = [env.render()]
    while env.agents:
        env.step({a: rng.uniform(-1, 1, env.action_space(a).shape) for a in env.agents})
        frames.append(env.render())
    path = save_video(frames, args.out)
    found = int((env.core.found_by[0] >= 0).sum())
    print(f"wrote {path}: {len(frames) - 1} steps, {found}/{len(env.core.sources)} sources found (random actions)")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from baselines import CONTROLLERS
    from odor_marl.config import make_config
    from odor_marl.evaluation import evaluate, median_success_trial, paired_test, record_plume, save_results
    from odor_marl.figures import plot_comparison, plot_trajectory, trial_video

    unknown = [p for p in args.policies if p not in CONTROLLERS]
    if unknown:
        raise SystemExit(f"unknown policies {unknown}; choose from {sorted(CONTROLLERS)}")
    config = make_config(args.config)
    t0 = time.perf_counter()
    plume = record_plume(config, args.trials, args.seed)
    t_plume = time.perf_counter() - t0
    policies = {p: CONTROLLERS[p]() for p in args.policies}
    results, raw = evaluate(policies, config, args.trials, args.seed, record=True, plume=plume)
    print(f"plume recorded in {t_plume:.1f} s, then {(time.perf_counter() - t0 - t_plume) / len(raw):.2f} s per policy")
    print(f"{args.trials} trials per policy on {args.config}, seeds {args.seed}..{args.seed + args.trials - 1}: "
          f"{time.perf_counter() - t0:.1f} s")  # fmt: skip
    print("| policy | success (95 % CI) | steps, median [q1, q3] | distance overhead, median [q1, q3] |")
    print("|---|---|---|---|")
    for name, m in results.items():
        lo, hi = m["success_ci"]
        st, ov = m["steps"], m["distance_overhead"]
        print(f"| {name} | {m['success_rate']:.1%} ({lo:.1%}-{hi:.1%}) | {st['median']:.0f} [{st['q1']:.0f}, "
              f"{st['q3']:.0f}] | {ov['median']:.2f} [{ov['q1']:.2f}, {ov['q3']:.2f}] |")  # fmt: skip
    if len(args.policies) > 1:
        first = args.policies[0]
        for other in args.policies[1:]:
            test = paired_test(raw[first], raw[other])
            print(
                f"{first} vs {other}: McNemar p = {test['success_p_value']:.2g} "
                f"({test['only_first_succeeded']} trials only {first}, {test['only_second_succeeded']} only {other})"
            )
    folder = save_results(args.out, results, raw, config, args.seed)
    plot_comparison(results, raw, folder / "fig5_comparison.png")
    first = raw[args.policies[0]]
    trial = median_success_trial(first)
    plot_trajectory(plume, first, config, trial, folder / "fig6_trajectory.png")
    trial_video(plume, first, config, trial, folder / "fig6_trajectory.gif")
    print(
        f"wrote {folder}/metrics.json, trials.csv, fig5_comparison.png, fig6_trajectory.png/.gif "
        f"(trial {trial} of {args.policies[0]}, the successful one with median steps)"
    )
    return 0


def _collect(args: argparse.Namespace) -> int:
    from baselines import CONTROLLERS
    from odor_marl.config import make_config
    from odor_marl.datasets import collect_pairs, save_pairs

    config = make_config(args.config)
    pairs = collect_pairs(CONTROLLERS[args.policy](), config, args.trials, args.seed)
    path = save_pairs(args.out, pairs, config)
    print(f"{args.trials} trials of {args.policy} on {args.config}: {len(pairs['step'])} state-action pairs "
          f"(the paper: 1,816 from 50 trials) -> {path}")  # fmt: skip
    return 0


def _bc(args: argparse.Namespace) -> int:
    from mcofis.model import MCOTSKConfig
    from mcofis.supervised import SupervisedConfig, save_run, train_supervised

    with np.load(args.data) as data:
        inputs, targets = data["state"], data["action"]
    model_cfg = MCOTSKConfig(n_rules=args.rules)
    train_cfg = SupervisedConfig(seed=args.seed)
    t0 = time.perf_counter()
    actor, history = train_supervised(inputs, targets, model_cfg, train_cfg)
    out = Path(args.out)
    save_run(out, actor, history)
    const = float(((targets - targets.mean(0)) ** 2).mean())
    write_json(out / "config.json", {"data": str(args.data), "model": asdict(model_cfg),
                                      "training": history["config"]})  # fmt: skip
    print(f"{len(inputs)} pairs, {len(history['train'])} epochs in {time.perf_counter() - t0:.1f} s: best validation "
          f"MSE {min(history['validation']):.2g} (a constant predictor: {const:.2g}) -> {out}/actor.pt")  # fmt: skip
    return 0


def _rules(args: argparse.Namespace) -> int:
    from mcofis.model import MCOTSK
    from mcofis.rules import format_rules, plot_memberships

    actor = MCOTSK.load(args.actor)
    print(format_rules(actor))
    if args.plot:
        print(f"wrote {plot_memberships(actor, args.plot)}")
    return 0


def _add_set(parser: argparse.ArgumentParser, text: str) -> None:
    """The ``--set KEY=VALUE ...`` option (read by ``_parse_set``)."""
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help=text)


def _parse_set(pairs: list[str]) -> dict:
    """``key=value`` strings to a dict; values are read as YAML (numbers, lists, true/false)."""
    import yaml

    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set expects key=value, got {pair!r}")
        out[key] = yaml.safe_load(value)
    return out


def _train(args: argparse.Namespace) -> int:
    from mcofis.ddpg import DDPGConfig
    from mcofis.run import run_training
    from odor_marl.config import make_config

    ddpg_fields = {f.name for f in fields(DDPGConfig)}
    overrides = _parse_set(args.set)
    ddpg = {k: v for k, v in overrides.items() if k in ddpg_fields}
    search = make_config(args.config, **{k: v for k, v in overrides.items() if k not in ddpg_fields})
    config = DDPGConfig(**{"episodes": args.episodes, "seed": args.seed, "rho": args.rho,
                           "reuse_plume": not args.fresh_plume, **ddpg})  # fmt: skip
    t0 = time.perf_counter()
    try:
        trainer = run_training(args.out, search, config, args.actor, args.sharing, args.resume, args.tensorboard)
    except KeyboardInterrupt:
        print(f"\ninterrupted: {args.out}/checkpoint.pt holds the last finished episode; add --resume to go on")
        return 130
    rewards = trainer.history["episode_reward"]
    print(f"{trainer.episode} episodes ({time.perf_counter() - t0:.0f} s this run); mean reward of the last 20: "
          f"{np.mean(rewards[-20:]):.2f} -> {args.out}")  # fmt: skip
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from odor_marl.reproduce import ReproduceConfig, reproduce

    overrides = tuple(_parse_set(args.set).items())
    cfg = ReproduceConfig(teacher_trials=args.teacher_trials, episodes=args.episodes, test_trials=args.trials,
                          snapshot_every=args.snapshot_every, overrides=overrides)  # fmt: skip
    t0 = time.perf_counter()
    report = reproduce(args.out, args.seeds, cfg)
    print(report.read_text())
    print(f"done in {time.perf_counter() - t0:.0f} s -> {report}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="odor-marl", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plume", help="render a plume snapshot (PNG, like the paper's Figure 2) and a GIF")
    p.add_argument("--out", default="results/plume", help="output folder (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--noise",
        choices=NOISE_INTEGRATIONS,
        default=PlumeConfig.noise_integration,
        help="corner-noise integration (default: %(default)s)",
    )
    p.add_argument("--gif-seconds", type=float, default=30.0, help="length of the GIF, 0 for none")
    p.set_defaults(func=_plume)
    e = sub.add_parser("episode", help="run one episode with random actions and write it as a GIF or MP4")
    e.add_argument("--config", default="paper", help="preset name or YAML/JSON file (default: %(default)s)")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--out", default="results/episode.gif", help=".gif or .mp4 (default: %(default)s)")
    e.set_defaults(func=_episode)
    v = sub.add_parser("evaluate", help="Monte Carlo test of controllers with common random numbers")
    v.add_argument("--config", default="paper_test", help="preset name or YAML/JSON file (default: %(default)s)")
    controllers = ["teacher", "upwind", "surge_cast", "chemotaxis", "levy_walk", "random_walk"]
    v.add_argument("--policies", nargs="+", default=controllers)
    v.add_argument("--trials", type=int, default=200)
    v.add_argument("--seed", type=int, default=0)
    v.add_argument("--out", default="results/evaluate")
    v.set_defaults(func=_evaluate)
    c = sub.add_parser("collect", help="teacher data: state-action pairs {C_t, dC_t, alpha, beta, mu} to .npz")
    c.add_argument("--config", default="paper", help="preset name or YAML/JSON file (default: %(default)s)")
    c.add_argument("--policy", default="teacher")
    c.add_argument("--trials", type=int, default=50)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--out", default="results/teacher_data.npz")
    c.set_defaults(func=_collect)
    b = sub.add_parser("bc", help="behaviour-clone an MCOTSK from teacher data (supervised stage)")
    b.add_argument("--data", default="results/teacher_data.npz")
    b.add_argument("--rules", type=int, default=10)
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--out", default="results/bc")
    b.set_defaults(func=_bc)
    t = sub.add_parser("train", help="the reinforced stage: DDPG from a (behaviour-cloned) actor, or RL only")
    t.add_argument("--config", default="paper", help="preset name or YAML/JSON file (default: %(default)s)")
    t.add_argument("--actor", default=None, help="initial actor (.pt); omit for the RL-only arm (grid init)")
    t.add_argument("--episodes", type=int, default=360)
    t.add_argument("--sharing", choices=("shared", "per_agent"), default="shared")
    t.add_argument("--rho", type=float, default=0.9, help="soft-update rho (paper 0.9; authors' code 0.99)")
    t.add_argument("--fresh-plume", action="store_true", help="a new plume every episode (default: one replayed)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out", default="results/train")
    t.add_argument("--resume", action="store_true")
    t.add_argument("--tensorboard", action="store_true")
    _add_set(t, "override DDPGConfig, SearchConfig or PlumeConfig fields, e.g. --set critic=mlp max_steps=80")
    t.set_defaults(func=_train)
    q = sub.add_parser("reproduce", help="the paper's whole protocol: data, BC, DDPG, RL-only, 21-model test, report")
    q.add_argument("--out", default="results/reproduce")
    q.add_argument("--seeds", type=int, default=1, help="repeat the protocol with seeds 0..S-1")
    q.add_argument("--episodes", type=int, default=360)
    q.add_argument("--snapshot-every", type=int, default=20)
    q.add_argument("--trials", type=int, default=200, help="Monte Carlo trials per model")
    q.add_argument("--teacher-trials", type=int, default=50)
    _add_set(q, "ablation: SearchConfig/PlumeConfig fields for both envs, e.g. --set vertical_dispersion=false")
    q.set_defaults(func=_reproduce)
    r = sub.add_parser("rules", help="print an actor's rule base in physical units and plot its memberships")
    r.add_argument("actor", help="a saved MCOTSK (.pt)")
    r.add_argument("--plot", default=None, help="PNG path for the membership functions")
    r.set_defaults(func=_rules)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
