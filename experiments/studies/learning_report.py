"""The learning study's report: every arm judged as the benchmark judges, the reinforced stage's verdicts and the
learning curves.

Per task and arm, over the seeds (each seed's arms meet the same test trials): success with its 95 % t-interval,
the odour share against the masked twin, margins over the blind ceiling and infotaxis (the benchmark's), over the
teacher and over the DAgger clone (paired t-tests over seeds; ``memory_report.judge_arms``). Verdicts, for each
learner from the clone: it beats the clone and the teacher (mean above, p < 0.05), it is stable (no seed more
than 5 points below its own clone) and it reaches the class's ceiling (within 3 points of the CEM or above);
and DAgger closes the cloning gap (within 2 points of the teacher). Each learner's curve (calibration success and
mean training return against robot-steps, mean over seeds) is checked for a return that rises while success
falls: a reward being gamed. ``verdict_rows`` judges the worlds of several studies side by side
(``scripts/learning_verdict.py``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from experiments.studies.memory_report import benchmark_unit, judge_arms, pct, pts
from odor_marl.io import atomic_path, read_json, write_json
from odor_marl.plotting import new_figure, save_figure

#: The arms that learn from the DAgger clone (the target's candidates).
FROM_CLONE = ("dagger + ddpg (paper)", "dagger + ddpg (horizon)", "dagger + ddpg (anchored)", "dagger + ppo",
              "dagger + ppo (central value)", "dagger + es")
TARGET = {"stable": -0.05, "cem": -0.03, "dagger": -0.02}
#: The target's first part, "the reinforced stage improves on the clone" (the CEM check is its second).
IMPROVES = ("beats its clone (p < 0.05)", "beats its teacher (p < 0.05)", "no seed more than 5 points below its clone")
#: The target's second part, checked where the study ran the CEM.
CEILING = "within 3 points of the CEM or above"


def mean_curve(units: list[dict], arm: str) -> dict:
    """An arm's curve, mean over seeds point by point: robot-steps, calibration success, training return."""
    curves = [u["curves"][arm] for u in units]
    n = min(len(c) for c in curves)

    def mean(key: str) -> list:
        return [None if any(c[i][key] is None for c in curves) else float(np.mean([c[i][key] for c in curves]))
                for i in range(n)]  # fmt: skip

    return {"robot_steps": mean("robot_steps"), "success": mean("success"), "return": mean("return")}


def summarise_task(units: list[dict], bench: dict | None) -> dict:
    rows, ceiling, info = judge_arms(units, bench, clone="dagger")
    rate = {a: np.array([u["success"][a] for u in units]) for a in rows}
    curves = {arm: mean_curve(units, arm) for arm in units[0]["curves"] if all(arm in u["curves"] for u in units)}
    verdicts = {}
    for arm in (a for a in FROM_CLONE if a in rows):
        r = rows[arm]
        beats = {k: r[k]["mean"] > 0 and (r[k]["p_value"] or 1.0) < 0.05 for k in ("vs_clone", "vs_teacher")}
        lowest = float((rate[arm] - rate["dagger"]).min())
        checks = {"beats its clone (p < 0.05)": beats["vs_clone"], "beats its teacher (p < 0.05)": beats["vs_teacher"],
                  "no seed more than 5 points below its clone": lowest >= TARGET["stable"]}  # fmt: skip
        if "cem" in rows:
            checks[CEILING] = bool(r["success"]["mean"] - rows["cem"]["success"]["mean"]
                                                                  >= TARGET["cem"])  # fmt: skip
        curve = curves[arm]
        gamed = len(curve["return"]) > 2 and curve["return"][-1] > curve["return"][1] and \
            curve["success"][-1] < curve["success"][0]  # fmt: skip
        verdicts[arm] = {"checks": checks, "met": all(checks.values()), "return_up_success_down": bool(gamed),
                         "lowest_vs_clone": lowest}  # fmt: skip
    gap = rows["dagger"]["vs_teacher"]["mean"]
    return {"rows": rows, "blind_ceiling": ceiling, "infotaxis": info, "verdicts": verdicts, "curves": curves,
            "dagger_closes_gap": bool(gap >= TARGET["dagger"]), "bc_vs_teacher": rows["bc"]["vs_teacher"]["mean"],
            "teacher": units[0]["teacher"], "dagger_rounds": [len(u["dagger"]) - 1 for u in units],
            "seconds": [u["seconds"] for u in units],
            "seconds_per_arm": {a: float(np.mean([u["seconds_per_arm"][a] for u in units])) for a in rows
                                if a in units[0]["seconds_per_arm"]}}  # fmt: skip


