"""Known answers for the statistics: McNemar's exact test, Wilcoxon on the trials both policies solved, the
multi-robot metrics on hand-made trials, and the report's t-intervals, paired tests and pooled Wilson
intervals on hand-made per-seed results."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from experiments.paper.report import over_seeds, paired_over_seeds, summarise
from experiments.paper.reproduce import arm_labels, default_tree
from experiments.settings import apply
from odor_marl import make_config
from odor_marl.evaluation.monte_carlo import (
    Trials,
    describe,
    mcnemar,
    median_success_trial,
    metrics,
    paired_test,
    wilson_interval,
)
from odor_marl.world.core import FOUND, LEFT, TRUNCATED

# ----------------------------------------------------------------------------------------------- McNemar


def _pairs(only_a: int, only_b: int, both: int, neither: int) -> tuple[np.ndarray, np.ndarray]:
    a = [1] * only_a + [0] * only_b + [1] * both + [0] * neither
    b = [0] * only_a + [1] * only_b + [1] * both + [0] * neither
    return np.array(a), np.array(b)


def test_mcnemar_is_the_exact_two_sided_binomial_test():
    """7 discordant pairs for a, 1 for b (n = 20): p = 2 P(X <= 1 | 8, 1/2) = 2 * 9 / 256 = 0.0703125 in both
    directions (one-sided would give 9/256 or 255/256); difference 6/20 with Wald half-width
    1.96 sqrt(8 - 36/20) / 20."""
    a, b = _pairs(7, 1, 5, 7)
    for first, second, sign in ((a, b, 1), (b, a, -1)):
        m = mcnemar(first, second)
        assert m["success_p_value"] == pytest.approx(18 / 256, rel=1e-12)
        assert m["difference"] == pytest.approx(sign * 0.3, rel=1e-12)
        half = 1.96 * math.sqrt(8 - 36 / 20) / 20  # 0.24402
        np.testing.assert_allclose(m["difference_ci"], (sign * 0.3 - half, sign * 0.3 + half), rtol=1e-12)
    m = mcnemar(a, b)
    assert (m["only_first_succeeded"], m["only_second_succeeded"]) == (7, 1)


def test_mcnemar_small_exact_values():
    """(3, 0) discordant: p = 2 / 8 = 0.25; (5, 0): 2 / 32; no discordant pair: p = 1 and difference 0."""
    assert mcnemar(*_pairs(3, 0, 2, 0))["success_p_value"] == pytest.approx(0.25, rel=1e-12)
    assert mcnemar(*_pairs(0, 5, 0, 3))["success_p_value"] == pytest.approx(1 / 16, rel=1e-12)
    m = mcnemar(*_pairs(0, 0, 4, 4))
    assert m["success_p_value"] == 1.0 and m["difference"] == 0.0


# ------------------------------------------------------------------------------------------ paired_test


def _single(steps: list[float | None]) -> Trials:
    """N = K = 1 trials; ``None`` marks a trial where the robot did not find the source (truncated at 60)."""
    b = len(steps)
    found = np.array([s is not None for s in steps])
    step = np.array([60 if s is None else s for s in steps])
    return Trials(seeds=np.arange(b), status=np.where(found, FOUND, TRUNCATED)[:, None].astype(np.int8),
                  steps=step[:, None], path=step[:, None].astype(float), straight=np.full((b, 1), 20.0),
                  found_by=np.where(found, 0, -1)[:, None], found_step=np.where(found, step, -1)[:, None],
                  trajectory=None)  # fmt: skip


def test_paired_test_runs_wilcoxon_on_the_trials_both_solved():
    """11 trials both solved, with differences a - b = 1, 2, -3, 4, ..., 11 (no ties): W- = 3, so the exact
    two-sided p = 2 #{subsets of 1..11 with sum <= 3} / 2^11 = 2 * 5 / 2048; plus trials only one solved
    (whose steps must not enter) with McNemar (3 only a, 2 only b): p = 1."""
    d = np.arange(1.0, 12.0)
    d[2] = -3.0
    b_both = 20.0 + np.arange(11)
    a_both = b_both + d
    a = _single([*a_both, 5, 6, 7, None, None])
    b = _single([*b_both, None, None, None, 50, 55])
    out = paired_test(a, b)
    assert out["both_succeeded"] == 11
    assert out["steps_p_value"] == pytest.approx(10 / 2048, rel=1e-9)
    assert out["steps_p_value"] == pytest.approx(stats.wilcoxon(a_both, b_both).pvalue, rel=1e-9)
    assert (out["only_first_succeeded"], out["only_second_succeeded"]) == (3, 2)
    assert out["success_p_value"] == pytest.approx(1.0)


def test_paired_test_needs_ten_trials_both_solved():
    """Nine trials both solved: no steps p-value; the McNemar part still there (4 only a, 0 only b: p = 1/8)."""
    a = _single([10, 11, 12, 13, 14, 15, 16, 17, 18, 3, 3, 3, 3])
    b = _single([11, 12, 13, 14, 15, 16, 17, 18, 19, None, None, None, None])
    out = paired_test(a, b)
    assert out["both_succeeded"] == 9 and "steps_p_value" not in out
    assert out["success_p_value"] == pytest.approx(1 / 8)


# -------------------------------------------------------------------------------------------- metrics()


def _multi() -> Trials:
    """4 trials, 3 robots, 2 sources, by hand:
    t0: source 0 by robot 0 at step 5, source 1 by robot 1 at step 12 (success, finder robot 1, overhead 15/10);
    t1: source 0 by robot 1 at step 8 only; t2: nothing found;
    t3: source 0 by robot 2 at step 20, source 1 by robot 0 at step 7 (success, finder robot 2, overhead 30/12).
    """
    return Trials(
        seeds=np.arange(4),
        status=np.array(
            [
                [FOUND, FOUND, TRUNCATED],
                [LEFT, FOUND, TRUNCATED],
                [TRUNCATED, LEFT, TRUNCATED],
                [FOUND, TRUNCATED, FOUND],
            ],
            np.int8,
        ),  # fmt: skip
        steps=np.array([[5, 12, 30], [3, 8, 30], [30, 9, 30], [7, 30, 20]]),
        path=np.array([[6.0, 15.0, 20.0], [3.0, 8.0, 25.0], [30.0, 9.0, 30.0], [9.0, 20.0, 30.0]]),
        straight=np.array([[4.0, 10.0, 5.0], [2.0, 6.0, 5.0], [5.0, 9.0, 5.0], [6.0, 5.0, 12.0]]),
        found_by=np.array([[0, 1], [1, -1], [-1, -1], [2, 0]]),
        found_step=np.array([[5, 12], [8, -1], [-1, -1], [20, 7]]),
        trajectory=None,
    )


def test_multi_robot_metrics_on_hand_made_trials():
    """Success 2/4; steps to all sources {12, 20}; steps to the first source = min over the found sources
    {5, 8, 7} (a max would give {12, 8, 20}); sources found 5/8; robots at a source 5/12; overhead {1.5, 2.5};
    time to source {4.8, 8} s at 0.4 s per step."""
    m = metrics(_multi(), make_config("paper", step_duration=0.4))
    assert m["trials"] == 4 and m["success_rate"] == 0.5
    np.testing.assert_allclose(m["success_ci"], wilson_interval(2, 4))
    first = m["steps_to_first_source"]
    assert first["n"] == 3 and first["median"] == 7.0 and first["mean"] == pytest.approx(20 / 3)
    half = stats.t.ppf(0.975, 2) * np.std([5, 8, 7], ddof=1) / math.sqrt(3)
    assert first["mean_high"] == pytest.approx(20 / 3 + half)
    every = m["steps_to_all_sources"]
    assert every["n"] == 2 and every["median"] == 16.0 and (every["q1"], every["q3"]) == (14.0, 18.0)
    assert m["steps"]["median"] == 16.0 and m["steps"]["n"] == 2
    assert m["sources_found_fraction"] == pytest.approx(5 / 8)
    assert m["robot_success_rate"] == pytest.approx(5 / 12)
    assert m["distance_overhead"]["median"] == pytest.approx(2.0) and m["distance_overhead"]["q1"] == 1.75
    assert m["time_to_source_s"]["mean"] == pytest.approx(6.4)


# ------------------------------------------------------------------------------------ the report's statistics


def test_wilson_interval_hand_values():
    """85/100: centre (0.85 + 1.96^2/200) / (1 + 1.96^2/100) = 0.83705, half-width 0.06989 -> 0.7672-0.9069;
    0/10 starts at 0; n = 0 gives (0, 1)."""
    lo, hi = wilson_interval(85, 100)
    assert lo == pytest.approx(0.76716, abs=2e-5) and hi == pytest.approx(0.90694, abs=2e-5)
    z = 1.96
    assert wilson_interval(0, 10) == pytest.approx((0.0, z**2 / 10 / (1 + z**2 / 10)), abs=1e-12)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_over_seeds_is_a_t_interval():
    """[0.8, 0.9, 0.85]: mean 0.85, s = 0.05, half-width t_{0.975, 2} 0.05 / sqrt 3 = 4.30265 * 0.0288675 = 0.124207;
    one seed: no interval."""
    cell = over_seeds([0.8, 0.9, 0.85])
    assert cell["mean"] == pytest.approx(0.85)
    assert cell["ci_half"] == pytest.approx(stats.t.ppf(0.975, 2) * 0.05 / math.sqrt(3), rel=1e-9)
    assert cell["ci_half"] == pytest.approx(0.124207, abs=1e-6)
    assert cell["per_seed"] == [0.8, 0.9, 0.85]
    one = over_seeds([0.7])
    assert one["mean"] == 0.7 and one["ci_half"] is None


def test_paired_over_seeds_is_a_paired_t_test():
    """d = a - b = [0.10, 0.05, 0.03, 0.12]: mean 0.075, s = 0.042032, half-width t_{0.975, 3} s / 2 = 0.066883,
    p = 2 P(T_3 > 0.075 / (s / 2)) = ttest_rel's; constant nonzero d: no p; d = 0 everywhere: p = 1."""
    a, b = [0.9, 0.95, 0.85, 0.92], [0.8, 0.9, 0.82, 0.8]
    out = paired_over_seeds(a, b)
    s = math.sqrt(0.0053 / 3)
    assert out["mean"] == pytest.approx(0.075)
    assert out["ci_half"] == pytest.approx(stats.t.ppf(0.975, 3) * s / 2, rel=1e-9)
    assert out["ci_half"] == pytest.approx(0.066883, abs=1e-5)
    assert out["p_value"] == pytest.approx(2 * stats.t.sf(0.075 / (s / 2), 3), rel=1e-9)
    assert out["p_value"] == pytest.approx(stats.ttest_rel(a, b).pvalue, rel=1e-12)
    assert paired_over_seeds([0.5, 0.6], [0.4, 0.5])["p_value"] is None
    assert paired_over_seeds([0.5, 0.6], [0.5, 0.6])["p_value"] == 1.0
    assert paired_over_seeds([0.5], [0.4])["p_value"] is None


