"""Infotaxis (Vergassola, Villermaux & Shraiman 2007): move where the expected entropy of the belief over the
source's position drops most.

The robot keeps a posterior P over the source position on a grid of ``cell`` m over the arena, the world's
``odor_marl.world.belief.Belief`` (Bayes' rule with a hit or a miss at its position each step, w the task's
``DetectionMap``). Each move r' (``n_moves`` headings at ``step`` m; staying put if ``stay``) is
scored by the expected entropy after it,

    E[S'](r') = (1 - P_f) (S(P~) - I),    I = H(p_h) - sum_r0 P~(r0) H(w(r' - r0)),

with P_f the belief mass within ``success_radius`` of r' (found: S' = 0), P~ the belief with that disc
removed and renormalised, p_h = sum P~ w the chance of a hit there, H the binary entropy and I the
information the reading at r' carries about r0 (the textbook sum over outcomes, rearranged). The robot
takes the move of least E[S'] (moves that leave the arena are not offered).

``space_aware`` (Loisy & Eloy 2022) scores a move by (1 - P_f) sum_o p_o J_o instead, over the outcomes o
(hit, miss), with J = log2(D + 2^(S - 1) - 1/2) (or the bracket itself where it is <= 0), D the
expected distance (in cells) to the source under the outcome's posterior and S its entropy in bits: a
proxy of the remaining search time that keeps infotaxis from long detours when information is cheap
far away.

Several robots (``cooperative``): one belief per world, updated with every running robot's reading;
each robot then picks its own move on that belief; found sources are known to the belief and their plumes
discounted, w -> 1 - (1 - w)(1 - w_found) (``Belief``).

K sources (``n_sources`` > 1; ours): the belief is ``Belief``'s K-source one, P the distribution of each source not
yet found, and a move is scored on it as above with the hit chance of K' unfound sources: w -> 1 - (1 - w) f
(1 - W)^(K' - 1), W = sum P w at the move (f the found sources' chance of no hit). With K = 1 this is the
one-source infotaxis, bit for bit.

``direct`` action model. Needs ``Sensed.position`` and ``Sensed.running``.
"""

from __future__ import annotations

import numba
import numpy as np

from odor_marl.evaluation.controller import Sensed
from odor_marl.plume import compiled
from odor_marl.world.actions import direct_action, wrap_angle
from odor_marl.world.belief import Belief
from odor_marl.world.detection import DetectionMap


