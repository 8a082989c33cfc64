"""The reproduction's report: each model's figures over seeds and pooled, each model against the two null
models (Upwind: blind to odour; Straight: blind to odour and wind) and against itself with its odour
readings masked, the paper's five observations with a verdict each, and the learning curve.

Statistics: means with 95 % t-intervals over protocol seeds; pooled successes (every seed's trials) with
Wilson 95 % intervals; McNemar's exact test on the pooled trials (paired: every model meets the same
trials) with the 95 % interval of the paired difference; paired t-tests over seeds.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from experiments.settings import Tree
from odor_marl.evaluation.monte_carlo import mcnemar, wilson_interval

#: The paper's figures (read off its Figure 5 and text), for the report.
PAPER = {"teacher": "~85 %", "supervised only": "~85 %", "supervised + RL": "> 95 %", "RL only": "~85 %",
         "Upwind": "-", "Straight": "-"}  # fmt: skip
NULLS = ("Upwind", "Straight")
_METRICS = {"success": lambda m: m["success_rate"], "steps": lambda m: m["steps"]["median"],
            "overhead": lambda m: m["distance_overhead"]["median"]}  # fmt: skip
LEARNED = ("supervised only", "supervised + RL", "RL only")
#: The models that read no odour: the null models and the constant actions the blind ceiling searches over;
#: every "..., odour-blind" twin counts as blind too.
BLIND_MODELS = ("upwind", "straight", "blind levy", "blind direct", "blind wind")


def over_seeds(values: list[float]) -> dict:
    """Mean and half-width of the 95 % t-interval over the seeds with a finite value (NaN where a seed has
    none, e.g. the median steps of a model that never succeeded; half-width None below two), and all values."""
    v = np.asarray(values, float)
    ok = v[np.isfinite(v)]
    half = float(stats.t.ppf(0.975, ok.size - 1) * ok.std(ddof=1) / np.sqrt(ok.size)) if ok.size > 1 else None
    return {"mean": float(ok.mean()) if ok.size else float("nan"), "ci_half": half, "per_seed": v.tolist()}


def paired_over_seeds(a: list[float], b: list[float]) -> dict:
    """Mean of a - b over seeds, its 95 % t-interval and the paired t-test's p (None below two seeds)."""
    d = np.asarray(a, float) - np.asarray(b, float)
    cell = over_seeds(d.tolist())
    p = None  # undefined below two seeds, or when every seed gives the same nonzero difference
    if len(d) > 1 and np.any(d != d[0]):
        p = float(stats.ttest_rel(a, b).pvalue)
    elif len(d) > 1 and d[0] == 0:
        p = 1.0
    return {**cell, "p_value": p}


def _pct(cell: dict) -> str:
    m = f"{100 * cell['mean']:.1f} %"
    return m if cell["ci_half"] is None else m + f" +- {100 * cell['ci_half']:.1f}"


def _num(cell: dict) -> str:
    return f"{cell['mean']:.2f}" if cell["ci_half"] is None else f"{cell['mean']:.2f} +- {cell['ci_half']:.2f}"


def _p(p: float | None) -> str:
    return "-" if p is None else f"{p:.2g}"


def _versus(test: dict) -> str:
    m = test["mcnemar"]
    lo, hi = m["difference_ci"]
    return (f"{100 * m['difference']:+.1f} ({100 * lo:+.1f} to {100 * hi:+.1f}), p = {_p(m['success_p_value'])}; "
            f"p = {_p(test['over_seeds']['p_value'])}")  # fmt: skip


def _observation(text: str, measured: str, statistic: str, reproduced: bool | None) -> dict:
    return {"observation": text, "measured": measured, "statistic": statistic, "reproduced": reproduced}