#: Successes out of 25 trials, per protocol seed (4 seeds), for every evaluated model.
COUNTS = {"teacher": [20, 22, 21, 22], "snapshot 0": [21, 21, 22, 21], "snapshot 2": [15, 16, 14, 15],
          "snapshot 4": [24, 25, 24, 24], "RL only": [21, 22, 20, 22], "upwind": [10, 12, 11, 9],
          "straight": [2, 3, 1, 2], "blind levy": [12, 13, 12, 11], "blind direct": [3, 3, 3, 3],
          "teacher, odour-blind": [14, 12, 14, 14], "snapshot 0, odour-blind": [5, 5, 5, 5],
          "snapshot 4, odour-blind": [6, 6, 6, 6], "RL only, odour-blind": [4, 4, 4, 4]}  # fmt: skip


def _per_seed() -> dict[int, dict]:
    """Per-seed results as ``experiments.paper.reproduce`` builds them; each model solves the first k trials, so
    McNemar's discordant pairs are sums of count differences."""
    per_seed = {}
    for s in range(4):
        outcomes = {name: [1] * k[s] + [0] * (25 - k[s]) for name, k in COUNTS.items()}
        metrics = {name: {"success_rate": k[s] / 25, "steps": {"median": 20.0 + s}, "distance_overhead":
                          {"median": 1.5}} for name, k in COUNTS.items()}  # fmt: skip
        per_seed[s] = {"metrics": metrics, "outcomes": outcomes}
    return per_seed


