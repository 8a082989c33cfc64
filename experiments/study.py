"""The studies, as the command line sees them before anything loads: ``STUDIES`` is their one registry.

A study is a module of ``experiments/`` with a function ``run_study(args) -> str`` that resolves its settings
(``study_tree``: its defaults, ``--quick``'s sizes, ``--backend`` / ``--address``, then ``--set``), runs or resumes
it into its folder (its units cached with ``experiments.cache``, in turn or on Ray with ``experiments.executor``, and
judged with ``experiments.judging``) and returns what the command prints. ``odor-marl study NAME`` (and the
top-level commands among them) is built from this table, so a new study is its module and its line here.
Free of the library's imports: ``odor-marl --help`` reads it without loading numpy.
"""

from __future__ import annotations

from argparse import Namespace
from dataclasses import dataclass


@dataclass(frozen=True)
class Study:
    """``help``: one line; ``run``: ``"module:function"`` (the function of ``args`` returning what to print);
    ``out``: its default folder; ``settings``: what ``--set`` reaches; ``quick``: what ``--quick`` runs (None: no
    quick mode); ``units``: its units may run on Ray (``--backend``, ``--address``); ``options``: its own flags
    (flag, help), strings defaulting to None; ``top``: a top-level command rather than ``study NAME``."""

    help: str
    run: str
    out: str
    settings: str
    quick: str | None = None
    units: bool = False
    options: tuple[tuple[str, str], ...] = ()
    top: bool = False


STUDIES: dict[str, Study] = {
    "benchmark": Study("every baseline on every task that needs odour, against its blind ceiling",
                       "experiments.studies.benchmark:run_study", "results/benchmark", "BenchmarkConfig",
                       "every task at toy sizes (a few minutes; for CI)", units=True, top=True,
                       options=(("--policy", "score your own policy instead: 'module:callable' (needs --allow-import) "
                                 "or an actor file (.pt); on the test trials, into --out (default results/score)"),
                                ("--name", "the policy's name in the result (default: --policy)"))),
    "calibrate": Study("the calibrated world: the noise gain where the teacher reaches ~85 %",
                       "experiments.studies.calibration:run_study", "results/calibrate", "CalibrateConfig"),
    "sensitivity": Study("success of memoryless control over the paper's unknowns",
                         "experiments.studies.sensitivity:run_study", "results/sensitivity", "SensitivityConfig"),
    "ablations": Study("variants of the reinforced stage, each a --set away, over the same seeds",
                       "experiments.paper.ablations:run_study", "results/ablations", "AblationConfig", units=True),
    "ceiling": Study("the best memoryless controllers of the teacher's and the MCOTSK's form",
                     "experiments.studies.ceiling:run_study", "results/ceiling", "CeilingConfig"),
    "multi": Study("N robots x K sources: the teacher, baselines, BC, BC + DDPG (shared, per robot), BC + "
                   "centralised critic, RL only", "experiments.studies.multi:run_study", "results/multi",
                   "MultiConfig (multi.*) or DDPGConfig (ddpg.*)", "a tiny grid at toy sizes (minutes; for CI)",
                   units=True, options=(("--reproduction", "an odor-marl reproduce folder of the same world, set "
                                         "beside the N = K = 1 cell"),)),
    "memory": Study("MCOTSK actors with memory trained by the framework on the benchmark's tasks: teacher, BC, "
                    "BC + DDPG, RL only, CEM (and MADDPG), 5 seeds", "experiments.studies.memory:run_study",
                    "results/memory", "MemoryConfig", "one task, two seeds at toy sizes (for CI)", units=True),
    "learning": Study("the reinforced stage from a DAgger clone: BC, DAgger, DDPG (paper, task horizon), PPO, ES, "
                      "PPO from scratch, CEM, with learning curves", "experiments.studies.learning:run_study",
                      "results/learning", "LearningConfig (learning.*), DAggerConfig (dagger.*), PPOConfig (ppo.*), "
                      "ESConfig (es.*), DDPGConfig (ddpg.*: the task-horizon arm)",
                      "one task, two seeds at toy sizes (for CI)", units=True),
}  # fmt: skip


def study_tree(args: Namespace, tree: dict, quick: dict | None = None) -> tuple[dict, str]:
    """A study's settings (``tree``, with ``quick``'s sizes under ``--quick``, then ``--backend``, ``--address``
    and ``--set``) and its folder (``--out``, else its default, ``_quick`` added under ``--quick`` so that a quick
    run never writes into a full one)."""
    from experiments import settings

    shorthands = {"backend": getattr(args, "backend", None), "address": getattr(args, "address", None)}
    quick_run = getattr(args, "quick", False)
    overrides = (quick if quick_run and quick else {}) | {k: v for k, v in shorthands.items() if v is not None}
    default = STUDIES[args.study].out
    tree = settings.apply(tree, overrides | settings.parse_set(args.set))
    out = args.out or (f"{default}_quick" if quick_run else default)
    claim_folder(out, settings.to_dict(tree), getattr(args, "overwrite", False))
    return tree, out


#: Settings that only add units to a study's folder (more seeds, tasks or arms) or say where they run: a folder
#: made with others resumes and grows.
EXTENDS = ("seeds", "tasks", "arms", "backend", "address")


def claim_folder(out: str, sections: dict, overwrite: bool) -> None:
    """Refuse ``out`` when its ``config.json`` was written with other settings than ``sections`` (plain data by
    section, ``EXTENDS`` aside), unless ``overwrite``: a study's caches would replace its results without a word.
    The same settings resume there; a folder without a readable config is free."""
    import json
    from pathlib import Path

    from odor_marl.io import read_json

    saved = read_json(Path(out) / "config.json")
    if overwrite or not isinstance(saved, dict):
        return
    ours = json.loads(json.dumps(sections))
    differ = [f"{name}.{key}" for name, section in ours.items() if isinstance(saved.get(name), dict)
              for key, value in section.items()
              if key not in EXTENDS and saved[name].get(key, value) != value]  # fmt: skip
    if differ:
        shown = ", ".join(f"{k} = {_at(saved, k)!r} there" for k in differ[:3]) + (", ..." if len(differ) > 3 else "")
        raise ValueError(f"{out} holds results of other settings ({shown}); the same settings resume there: choose "
                         "another --out, or add --overwrite to replace them")


def _at(saved: dict, dotted: str):
    section, key = dotted.split(".", 1)
    return saved[section][key]