def summarise_learning(per_task: dict[str, list[dict]], cfg) -> dict:
    tasks = {name: summarise_task(units, benchmark_unit(cfg.benchmark, name, cfg.test_trials))
             for name, units in per_task.items()}  # fmt: skip
    met = [name for name, t in tasks.items() if any(v["met"] for v in t["verdicts"].values())]
    return json.loads(json.dumps({"tasks": tasks, "worlds_meeting_target": met}, default=float))


def plot_curves(name: str, t: dict, path: Path) -> Path:
    """Calibration success and mean training return against robot-steps, one line per learner (mean over seeds),
    the teacher and the DAgger clone as horizontal lines."""
    fig, (top, bottom) = new_figure(nrows=2, figsize=(7, 6), sharex=True)
    for arm, curve in t["curves"].items():
        steps = np.array(curve["robot_steps"], float)
        top.plot(steps, 100 * np.array(curve["success"]), "o-", markersize=3, label=arm)
        ret = [(s, r) for s, r in zip(steps, curve["return"], strict=True) if r is not None]
        if ret:
            bottom.plot(*zip(*ret, strict=True), "o-", markersize=3, label=arm)
    top.axhline(100 * t["teacher"]["calibration_success"], color="k", linestyle="--", label="teacher")
    dagger = [c["success"][0] for a, c in t["curves"].items() if a.startswith("dagger")]
    if dagger:
        top.axhline(100 * dagger[0], color="grey", linestyle=":", label="DAgger clone")
    top.set_ylabel("calibration success (%)")
    top.set_title(f"Learning curves ({name})")
    top.legend(fontsize=7)
    bottom.set_ylabel("mean training return")
    bottom.set_xlabel("robot-steps")
    return save_figure(fig, path)