def test_summarise_on_hand_made_seeds():
    """Pooled teacher 85/100 -> Wilson 0.7672-0.9069; success over seeds a t-interval; supervised + RL vs Upwind:
    55 discordant pairs all one way, p = 2^-54, difference 0.55 +- 1.96 sqrt(55 - 55^2/100) / 100; paired t-test
    over seeds against RL only as scipy's ttest_rel; every observation's verdict as worked out by hand."""
    tree = apply(default_tree(), {"episodes": 4, "snapshot_every": 2})
    summary, report = summarise(_per_seed(), tree, arm_labels(tree))
    table = summary["table"]
    pool = table["teacher"]["pooled"]
    assert (pool["successes"], pool["trials"], pool["rate"]) == (85, 100, 0.85)
    np.testing.assert_allclose(pool["ci"], (0.76716, 0.90694), atol=2e-5)
    assert table["supervised + RL"]["pooled"]["successes"] == 97 and table["Straight"]["pooled"]["successes"] == 8
    teacher = np.array(COUNTS["teacher"]) / 25
    assert table["teacher"]["success"]["mean"] == pytest.approx(0.85)
    assert table["teacher"]["success"]["ci_half"] == pytest.approx(
        stats.t.ppf(0.975, 3) * teacher.std(ddof=1) / 2, rel=1e-9)  # fmt: skip
    assert table["teacher"]["steps"]["mean"] == pytest.approx(21.5)

    vs = summary["versus_nulls"]["supervised + RL"]["Upwind"]
    assert vs["mcnemar"]["only_first_succeeded"] == 55 and vs["mcnemar"]["only_second_succeeded"] == 0
    assert vs["mcnemar"]["success_p_value"] == pytest.approx(2.0**-54, rel=1e-9)
    half = 1.96 * math.sqrt(55 - 55**2 / 100) / 100
    np.testing.assert_allclose(vs["mcnemar"]["difference_ci"], (0.55 - half, 0.55 + half), rtol=1e-9)
    final, upwind = np.array(COUNTS["snapshot 4"]) / 25, np.array(COUNTS["upwind"]) / 25
    assert vs["over_seeds"]["p_value"] == pytest.approx(stats.ttest_rel(final, upwind).pvalue, rel=1e-9)
    assert set(summary["versus_nulls"]) == {"teacher", "supervised only", "supervised + RL", "RL only"}

    rl_only = np.array(COUNTS["RL only"]) / 25
    paired = summary["paired_vs_rl_only"]
    assert paired["mean"] == pytest.approx(0.12)
    assert paired["p_value"] == pytest.approx(stats.ttest_rel(final, rl_only).pvalue, rel=1e-9)
    assert summary["odour_use"]["supervised only"]["blind_success"] == pytest.approx(0.2)
    assert summary["odour_use"]["RL only"]["mcnemar"]["only_first_succeeded"] == 85 - 16
    assert summary["odour_use"]["teacher"]["mcnemar"]["difference"] == pytest.approx((85 - 54) / 100)
    # The blind ceiling: the masked teacher, 54 / 100 pooled, above every blind model (blind levy 48, upwind 42).
    ceiling = summary["blind_ceiling"]
    assert (ceiling["model"], ceiling["rate"]) == ("teacher, odour-blind", 0.54)
    np.testing.assert_allclose(ceiling["ci"], wilson_interval(54, 100))
    assert ceiling["per_seed"] == [0.56, 0.48, 0.56, 0.56]
    assert (ceiling["named"]["model"], ceiling["named"]["rate"]) == ("blind levy", 0.48)
    assert "**Blind ceiling**: 54.0 % (teacher, odour-blind" in report

    # teacher 0.767-0.907 meets 80-90; clone vs teacher: 2 and 2 discordant, +-3.9 points; the first RL snapshot
    # is 25 trials below the clone (p = 2^-24); final 97 % with 12 discordant pairs over the clone (p = 2^-11);
    # + RL - RL only = [0.12, 0.12, 0.16, 0.08] per seed: mean 0.12, interval +-0.052 holds 0.10, p = 0.005.
    verdicts = [o["reproduced"] for o in summary["observations"]]
    assert verdicts == [True, True, True, True, True]
    assert "snapshot 2" in summary["observations"][2]["observation"]
    assert summary["curve"]["episodes"] == [0, 2, 4]
    np.testing.assert_allclose(summary["curve"]["mean"], [0.85, 0.6, 0.97])
    assert "85/100 (76.7-90.7 %)" in report