def observations(table: dict, pooled: dict, success: dict, first_rl: str) -> list[dict]:
    """The paper's five observations, each with what we measured, its statistic and a verdict (rules in
    each statistic's text; ``first_rl`` is the first snapshot after RL starts)."""
    teacher, final = table["teacher"]["pooled"], table["supervised + RL"]["pooled"]
    clone = mcnemar(pooled["supervised only"], pooled["teacher"])
    dip = mcnemar(pooled[first_rl], pooled["supervised only"])
    gain = mcnemar(pooled["supervised + RL"], pooled["supervised only"])
    vs_rl = paired_over_seeds(success["supervised + RL"], success["RL only"])
    (t_lo, t_hi), (c_lo, c_hi), (f_lo, f_hi) = teacher["ci"], clone["difference_ci"], final["ci"]
    out = [
        _observation("the teacher succeeds in ~85 % of the trials", f"{100 * teacher['rate']:.1f} %",
                     f"pooled Wilson 95 % CI {100 * t_lo:.1f}-{100 * t_hi:.1f} %; reproduced if the interval "
                     "overlaps 80-90 %",
                     t_lo <= 0.90 and t_hi >= 0.80),
        _observation("the clone matches the teacher", f"{100 * clone['difference']:+.1f} points",
                     f"paired difference 95 % CI {100 * c_lo:+.1f} to {100 * c_hi:+.1f} points (McNemar p = "
                     f"{_p(clone['success_p_value'])}); reproduced if the whole interval lies within +-5",
                     c_lo >= -0.05 and c_hi <= 0.05),
        _observation(f"success dips early in RL ({first_rl})", f"{100 * dip['difference']:+.1f} points against the "
                     "clone", f"McNemar p = {_p(dip['success_p_value'])}; reproduced if lower with p < 0.05",
                     dip["difference"] < 0 and dip["success_p_value"] < 0.05),
        _observation("supervised + RL exceeds 95 % and the clone", f"{100 * final['rate']:.1f} %, "
                     f"{100 * gain['difference']:+.1f} points over the clone", f"pooled Wilson 95 % CI "
                     f"{100 * f_lo:.1f}-{100 * f_hi:.1f} %; McNemar vs the clone p = {_p(gain['success_p_value'])}; "
                     "reproduced if the rate is >= 95 % and above the clone with p < 0.05",
                     final["rate"] >= 0.95 and gain["difference"] > 0 and gain["success_p_value"] < 0.05),
    ]  # fmt: skip
    if vs_rl["p_value"] is None:
        verdict, statistic = None, "needs at least two seeds"
    else:
        half = vs_rl["ci_half"]
        verdict = vs_rl["mean"] > 0 and vs_rl["p_value"] < 0.05 and abs(vs_rl["mean"] - 0.10) <= half
        statistic = (f"mean over seeds, 95 % t-interval +-{100 * half:.1f}, paired t-test p = "
                     f"{_p(vs_rl['p_value'])}; reproduced if the mean is positive, p < 0.05 and the interval "
                     "holds +10")  # fmt: skip
    out.append(_observation("supervised + RL is ~10 points above RL only", f"{100 * vs_rl['mean']:+.1f} points",
                            statistic, verdict))  # fmt: skip
    return out


def summarise(per_seed: dict[int, dict], tree: Tree, arms: dict[str, str], stacked: bool | None = None
              ) -> tuple[dict, str]:  # fmt: skip
    """Summary data and the Markdown report; ``arms`` maps report labels to evaluated model names; ``stacked``:
    whether the RL runs were trained stacked (S runs in one ``Trainer``) or each alone, for the report's first line."""
    seeds = sorted(per_seed)
    t = tree["train"]
    metrics = {s: per_seed[s]["metrics"] for s in seeds}
    table, pooled, success = {}, {}, {}
    for label, key in arms.items():
        table[label] = {m: over_seeds([pick(metrics[s][key]) for s in seeds]) for m, pick in _METRICS.items()}
        pooled[label] = np.concatenate([per_seed[s]["outcomes"][key] for s in seeds]).astype(bool)
        n, k = pooled[label].size, int(pooled[label].sum())
        table[label]["pooled"] = {"successes": k, "trials": n, "rate": k / n, "ci": list(wilson_interval(k, n))}
        success[label] = table[label]["success"]["per_seed"]
    versus = {label: {null: {"mcnemar": mcnemar(pooled[label], pooled[null]),
                             "over_seeds": paired_over_seeds(success[label], success[null])} for null in NULLS}
              for label in arms if label not in NULLS}  # fmt: skip
    odour = {}
    for label in ("teacher", *LEARNED):
        blind = np.concatenate([per_seed[s]["outcomes"][f"{arms[label]}, odour-blind"] for s in seeds]).astype(bool)
        odour[label] = {"blind_success": float(blind.mean()), "mcnemar": mcnemar(pooled[label], blind)}
    first_rl = f"snapshot {min(t.snapshot_every, t.episodes)}"
    pooled[first_rl] = np.concatenate([per_seed[s]["outcomes"][first_rl] for s in seeds]).astype(bool)
    found = observations(table, pooled, success, first_rl)
    curve = learning_curve(metrics, sorted(set(range(0, t.episodes + 1, t.snapshot_every)) | {t.episodes}))
    summary = {"table": table, "versus_nulls": versus, "odour_use": odour, "observations": found, "curve": curve,
               "paired_vs_rl_only": paired_over_seeds(success["supervised + RL"], success["RL only"]),
               "blind_ceiling": blind_ceiling(per_seed)}  # fmt: skip
    return summary, markdown(summary, tree, seeds, stacked)


def blind_ceiling(per_seed: dict[int, dict]) -> dict:
    """The odour-blind model with the best pooled success, among the blind models and every masked twin, with its
    pooled Wilson interval and its success per seed; and the best of ``BLIND_MODELS`` alone (``named``)."""
    seeds = sorted(per_seed)
    names = [n for n in per_seed[seeds[0]]["outcomes"] if n in BLIND_MODELS or n.endswith(", odour-blind")]

    def best(candidates: list[str]) -> dict:
        pooled = {n: np.concatenate([per_seed[s]["outcomes"][n] for s in seeds]).astype(bool) for n in candidates}
        top = max(candidates, key=lambda n: pooled[n].mean())
        k, n = int(pooled[top].sum()), pooled[top].size
        return {"model": top, "rate": k / n, "ci": list(wilson_interval(k, n)),
                "per_seed": [float(np.mean(per_seed[s]["outcomes"][top])) for s in seeds]}  # fmt: skip

    return {**best(names), "named": best([n for n in names if n in BLIND_MODELS])}


