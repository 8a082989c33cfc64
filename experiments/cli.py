"""The ``odor-marl`` command line: one sub-command per driver. Every command that takes a config takes
``--set key=value ...`` for any of its settings; flags are shorthands whose defaults are the configs'.
A mistake (a bad value, a missing file) prints one line and exits with 2; ``--debug`` shows the traceback."""

from __future__ import annotations

import argparse
import os
import sys
import zipfile

from experiments.study import STUDIES

#: What the parser shows without importing the library, so that ``--help`` and usage errors start at once
#: (``tests/test_hardening.py`` ties the noise integrations to ``odor_marl.plume.config`` and the policies
#: to ``baselines.CONTROLLERS``, the runs per process to ``experiments.executor``): the corner-noise integrations and
#: their default, evaluate's default policies, reproduce's default runs per process.
NOISE_INTEGRATIONS, NOISE_DEFAULT = ("dt", "sqrt_dt"), "dt"
DEFAULT_POLICIES = ("teacher", "upwind", "straight", "surge_cast", "chemotaxis", "levy_walk", "random_walk")
RUNS_PER_PROCESS = 10


def _seed(text: str) -> int:
    """An argparse type: a seed in [0, 2**62), the range every random stream accepts."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not 0 <= value < 2**62:
        raise argparse.ArgumentTypeError(f"{value} is outside [0, 2**62)")
    return value


def _gif_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= value <= 600.0:
        raise argparse.ArgumentTypeError(f"{value} s is outside [0, 600]")
    return value


_OUT = "output folder (default: %(default)s)"


def _config_options(p: argparse.ArgumentParser, default: str | None, sections: str) -> None:
    if default is not None:
        p.add_argument("--config", default=default, help="preset name or YAML/JSON file (default: %(default)s)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help=f"override any {sections} field, e.g. --set noise_gain=2.5 (values read as YAML)")  # fmt: skip


def _plume_parser(sub) -> None:
    p = sub.add_parser("plume", help="render a plume snapshot (PNG, like the paper's Figure 2) and a GIF")
    p.add_argument("--out", default="results/plume", help="output folder (default: %(default)s)")
    p.add_argument("--seed", type=_seed, default=0, help="plume seed (default: %(default)s)")
    p.add_argument("--noise", choices=NOISE_INTEGRATIONS, default=NOISE_DEFAULT,
                   help="corner-noise integration (default: %(default)s)")  # fmt: skip
    p.add_argument("--gif-seconds", type=_gif_seconds, default=30.0,
                   help="length of the GIF (s, 0-600; 0: none; default: %(default)s)")  # fmt: skip
    _config_options(p, None, "PlumeConfig")
    p.set_defaults(func="plume")
    k = sub.add_parser("plume-bank", help="simulate M plume realisations x T robot steps once and store them")
    k.add_argument("--out", required=True, help="the new bank folder (select it with --set model=bank:DIR)")
    _config_options(k, "paper", "SearchConfig/PlumeConfig")
    k.add_argument("--realisations", type=int, default=100, help="M (default: %(default)s)")
    k.add_argument("--steps", type=int, default=None, help="T robot steps each (default: the config's max_steps)")
    k.add_argument("--first-seed", type=_seed, default=None,
                   help="plume seed of realisation 0 (default: the config's seed_offset)")  # fmt: skip
    k.set_defaults(func="plume_bank")
    e = sub.add_parser("episode", help="run one episode with random actions and write it as a GIF or MP4")
    _config_options(e, "paper", "SearchConfig/PlumeConfig")
    e.add_argument("--seed", type=_seed, default=0, help="episode seed (default: %(default)s)")
    e.add_argument("--out", default="results/episode.gif", help=".gif or .mp4 (default: %(default)s)")
    e.set_defaults(func="episode")


def _controller_parsers(sub) -> None:
    v = sub.add_parser("evaluate", help="Monte Carlo test of controllers with common random numbers")
    _config_options(v, "paper_test", "SearchConfig/PlumeConfig")
    v.add_argument("--policies", nargs="+", default=list(DEFAULT_POLICIES),
                   help=f"controller names or saved actors (.pt) (default: {' '.join(DEFAULT_POLICIES)})")  # fmt: skip
    v.add_argument("--trials", type=int, default=200, help="Monte Carlo trials per policy (default: %(default)s)")
    v.add_argument("--seed", type=_seed, default=0, help="episode seed of the first trial (default: %(default)s)")
    v.add_argument("--out", default="results/evaluate", help="output folder (default: %(default)s)")
    v.add_argument("--overwrite", action="store_true", help="replace an evaluation already in --out")
    v.add_argument("--ceiling-trials", type=int, default=200,
                   help="calibration trials on which the blind ceiling's constant policies are chosen (0: Straight, "
                   "Upwind and the masked policies only; default %(default)s)")  # fmt: skip
    v.set_defaults(func="evaluate_command")
    c = sub.add_parser("collect", help="teacher data: state-action pairs {C_t, dC_t, alpha, beta, mu} to .npz")
    _config_options(c, "paper", "SearchConfig/PlumeConfig")
    c.add_argument("--policy", default="teacher", help="the controller to record (default: %(default)s)")
    c.add_argument("--trials", type=int, default=50, help="episodes (default: %(default)s)")
    c.add_argument("--seed", type=_seed, default=0, help="episode seed of the first trial (default: %(default)s)")
    c.add_argument("--out", default="results/teacher_data.npz", help="the pairs' .npz (default: %(default)s)")
    c.set_defaults(func="collect")


def _learning_parsers(sub) -> None:
    b = sub.add_parser("bc", help="behaviour-clone an MCOTSK from teacher data (supervised stage)")
    b.add_argument("--data", default="results/teacher_data.npz", help="teacher pairs (default: %(default)s)")
    b.add_argument("--rules", type=int, default=None, help="shorthand for --set n_rules=N (default 10)")
    b.add_argument("--seed", type=_seed, default=None, help="shorthand for --set supervised.seed=S (default 0)")
    b.add_argument("--out", default="results/bc", help="output folder (default: %(default)s)")
    _config_options(b, None, "MCOTSKConfig (model.*) or SupervisedConfig (supervised.*)")
    b.set_defaults(func="bc")
    t = sub.add_parser("train", help="the reinforced stage: DDPG from a (behaviour-cloned) actor, or RL only")
    _config_options(t, "paper", "SearchConfig/PlumeConfig, DDPGConfig (ddpg.*) or TrainConfig (train.*)")
    t.add_argument("--actor", default=None, help="initial actor (.pt); omit for the RL-only arm (grid init)")
    t.add_argument("--episodes", type=int, default=None, help="shorthand for --set episodes=E (default 360)")
    t.add_argument("--algorithm", default=None, help="the learner, a name in mcofis.config.LEARNERS (ddpg, maddpg, "
                   "...; shorthand for --set train.algorithm=A, default ddpg)")  # fmt: skip
    t.add_argument("--sharing", choices=("shared", "per_agent"), default=None, help="shorthand (default shared)")
    t.add_argument("--rho", type=float, default=None, help="soft-update rho (paper 0.9; authors' code 0.99)")
    t.add_argument("--fresh-plume", action="store_true", help="a new plume every episode (reuse_plume=false)")
    t.add_argument("--seed", type=_seed, default=None, help="shorthand for --set train.seed=S (default 0)")
    t.add_argument("--out", default="results/train", help="output folder (default: %(default)s)")
    t.add_argument("--resume", action="store_true", help="continue the run in --out (a larger --episodes extends it)")
    t.add_argument("--overwrite", action="store_true", help="delete a run already in --out and start afresh")
    t.add_argument("--tensorboard", action="store_true", help="also write TensorBoard scalars")
    t.set_defaults(func="train_command")
    r = sub.add_parser("rules", help="print an actor's rule base in physical units and plot its memberships")
    r.add_argument("actor", help="a saved MCOTSK (.pt)")
    r.add_argument("--plot", default=None, help="PNG path for the membership functions")
    r.add_argument("--task", default=None, help="for an actor that reads the belief: the task whose belief it reads "
                   "(what it does on hand-made beliefs there)")
    r.add_argument("--threshold", type=float, default=None, help="with --task: the belief's detection threshold "
                   "(the actor's teacher's; default the task's belief_threshold)")
    r.set_defaults(func="rules")


def _study_parsers(sub) -> None:
    q = sub.add_parser("reproduce", help="the paper's whole protocol: data, BC, DDPG, RL-only, the Monte Carlo test, "
                       "report")  # fmt: skip
    q.add_argument("--out", default="results/reproduce", help=_OUT)
    q.add_argument("--seeds", type=int, default=1, help="repeat the protocol with seeds 0..S-1 (default: %(default)s)")
    q.add_argument("--episodes", type=int, default=None, help="shorthand for --set episodes=E (default 360)")
    q.add_argument("--snapshot-every", type=int, default=None, help="episodes between snapshots (default 20)")
    q.add_argument("--trials", type=int, default=None, help="Monte Carlo trials per model (default 200)")
    q.add_argument("--teacher-trials", type=int, default=None, help="teacher trials for the BC data (default 50)")
    q.add_argument("--world", choices=("paper", "paper_calibrated"), default=None,
                   help="the paper's literal world or the calibrated one (default paper)")  # fmt: skip
    q.add_argument("--variant", default=None, help="a named variant (experiments/paper/variants.py), e.g. 'TD3'")
    q.add_argument("--backend", choices=("sequential", "ray"), default="sequential",
                   help="run the seeds in turn or on Ray, same results (default: %(default)s)")  # fmt: skip
    q.add_argument("--address", default=None, help="a Ray cluster's address (default: ray.init() on this machine)")
    q.add_argument("--runs-per-process", type=int, default=RUNS_PER_PROCESS,
                   help="training runs stacked in one process, two per seed; 1: each alone, the lone learner's "
                        "numbers (default: %(default)s)")  # fmt: skip
    q.add_argument("--overwrite", action="store_true",
                   help="run into a folder made with other settings, replacing the results they change")  # fmt: skip
    _config_options(q, None, "setting of the reproduction (env fields apply to both envs; ddpg.*, train.*, "
                    "model.*, supervised.*, reproduce.*)")  # fmt: skip
    q.set_defaults(func="reproduce_command")
    studies = sub.add_parser("study", help="studies of the paper's world and beyond it (see odor-marl study -h)")
    under = studies.add_subparsers(dest="study", required=True)
    for name, study in STUDIES.items():  # the registry (experiments/study.py): one line per study
        p = (sub if study.top else under).add_parser(name, help=study.help.replace("%", "%%"))
        quick = " (default: {0}, or {0}_quick with --quick)" if study.quick else " (default: {0})"
        p.add_argument("--out", default=None, help="output folder" + quick.format(study.out))
        if study.quick:
            p.add_argument("--quick", action="store_true", help=study.quick)
        if study.units:
            p.add_argument("--backend", choices=("sequential", "ray"), default=None,
                           help="run the units in turn or on Ray, same results (default: sequential)")  # fmt: skip
            p.add_argument("--address", default=None, help="a Ray cluster's address (default: ray.init() here)")
        for flag, text in study.options:
            p.add_argument(flag, default=None, metavar=flag.strip("-").upper(), help=text)
        p.add_argument("--overwrite", action="store_true", help="run into a folder made with other settings, "
                       "replacing the results they change")  # fmt: skip
        _config_options(p, None, study.settings)
        p.set_defaults(func="study_command", study=name)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="odor-marl", description=__doc__.split("\n")[0])
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    parser.add_argument("--allow-import", action="store_true",
                        help="let a plume model be a 'module:Class' path (importing it runs its code)")  # fmt: skip
    parser.add_argument("--threads", type=int, default=1,
                        help="threads for torch's models and the plume's worlds (default 1; see README)")  # fmt: skip
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_plume_parser, _controller_parsers, _learning_parsers, _study_parsers):
        add(sub)
    return parser


def user_errors() -> tuple[type[BaseException], ...]:
    """The mistakes and failures a user meets (bad values, missing or corrupt files, a full disk, a diverged
    run): one line each, exit status 2."""
    import yaml

    return (ValueError, OSError, KeyError, ArithmeticError, EOFError, RuntimeError, yaml.YAMLError,
            zipfile.BadZipFile)  # fmt: skip


#: The commands whose settings are the env's alone (``SearchConfig`` / ``PlumeConfig``): ``check_settings``
#: resolves them before the command loads torch and the kernels.
ENV_COMMANDS = ("evaluate_command", "collect", "episode", "plume_bank")


def check_settings(args: argparse.Namespace) -> None:
    """Resolve the settings of an env-only command (``ENV_COMMANDS``, ``plume``) or of a learning command
    (``experiments.learning_settings.TREES``), raising its config error; the command resolves them again with the same
    functions (``experiments.settings``, ``experiments.learning_settings``), none of which loads torch."""
    from experiments import learning_settings, settings

    if args.func == "plume":
        settings.plume_config(args.noise, args.set)
    elif args.func in ENV_COMMANDS:
        settings.search_config(args.config, args.set)
    elif (key := f"study {args.study}" if args.func == "study_command" else args.func) in learning_settings.TREES:
        learning_settings.TREES[key](args)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)  # --help and usage errors end here, before the library loads
    try:
        from odor_marl import numerics  # first: it pins numpy's, torch's and MKL's code paths before they load

        numerics.pin()
        from odor_marl.plume import allow_imports

        allow_imports(args.allow_import)
        check_settings(args)  # a config error's one line comes before torch and the compiled kernels load
        import numba
        import torch

        from experiments import commands

        torch.set_num_threads(max(1, args.threads))
        numba.set_num_threads(min(max(1, args.threads), numba.config.NUMBA_NUM_THREADS))  # the plume's worlds
        return getattr(commands, args.func)(args)
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (e.g. `odor-marl evaluate | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except user_errors() as err:
        if args.debug:
            raise
        message = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        print(f"odor-marl {args.command}: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