def test_over_seeds_leaves_seeds_without_a_value_out():
    """A seed whose model never succeeded has no median steps (NaN): the interval is over the other seeds."""
    cell = over_seeds([0.8, float("nan"), 0.9])
    assert cell["mean"] == pytest.approx(0.85)
    assert cell["ci_half"] == pytest.approx(stats.t.ppf(0.975, 1) * np.std([0.8, 0.9], ddof=1) / np.sqrt(2))
    assert over_seeds([float("nan")])["ci_half"] is None


# ------------------------------------------------------------------------- describe, McNemar's edges, Wilcoxon


_KEYS = ("n", "median", "q1", "q3", "mean", "mean_low", "mean_high")


def test_describe_on_hand_made_values():
    """[1, 2, 3, 4] (with a NaN and an inf dropped): quartiles by linear interpolation, mean 2.5 +- t(0.975, 3)
    sqrt(5/3) / 2; two values give a finite interval, one value and none give NaN, with n counted."""
    got = describe(np.array([4.0, 1.0, np.nan, 3.0, np.inf, 2.0]))
    half = 3.182446305284263 * math.sqrt(5 / 3) / 2
    assert got == pytest.approx({"n": 4, "median": 2.5, "q1": 1.75, "q3": 3.25, "mean": 2.5, "mean_low": 2.5 - half,
                                 "mean_high": 2.5 + half}, rel=1e-12)  # fmt: skip
    two = describe([1, 3])
    assert (two["mean_low"], two["mean_high"]) == pytest.approx((2 - 12.706204736174705, 2 + 12.706204736174705))
    one = describe([5.0])
    assert tuple(one) == _KEYS and one["n"] == 1 and one["median"] == 5.0 and one["mean"] == 5.0
    assert math.isnan(one["mean_low"]) and math.isnan(one["mean_high"])
    for empty in ([], [np.nan, -np.inf]):
        got = describe(empty)
        assert tuple(got) == _KEYS and got["n"] == 0 and isinstance(got["n"], int)
        assert all(math.isnan(got[k]) for k in _KEYS[1:])


