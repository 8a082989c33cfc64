"""One rollout loop for B worlds x N robots, shared by the evaluator, the teacher-data collector and the
trainers: reset the core, then step it with a policy until every robot has finished, yielding each step.

    for step in rollout(core, controller.act, seed=np.arange(200)):
        ...  # step.obs, step.action, step.reward, step.next_obs, step.running: arrays (B, N, ...)
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from odor_marl.evaluation.controller import Sensed
from odor_marl.world.core import SearchCore

#: A policy maps observations (B, N, D) and what the robots sense to actions (B, N, A) in [-1, 1].
Policy = Callable[[np.ndarray, Sensed], np.ndarray]


@dataclass(frozen=True)
class Step:
    """Step ``t`` (0-based) of B worlds x N robots. ``obs``, ``sensed``, ``state`` are from before it;
    ``running`` (B, N) marks the robots that acted (finished robots get reward 0 and keep their obs);
    ``state`` / ``next_state`` (B, S) are the global states when the rollout was asked for them."""

    t: int
    obs: np.ndarray
    sensed: Sensed
    action: np.ndarray
    reward: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    running: np.ndarray
    state: np.ndarray | None = None
    next_state: np.ndarray | None = None


def rollout(core: SearchCore, policy: Policy, seed: int | Sequence[int],
            plume_seed: int | Sequence[int] | None = None, with_state: bool = False) -> Iterator[Step]:  # fmt: skip
    """Reset ``core`` with ``seed`` (and ``plume_seed``, see ``SearchCore.reset``) and run ``policy`` until
    every robot of every world has finished; yields one ``Step`` per robot step."""
    obs = core.reset(seed=seed, plume_seed=plume_seed)
    state = core.state() if with_state else None
    while core.active.any():
        running = core.active
        sensed = Sensed.from_core(core)
        t = int(core.t[0])  # the worlds were reset together: one clock
        action = policy(obs, sensed)
        next_obs, reward, terminated, truncated = core.step(action)
        next_state = core.state() if with_state else None
        yield Step(t, obs, sensed, action, reward, next_obs, terminated, truncated, running, state, next_state)
        obs, state = next_obs, next_state
