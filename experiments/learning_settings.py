"""The settings of the learning commands, free of torch, so that a mistake in them is one line before torch
loads: the reproduction protocol's (``ReproduceConfig``, the tree of every setting), the ablation study's
(``AblationConfig``), and the trees of ``odor-marl train``, ``bc`` and ``reproduce`` as their flags and
``--set`` resolve them (the commands and the command line's early check share these functions)."""

from __future__ import annotations

from argparse import Namespace
from dataclasses import dataclass

import numpy as np

from experiments.executor import BACKENDS, RUNS_PER_PROCESS
from experiments.paper.variants import VARIANTS
from experiments.settings import Tree, apply, field_names, parse_set
from mcofis.config import LEARNERS, DDPGConfig, MCOTSKConfig, SupervisedConfig, TrainConfig, learner_section
from odor_marl.checks import check_choice, check_int, coerce_numbers
from odor_marl.seeds import BENCHMARK_FIRST, CALIBRATION_FIRST, VALIDATION_FIRST, check_test_trials
from odor_marl.world.config import make_config

WORLDS = ("paper", "paper_calibrated")


@dataclass(frozen=True)
class ReproduceConfig:
    """The protocol's own settings: the world (its training preset; the test preset is ``<world>_test``
    unless ``test_config`` names another, e.g. ``paper_wide_test``), teacher trials and Monte Carlo
    trials per model."""

    world: str = "paper"
    test_config: str | None = None
    teacher_trials: int = 50
    test_trials: int = 200
    trials: str = "test"  # or "validation": trials kept apart for choosing among variants (odor_marl.seeds)
    ceiling_trials: int = 200  # calibration trials on which the blind ceiling's constant policies are chosen

    def __post_init__(self) -> None:
        coerce_numbers(self)
        check_choice("world", self.world, WORLDS)
        check_choice("trials", self.trials, ("test", "validation"))
        check_int("teacher_trials", self.teacher_trials, 1, 10**4)
        check_int("test_trials", self.test_trials, 1, CALIBRATION_FIRST)
        check_int("ceiling_trials", self.ceiling_trials, 1, VALIDATION_FIRST - BENCHMARK_FIRST)
        make_config(self.test_env_name)  # an unknown preset is refused here

    @property
    def test_env_name(self) -> str:
        return self.test_config or f"{self.world}_test"


def default_tree() -> Tree:
    """Every setting of a reproduction: ``env`` holds SearchConfig/PlumeConfig fields for both envs."""
    return {"reproduce": ReproduceConfig(), "env": {}, "model": MCOTSKConfig(), "supervised": SupervisedConfig(),
            "ddpg": DDPGConfig(), "train": TrainConfig()}  # fmt: skip


@dataclass(frozen=True)
class AblationConfig:
    """``variants`` (names in ``VARIANTS``) over ``seeds`` seeds in ``world``; ``base``: settings for every
    variant first (``{key: value}`` as for ``--set``, e.g. smaller sizes for a quick look); each variant's
    reproduction stacks ``runs_per_process`` training runs (``odor-marl reproduce --runs-per-process``)."""

    world: str = "paper_calibrated"
    seeds: int = 5
    variants: tuple[str, ...] = tuple(VARIANTS)
    trials: str = "validation"
    base: tuple[tuple[str, object], ...] = ()
    runs_per_process: int = RUNS_PER_PROCESS
    backend: str = "sequential"  # the variants in turn, or as units on Ray (same results)
    address: str | None = None

    def __post_init__(self) -> None:
        coerce_numbers(self)
        object.__setattr__(self, "variants", tuple(self.variants))
        base = self.base.items() if isinstance(self.base, dict) else self.base
        object.__setattr__(self, "base", tuple((str(k), v) for k, v in base))
        apply(default_tree(), dict(self.base))  # unknown settings are refused here
        check_int("seeds", self.seeds, 1, 1000)
        for v in self.variants:
            check_choice("variants", v, list(VARIANTS))
        check_choice("trials", self.trials, ("test", "validation"))
        check_int("runs_per_process", self.runs_per_process, 1, 10**4)
        check_choice("backend", self.backend, BACKENDS)


