"""``odor-marl study ceiling``: how well can memoryless (C_t, dC_t) -> (alpha, beta, mu) control do at all?

The room RL has above the teacher is bounded by the best controller of the actor's own kind. This study
searches two families by the cross-entropy method (``experiments.studies.cem``) on calibration trials of the
world's test env (``odor_marl.seeds.CEILING_FIRST`` onwards, used by nothing else): the teacher's form
with three reading sets (9 fuzzy rules, 32 numbers), and every parameter of an MCOTSK started at the
behaviour-cloned actor (120 numbers for 10 rules). Each search's final mean is then scored on held-out trials (by
default the test trials of the reproduction's five seeds), beside the teacher, Upwind and the clone
on the same trials. A search finds a lower bound of the ceiling, not the ceiling itself.
"""

from __future__ import annotations

import json
import time
from argparse import Namespace
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from baselines import FuzzyLevyTaxis, Straight, Upwind
from experiments.studies.cem import Scorer, generation, teacher_from_vector, teacher_start
from experiments.study import study_tree
from mcofis.config import SupervisedConfig
from mcofis.controller import ActorController
from mcofis.model import MCOTSK
from mcofis.supervised import train_supervised
from odor_marl.checks import check_choice, check_int, coerce_numbers
from odor_marl.evaluation.datasets import collect_pairs
from odor_marl.evaluation.monte_carlo import wilson_interval
from odor_marl.io import write_json
from odor_marl.seeds import CEILING_FIRST
from odor_marl.world.config import make_config

FORMS = ("teacher", "mcotsk")


@dataclass(frozen=True)
class CeilingConfig:
    world: str = "paper_calibrated"
    trials: int = 600
    held_out: int = 1000
    iterations: int = 15
    population: int = 40
    elite: int = 8
    forms: tuple[str, ...] = FORMS
    seed: int = 0

    def __post_init__(self) -> None:
        coerce_numbers(self)
        object.__setattr__(self, "forms", tuple(self.forms))
        make_config(self.world), make_config(f"{self.world}_test")
        for name, low in (("trials", 1), ("held_out", 1), ("iterations", 0), ("population", 2), ("elite", 1)):
            check_int(name, getattr(self, name), low, 10**6)
        if self.elite > self.population:
            raise ValueError(f"elite = {self.elite} must be at most population = {self.population}")
        for form in self.forms:
            check_choice("forms", form, FORMS)


class ParameterVector:
    """An MCOTSK's trainable parameters as one flat vector, and back into a copy of the model."""

    def __init__(self, model: MCOTSK) -> None:
        self.model = model
        self.shapes = [p.shape for p in model.parameters()]

    def get(self) -> np.ndarray:
        return torch.cat([p.detach().reshape(-1) for p in self.model.parameters()]).numpy().astype(np.float64)

    def controller(self, v: np.ndarray) -> ActorController:
        actor = MCOTSK(self.model.config)
        actor.load_state_dict(self.model.state_dict())
        with torch.no_grad():
            torch.nn.utils.vector_to_parameters(torch.as_tensor(v, dtype=torch.float32), actor.parameters())
        return ActorController(actor)


def _search(path: Path, start: tuple[np.ndarray, np.ndarray], build, score: Scorer, cfg: CeilingConfig,
            unit_from: int, desc: str) -> dict:  # fmt: skip
    """A resumable cross-entropy search; its state is saved after every generation."""
    state = json.loads(path.read_text()) if path.exists() else None
    if state is None or state["config"] != json.loads(json.dumps(asdict(cfg))):
        state = {"config": asdict(cfg), "iteration": 0, "mean": start[0].tolist(), "std": start[1].tolist(),
                 "history": []}  # fmt: skip
    for it in tqdm(range(state["iteration"], cfg.iterations), desc=desc, initial=state["iteration"],
                   total=cfg.iterations, disable=None):  # fmt: skip
        mean, std, scores = generation(np.array(state["mean"]), np.array(state["std"]), lambda v: score(build(v)),
                                       cfg.population, cfg.elite, unit_from, cfg.seed, it)  # fmt: skip
        state.update(iteration=it + 1, mean=mean.tolist(), std=std.tolist())
        state["history"].append({"iteration": it, "best": float(scores.max()), "mean": float(scores.mean())})
        write_json(path, state)
    return state


def ceiling(out: str | Path, cfg: CeilingConfig) -> dict:
    """Run (or resume) both searches into ``out``; writes ``ceiling.json`` and the best MCOTSK's file."""
    out = Path(out)
    train_env, test_env = make_config(cfg.world), make_config(f"{cfg.world}_test")
    pairs = collect_pairs(FuzzyLevyTaxis(), train_env, 50, cfg.seed)
    clone, _ = train_supervised(pairs["state"], pairs["action"], config=SupervisedConfig(seed=cfg.seed))
    calibration = Scorer(test_env, cfg.trials, CEILING_FIRST)
    held = Scorer(test_env, cfg.held_out, 0)
    results = {"teacher (calibrated rules)": held(FuzzyLevyTaxis()), "Upwind": held(Upwind()),
               "Straight": held(Straight()), "clone": held(ActorController(clone))}  # fmt: skip
    searches = {}
    if "teacher" in cfg.forms:
        state = _search(out / "search_teacher.json", teacher_start(3), lambda v: teacher_from_vector(v, 3),
                        calibration, cfg, 5, "teacher form")  # fmt: skip
        best = teacher_from_vector(np.array(state["mean"]), 3)
        searches["teacher form, 9 rules"] = {"calibration": calibration(best), "held_out": held(best),
                                             "rules": best.to_dict(), "history": state["history"]}  # fmt: skip
    if "mcotsk" in cfg.forms:
        vector = ParameterVector(clone)
        start = vector.get()
        state = _search(out / "search_mcotsk.json", (start, np.full(start.size, 0.3)), vector.controller,
                        calibration, cfg, start.size, "MCOTSK form")  # fmt: skip
        best = vector.controller(np.array(state["mean"]))
        best.actor.save(out / "ceiling_mcotsk.pt")
        searches["MCOTSK from the clone"] = {"calibration": calibration(best), "held_out": held(best),
                                             "history": state["history"]}  # fmt: skip
    n = cfg.held_out
    refs = {k: {"success_rate": v, "ci": wilson_interval(round(v * n), n)} for k, v in results.items()}
    found = {k: {**v, "ci": wilson_interval(round(v["held_out"] * n), n)} for k, v in searches.items()}
    result = {"config": asdict(cfg), "held_out_trials": n, "references": refs, "searches": found}
    write_json(out / "ceiling.json", result)
    return result


def run_study(args: Namespace) -> str:
    """``odor-marl study ceiling``: the searches into its folder; their table."""
    tree, out = study_tree(args, {"ceiling": CeilingConfig()})
    t0 = time.perf_counter()
    result = ceiling(out, tree["ceiling"])
    lines = [f"| controller | calibration trials | held-out trials ({result['held_out_trials']}, Wilson 95 % CI) |",
             "|---|---|---|"]  # fmt: skip
    for name, r in result["references"].items():
        lines.append(f"| {name} | - | {r['success_rate']:.1%} ({r['ci'][0]:.1%}-{r['ci'][1]:.1%}) |")
    for name, r in result["searches"].items():
        lines.append(f"| {name} (search) | {r['calibration']:.1%} | {r['held_out']:.1%} ({r['ci'][0]:.1%}-"
                     f"{r['ci'][1]:.1%}) |")  # fmt: skip
    return "\n".join([*lines, f"done in {time.perf_counter() - t0:.0f} s -> {out}/ceiling.json"])
