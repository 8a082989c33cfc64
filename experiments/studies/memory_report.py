"""The memory study's report: every arm judged as the benchmark judges, against the issue's target.

Per task and arm, over the seeds (each seed's arm meets the same test trials): success (mean, 95 %
t-interval, per seed); the odour share (success minus the masked twin's; mean over seeds with its
t-interval, McNemar's exact test on the pooled paired trials); margins over the blind ceiling and
infotaxis (the benchmark's, on the same trials), over the teacher (one-sample t-test over seeds: the
teacher is deterministic) and over the clone (paired t-test over seeds). The target, for supervised + RL
on a task: above its clone and its teacher (p < 0.05), >= 30 points above the blind ceiling, an odour
share >= 30 points, and within 5 points of infotaxis or above. The CEM's ceiling tells a short policy
class (the CEM is low too) from a short learner (the CEM is high, DDPG below it).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from experiments.judging import masked
from experiments.paper.report import over_seeds, paired_over_seeds
from experiments.studies.benchmark import valid_unit
from odor_marl.benchmark import reference
from odor_marl.evaluation.monte_carlo import mcnemar
from odor_marl.io import atomic_path, read_json, write_json

SUPERVISED_RL = ("bc + ddpg", "bc + ddpg (warm-up)")
TARGET = {"ceiling": 0.30, "odour": 0.30, "infotaxis": -0.05}


def benchmark_unit(folder: str, name: str, trials: int) -> dict | None:
    """Task ``name``'s unit of the ``odor-marl benchmark`` run in ``folder`` on ``trials`` test trials (the study's
    own, so every comparison is on the same trials); without a run there, the benchmark's shipped reference rows
    (``odor_marl.benchmark.reference``, the same per-task keys) when they hold ``trials`` test trials; else None."""
    unit = read_json(Path(folder) / "tasks" / name / "unit.json")
    try:
        if valid_unit(unit, name, trials):
            return unit
    except (KeyError, TypeError, ValueError, AttributeError, IndexError):
        pass
    entry = ((reference() or {}).get("tasks") or {}).get(name)
    return entry if isinstance(entry, dict) and entry.get("test_trials") == trials else None


def judge_arms(units: list[dict], bench: dict | None, clone: str = "bc") -> tuple[dict, float | None, dict]:
    """Per arm of the units (one per seed): success, masked twin, odour share, margins over the teacher, the arm
    ``clone``, the benchmark's blind ceiling and infotaxis; and that ceiling and infotaxis. Arms that not every
    unit has (a study being extended by arms) are left out."""
    arms = [a for a in units[0]["success"]
            if not a.endswith("(odour masked)") and all(a in u["success"] for u in units)]  # fmt: skip
    rate = {a: [u["success"][a] for u in units] for a in arms}
    rows = {}
    ceiling = bench["blind_ceiling"]["success"] if bench else None
    info_name = max(("infotaxis", "space-aware infotaxis"), key=lambda m: bench["policies"][m]["success"]) if bench \
        else None  # fmt: skip
    infotaxis = bench["policies"][info_name]["success"] if bench else None
    for a in arms:
        blind = [u["success"][masked(a)] for u in units]
        pooled = np.concatenate([u["outcomes"][a] for u in units]).astype(bool)
        pooled_blind = np.concatenate([u["outcomes"][masked(a)] for u in units]).astype(bool)
        share = paired_over_seeds(rate[a], blind)
        rows[a] = {
            "success": over_seeds(rate[a]), "masked": over_seeds(blind), "odour_share": share,
            "odour_share_mcnemar": mcnemar(pooled, pooled_blind),
            "vs_teacher": paired_over_seeds(rate[a], rate["teacher"]),
            "vs_clone": paired_over_seeds(rate[a], rate[clone]),
            "vs_ceiling": None if ceiling is None else over_seeds([r - ceiling for r in rate[a]]),
            "vs_infotaxis": None if infotaxis is None else over_seeds([r - infotaxis for r in rate[a]]),
        }  # fmt: skip
    return rows, ceiling, {"policy": info_name, "success": infotaxis}


def summarise_task(units: list[dict], bench: dict | None) -> dict:
    rows, ceiling, info = judge_arms(units, bench)
    infotaxis = info["success"]
    verdicts = {}
    for a in SUPERVISED_RL:
        r = rows[a]
        above = {k: r[k]["mean"] > 0 and (r[k]["p_value"] or 1.0) < 0.05 for k in ("vs_clone", "vs_teacher")}
        checks = {
            "beats its clone (p < 0.05)": above["vs_clone"],
            "beats its teacher (p < 0.05)": above["vs_teacher"],
            ">= 30 points above the blind ceiling": ceiling is not None
            and r["vs_ceiling"]["mean"] >= TARGET["ceiling"],
            "odour share >= 30 points": r["odour_share"]["mean"] >= TARGET["odour"],
            "within 5 points of infotaxis or above": infotaxis is not None
            and r["vs_infotaxis"]["mean"] >= TARGET["infotaxis"],
        }  # fmt: skip
        verdicts[a] = {"checks": checks, "met": all(checks.values())}
    return {"rows": rows, "blind_ceiling": ceiling, "infotaxis": info,
            "teacher": units[0]["teacher"], "verdicts": verdicts, "seconds": [u["seconds"] for u in units],
            "pairs": [u["pairs"] for u in units], "cem_history": [u["cem_history"] for u in units]}  # fmt: skip


def summarise_memory(per_task: dict[str, list[dict]], cfg) -> dict:
    tasks = {name: summarise_task(units, benchmark_unit(cfg.benchmark, name, cfg.test_trials))
             for name, units in per_task.items()}  # fmt: skip
    met = [name for name, t in tasks.items() if any(v["met"] for v in t["verdicts"].values())]
    return json.loads(json.dumps({"tasks": tasks, "tasks_meeting_target": met}, default=float))


def pct(cell: dict | None) -> str:
    if cell is None:
        return "-"
    return f"{100 * cell['mean']:.1f}" + ("" if cell["ci_half"] is None else f" +- {100 * cell['ci_half']:.1f}")


def pts(cell: dict | None) -> str:
    if cell is None:
        return "-"
    text = f"{100 * cell['mean']:+.1f}" + ("" if cell["ci_half"] is None else f" +- {100 * cell['ci_half']:.1f}")
    p = cell.get("p_value")
    return text + ("" if p is None else f" (p = {p:.2g})")


def markdown(summary: dict, cfg) -> str:
    lines = ["# Memory actors on the benchmark's tasks", "",
             f"{cfg.seeds} seeds per task; every arm on the same {cfg.test_trials} test trials of the task (the "
             "benchmark's); means over seeds +- 95 % t-intervals (points); p: t-tests over seeds (one-sample against "
             "the deterministic teacher, paired against the clone). Odour share: success minus the same actor with "
             "its readings and memory masked; McNemar p on the pooled paired trials. Blind ceiling and infotaxis: "
             f"the benchmark's (`{cfg.benchmark}`), on the same trials.", ""]  # fmt: skip
    for name, t in summary["tasks"].items():
        te = t["teacher"]
        lines += [f"## `{name}`", "",
                  f"Teacher: memory surge-and-cast, surge {te['surge_time']:g} s, amplitude {te['amplitude']:g} m "
                  f"growing {te['growth']:g} m/s, cast {te['cast_angle']:g} deg off upwind, detections above "
                  f"{te['threshold']:g} ({100 * te['calibration_success']:.1f} % on the calibration trials). Blind "
                  f"ceiling {100 * t['blind_ceiling']:.1f} %; {t['infotaxis']['policy']} "
                  f"{100 * t['infotaxis']['success']:.1f} %." if t["blind_ceiling"] is not None else
                  f"No benchmark results of these {cfg.test_trials} test trials in `{cfg.benchmark}`: no blind ceiling "
                  "or infotaxis to compare with.", "",
                  "| arm | success (%) | masked (%) | odour share (points; McNemar p) | vs blind ceiling | vs teacher "
                  "| vs clone | vs infotaxis |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for arm, r in t["rows"].items():
            mc = r["odour_share_mcnemar"]["success_p_value"]
            lines.append(f"| {arm} | {pct(r['success'])} | {pct(r['masked'])} | {pts(r['odour_share'])}; {mc:.2g} | "
                         f"{pts(r['vs_ceiling'])} | {pts(r['vs_teacher'])} | {pts(r['vs_clone'])} | "
                         f"{pts(r['vs_infotaxis'])} |")  # fmt: skip
        lines.append("")
        for arm, v in t["verdicts"].items():
            missed = [k for k, ok in v["checks"].items() if not ok]
            lines.append(f"- Target for {arm}: **{'met' if v['met'] else 'missed'}**" +
                         ("" if v["met"] else f" (short of: {'; '.join(missed)})"))  # fmt: skip
        cem, best = t["rows"]["cem"]["success"]["mean"], max(t["rows"][a]["success"]["mean"] for a in SUPERVISED_RL)
        need = None if t["blind_ceiling"] is None else max(t["blind_ceiling"] + TARGET["ceiling"],
                                                           t["infotaxis"]["success"] + TARGET["infotaxis"])  # fmt: skip
        if need is not None:
            link = ("the policy class (the CEM's ceiling is short of the target too)" if cem < need else
                    "the learner (the CEM reaches the target level, DDPG does not)" if best < need else "neither")
            lines.append(f"- Short link: {link}: CEM {100 * cem:.1f} %, best supervised + RL {100 * best:.1f} %, "
                         f"target level {100 * need:.1f} %.")  # fmt: skip
        lines.append("")
    met = summary["tasks_meeting_target"]
    lines.append(f"Tasks meeting the target: {len(met)} of {len(summary['tasks'])}" + (f" ({', '.join(met)})" if met
                                                                                      else "") + ".")  # fmt: skip
    return "\n".join(lines) + "\n"


def write_memory_report(out: Path, summary: dict, cfg) -> Path:
    write_json(out / "summary.json", summary)
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(markdown(summary, cfg))
    return out / "report.md"
