"""Action models: from an action in Box(-1, 1) to the robot's new heading and step length, and back.

All functions take arrays of any common shape (B, N robots, ...); angles in rad, lengths in m.
``ACTION_MODELS`` is the one table of the action models (``SearchConfig`` checks against it, the compiled step
takes their codes from it, an actor's outputs are named and bounded by it); ``LEVY_BOUNDS`` is the one home of
the paper's (mu, alpha, beta) ranges: ``SearchConfig``, the controllers and the MCOTSK's output rescale read it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class ActionSettings(Protocol):
    """What the action models read of an ``odor_marl.world.config.SearchConfig`` (typed structurally, so that the
    config, which checks its names against ``ACTION_MODELS``, and this module do not import each other)."""

    action_model: str
    mu_bounds: tuple[float, float]
    alpha_bounds: tuple[float, float]
    beta_bounds: tuple[float, float]
    levy_min_step: float
    max_step: float
    max_turn: float

#: The Levy parameters' ranges (the authors' code): mu in [1.02, 3], alpha and beta in [0, 1], in this order.
LEVY_BOUNDS: tuple[tuple[float, float], ...] = ((1.02, 3.0), (0.0, 1.0), (0.0, 1.0))
LEVY_NAMES = ("mu", "alpha", "beta")


@dataclass(frozen=True)
class ActionModel:
    """An action model: the ``names`` of its numbers (their number is its width), each in [-1, 1] and mapped
    linearly onto the physical range ``bounds(config)`` gives it (``decode``; the compiled step follows it by the
    model's position in ``ACTION_MODELS``)."""

    names: tuple[str, ...]
    bounds: Callable[[ActionSettings], tuple[tuple[float, float], ...]]


#: The action models: ``levy`` (the paper, Eqs. 11-13), ``direct`` (a turn from the heading and a step) and
#: ``wind`` (ours: a heading offset from upwind and a step).
ACTION_MODELS: dict[str, ActionModel] = {
    "levy": ActionModel(LEVY_NAMES, lambda c: (c.mu_bounds, c.alpha_bounds, c.beta_bounds)),
    "direct": ActionModel(("turn", "step"), lambda c: ((-c.max_turn, c.max_turn), (0.0, c.max_step))),
    "wind": ActionModel(("offset", "step"), lambda c: ((-c.max_turn, c.max_turn), (0.0, c.max_step))),
}


def upwind_direction(wind: np.ndarray) -> np.ndarray:
    """theta_u, the direction (rad) the wind (..., 2) comes from: atan2(-v, -u)."""
    return np.arctan2(-wind[..., 1], -wind[..., 0])


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def rescale(a: np.ndarray, bounds: tuple[float, float]) -> np.ndarray:
    """Map a in [-1, 1] linearly onto [low, high]."""
    low, high = bounds
    return low + 0.5 * (np.asarray(a) + 1.0) * (high - low)


def levy_parameters(actions: np.ndarray, config: ActionSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mu, alpha, beta) from a Levy action (..., 3) in [-1, 1]: the MCOTSK outputs after Tanh, rescaled."""
    return (
        rescale(actions[..., 0], config.mu_bounds),
        rescale(actions[..., 1], config.alpha_bounds),
        rescale(actions[..., 2], config.beta_bounds),
    )


def levy_turn(alpha: np.ndarray, beta: np.ndarray, heading: np.ndarray, upwind: np.ndarray, rnd: np.ndarray):
    """New heading T_a (Eqs. 11 and 13).

    T_a = 2 atan((1 - alpha) / (1 + alpha) tan(pi (rnd - 0.5))) + bias, bias = beta theta_u + (1 - beta) theta_a,
    with the blend taken on the circle: bias = theta_a + beta * wrap(theta_u - theta_a), so that headings
    of -179 and 179 degrees blend to 180, not 0. The random term is wrapped-Cauchy distributed with
    concentration alpha (alpha = 1: no turn noise; alpha = 0: uniform).
    """
    bias = heading + beta * wrap_angle(upwind - heading)
    spread = 2.0 * np.arctan((1.0 - alpha) / (1.0 + alpha) * np.tan(np.pi * (rnd - 0.5)))
    return wrap_angle(bias + spread)


def levy_step(mu: np.ndarray, rnd: np.ndarray, min_step: float, max_step: float) -> np.ndarray:
    """Step length M_l = L_min * rnd^(1 / (1 - mu)) (Eq. 12), a Pareto law with tail index mu - 1,
    capped at ``max_step`` (the authors cap it at 1 m per step)."""
    with np.errstate(over="ignore"):  # mu near 1 overflows to inf for small rnd, and inf is capped: no warning
        return np.minimum(min_step * rnd ** (1.0 / (1.0 - mu)), max_step)


def decode(
    actions: np.ndarray, heading: np.ndarray, upwind: np.ndarray, rnd: np.ndarray, config: ActionSettings
) -> tuple[np.ndarray, np.ndarray]:
    """New heading and step length for actions (..., A) already clipped to [-1, 1].

    ``rnd`` (..., 2) holds the two uniform numbers of Eqs. 11 and 12 (unused by the direct model).
    """
    if config.action_model == "levy":
        mu, alpha, beta = levy_parameters(actions, config)
        new_heading = levy_turn(alpha, beta, heading, upwind, rnd[..., 0])
        return new_heading, levy_step(mu, rnd[..., 1], config.levy_min_step, config.max_step)
    turn = actions[..., 0] * config.max_turn
    step = rescale(actions[..., 1], (0.0, config.max_step))
    return wrap_angle((upwind if config.action_model == "wind" else heading) + turn), step


def levy_action(mu: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
                bounds: tuple[tuple[float, float], ...] = LEVY_BOUNDS) -> np.ndarray:  # fmt: skip
    """(..., 3) Levy actions in [-1, 1] for the given parameters: the inverse of ``levy_parameters``."""
    out = [2 * (np.asarray(v, float) - lo) / (hi - lo) - 1 for v, (lo, hi) in zip((mu, alpha, beta), bounds,
                                                                                  strict=True)]  # fmt: skip
    return np.clip(np.stack(np.broadcast_arrays(*out), axis=-1), -1.0, 1.0)


def direct_action(turn: np.ndarray, step: np.ndarray, max_turn: float = np.pi, max_step: float = 1.0) -> np.ndarray:
    """(..., 2) direct actions for a turn (rad) and a step (m): the inverse of the ``direct`` decode; the
    same numbers are ``wind`` actions for an offset (rad) from upwind and a step."""
    a = np.stack(np.broadcast_arrays(np.asarray(turn) / max_turn, 2 * np.asarray(step) / max_step - 1), axis=-1)
    return np.clip(a, -1.0, 1.0)
