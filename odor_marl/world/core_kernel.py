"""``SearchCore.step`` compiled (numba), in two kernels around the plume: ``move`` (the actions clipped, the
upwind direction, the Levy draws, Eqs. 11-13 or the direct and wind models, the move) and ``settle`` (the new
readings and wind taken in, the memory features, the finite guard, the outcomes, Eq. 14's reward, the status and
the observations). The plume's own calls (``advance``, ``concentration_at``, ``wind_at``) and the sensor noise
stay between them, in the plume's kernels.

The numpy code of ``odor_marl.world.core``, ``odor_marl.world.actions`` and ``odor_marl.world.observations`` is the
readable statement and the test oracle: these kernels evaluate the same expressions in the same order, element by
element, so both paths give bit-identical episodes (``tests/test_core_kernel.py``; numpy's transcendental functions
and numba's agree bit for bit under the pinned numeric code paths, ``odor_marl.numerics``). The switch is the
plume's, ``odor_marl.plume.compiled.USE_NUMBA`` (``ODOR_MARL_NO_NUMBA=1``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from odor_marl.plume.rng import uniform_scalar
from odor_marl.world.actions import ACTION_MODELS
from odor_marl.world.observations import FEATURES

#: The kernels' codes: each action model and observation feature by its position in its table
#: (``odor_marl.world.actions.ACTION_MODELS``, ``odor_marl.world.observations.FEATURES``). The branches below are
#: written against these numbers (numba compiles them as constants, and its cache follows this file only), so the
#: tables' order is checked here, at import: a model or feature the kernels do not know is refused before any
#: episode.
LEVY, DIRECT, WIND = range(3)
(CONCENTRATION, CONCENTRATION_CHANGE, WIND_FEATURE, HEADING, POSITION, NEIGHBOURS, SINCE_DETECTION, TRAVEL, TRACE,
 UPWIND_HEADING, BELIEF) = range(11)  # fmt: skip
_KNOWN = (("levy", "direct", "wind"), ("concentration", "concentration_change", "wind", "heading", "position",
          "neighbours", "since_detection", "travel", "trace", "upwind_heading", "belief"))  # fmt: skip
#: The belief's width (``odor_marl.world.belief.BELIEF_FEATURES``): the kernel skips those columns, which the core
#: writes after it.
BELIEF_WIDTH = 9
if (tuple(ACTION_MODELS), tuple(FEATURES)) != _KNOWN:
    raise ImportError(f"odor_marl.world.core_kernel compiles the action models {_KNOWN[0]} and the features "
                      f"{_KNOWN[1]}, in this order; the tables hold {tuple(ACTION_MODELS)} and {tuple(FEATURES)}: "
                      "give the new entries their kernel branches and codes")  # fmt: skip
MODEL_CODES = {name: k for k, name in enumerate(ACTION_MODELS)}
FEATURE_CODES = {name: k for k, name in enumerate(FEATURES)}
#: Robot status codes (``SearchCore.status``; ``odor_marl.world.core`` exports them).
STATUS = ("running", "found_source", "left_area", "truncated", "all_found")
RUNNING, FOUND, LEFT, TRUNCATED, ALL_FOUND = range(len(STATUS))
_PI = np.pi
_TWO_PI = 2 * np.pi


@numba.njit(cache=True)
def _wrap(a: float) -> float:
    """``actions.wrap_angle`` for one angle."""
    return (a + _PI) % _TWO_PI - _PI


@numba.njit(cache=True)
def _rescale(a: float, low: float, high: float) -> float:
    return low + 0.5 * (a + 1.0) * (high - low)


@numba.njit(cache=True)
def move(actions, active, heading, pos, path, steps, wind, keys, t, model, bounds, min_step, max_step, max_turn,
         upwind, moved, length):  # fmt: skip
    """The first half of a step, in place: ``heading``, ``pos``, ``path``, ``steps``; writes ``upwind`` (B, N),
    ``moved`` (B, N, 2) and ``length`` (B, N). ``bounds`` (3, 2): mu, alpha, beta ranges; ``keys`` (B,): each
    world's Levy stream key."""
    n_worlds, n_robots = active.shape
    for b in range(n_worlds):
        for n in range(n_robots):
            act = active[b, n]
            up = math.atan2(-wind[b, n, 1], -wind[b, n, 0])
            upwind[b, n] = up
            a0 = min(max(actions[b, n, 0] if act else 0.0, -1.0), 1.0)
            a1 = min(max(actions[b, n, 1] if act else 0.0, -1.0), 1.0)
            if model == LEVY:
                a2 = min(max(actions[b, n, 2] if act else 0.0, -1.0), 1.0)
                counter = np.uint64(t[b]) * np.uint64(n_robots) + np.uint64(n)
                r0 = uniform_scalar(keys[b], counter * np.uint64(2))
                r1 = uniform_scalar(keys[b], counter * np.uint64(2) + np.uint64(1))
                mu = _rescale(a0, bounds[0, 0], bounds[0, 1])
                alpha = _rescale(a1, bounds[1, 0], bounds[1, 1])
                beta = _rescale(a2, bounds[2, 0], bounds[2, 1])
                bias = heading[b, n] + beta * _wrap(up - heading[b, n])
                spread = 2.0 * math.atan((1.0 - alpha) / (1.0 + alpha) * math.tan(_PI * (r0 - 0.5)))
                new_heading = _wrap(bias + spread)
                step = min(min_step * r1 ** (1.0 / (1.0 - mu)), max_step)
            else:
                turn = a0 * max_turn
                step = _rescale(a1, 0.0, max_step)
                new_heading = _wrap((up if model == WIND else heading[b, n]) + turn)
            if not act:
                step = 0.0
                new_heading = heading[b, n]
            length[b, n] = step
            heading[b, n] = new_heading
            mx = step * math.cos(new_heading)
            my = step * math.sin(new_heading)
            moved[b, n, 0], moved[b, n, 1] = mx, my
            pos[b, n, 0] = pos[b, n, 0] + mx
            pos[b, n, 1] = pos[b, n, 1] + my
            path[b, n] += step
            steps[b, n] += 1 if act else 0


