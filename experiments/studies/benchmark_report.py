"""The benchmark's outputs: ``benchmark.md`` (the summary and one table per task), the success figure, and
each task's picture (its plume, start box, sources and the typical trajectory of its best odour-using
baseline)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import Rectangle

from experiments.figures import _trial_frame
from experiments.judging import BLIND, POSITIONED, describe_positioned
from odor_marl.evaluation.controller import Controller
from odor_marl.evaluation.monte_carlo import Trials, median_success_trial, record_plume, run_trials
from odor_marl.io import atomic_path
from odor_marl.plotting import new_figure, save_figure
from odor_marl.world.config import SearchConfig
from odor_marl.world.tasks import Task


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _ci(lo_hi) -> str:
    return f"{100 * lo_hi[0]:.1f}-{100 * lo_hi[1]:.1f}"


def _p(p: float) -> str:
    return f"{p:.2g}"


def summary_table(result: dict) -> str:
    """One row per task: its blind ceiling and its best odour-using baseline (each chosen on the calibration
    trials, scored on the test trials), the highest of each kind on the test trials, and the rules."""
    cfg = result["config"]
    lines = [f"| task | robots / sources | blind ceiling (<= {_pct(cfg['ceiling_max'])}) | highest blind on test | "
             f"best odour-using baseline (>= {_pct(cfg['odour_min'])}) | its odour share | highest odour-using on "
             "test | rules met |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, unit in result["tasks"].items():
        ceiling, best = unit["blind_ceiling"], unit["best_odour"]
        top, top_odour = unit["highest_blind_on_test"], unit["highest_odour_on_test"]
        row = unit["policies"][best["policy"]]
        met = "reference" if unit["reference"] else ("yes" if all(unit["rules"].values()) else
                                                     "no: " + ", ".join(k for k, v in unit["rules"].items() if not v))
        lines.append(f"| `{name}` | {unit['n_robots']} / {unit['n_sources']} | {_pct(ceiling['success'])} "
                     f"({ceiling['policy']}) | {_pct(top['success'])} ({top['policy']}) | {_pct(best['success'])} "
                     f"({best['policy']}) | {100 * row['odour_share']:+.1f} points (p = {_p(row['odour_share_p'])}) | "
                     f"{_pct(top_odour['success'])} ({top_odour['policy']}) | {met} |")  # fmt: skip
    return "\n".join(lines)


def _blind(unit: dict) -> list[str]:
    """A unit's blind policies (units written before the v1 tasks name none: theirs are ``BLIND``)."""
    return unit.get("blind", list(BLIND))


