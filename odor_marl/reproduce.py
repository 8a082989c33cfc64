"""``odor-marl reproduce``: the paper's whole protocol, one command, every stage cached and resumable.

Per seed: teacher data (50 trials of the teacher on ``paper``) -> supervised MCOTSK -> DDPG for 360
episodes with a snapshot every 20 -> the RL-only arm with the same budget -> the Monte Carlo test of the
21 models (teacher; snapshots 0, 20, ..., 360; RL-only) on ``paper_test``, 200 trials each, common random
numbers; protocol seed s tests on trials s * 200, ..., s * 200 + 199, so seeds see disjoint test sets.
Stages write into ``<out>/seed_<s>/``; a stage whose outputs exist for the same settings
(``stage.json``) is skipped, and the training stage resumes from its checkpoint.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from odor_marl.config import make_config
from odor_marl.evaluation import wilson_interval
from odor_marl.io import write_json

#: The paper's figures (read off its Figure 5 and text), for the report.
PAPER = {"teacher": "~85 %", "supervised only": "~85 %", "supervised + RL": "> 95 %", "RL only": "~85 %"}


@dataclass(frozen=True)
class ReproduceConfig:
    teacher_trials: int = 50
    episodes: int = 360
    snapshot_every: int = 20
    test_trials: int = 200
    train_config: str = "paper"
    test_config: str = "paper_test"
    rho: float = 0.9
    overrides: tuple[tuple[str, object], ...] = ()  # (field, value) applied to both envs, for ablations

    def search_configs(self):
        """The resolved training and test configs."""
        extra = dict(self.overrides)
        return make_config(self.train_config, **extra), make_config(self.test_config, **extra)


def _stage(folder: Path, settings: dict, outputs: list[str]) -> bool:
    """True if the stage in ``folder`` already finished with these settings (then it is skipped)."""
    marker = folder / "stage.json"
    done = marker.exists() and json.loads(marker.read_text()) == settings
    return done and all((folder / o).exists() for o in outputs)


def _finish(folder: Path, settings: dict) -> None:
    write_json(folder / "stage.json", settings)


def run_seed(out: Path, seed: int, cfg: ReproduceConfig, log=print) -> dict:
    """All stages for one seed; returns the metrics of the 21 models."""
    from baselines import FuzzyLevyTaxis
    from mcofis.controller import ActorController
    from mcofis.ddpg import DDPGConfig
    from mcofis.model import MCOTSK
    from mcofis.run import run_training
    from mcofis.supervised import SupervisedConfig, save_run, train_supervised
    from odor_marl.datasets import collect_pairs, save_pairs
    from odor_marl.evaluation import evaluate, median_success_trial, record_plume, save_results
    from odor_marl.figures import plot_comparison, plot_trajectory
    from odor_marl.plume import FilamentPlume
    from odor_marl.plume.render import save_snapshot

    train_search, test_search = cfg.search_configs()
    # A stage is redone when any of these change, code defaults included (the resolved configs, the teacher).
    resolved = {"train_config": train_search.to_dict(), "test_config": test_search.to_dict(),
                "teacher": FuzzyLevyTaxis().to_dict()}  # fmt: skip
    base = json.loads(json.dumps({"seed": seed, **asdict(cfg), **resolved}))

    data_dir = out / "teacher_data"
    settings = {**base, "stage": "teacher_data"}
    if not _stage(data_dir, settings, ["teacher_data.npz"]):
        pairs = collect_pairs(FuzzyLevyTaxis(), train_search, cfg.teacher_trials, seed)
        save_pairs(data_dir / "teacher_data.npz", pairs, train_search)
        _finish(data_dir, settings)
    with np.load(data_dir / "teacher_data.npz") as d:
        inputs, targets = d["state"], d["action"]
    log(f"seed {seed}: teacher data, {len(inputs)} pairs")

    bc_dir = out / "supervised"
    settings = {**base, "stage": "supervised"}
    if not _stage(bc_dir, settings, ["actor.pt"]):
        actor, history = train_supervised(inputs, targets, config=SupervisedConfig(seed=seed))
        save_run(bc_dir, actor, history)
        _finish(bc_dir, settings)
    log(f"seed {seed}: supervised MCOTSK")

    ddpg = DDPGConfig(episodes=cfg.episodes, snapshot_every=cfg.snapshot_every, seed=seed, rho=cfg.rho)
    arms = {"supervised_rl": str(bc_dir / "actor.pt"), "rl_only": None}
    for arm, actor_path in arms.items():
        folder = out / arm
        settings = {**base, "stage": arm}
        if not _stage(folder, settings, ["rewards.csv"]):
            # Resume only a run started with these settings; a stale one (other settings) starts afresh.
            started = folder / "started.json"
            resume = started.exists() and json.loads(started.read_text()) == settings
            if not resume and folder.exists():
                shutil.rmtree(folder)
            write_json(started, settings)
            run_training(folder, train_search, ddpg, actor_path, resume=resume and (folder / "checkpoint.pt").exists())
            _finish(folder, settings)
        log(f"seed {seed}: {arm} trained")

    eval_dir = out / "evaluation"
    test_seed = seed * cfg.test_trials  # disjoint test trials per protocol seed (seed 0: trials 0..199)
    settings = {**base, "stage": "evaluation", "test_seed": test_seed}
    if not _stage(eval_dir, settings, ["metrics.json"]):
        policies = {"teacher": FuzzyLevyTaxis()}
        for ep in range(0, cfg.episodes + 1, cfg.snapshot_every):
            policies[f"snapshot {ep}"] = ActorController(MCOTSK.load(out / "supervised_rl" / "snapshots" /
                                                                    f"actor_ep{ep:04d}.pt"))  # fmt: skip
        policies["RL only"] = ActorController(MCOTSK.load(out / "rl_only" / "snapshots" /
                                                          f"actor_ep{cfg.episodes:04d}.pt"))  # fmt: skip
        plume = record_plume(test_search, cfg.test_trials, test_seed)
        results, raw = evaluate(policies, test_search, cfg.test_trials, test_seed, False, record=True, plume=plume)
        save_results(eval_dir, results, raw, test_search, test_seed)
        plot_comparison(results, raw, eval_dir / "fig5_models.png")
        final = raw[f"snapshot {cfg.episodes}"]
        plot_trajectory(plume, final, test_search, median_success_trial(final), eval_dir / "fig6_trajectory.png")
        snapshot = FilamentPlume(train_search.plume)
        snapshot.reset(seed=seed)
        save_snapshot(snapshot, eval_dir / "fig2_plume.png")
        _finish(eval_dir, settings)
    log(f"seed {seed}: 21 models evaluated")
    return json.loads((eval_dir / "metrics.json").read_text())["metrics"]


def summarise(per_seed: dict[int, dict], cfg: ReproduceConfig) -> tuple[dict, str]:
    """Mean and 95 % interval over seeds of each arm's figures, a paired test of supervised + RL against
    RL only across seeds, and the Markdown report."""
    arms = {"teacher": "teacher", "supervised only": "snapshot 0", "supervised + RL": f"snapshot {cfg.episodes}",
            "RL only": "RL only"}  # fmt: skip
    seeds = sorted(per_seed)
    table, lines = {}, []
    for label, key in arms.items():
        row = {}
        for metric, pick in (("success", lambda m: m["success_rate"]), ("steps", lambda m: m["steps"]["median"]),
                             ("overhead", lambda m: m["distance_overhead"]["median"])):  # fmt: skip
            v = np.array([pick(per_seed[s][key]) for s in seeds], float)
            mean = float(np.nanmean(v))
            half = (
                float(stats.t.ppf(0.975, len(v) - 1) * np.nanstd(v, ddof=1) / np.sqrt(len(v))) if len(v) > 1 else None
            )
            row[metric] = {"mean": mean, "ci_half": half, "per_seed": v.tolist()}
        table[label] = row
    a = np.array(table["supervised + RL"]["success"]["per_seed"])
    b = np.array(table["RL only"]["success"]["per_seed"])
    paired = float(stats.ttest_rel(a, b).pvalue) if len(seeds) > 1 and np.any(a != b) else None

    def fmt(cell: dict, pct: bool) -> str:
        m = f"{100 * cell['mean']:.1f} %" if pct else f"{cell['mean']:.2f}"
        if cell["ci_half"] is None:
            return m
        return m + (f" +- {100 * cell['ci_half']:.1f}" if pct else f" +- {cell['ci_half']:.2f}")

    lines.append(f"# Reproduction of Chen et al. (2022): {len(seeds)} seed(s) {seeds}, {cfg.test_trials} test trials "
                 f"on `{cfg.test_config}`, {cfg.episodes} RL episodes\n")  # fmt: skip
    if cfg.overrides:
        lines.append(f"Ablation: {dict(cfg.overrides)} in both envs.\n")
    lines.append("| model | paper success | our success | all trials pooled (Wilson 95 % CI) | median steps | "
                 "median distance overhead |")  # fmt: skip
    lines.append("|---|---|---|---|---|---|")
    for label, key in arms.items():
        row = table[label]
        n = sum(per_seed[s][key]["trials"] for s in seeds)
        k = round(sum(per_seed[s][key]["success_rate"] * per_seed[s][key]["trials"] for s in seeds))
        lo, hi = wilson_interval(k, n)
        row["pooled"] = {"successes": k, "trials": n, "ci": [lo, hi]}
        lines.append(f"| {label} | {PAPER[label]} | {fmt(row['success'], True)} | {k}/{n} ({100 * lo:.1f}-"
                     f"{100 * hi:.1f} %) | {fmt(row['steps'], False)} | {fmt(row['overhead'], False)} |")  # fmt: skip
    lines.append("")
    lines.append("Intervals: +- are 95 % t-intervals over seeds (none with one seed); per-seed Wilson intervals are in "
                 "`seed_*/evaluation/metrics.json`. Figures per seed: `evaluation/fig2_plume.png`, "
                 "`supervised/fig3_loss.png`, `supervised_rl/fig4_rewards.png`, `evaluation/fig5_models.png`, "
                 "`evaluation/fig6_trajectory.png`.")  # fmt: skip
    if paired is not None:
        lines.append(f"\nSupervised + RL vs RL only, paired t-test over seeds on the success rate: p = {paired:.3g}.")
    return {"table": table, "paired_p_value": paired}, "\n".join(lines) + "\n"


def reproduce(out: str | Path, seeds: int = 1, cfg: ReproduceConfig | None = None, log=print) -> Path:
    cfg = cfg or ReproduceConfig()
    out = Path(out)
    train, test = cfg.search_configs()
    write_json(out / "config.json", {"reproduce": asdict(cfg), "seeds": list(range(seeds)),
                                     "train": train.to_dict(), "test": test.to_dict()})  # fmt: skip
    per_seed = {s: run_seed(out / f"seed_{s}", s, cfg, log) for s in range(seeds)}
    summary, report = summarise(per_seed, cfg)
    write_json(out / "summary.json", summary)
    from odor_marl.io import atomic_path

    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(report)
    return out / "report.md"
