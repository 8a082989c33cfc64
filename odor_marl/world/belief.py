"""The Bayesian belief over the source position that infotaxis keeps (Vergassola, Villermaux & Shraiman 2007), and
a few numbers that summarise it in a robot's frame.

The belief P is a posterior over the source position on a grid of ``cell`` m over the arena, uniform at the
start (over the cells that meet the task's ``source_region`` where it draws its source), one per world and
*group* (the whole team when ``cooperative``, else each robot alone). After each step it is multiplied by the
likelihood of what every running robot of the group sensed at its position r: a hit
(reading above ``threshold``) with probability w(r - r0), or a miss with 1 - w, w being the task's
``DetectionMap``; cells within ``success_radius`` of a running robot are set to 0 (the source would have been
found), and P is normalised. A robot that has stopped inside the arena found a source (the env stops robots
only there, at the arena's edge or at the step limit): that source is known, its cells are set aside, and its
own plume no longer counts as evidence for the others, w -> 1 - (1 - w)(1 - w_found). A stopped robot's
readings are not used.

K sources (``n_sources`` > 1; ours, an assumed-density filter in the manner of Minka 2001): the K' sources not yet
found are taken as independent, each distributed as P, and a hit at r happens with chance
1 - f(r) prod_k (1 - w(r - s_k)) (f: the found sources' chance of no hit there). A miss multiplies the joint
belief by prod_k (1 - w(r - s_k)), so P <- P (1 - w) stays exact; after a hit P becomes the exact marginal of one
source, P(s) (1 - f (1 - w(r - s)) (1 - W)^(K' - 1)) with W = sum P w the chance of a hit from another source,
projected back to independent sources. A robot reaching a source that was not yet found stops, and the belief
then explains the past again: P is recomputed from the episode's readings with the new found set and K'
(each hit with the W it had then), so that the found source's plume no longer pulls the search towards it. With
K = 1 every step is the one-source update above, bit for bit.

``features`` summarises the belief for each robot in its own frame (``BELIEF_FEATURES``): the entropy (bits), the
posterior mean's offset along and left of the heading (m), the spread (m), the belief mass ahead, left, behind
and right (quarter planes around the heading, a cell on a boundary shared equally), and the chance of a hit where
the robot stands. These describe the belief; they leave the decision (which infotaxis takes by scoring moves) to
whoever reads them.
"""

from __future__ import annotations

import numpy as np

from odor_marl.world.config import SearchConfig
from odor_marl.world.detection import DetectionMap, stored_detection_map

#: The belief summary's numbers, in order (``Belief.features``).
BELIEF_FEATURES = ("belief_entropy", "belief_along", "belief_left", "belief_spread", "mass_ahead", "mass_left",
                   "mass_behind", "mass_right", "p_hit_here")  # fmt: skip