def task_table(unit: dict) -> str:
    """Every policy of one task: success (Wilson 95 % CI), any-source success for several sources, median steps
    and overhead of the successes, the odour share (masked success, difference, McNemar p)."""
    several = unit["n_sources"] > 1
    head = "| policy | calibration | success (95 % CI) |" + (" any source (95 % CI) |" if several else "")
    head += (" median steps | median overhead | masked success | odour share (points, 95 % CI) | McNemar p |"
             " uses odour |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    blind = _blind(unit)
    for name, r in unit["policies"].items():  # in the benchmark's order: the blind policies, then the odour ones
        cells = [f"{name}{' (blind)' if name in blind else ''}", _pct(r["calibration_success"]),
                 f"{_pct(r['success'])} ({_ci(r['success_ci'])})"]
        if several:
            cells.append(f"{_pct(r['any_source'])} ({_ci(r['any_source_ci'])})")
        cells += ["-" if r["steps_median"] is None else f"{r['steps_median']:.0f}",
                  "-" if r["overhead_median"] is None else f"{r['overhead_median']:.2f}",
                  _pct(r["masked_success"]),
                  f"{100 * r['odour_share']:+.1f} ({100 * r['odour_share_ci'][0]:+.1f} to "
                  f"{100 * r['odour_share_ci'][1]:+.1f})", _p(r["odour_share_p"]),
                  "yes" if r["uses_odour"] else "no"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def tuned_line(unit: dict) -> str:
    """What the calibration chose, in physical units."""
    t = unit["tuned"]
    mu, alpha, beta = t["blind levy"]["params"]
    turn, step = t["blind direct"]["params"]
    offset, wind_step = t["blind wind"]["params"]
    thr, surge, sweep, growth, angle = t["surge_cast (tuned)"]["params"]
    return (f"Calibration chose: blind Levy mu {mu:.2f}, alpha {alpha:.2f}, beta {beta:.2f} "
            f"({_pct(t['blind levy']['calibration_success'])} of {t['blind levy']['candidates']} candidates' best); "
            f"blind direct turn {np.degrees(turn):.0f} deg, step {step:.2f} m "
            f"({_pct(t['blind direct']['calibration_success'])}, {t['blind direct']['candidates']} candidates); "
            f"blind wind {np.degrees(offset):.0f} deg off upwind, step {wind_step:.2f} m "
            f"({_pct(t['blind wind']['calibration_success'])}, {t['blind wind']['candidates']} candidates); "
            f"surge-and-cast threshold {thr:g}, {surge:.0f} surge steps, sweeps of {sweep:.0f} steps growing by "
            f"{growth:.0f}, cast {np.degrees(angle):.0f} deg off upwind "
            f"({_pct(t['surge_cast (tuned)']['calibration_success'])}, {t['surge_cast (tuned)']['candidates']} "
            f"candidates); infotaxis threshold {t['infotaxis']['params'][0]:g} "
            f"({_pct(t['infotaxis']['calibration_success'])}), space-aware {t['space-aware infotaxis']['params'][0]:g} "
            f"({_pct(t['space-aware infotaxis']['calibration_success'])})"
            + "".join(f"; {p} {describe_positioned(p, t[p]['params'])} ({_pct(t[p]['calibration_success'])}, "
                      f"{t[p]['candidates']} candidates)" for p in POSITIONED if p in t) + ".")  # fmt: skip


def markdown(result: dict) -> str:
    cfg = result["config"]
    parts = [
        "# Benchmark: tasks that need odour",
        "",
        f"{cfg['test_trials']} test trials per task (trials 0-{cfg['test_trials'] - 1} of each task's test preset; "
        "common random numbers); the blind policies and the tuned baselines chosen on "
        f"{cfg['calibration_trials']} calibration trials that no test uses. Blind ceiling: the odour-blind policy "
        f"best on those calibration trials, among {', '.join(BLIND)} (on the v1 tasks, whose robots know their "
        "position, also the best lawnmower sweep and wall-reflecting walk) and every odour-using baseline with its "
        "readings masked (a masked policy with memory, e.g. a zigzag, is odour-blind too), and its success on the "
        "test trials; the best odour-using baseline is chosen the same way; the highest of each kind on the test "
        "trials is given beside them, a maximum over test trials, biased upwards. Odour share: success "
        "minus the same policy with its readings masked, McNemar's exact test on the paired trials; a policy uses "
        "odour when the share is > 0 at p < 0.05. Any source: at least one source found (several sources).",
        "",
        summary_table(result),
    ]
    for name, unit in result["tasks"].items():
        parts += ["", f"## `{name}`", "", unit["why"], "", task_table(unit), "", tuned_line(unit), "",
                  f"![{name}](tasks/{name}/{name}.png)"]  # fmt: skip
    return "\n".join(parts) + "\n"


def plot_success(result: dict, path: str | Path) -> Path:
    """Success per task (groups) and policy (bars), blind policies hatched, the ceiling rule dashed."""
    tasks = list(result["tasks"])
    policies = list(dict.fromkeys(p for t in tasks for p in result["tasks"][t]["policies"]))  # every task's, in order
    blind = {p for t in tasks for p in _blind(result["tasks"][t])}
    fig, ax = new_figure(figsize=(max(8, 1.9 * len(tasks)), 4.2), dpi=110)
    width = 0.8 / len(policies)
    for j, name in enumerate(policies):
        rows = [result["tasks"][t]["policies"].get(name, {"success": np.nan, "success_ci": (np.nan, np.nan)})
                for t in tasks]  # a position-aware policy has no bar on a v0 task  # fmt: skip
        rates = np.array([r["success"] for r in rows])
        ci = np.array([r["success_ci"] for r in rows])
        x = np.arange(len(tasks)) - 0.4 + (j + 0.5) * width
        ax.bar(x, 100 * rates, width, label=name, hatch="//" if name in blind else None,
               color=f"C{j}", alpha=0.85, edgecolor="white")  # fmt: skip
        ax.errorbar(x, 100 * rates, yerr=100 * np.abs(ci.T - rates), fmt="none", ecolor="black", elinewidth=0.6)
    ax.axhline(100 * result["config"]["ceiling_max"], color="grey", linestyle="--", linewidth=0.8)
    ax.axhline(100 * result["config"]["odour_min"], color="grey", linestyle=":", linewidth=0.8)
    ax.set_xticks(np.arange(len(tasks)), tasks, rotation=20, ha="right")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=7, ncol=3, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return save_figure(fig, path)


def task_picture(policy: Controller, trials: Trials, config: SearchConfig, spec: Task, path: str | Path,
                 title: str) -> Path:  # fmt: skip
    """The task's plume at the last step of ``policy``'s median successful test trial, its start box(es), the
    sources with their success discs (and the region a v1 task draws them in), and the robots' paths there."""
    trial = median_success_trial(trials)
    alone = run_trials(policy, config, 1, int(trials.seeds[trial]), record=True)
    plume = record_plume(config, 1, int(trials.seeds[trial]))
    fig = _trial_frame(plume, alone, config, 0, int(alone.steps[0].max()), f"{spec.name}, {title}")
    ax = fig.axes[0]
    (x0, x1), (y0, y1) = config.start_x, config.start_y
    boxes = [(y0, y1), (-y1, -y0)] if config.start_mirror else [(y0, y1)]
    for lo, hi in boxes:
        ax.add_patch(Rectangle((x0, lo), x1 - x0, hi - lo, fill=False, edgecolor="black", linestyle="--",
                               linewidth=1.0, zorder=3))  # fmt: skip
    if config.source_region is not None:  # where the v1 tasks draw their source, dotted
        sx0, sx1, sy0, sy1 = config.source_region
        ax.add_patch(Rectangle((sx0, sy0), sx1 - sx0, sy1 - sy0, fill=False, edgecolor="goldenrod", linestyle=":",
                               linewidth=1.2, zorder=3))  # fmt: skip
    return save_figure(fig, path)


def write_report(out: Path, result: dict) -> Path:
    plot_success(result, out / "fig_benchmark.png")
    with atomic_path(out / "benchmark.md") as tmp:
        tmp.write_text(markdown(result))
    return out / "benchmark.md"


__all__ = ["markdown", "plot_success", "summary_table", "task_picture", "task_table", "write_report"]