@numba.njit(cache=True)
def settle(active, new_reading, new_wind, upwind, moved, length, pos, heading, reading, prev_reading, wind,
           memory, since, trace, travel, travel_start, sources, found_by, found_step, found_source, status, steps,
           t, obs, features, n_neighbours, low, high, scalars, flags, reward, terminated,
           truncated) -> int:  # fmt: skip
    """The second half of a step, in place; returns -1, or the first non-finite robot's flat index b * N + n.

    ``sources`` (B, K, 2): each world's source positions (m). ``scalars``: memory_threshold, step_duration,
    memory_horizon, trace decay exp(-dt / tau), success_radius, x_min, x_max, y_min, y_max, reward_c0,
    success_reward, boundary_penalty, step_penalty; ``flags``: the
    reward's code (its index in ``odor_marl.world.config.REWARDS``), end_when_all_found, max_steps."""
    n_worlds, n_robots = active.shape
    n_sources = sources.shape[1]
    threshold, dt, horizon, decay, radius = scalars[0], scalars[1], scalars[2], scalars[3], scalars[4]
    x_min, x_max, y_min, y_max = scalars[5], scalars[6], scalars[7], scalars[8]
    c0, success, boundary, step_penalty = scalars[9], scalars[10], scalars[11], scalars[12]
    reward_code, all_found_ends, max_steps = flags[0], flags[1], flags[2]
    bad = -1
    for b in range(n_worlds):
        for n in range(n_robots):  # readings, wind, memory (core.step, observations.memory_update)
            act = active[b, n]
            if act:
                prev_reading[b, n] = reading[b, n]
                reading[b, n] = new_reading[b, n]
                wind[b, n, 0], wind[b, n, 1] = new_wind[b, n, 0], new_wind[b, n, 1]
            if memory:
                u0, u1 = math.cos(upwind[b, n]), math.sin(upwind[b, n])
                s0 = moved[b, n, 0] * u0 + moved[b, n, 1] * u1
                s1 = moved[b, n, 1] * u0 - moved[b, n, 0] * u1
                if not act:
                    s0, s1 = 0.0, 0.0
                detected = act and reading[b, n] > threshold
                travel_start[b, n, 0] = travel_start[b, n, 0] + s0
                travel_start[b, n, 1] = travel_start[b, n, 1] + s1
                travel[b, n, 0] = 0.0 if detected else travel[b, n, 0] + s0
                travel[b, n, 1] = 0.0 if detected else travel[b, n, 1] + s1
                clock = min(since[b, n] + dt, horizon)
                since[b, n] = 0.0 if detected else (clock if act else since[b, n])
                if act:
                    trace[b, n] = decay * trace[b, n] + (1.0 - decay) * reading[b, n]
            finite = (np.isfinite(pos[b, n, 0]) and np.isfinite(pos[b, n, 1]) and np.isfinite(reading[b, n])
                      and np.isfinite(wind[b, n, 0]) and np.isfinite(wind[b, n, 1]))  # fmt: skip
            if not finite and bad < 0:
                bad = b * n_robots + n
    if bad >= 0:
        return bad
    reached = np.zeros(n_robots, np.bool_)
    outside = np.zeros(n_robots, np.bool_)
    for b in range(n_worlds):
        # outcomes (core._outcomes): every robot within reach of a source not yet found finds it
        newly = np.zeros(n_sources, np.bool_)
        first = np.zeros(n_sources, np.int64)
        for n in range(n_robots):
            reached[n] = False
            pick = -1
            for k in range(n_sources):
                ox, oy = pos[b, n, 0] - sources[b, k, 0], pos[b, n, 1] - sources[b, k, 1]
                near = math.sqrt(ox * ox + oy * oy) <= radius and found_by[b, k] < 0 and active[b, n]
                if near:
                    reached[n] = True
                    if pick < 0:
                        pick = k
                    if not newly[k]:
                        newly[k], first[k] = True, n
            if reached[n]:
                found_source[b, n] = pick
            x, y = pos[b, n, 0], pos[b, n, 1]
            outside[n] = active[b, n] and not reached[n] and (x < x_min or x > x_max or y < y_min or y > y_max)
        for k in range(n_sources):
            if newly[k]:
                found_by[b, k], found_step[b, k] = first[k], t[b]
        done = True
        for k in range(n_sources):
            done = done and found_by[b, k] >= 0
        for n in range(n_robots):  # reward (Eq. 14) and status
            act = active[b, n]
            gain = reading[b, n] / c0 * math.cos(upwind[b, n] - heading[b, n])
            if reward_code == 1:  # "authors"
                gain = gain * length[b, n]
            elif reward_code == 2:  # "no shaping"
                gain = 0.0
            r = success if reached[n] else (boundary if outside[n] else step_penalty + gain)
            reward[b, n] = r if act else 0.0
            if reached[n]:
                status[b, n] = FOUND
            if outside[n]:
                status[b, n] = LEFT
            if all_found_ends and status[b, n] == RUNNING and done:
                status[b, n] = ALL_FOUND
            if status[b, n] == RUNNING and steps[b, n] >= max_steps:
                status[b, n] = TRUNCATED
            finished = act and status[b, n] != RUNNING
            truncated[b, n] = finished and status[b, n] == TRUNCATED
            terminated[b, n] = finished and not truncated[b, n]
        for n in range(n_robots):  # observations (observations.observe) of the robots that acted
            if active[b, n]:
                _observe(b, n, pos, heading, reading, prev_reading, wind, since, trace, travel, features,
                         n_neighbours, low, high, obs)  # fmt: skip
    return -1