def train_tree(args: Namespace) -> Tree:
    """``odor-marl train``'s settings: the env preset, the learner's (``--algorithm``; its section named by
    ``learner_section``) and the loop's, then the flags and ``--set``."""
    shorthands = {"episodes": args.episodes, "sharing": args.sharing, "rho": args.rho, "train.seed": args.seed,
                  "reuse_plume": False if args.fresh_plume else None, "train.algorithm": args.algorithm}  # fmt: skip
    overrides = {k: v for k, v in shorthands.items() if v is not None} | parse_set(args.set)
    algorithm = overrides.get("train.algorithm", overrides.get("algorithm", TrainConfig.algorithm))
    section = learner_section(algorithm)  # refuses an unknown learner
    tree = {"search": make_config(args.config), section: LEARNERS[algorithm][0](), "train": TrainConfig()}
    return apply(tree, overrides)


def bc_tree(args: Namespace) -> tuple[Tree, np.ndarray, np.ndarray]:
    """``odor-marl bc``'s settings for its teacher data (the MCOTSK's shape follows the data; then the flags and
    ``--set``), and the data's inputs and targets."""
    with np.load(args.data) as data:
        if "state" not in data or "action" not in data:
            raise ValueError(f"{args.data} holds no teacher data (arrays 'state' and 'action'; see odor-marl collect)")
        inputs, targets = data["state"], data["action"]
    m = inputs.shape[1]
    names = tuple(f"x{k}" for k in range(m)) if m != 2 else MCOTSKConfig.input_names
    model = MCOTSKConfig(n_inputs=m, n_outputs=targets.shape[1], input_names=names)
    shorthands = {"n_rules": args.rules, "supervised.seed": args.seed}
    overrides = {k: v for k, v in shorthands.items() if v is not None} | parse_set(args.set)
    return apply({"model": model, "supervised": SupervisedConfig()}, overrides), inputs, targets


def reproduce_tree(args: Namespace) -> Tree:
    """``odor-marl reproduce``'s settings: a named variant's, then the flags, then ``--set`` (bare
    SearchConfig/PlumeConfig names are ablations of both envs: the ``env`` section)."""
    if args.seeds < 1:
        raise ValueError(f"--seeds = {args.seeds} must be at least 1")
    check_int("runs_per_process", args.runs_per_process, 1, 10**4)
    if args.variant is not None and args.variant not in VARIANTS:
        raise ValueError(f"unknown --variant {args.variant!r}; variants are {sorted(VARIANTS)}")
    shorthands = {"episodes": args.episodes, "snapshot_every": args.snapshot_every, "test_trials": args.trials,
                  "teacher_trials": args.teacher_trials, "world": args.world}  # fmt: skip
    overrides = {**(VARIANTS[args.variant] if args.variant else {}),
                 **{k: v for k, v in shorthands.items() if v is not None}}  # fmt: skip
    tree = default_tree()
    search_fields = field_names(tree["env"])
    overrides |= {(f"env.{k}" if k in search_fields else k): v for k, v in parse_set(args.set).items()}
    tree = apply(tree, overrides)
    check_test_trials(args.seeds, tree["reproduce"].test_trials)
    return tree


def ablations_tree(args: Namespace) -> Tree:
    """``odor-marl study ablations``'s settings: --backend and --address, then ``--set``."""
    shorthands = {k: v for k, v in {"backend": args.backend, "address": args.address}.items() if v is not None}
    return apply({"ablations": AblationConfig()}, shorthands | parse_set(args.set))


#: The learning commands whose settings the command line checks before torch loads, and how it resolves them.
TREES = {"train_command": train_tree, "bc": bc_tree, "reproduce_command": reproduce_tree,
         "study ablations": ablations_tree}  # fmt: skip