def learning_curve(metrics: dict[int, dict], episodes: list[int]) -> dict:
    """Success of the snapshots over episodes: per seed, mean and 95 % t-band; and the reference lines."""
    eps = episodes
    per = np.array([[metrics[s][f"snapshot {e}"]["success_rate"] for e in eps] for s in sorted(metrics)])
    cells = [over_seeds(per[:, j].tolist()) for j in range(len(eps))]
    refs = {name: over_seeds([metrics[s][key]["success_rate"] for s in sorted(metrics)])["mean"]
            for name, key in (("teacher", "teacher"), ("Upwind", "upwind"), ("Straight", "straight"),
                              ("RL only", "RL only"))}  # fmt: skip
    return {"episodes": eps, "per_seed": per.tolist(), "mean": [c["mean"] for c in cells],
            "ci_half": [c["ci_half"] for c in cells], "references": refs}  # fmt: skip


def markdown(summary: dict, tree: Tree, seeds: list[int], stacked: bool | None = None) -> str:
    r, t = tree["reproduce"], tree["train"]
    how = {None: "", True: " (the RL runs stacked in one process)", False: " (each RL run alone)"}[stacked]
    lines = [f"# Reproduction of Chen et al. (2022) in the `{r.world}` world: {len(seeds)} seed(s) {seeds}, "
             f"{r.test_trials} {r.trials} trials per seed on `{r.test_env_name}`, {t.episodes} RL episodes{how}\n"
             ]  # fmt: skip
    if tree["env"]:
        lines.append(f"Ablation: {dict(tree['env'])} in both envs.\n")
    lines += ["| model | paper | success, mean over seeds | per seed | pooled (Wilson 95 % CI) | median steps | "
              "median overhead |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for label, row in summary["table"].items():
        pool = row["pooled"]
        per = ", ".join(f"{100 * v:.1f}" for v in row["success"]["per_seed"])
        lines.append(f"| {label} | {PAPER[label]} | {_pct(row['success'])} | {per} | {pool['successes']}/"
                     f"{pool['trials']} ({100 * pool['ci'][0]:.1f}-{100 * pool['ci'][1]:.1f} %) | {_num(row['steps'])} "
                     f"| {_num(row['overhead'])} |")  # fmt: skip
    lines += ["", "## Against the null models, and without odour", "",
              "Upwind heads into the local wind; Straight keeps its start heading. Differences in points on the "
              "pooled trials (95 % CI), McNemar p; then the paired t-test over seeds. Without odour: the same actor "
              "with its readings masked (C_t = dC_t = 0).", "",
              "| model | vs Upwind | vs Straight | without odour: success, difference, McNemar p |",
              "|---|---|---|---|"]  # fmt: skip
    for label, vs in summary["versus_nulls"].items():
        cells = [_versus(vs[null]) for null in NULLS]
        use = summary["odour_use"].get(label)
        blind = "-" if use is None else (f"{100 * use['blind_success']:.1f} %, "
                                         f"{100 * use['mcnemar']['difference']:+.1f}, p = "
                                         f"{_p(use['mcnemar']['success_p_value'])}")  # fmt: skip
        lines.append(f"| {label} | {cells[0]} | {cells[1]} | {blind} |")
    c = summary["blind_ceiling"]
    lines += ["", f"**Blind ceiling**: {100 * c['rate']:.1f} % ({c['model']}; pooled Wilson 95 % CI "
              f"{100 * c['ci'][0]:.1f}-{100 * c['ci'][1]:.1f} %), the best odour-blind policy on these trials among "
              f"Straight, Upwind, the best constant Levy, direct and wind actions (chosen on {r.ceiling_trials} "
              f"calibration trials) and every model with its readings masked; among the first five: "
              f"{100 * c['named']['rate']:.1f} "
              f"% ({c['named']['model']}). A model uses odour when its difference without odour is > 0 at p < 0.05.",
              "", "## The paper's observations", "", "| observation | measured | statistic | verdict |",
              "|---|---|---|---|"]  # fmt: skip
    for o in summary["observations"]:
        verdict = {True: "reproduced", False: "not reproduced", None: "not tested"}[o["reproduced"]]
        lines.append(f"| {o['observation']} | {o['measured']} | {o['statistic']} | **{verdict}** |")
    lines += ["", "Intervals: +- are 95 % t-intervals over seeds (none with one seed). The learning curve (success of "
              "the supervised + RL snapshots, mean and 95 % band over seeds) is `fig_learning_curve.png`; per seed: "
              "`evaluation/fig2_plume.png`, `supervised/fig3_loss.png`, `supervised_rl/fig4_rewards.png`, "
              "`evaluation/fig5_models.png`, `evaluation/fig6_trajectory.png`."]  # fmt: skip
    return "\n".join(lines) + "\n"