def test_mcnemar_takes_zero_one_lists_and_clips_its_interval():
    """0/1 integers and other truthy numbers count as booleans; tiny samples: the Wald half-width uses the
    discordant variance as it is (no floor), and the interval is clipped to [-1, 1] on either side."""
    a, b = _pairs(7, 1, 5, 7)
    assert mcnemar(list(a), list(b)) == mcnemar(a.astype(bool), b.astype(bool))
    assert mcnemar(a * 0.5, b * 2.0) == mcnemar(a.astype(bool), b.astype(bool))  # any truthy value succeeds
    m = mcnemar(*_pairs(1, 0, 0, 9))  # variance term 1 - 1/10 = 0.9
    half = 1.96 * math.sqrt(0.9) / 10
    np.testing.assert_allclose(m["difference_ci"], (0.1 - half, 0.1 + half), rtol=1e-12)
    assert mcnemar(*_pairs(2, 0, 0, 1))["difference_ci"] == (pytest.approx(2 / 3 - 1.96 * math.sqrt(2 / 3) / 3), 1.0)
    assert mcnemar(*_pairs(0, 2, 0, 1))["difference_ci"] == (-1.0, pytest.approx(-2 / 3 + 1.96 * math.sqrt(2 / 3) / 3))


def _solved(steps_a: list[int], steps_b: list[int]) -> tuple[Trials, Trials]:
    n = len(steps_a)
    return tuple(Trials(np.arange(n), np.full((n, 1), FOUND), np.array(s)[:, None], np.ones((n, 1)), np.ones((n, 1)),
                        np.zeros((n, 1), int), np.array(s)[:, None], None) for s in (steps_a, steps_b))  # fmt: skip