def binary_entropy(w: np.ndarray) -> np.ndarray:
    """H(w) = -w ln w - (1 - w) ln(1 - w) (nats), 0 at w in {0, 1}."""
    w = np.asarray(w, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -(w * np.log(w) + (1 - w) * np.log1p(-w))
    return np.where((w > 0) & (w < 1), h, 0.0)


def entropy(p: np.ndarray, axes: tuple[int, ...]) -> np.ndarray:
    """-sum p ln p over ``axes`` (nats)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return -np.where(p > 0, p * np.log(p), 0.0).sum(axis=axes)


class Infotaxis:
    """``likelihood``: the task's ``DetectionMap``; ``area``: (x_min, x_max, y_min, y_max) of the arena; ``region``:
    where the task draws its source (``SearchConfig.source_region``), the prior's support (None: the arena);
    ``n_sources``: the number of sources in the world (the K-source belief when > 1)."""

    action_model = "direct"

    def __init__(self, likelihood: DetectionMap, area: tuple[float, float, float, float], threshold: float,
                 success_radius: float = 2.0, cell: float | None = None, n_moves: int = 8, stay: bool = False,
                 step: float = 1.0, cooperative: bool = True, space_aware: bool = False,
                 region: tuple[float, float, float, float] | None = None, n_sources: int = 1) -> None:  # fmt: skip
        self.state = Belief(likelihood, area, threshold, success_radius, cell, cooperative, region, n_sources)
        self.map, self.threshold, self.table = likelihood, self.state.threshold, self.state.table
        self.log_w, self.log_m = np.log(self.table), np.log1p(-self.table)
        self.cell, self.xs, self.ys = self.state.cell, self.state.xs, self.state.ys
        self.x_min, self.x_max, self.y_min, self.y_max = area
        self.radius, self.step, self.cooperative, self.space_aware = success_radius, step, cooperative, space_aware
        angles = 2 * np.pi * np.arange(n_moves) / n_moves
        moves = step * np.stack([np.cos(angles), np.sin(angles)], -1)
        self.moves = np.vstack([moves, np.zeros((1, 2))]) if stay else moves  # (M, 2) m

    # ------------------------------------------------------------------------------------- belief
    def reset(self, batch_size: int, n_robots: int) -> None:
        self.state.reset(batch_size, n_robots)

    @property
    def belief(self) -> np.ndarray:
        """(B, G, nx, ny) the posterior over the source position (``Belief.p``)."""
        return self.state.p

    def update(self, sensed: Sensed) -> None:
        """Bayes' rule with every running robot's reading at its position; found sources become known."""
        self.state.update(sensed.position, sensed.running, sensed.reading > self.threshold)

    # ----------------------------------------------------------------------------------- decision
    def scores(self, sensed: Sensed) -> np.ndarray:
        """(B, N, M) score of each move (least is best): the expected entropy after it, or the space-aware
        proxy; inf for moves off the arena."""
        pos = self.state.group(sensed.position)  # (B, G, Ng, 2)
        cand = pos[..., None, :] + self.moves  # (B, G, Ng, M, 2)
        b, g, ng, m = cand.shape[:4]
        flat = np.ascontiguousarray(cand.reshape(b, g, ng * m, 2))
        miss = self.state.found_factor(flat)
        if self.state.n_sources > 1:  # nor a hit from the other unfound sources
            others = self.state.hit_chance(self.belief, self.state.window(flat))
            miss = miss * (1 - others) ** (self.state.unfound()[..., None] - 1)
        if compiled.USE_NUMBA:
            score = np.zeros(flat.shape[:3])
            running = np.repeat(self.state.group(sensed.running), m, axis=2)  # finished robots' moves are not scored
            with np.errstate(divide="ignore", invalid="ignore"):
                plogp = np.where(self.belief > 0, self.belief * np.log(self.belief), 0.0)
            _scores_compiled(self.belief, plogp, flat, miss, running, self.table, self.log_w, self.log_m,
                             self.map.x0, self.map.y0, self.map.cell, self.xs, self.ys, self.radius**2, self.cell,
                             self.space_aware, score)  # fmt: skip
        else:
            score = self._scores_numpy(flat, miss)
        score = score.reshape(b, g, ng, m)
        off = ((cand[..., 0] < self.x_min) | (cand[..., 0] > self.x_max) | (cand[..., 1] < self.y_min)
               | (cand[..., 1] > self.y_max))  # fmt: skip
        score = np.where(off, np.inf, score)
        return score.reshape(b, g * ng, m) if self.cooperative else score.reshape(b, g, m)

    def _scores_numpy(self, flat: np.ndarray, miss: np.ndarray) -> np.ndarray:
        """The scores of candidate positions ``flat`` (B, G, K, 2) as array algebra: the readable statement
        of what ``_scores_compiled`` computes in one pass over the cells (its test oracle)."""
        w = 1 - (1 - self.state.window(flat)) * miss[..., None, None]  # (B, G, K, nx, ny)
        p = self.belief[:, :, None]  # (B, G, 1, nx, ny)
        near = self.state.disc(flat)
        p_found = np.where(near, p, 0.0).sum(axis=(3, 4))
        rest = np.where(near, 0.0, p)
        z = rest.sum(axis=(3, 4), keepdims=True)
        q = rest / np.where(z > 0, z, 1.0)  # P~ (B, G, K, nx, ny)
        p_hit = (q * w).sum(axis=(3, 4))
        if not self.space_aware:
            info = binary_entropy(p_hit) - (q * binary_entropy(w)).sum(axis=(3, 4))
            return (1 - p_found) * (entropy(q, (3, 4)) - info)
        dist = np.hypot(flat[..., 0, None, None] - self.xs[:, None], flat[..., 1, None, None] - self.ys) / self.cell
        score = np.zeros(p_found.shape)
        for like, mass in ((w, p_hit), (1 - w, 1 - p_hit)):
            post = q * like
            total = post.sum(axis=(3, 4), keepdims=True)
            post = post / np.where(total > 0, total, 1.0)
            value = (post * dist).sum(axis=(3, 4)) + 2 ** (entropy(post, (3, 4)) / np.log(2) - 1) - 0.5
            score += mass * np.where(value > 0, np.log2(np.where(value > 0, value, 1.0)), value)
        return (1 - p_found) * score

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        if sensed.position is None or sensed.running is None:
            raise ValueError("infotaxis needs the robots' positions and running flags (Sensed.from_core gives them)")
        self.update(sensed)
        best = np.argmin(self.scores(sensed), axis=-1)  # (B, N)
        move = self.moves[best]
        length = np.hypot(move[..., 0], move[..., 1])
        heading = np.where(length > 0, np.arctan2(move[..., 1], move[..., 0]), sensed.heading)
        return direct_action(wrap_angle(heading - sensed.heading), length)


@numba.njit(cache=True)
def _scores_compiled(belief, plogp, cand, miss, running, table, log_w, log_m, x0, y0, map_cell, xs, ys, radius_sq,
                     cell, space_aware, out):  # fmt: skip
    """``Infotaxis._scores_numpy`` in one pass over the cells per candidate of a running robot: the sums it
    needs, accumulated. ``plogp`` = P ln P, ``log_w`` = ln w and ``log_m`` = ln(1 - w) of the table are
    computed once per step, so without found sources the pass takes no logarithm.

    With P the belief, w the hit chance (``miss`` f < 1 where found sources add hits: 1 - w = (1 - t) f) and
    disc the cells within reach of the candidate: P_f = sum_disc P, z = sum_rest P, and (over the rest)
    sum P w, sum P ln P, sum P H(w); for the space-aware score also, per outcome (l = w for a hit, 1 - w
    for a miss), sum P l, sum P l ln(P l) = sum l P ln P + P l ln l, and sum P l d. Then
    S(P~) = ln z - sum P ln P / z and I = H(p_h) - sum P H(w) / z, as the module docstring derives.
    """
    n_b, n_g, n_k = cand.shape[:3]
    nx, ny = xs.size, ys.size
    mx, my = table.shape
    bjs = np.empty(ny, dtype=np.int64)
    for b in range(n_b):
        for g in range(n_g):
            for k in range(n_k):
                if not running[b, g, k]:
                    continue
                px, py, f = cand[b, g, k, 0], cand[b, g, k, 1], miss[b, g, k]
                log_f = np.log(f)
                p_f = z = s_w = s_plogp = s_h = 0.0
                h0 = h1 = h2 = m0 = m1 = m2 = 0.0  # per outcome: sum P l, sum P l ln(P l), sum P l d
                for j in range(ny):
                    bjs[j] = min(max(int(np.rint((py - ys[j] - y0) / map_cell)), 0), my - 1)
                for i in range(nx):
                    dx = px - xs[i]
                    bi = min(max(int(np.rint((dx - x0) / map_cell)), 0), mx - 1)
                    for j in range(ny):
                        p = belief[b, g, i, j]
                        if p <= 0.0:
                            continue
                        dy = py - ys[j]
                        if dx * dx + dy * dy <= radius_sq:
                            p_f += p
                            continue
                        bj = bjs[j]
                        if f == 1.0:
                            w, lw, lm = table[bi, bj], log_w[bi, bj], log_m[bi, bj]
                        else:
                            w = 1.0 - (1.0 - table[bi, bj]) * f
                            lw, lm = np.log(w), log_m[bi, bj] + log_f
                        m = 1.0 - w
                        pl = plogp[b, g, i, j]
                        z += p
                        s_plogp += pl
                        s_w += p * w
                        s_h -= p * (w * lw + m * lm)
                        if space_aware:
                            d = np.sqrt(dx * dx + dy * dy) / cell
                            h0 += p * w
                            h1 += w * pl + p * w * lw
                            h2 += p * w * d
                            m0 += p * m
                            m1 += m * pl + p * m * lm
                            m2 += p * m * d
                if z <= 0.0:
                    out[b, g, k] = 0.0
                    continue
                p_hit = s_w / z
                if not space_aware:
                    h_hit = 0.0
                    if 0.0 < p_hit < 1.0:
                        h_hit = -(p_hit * np.log(p_hit) + (1.0 - p_hit) * np.log1p(-p_hit))
                    out[b, g, k] = (1.0 - p_f) * ((np.log(z) - s_plogp / z) - (h_hit - s_h / z))
                    continue
                total = 0.0
                for a0, a1, a2, mass in ((h0, h1, h2, p_hit), (m0, m1, m2, 1.0 - p_hit)):
                    if a0 <= 0.0:
                        continue
                    bits = (np.log(a0) - a1 / a0) / np.log(2.0)  # entropy of P l / sum P l
                    value = a2 / a0 + 2.0 ** (bits - 1.0) - 0.5
                    total += mass * (np.log2(value) if value > 0.0 else value)
                out[b, g, k] = (1.0 - p_f) * total