@numba.njit(cache=True)
def _observe(b, n, pos, heading, reading, prev_reading, wind, since, trace, travel, features, n_neighbours, low,
             high, obs):  # fmt: skip
    c, s = math.cos(heading[b, n]), math.sin(heading[b, n])
    i = 0
    for f in features:
        if f == CONCENTRATION:
            i = _put(obs, b, n, i, reading[b, n], low, high)
        elif f == CONCENTRATION_CHANGE:
            i = _put(obs, b, n, i, reading[b, n] - prev_reading[b, n], low, high)
        elif f == WIND_FEATURE:
            i = _put(obs, b, n, i, c * wind[b, n, 0] + s * wind[b, n, 1], low, high)
            i = _put(obs, b, n, i, -s * wind[b, n, 0] + c * wind[b, n, 1], low, high)
        elif f == HEADING:
            i = _put(obs, b, n, i, c, low, high)
            i = _put(obs, b, n, i, s, low, high)
        elif f == POSITION:
            i = _put(obs, b, n, i, pos[b, n, 0], low, high)
            i = _put(obs, b, n, i, pos[b, n, 1], low, high)
        elif f == NEIGHBOURS:
            i = _neighbours(b, n, pos, heading, reading, n_neighbours, low, high, obs, i)
        elif f == SINCE_DETECTION:
            i = _put(obs, b, n, i, since[b, n], low, high)
        elif f == TRAVEL:
            i = _put(obs, b, n, i, travel[b, n, 0], low, high)
            i = _put(obs, b, n, i, travel[b, n, 1], low, high)
        elif f == TRACE:
            i = _put(obs, b, n, i, trace[b, n], low, high)
        elif f == UPWIND_HEADING:
            rel = heading[b, n] - math.atan2(-wind[b, n, 1], -wind[b, n, 0])
            i = _put(obs, b, n, i, math.cos(rel), low, high)
            i = _put(obs, b, n, i, math.sin(rel), low, high)
        elif f == BELIEF:
            i += BELIEF_WIDTH


@numba.njit(cache=True)
def _put(obs, b, n, i, value, low, high) -> int:
    """obs[b, n, i] = value clipped to [low[i], high[i]] (np.clip in float64, then float32); returns i + 1."""
    obs[b, n, i] = np.float32(min(max(value, np.float64(low[i])), np.float64(high[i])))
    return i + 1


@numba.njit(cache=True)
def _neighbours(b, n, pos, heading, reading, k, low, high, obs, i) -> int:
    """The k nearest other robots (stable order of distance, as ``np.argsort(kind="stable")``): offset in the
    robot's frame and reading."""
    n_robots = pos.shape[1]
    dist = np.empty(n_robots)
    for j in range(n_robots):
        dist[j] = np.inf if j == n else math.hypot(pos[b, j, 0] - pos[b, n, 0], pos[b, j, 1] - pos[b, n, 1])
    order = np.arange(n_robots)
    for p in range(1, n_robots):  # insertion sort: stable
        q = p
        while q > 0 and dist[order[q - 1]] > dist[order[q]]:
            order[q - 1], order[q] = order[q], order[q - 1]
            q -= 1
    c, s = math.cos(heading[b, n]), math.sin(heading[b, n])
    for m in range(k):
        j = order[m]
        ox, oy = pos[b, j, 0] - pos[b, n, 0], pos[b, j, 1] - pos[b, n, 1]
        i = _put(obs, b, n, i, c * ox + s * oy, low, high)
        i = _put(obs, b, n, i, -s * ox + c * oy, low, high)
        i = _put(obs, b, n, i, reading[b, j], low, high)
    return i