def test_paired_test_runs_wilcoxon_from_ten_trials_and_gives_1_for_equal_steps():
    """Exactly 10 trials both solved is enough for Wilcoxon (the p-value equals scipy's on those steps); equal
    steps everywhere give p = 1 without calling it; other seeds are refused with a message."""
    a, b = _solved(list(range(20, 30)), [21, 23, 22, 25, 24, 27, 26, 29, 28, 31])
    out = paired_test(a, b)
    assert out["both_succeeded"] == 10
    assert out["steps_p_value"] == stats.wilcoxon(a.finish_steps, b.finish_steps).pvalue
    assert paired_test(a, a)["steps_p_value"] == 1.0
    assert "steps_p_value" not in paired_test(*_solved(list(range(9)), list(range(9))))
    other = Trials(a.seeds + 1, a.status, a.steps, a.path, a.straight, a.found_by, a.found_step, None)
    with pytest.raises(ValueError, match="^paired_test needs both policies evaluated on the same trial seeds$"):
        paired_test(a, other)


def test_the_median_successful_trial():
    """Four solved trials (steps 30, 10, 40, 20 at indices 1, 2, 4, 5): sorted by steps 2, 5, 1, 4, and index
    len // 2 = 2 of that order is trial 1; with none solved, trial 0."""
    steps = [99, 30, 10, 99, 40, 20]
    found = np.array([-1, 0, 0, -1, 0, 0])[:, None]
    t = Trials(np.arange(6), np.zeros((6, 1), int), np.array(steps)[:, None], np.ones((6, 1)), np.ones((6, 1)),
               found, np.array(steps)[:, None], None)  # fmt: skip
    assert median_success_trial(t) == 1
    none = Trials(t.seeds, t.status, t.steps, t.path, t.straight, np.full((6, 1), -1), t.found_step, None)
    assert median_success_trial(none) == 0


def test_wilson_interval_stays_in_0_1_where_rounding_would_leave_it():
    """At k = n (and k = 0) the exact Wilson bounds are 1 (and 0); in floating point centre + half exceeds 1
    for many n, so the bounds are clipped."""
    for n in range(1, 300):
        for k in (0, n):
            low, high = wilson_interval(k, n)
            assert 0.0 <= low <= high <= 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)