class Belief:
    """``likelihood``: the task's ``DetectionMap``; ``area``: (x_min, x_max, y_min, y_max) of the arena (m);
    ``cell``: the grid's cell (m; the map's by default); ``region``: (x_lo, x_hi, y_lo, y_hi) m where the source is
    drawn (the prior is uniform over the cells that meet it; None: over the arena). State after ``reset``: ``p``
    (B, G, nx, ny), the found sources ``found`` (B, G, N_g) and where ``found_at`` (B, G, N_g, 2). ``n_sources``:
    the number K of sources in the world (the module docstring's K-source belief when K > 1)."""

    def __init__(self, likelihood: DetectionMap, area: tuple[float, float, float, float], threshold: float,
                 success_radius: float = 2.0, cell: float | None = None, cooperative: bool = True,
                 region: tuple[float, float, float, float] | None = None, n_sources: int = 1) -> None:  # fmt: skip
        if isinstance(n_sources, bool) or not isinstance(n_sources, int | np.integer) or n_sources < 1:
            raise ValueError(f"n_sources = {n_sources!r} must be an integer >= 1")
        self.n_sources = int(n_sources)
        self.map, self.threshold = likelihood, float(threshold)
        self.table = likelihood.table(self.threshold)  # in [EPS, 1 - EPS]: both logarithms finite
        self.cell = likelihood.cell if cell is None else float(cell)
        self.x_min, self.x_max, self.y_min, self.y_max = area
        self.radius, self.cooperative = success_radius, cooperative
        self.xs = np.arange(self.x_min + self.cell / 2, self.x_max, self.cell)  # cell centres (m)
        self.ys = np.arange(self.y_min + self.cell / 2, self.y_max, self.cell)
        cells = len(self.xs) * len(self.ys)
        if region is None:
            self.prior = np.full((len(self.xs), len(self.ys)), 1.0 / cells)  # (nx, ny)
        else:
            half, (x_lo, x_hi, y_lo, y_hi) = self.cell / 2, region
            meets = ((self.xs + half >= x_lo) & (self.xs - half <= x_hi))[:, None] & \
                ((self.ys + half >= y_lo) & (self.ys - half <= y_hi))[None, :]  # fmt: skip
            self.prior = meets / meets.sum()

    def reset(self, batch_size: int, n_robots: int) -> None:
        """A uniform belief per world and group, nothing found."""
        groups = 1 if self.cooperative else n_robots
        self.p = np.repeat(self.prior[None, None], batch_size * groups, axis=0).reshape(
            batch_size, groups, *self.prior.shape)  # (B, G, nx, ny)  # fmt: skip
        members = n_robots if self.cooperative else 1
        self.found_at = np.zeros((batch_size, groups, members, 2))  # where each robot of a group found a source
        self.found = np.zeros((batch_size, groups, members), dtype=bool)
        # K > 1: each step's (position, running, hit, W) per group member (B, G, Ng, ...), and each world's first
        # step of its episode, from which the belief is recomputed when a source is found
        self.history: list[tuple[np.ndarray, ...]] = []
        self.start = np.zeros(batch_size, dtype=np.int64)

    def group(self, values: np.ndarray) -> np.ndarray:
        """(B, N, ...) per robot -> (B, G, N_g, ...) per group (G = 1, or N groups of one)."""
        b, n = values.shape[:2]
        return values.reshape(b, 1, n, *values.shape[2:]) if self.cooperative else values[:, :, None]

    def window(self, pos: np.ndarray) -> np.ndarray:
        """(..., 2) positions -> (..., nx, ny): w(r - r0) for every cell r0."""
        dx = pos[..., 0, None] - self.xs
        dy = pos[..., 1, None] - self.ys
        i, j = self.map.bins(dx, dy)
        return self.table[i[..., :, None], j[..., None, :]]

    def disc(self, pos: np.ndarray) -> np.ndarray:
        """(..., 2) positions -> (..., nx, ny) bool: cells within the success radius."""
        dx = pos[..., 0, None, None] - self.xs[:, None]
        dy = pos[..., 1, None, None] - self.ys[None, :]
        return dx * dx + dy * dy <= self.radius**2

    def restart(self, worlds: np.ndarray) -> None:
        """Worlds ``worlds`` (indices) back to the prior with nothing found; the others go on."""
        self.p[worlds] = self.prior
        self.found[worlds], self.found_at[worlds] = False, 0.0
        self.start[worlds] = len(self.history)
        done = int(self.start.min())  # steps no world's episode reaches back to
        self.history, self.start = self.history[done:], self.start - done

    def found_factor(self, pos: np.ndarray, found: np.ndarray | None = None,
                     found_at: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """(B, G, K, 2) positions -> (B, G, K): the chance of no hit there from the group's found sources
        (``found``, ``found_at``: those of the worlds ``pos`` is for; all worlds' by default)."""
        found = self.found if found is None else found
        found_at = self.found_at if found_at is None else found_at
        if not found.any():
            return np.ones(pos.shape[:-1])
        off = pos[:, :, :, None, :] - found_at[:, :, None]  # (B, G, K, Ng, 2)
        w = np.where(found[:, :, None], self.map.at(off[..., 0], off[..., 1], self.threshold), 0.0)
        return np.prod(1 - w, axis=-1)

    def unfound(self, found: np.ndarray | None = None, found_at: np.ndarray | None = None) -> np.ndarray:
        """(B, G) int: K', the sources a group has not found, at least 1 (robots that stop within two success
        radii of one that found a source before them, or in the same step, found the same source)."""
        found = self.found if found is None else found
        found_at = self.found_at if found_at is None else found_at
        gap = found_at[..., :, None, :] - found_at[..., None, :, :]  # (B, G, Ng, Ng, 2)
        close = (gap**2).sum(-1) <= (2 * self.radius) ** 2
        earlier = np.tri(found.shape[-1], k=-1, dtype=bool)  # j < i
        repeat = (close & earlier & found[..., None, :]).any(-1)
        return np.maximum(self.n_sources - (found & ~repeat).sum(-1), 1)

    @staticmethod
    def hit_chance(p: np.ndarray, window: np.ndarray) -> np.ndarray:
        """(B, G, K) W = sum P w: the chance of a hit from one unfound source distributed as ``p`` (B, G, nx, ny),
        at the K positions whose ``window`` (B, G, K, nx, ny) is given."""
        return np.einsum("bgxy,bgkxy->bgk", p, window)

    def update(self, position: np.ndarray, running: np.ndarray, hit: np.ndarray,
               worlds: np.ndarray | None = None) -> None:  # fmt: skip
        """Bayes' rule with every running robot's reading at its position (``position`` (B, N, 2) m, ``running``
        and ``hit`` (B, N) bool); robots stopped inside the arena become found sources. ``worlds``: only
        these worlds' beliefs (the arrays still hold every world)."""
        rows = slice(None) if worlds is None else np.asarray(worlds, dtype=np.int64)
        pos, running, hit = self.group(position[rows]), self.group(running[rows]), self.group(hit[rows])
        found, found_at = self.found[rows], self.found_at[rows]  # (B', G, Ng), (B', G, Ng, 2)
        miss = self.found_factor(pos, found, found_at)
        window, p = self.window(pos), self.p[rows]
        if self.n_sources > 1:
            left, w_then = self.unfound(found, found_at), self.hit_chance(p, window)
            miss = miss * (1 - w_then) ** (left[..., None] - 1)  # nor from the other unfound sources
        w = 1 - (1 - window) * miss[..., None, None]  # (B', G, Ng, nx, ny)
        like = np.where(hit[..., None, None], w, 1 - w)
        like = np.where(running[..., None, None], like, 1.0)
        inside = ((pos[..., 0] >= self.x_min) & (pos[..., 0] <= self.x_max) & (pos[..., 1] >= self.y_min)
                  & (pos[..., 1] <= self.y_max))  # fmt: skip
        newly = ~running & inside & ~found  # stopped inside the arena: at a source
        found_at = np.where(newly[..., None], pos, found_at)
        found = found | newly
        # No source left within reach of a running robot (it would have stopped), nor at a found one
        # (each source is found once).
        checked = (self.disc(pos) & (running | found)[..., None, None]).any(axis=2)
        post = np.where(checked, 0.0, p * like.prod(axis=2))
        total = post.sum(axis=(2, 3), keepdims=True)
        p = np.where(total > 0, post / np.where(total > 0, total, 1.0), p)
        if self.n_sources > 1:
            self._remember(rows, pos, running, hit, w_then)
            fresh = (self.unfound(found, found_at) < left).any(axis=1)  # worlds where a group found a source
            if fresh.any():
                worlds = np.arange(self.p.shape[0])[rows][fresh]
                p[fresh] = self._explain(worlds, found[fresh], found_at[fresh], p[fresh])
        self.p[rows], self.found[rows], self.found_at[rows] = p, found, found_at

    def _remember(self, rows, pos: np.ndarray, running: np.ndarray, hit: np.ndarray, w: np.ndarray) -> None:
        """Keep this step's readings (of the worlds ``rows``; the others' as not running) for ``_explain``."""
        b = self.p.shape[0]
        step = (np.zeros((b, *pos.shape[1:])), np.zeros((b, *running.shape[1:]), bool),
                np.zeros((b, *hit.shape[1:]), bool), np.zeros((b, *w.shape[1:])))  # fmt: skip
        for full, part in zip(step, (pos, running, hit, w), strict=True):
            full[rows] = part
        self.history.append(step)

    def _explain(self, worlds: np.ndarray, found: np.ndarray, found_at: np.ndarray, p: np.ndarray) -> np.ndarray:
        """(B', G, nx, ny) the belief of ``worlds`` recomputed from their episodes' readings, with the found
        sources ``found``, ``found_at`` known throughout and the unfound count they leave; each hit keeps the
        other sources' hit chance W it had then. ``p``: kept where nothing is left."""
        left = self.unfound(found, found_at)
        log_like = np.zeros(p.shape)
        checked = (self.disc(found_at) & found[..., None, None]).any(axis=2)
        for t, (pos, running, hit, w) in enumerate(self.history):
            live = running[worlds] & (t >= self.start[worlds])[:, None, None]
            if not live.any():
                continue
            at, window = pos[worlds], self.window(pos[worlds])
            miss = self.found_factor(at, found, found_at) * (1 - w[worlds]) ** (left[..., None] - 1)
            like = np.where(hit[worlds][..., None, None], 1 - (1 - window) * miss[..., None, None], 1 - window)
            log_like += np.where(live[..., None, None], np.log(like), 0.0).sum(axis=2)
            checked |= (self.disc(at) & live[..., None, None]).any(axis=2)
        keep = ~checked & (self.prior > 0)
        top = np.where(keep, log_like, -np.inf).max(axis=(2, 3), keepdims=True)
        post = np.where(keep, self.prior * np.exp(log_like - np.where(np.isfinite(top), top, 0.0)), 0.0)
        total = post.sum(axis=(2, 3), keepdims=True)
        return np.where(total > 0, post / np.where(total > 0, total, 1.0), p)

    def span(self) -> float:
        """The arena's diagonal (m): the bound of every offset and spread ``features`` gives."""
        return float(np.hypot(self.x_max - self.x_min, self.y_max - self.y_min))

    def features(self, position: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """(B, N, 9) the ``BELIEF_FEATURES`` of each robot's group belief, at its ``position`` (B, N, 2) m and
        ``heading`` (B, N) rad; every number finite and within ``feature_bounds``."""
        b, n = heading.shape
        rows = np.zeros((b, n), dtype=np.int64) if self.cooperative else np.broadcast_to(np.arange(n), (b, n))
        mine = self.p[np.arange(b)[:, None], rows]  # (B, N, nx, ny): robot i reads group 0, or its own
        with np.errstate(divide="ignore", invalid="ignore"):
            bits = -np.where(mine > 0, mine * np.log2(mine), 0.0).sum(axis=(2, 3))
        gx, gy = np.meshgrid(self.xs, self.ys, indexing="ij")  # (nx, ny) cell centres
        mean = np.stack([(mine * gx).sum(axis=(2, 3)), (mine * gy).sum(axis=(2, 3))], -1)  # (B, N, 2)
        square = (gx - mean[..., 0, None, None]) ** 2 + (gy - mean[..., 1, None, None]) ** 2  # (B, N, nx, ny) m^2
        spread = np.sqrt((mine * square).sum(axis=(2, 3)))
        c, s = np.cos(heading), np.sin(heading)
        off = mean - position
        along, left = c * off[..., 0] + s * off[..., 1], -s * off[..., 0] + c * off[..., 1]
        dx, dy = gx - position[..., 0, None, None], gy - position[..., 1, None, None]  # (B, N, nx, ny)
        u = c[..., None, None] * dx + s[..., None, None] * dy  # each cell along the heading (m)
        v = -s[..., None, None] * dx + c[..., None, None] * dy  # and to its left
        mass = np.stack([(mine * _quarter(x, np.abs(y))).sum(axis=(2, 3)) for x, y in ((u, v), (v, u), (-u, v),
                                                                                      (-v, u))], -1)  # fmt: skip
        pos = self.group(position)
        if self.n_sources == 1:
            w = 1 - (1 - self.window(pos)) * self.found_factor(pos)[..., None, None]  # (B, G, Ng, nx, ny)
            p_hit = (self.p[:, :, None] * w).sum(axis=(3, 4))  # (B, G, Ng)
        else:  # 1 - f (1 - W)^K'
            none = (1 - self.hit_chance(self.p, self.window(pos))) ** self.unfound()[..., None]
            p_hit = 1 - self.found_factor(pos) * none
        p_hit = p_hit.reshape(b, n) if self.cooperative else p_hit[:, :, 0]
        out = np.concatenate([bits[..., None], along[..., None], left[..., None], spread[..., None], mass,
                              p_hit[..., None]], -1)  # fmt: skip
        low, high = self.feature_bounds()
        return np.clip(out, low, high)

    def feature_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of ``features``: entropy in [0, log2(cells)] bits, offsets in [-span, span] m, spread in
        [0, span] m, masses and the hit chance in [0, 1]."""
        span, bits = self.span(), float(np.log2(len(self.xs) * len(self.ys)))
        low = np.array([0.0, -span, -span, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        high = np.array([bits, span, span, span, 1.0, 1.0, 1.0, 1.0, 1.0])
        return low, high


#: Hand-made beliefs for reading an actor (``situations``): a name and the Gaussian blobs of the belief, each
#: (along, left, sigma) in m in the robot's frame, mixed with equal weights; no blob: the belief's prior.
SITUATIONS = (
    ("the prior (nothing learnt yet)", ()),
    ("concentrated 5 m ahead", ((5.0, 0.0, 1.0),)),
    ("concentrated 15 m ahead", ((15.0, 0.0, 1.0),)),
    ("concentrated 5 m to the left", ((0.0, 5.0, 1.0),)),
    ("concentrated 5 m to the right", ((0.0, -5.0, 1.0),)),
    ("concentrated 5 m behind", ((-5.0, 0.0, 1.0),)),
    ("spread, 10 m ahead", ((10.0, 0.0, 6.0),)),
    ("split ahead-left and ahead-right", ((8.0, 6.0, 1.0), (8.0, -6.0, 1.0))),
    ("split left and right", ((0.0, 6.0, 1.0), (0.0, -6.0, 1.0))),
)


def situations(belief: Belief, position: tuple[float, float], heading: float) -> dict[str, np.ndarray]:
    """The ``BELIEF_FEATURES`` (9,) of each of ``SITUATIONS`` for a robot at ``position`` (m) facing ``heading``
    (rad): each blob a Gaussian over the belief's cells, the mixture normalised, nothing found; computed by
    ``Belief.features`` itself, so they are what an actor reading this belief would see. Resets ``belief``: its
    state afterwards holds the situations."""
    c, s = np.cos(heading), np.sin(heading)
    gx, gy = np.meshgrid(belief.xs, belief.ys, indexing="ij")
    beliefs = []
    for _, blobs in SITUATIONS:
        p = belief.prior.copy() if not blobs else np.zeros_like(belief.prior)
        for along, left, sigma in blobs:
            x0, y0 = position[0] + c * along - s * left, position[1] + s * along + c * left
            p += np.exp(-((gx - x0) ** 2 + (gy - y0) ** 2) / (2 * sigma**2))
        beliefs.append(p / p.sum())
    belief.reset(len(SITUATIONS), 1)
    belief.p[:, 0] = np.stack(beliefs)
    where = np.broadcast_to(np.asarray(position, dtype=float), (len(SITUATIONS), 1, 2))
    out = belief.features(where, np.full((len(SITUATIONS), 1), float(heading)))[:, 0]
    return {name: row for (name, _), row in zip(SITUATIONS, out, strict=True)}


def _quarter(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A cell's share of the quarter plane around the axis it lies ``x`` m along and ``y`` >= 0 m off: 1 inside
    (x > y), half on a boundary (x = y > 0), a quarter at the robot itself, so that the four masses sum to one
    and mirror images get equal masses."""
    return np.where(x > y, 1.0, np.where(x == y, np.where(x > 0, 0.5, 0.25), 0.0))


def world_belief(config: SearchConfig) -> Belief:
    """The belief the "belief" observation keeps in ``config``'s world: its stored detection map, a hit above
    ``belief_threshold``, one per team (``belief_team``) or per robot, over the world's number of sources
    (``SearchCore`` resets and updates it)."""
    detection = stored_detection_map(config)
    if config.belief_threshold not in detection.thresholds:
        raise ValueError(f"belief_threshold = {config.belief_threshold!r} is not one of this world's detection map "
                         f"thresholds {list(detection.thresholds)}")  # fmt: skip
    p = config.plume
    return Belief(detection, (p.x_min, p.x_max, p.y_min, p.y_max), config.belief_threshold, config.success_radius,
                  cooperative=config.belief_team, region=config.source_region, n_sources=p.n_sources)  # fmt: skip