def markdown(summary: dict, cfg) -> str:
    lines = ["# The reinforced stage from a DAgger clone", "",
             f"{cfg.seeds} seeds per task; every arm on the same {cfg.test_trials} test trials of the task (the "
             "benchmark's); means over seeds +- 95 % t-intervals (points); p: paired t-tests over seeds. Odour "
             "share: success minus the same actor with its readings masked. Learners from the clone: "
             f"{cfg.budget:,} robot-steps each (the paper-settings DDPG {cfg.paper_budget:,}). Curves: "
             "calibration trials.", ""]  # fmt: skip
    for name, t in summary["tasks"].items():
        te = t["teacher"]
        lines += [f"## `{name}`", "",
                  f"Teacher {100 * te['calibration_success']:.1f} % on the calibration trials; BC "
                  f"{pts(t['rows']['bc']['vs_teacher'])} and DAgger {pts(t['rows']['dagger']['vs_teacher'])} "
                  f"against it on the test trials (DAgger rounds per seed: {t['dagger_rounds']}). "
                  + ("" if t["blind_ceiling"] is None else f"Blind ceiling {100 * t['blind_ceiling']:.1f} %; "
                     f"{t['infotaxis']['policy']} {100 * t['infotaxis']['success']:.1f} %."), "",
                  "| arm | success (%) | odour share (points) | vs blind ceiling | vs teacher | vs DAgger clone "
                  "| vs infotaxis | seconds |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for arm, r in t["rows"].items():
            secs = t["seconds_per_arm"].get(arm)
            lines.append(f"| {arm} | {pct(r['success'])} | {pts(r['odour_share'])} | {pts(r['vs_ceiling'])} | "
                         f"{pts(r['vs_teacher'])} | {pts(r['vs_clone'])} | {pts(r['vs_infotaxis'])} | "
                         f"{'-' if secs is None else f'{secs:.0f}'} |")  # fmt: skip
        lines += ["", f"![curves](curves_{name}.png)", ""]
        for arm, v in t["verdicts"].items():
            missed = [k for k, ok in v["checks"].items() if not ok]
            lines.append(f"- {arm}: target **{'met' if v['met'] else 'missed'}**"
                         + ("" if v["met"] else f" (short of: {'; '.join(missed)})")
                         + ("" if CEILING in v["checks"] else
                            " (the CEM not run: the ceiling unchecked)")
                         + ("; its training return rose while its calibration success fell (reward gamed?)"
                            if v["return_up_success_down"] else ""))  # fmt: skip
        lines += [f"- DAgger {'closes' if t['dagger_closes_gap'] else 'does not close'} the cloning gap "
                  "(within 2 points of the teacher).", ""]  # fmt: skip
    met = summary["worlds_meeting_target"]
    lines.append(f"Worlds meeting the target: {len(met)} of {len(summary['tasks'])}" + (f" ({', '.join(met)})" if met
                                                                                       else "") + ".")  # fmt: skip
    return "\n".join(lines) + "\n"


def write_learning_report(out: Path, summary: dict, per_task: dict, cfg) -> Path:
    write_json(out / "summary.json", summary)
    for name, t in summary["tasks"].items():
        plot_curves(name, t, out / f"curves_{name}.png")
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(markdown(summary, cfg))
    return out / "report.md"


def units_of(task: Path) -> list[dict]:
    """The task folder's cached units, seed 0, 1, ... up to the first one missing (a study's seeds are a prefix)."""
    units = []
    while (unit := read_json(task / f"seed_{len(units)}" / "unit.json")) is not None:
        units.append(unit)
    return units


def judged_worlds(study: Path):
    """(world, the study's ``learning`` settings, ``summarise_task``'s judgement, seeds) for every world of the
    learning study in folder ``study`` with cached units (seed 0 up to the first missing one)."""
    config = read_json(study / "config.json")
    if not isinstance(config, dict) or "learning" not in config:
        raise ValueError(f"{study} is not a learning study's folder (no config.json with a 'learning' section)")
    learning = config["learning"]
    for task in sorted(p for p in study.iterdir() if p.is_dir()):
        units = units_of(task)
        if units:
            bench = benchmark_unit(learning["benchmark"], task.name, learning["test_trials"])
            yield task.name, learning, summarise_task(units, bench), len(units)


def verdict_rows(study: Path) -> list[dict]:
    """One row per world of the learning study in folder ``study`` (``judged_worlds``): the seeds, the teacher and
    the DAgger clone, the best learner from the clone (one that *improves*, else the highest mean success), its
    margins, its lowest seed against that seed's clone, the CEM where the study ran it. The target's two parts
    apart: it *improves* (beats the clone and the teacher at p < 0.05, no seed more than 5 points below its clone)
    and it *reaches the ceiling* (within 3 points of the CEM or above)."""
    rows = []
    for name, learning, t, seeds in judged_worlds(study):
        learners = [a for a in FROM_CLONE if a in t["verdicts"]]
        if not learners:
            continue
        improves = {a: all(t["verdicts"][a]["checks"][k] for k in IMPROVES) for a in learners}
        best = max(learners, key=lambda a: (improves[a], t["rows"][a]["success"]["mean"]))
        v, r = t["verdicts"][best], t["rows"][best]
        cem = t["rows"].get("cem")
        rows.append({"world": name, "study": study.name, "reward": learning.get("reward", "paper"),
                     "seeds": seeds, "teacher": t["rows"]["teacher"]["success"],
                     "dagger": t["rows"]["dagger"]["success"], "learner": best, "success": r["success"],
                     "vs_clone": r["vs_clone"], "vs_teacher": r["vs_teacher"],
                     "lowest_vs_clone": v["lowest_vs_clone"], "odour_share": r["odour_share"],
                     "cem": None if cem is None else cem["success"], "improves": improves[best],
                     "reaches_ceiling": v["checks"].get(CEILING),
                     "reward_gamed": v["return_up_success_down"]})  # fmt: skip
    return rows


def verdict_table(rows: list[dict]) -> str:
    """``verdict_rows``' rows as a markdown table, and the count of worlds improved at 20 seeds or more."""
    lines = ["| world | reward | seeds | teacher | DAgger | best learner from the clone | success | vs clone | "
             "vs teacher | lowest seed vs clone | odour share | CEM | improves | reaches the CEM |",
             "|---" * 14 + "|"]  # fmt: skip
    for r in rows:
        ceiling = "not run" if r["reaches_ceiling"] is None else ("yes" if r["reaches_ceiling"] else "no")
        lines.append(f"| `{r['world']}` | {r['reward']} | {r['seeds']} | {pct(r['teacher'])} | {pct(r['dagger'])} | "
                     f"{r['learner']} | {pct(r['success'])} | {pts(r['vs_clone'])} | {pts(r['vs_teacher'])} | "
                     f"{100 * r['lowest_vs_clone']:+.1f} | {pts(r['odour_share'])} | {pct(r['cem'])} | "
                     f"{'**yes**' if r['improves'] else 'no'} | {ceiling} |")  # fmt: skip
    met = sorted({r["world"] for r in rows if r["improves"] and r["seeds"] >= 20})
    worlds = sorted({r["world"] for r in rows})
    lines += ["", f"Worlds where the reinforced stage improves on its clone and its teacher at 20 seeds or more: "
                  f"{len(met)} of {len(worlds)} judged" + (f" ({', '.join(met)})" if met else "") + "."]  # fmt: skip
    return "\n".join(lines) + "\n"


def arm_table(studies: list[Path]) -> str:
    """Every arm of every world of ``studies`` as a markdown table, an arm a row and a world a column: its success
    (%, mean over seeds), its margin over the DAgger clone (points, with p) and its odour share."""
    worlds = [(name, seeds, t["rows"]) for study in studies for name, _, t, seeds in judged_worlds(study)]
    arms = [a for a in ("teacher", "bc", "dagger", *FROM_CLONE, "ppo only", "cem")
            if any(a in rows for _, _, rows in worlds)]  # fmt: skip
    lines = ["| arm | " + " | ".join(f"`{name}` ({seeds} seeds)" for name, seeds, _ in worlds) + " |",
             "|---" * (len(worlds) + 1) + "|"]  # fmt: skip
    for arm in arms:
        cells = []
        for _, _, rows in worlds:
            r = rows.get(arm)
            cells.append("-" if r is None else f"{100 * r['success']['mean']:.1f} ({_short(r['vs_clone'])}; "
                                                f"odour {100 * r['odour_share']['mean']:+.1f})")  # fmt: skip
        lines.append(f"| {arm} | " + " | ".join(cells) + " |")
    lines += ["", "(success on the test trials, %, mean over seeds; in brackets its margin over the DAgger clone, "
                  "points, p from a paired t-test over seeds, and its odour share, points)"]  # fmt: skip
    return "\n".join(lines) + "\n"


def _short(cell: dict) -> str:
    p = cell.get("p_value")
    return f"{100 * cell['mean']:+.1f}" + ("" if p is None or not np.isfinite(p) else f", p = {p:.2g}")
