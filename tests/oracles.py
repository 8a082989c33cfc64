"""Reference statements that the library's batched code is checked against, bit for bit.

``reference_ddpg_update``: one DDPG learning step (Eqs. 7-10, the TD3 options) written for one learner with its
modules and torch's own optimisers, the way a reference implementation reads. The library has one statement of
the update, ``StackedDDPG.update``, for any number of runs; a lone run (``vectorised=False``) must be this one
bit for bit, which is what makes the stacked arithmetic checkable.

``ReferenceTrainer``: the authors' training loop for one run of DDPG, written plainly: one learner per group of
robots, each acting, exploring, observing and updating in turn on B worlds, DropRule from torch's global
generator. ``mcofis.trainer.Trainer`` of one run (not vectorised) must be this one bit for bit.
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from mcofis.algorithms.ddpg import DDPG, soft_update, td_target
from mcofis.config import DDPGConfig, TrainConfig
from mcofis.model import MCOTSK
from odor_marl.evaluation.rollout import rollout
from odor_marl.plume import RecordedPlume
from odor_marl.seeds import training_seeds
from odor_marl.world.config import SearchConfig
from odor_marl.world.core import SearchCore


def reference_ddpg_update(agent: DDPG) -> dict[str, float]:
    """One critic step (Eq. 7), one actor step (Eq. 8, or TD3+BC's form with ``anchor``), soft target updates
    (Eqs. 9-10) of ``agent``, once its buffer holds ``learning_starts`` (and at least a batch of) transitions;
    DropRule from torch's global generator. ``agent`` must never have been updated by the library (its networks
    would be stacked views)."""
    c = agent.config
    if agent.buffer.count < max(c.learning_starts, c.batch_size):
        return {}
    s, a, r, s2, term = agent.buffer.sample(c.batch_size, agent.rng)
    with torch.no_grad():
        a2 = agent.actor_targ(s2)
        if c.target_noise > 0:
            noise = np.clip(c.target_noise * agent.rng.standard_normal(a2.shape), -c.target_noise_clip,
                            c.target_noise_clip)  # fmt: skip
            a2 = (a2 + torch.from_numpy(noise.astype(np.float32))).clamp(-1.0, 1.0)
        q_next = agent.q(agent.critics_targ, s2, a2)
        y = td_target(r, q_next[0] if len(q_next) == 1 else torch.minimum(*q_next), term, c.gamma)
    qs = agent.q(agent.critics, s, a)
    critic_loss = sum(torch.mean((q - y) ** 2) for q in qs)
    agent.critic_opt.zero_grad()
    critic_loss.backward()
    agent.critic_opt.step()
    stats = {"critic_loss": critic_loss.item(), "q": qs[0].mean().item()}
    policy_step = agent.learn_steps >= c.actor_delay and agent.learn_steps % c.policy_delay == 0
    if policy_step:
        agent.actor.train()
        pi = agent.actor(s)
        q = agent.q(agent.critics[:1], s, pi)[0]
        if c.anchor > 0:  # TD3+BC's form, anchored to the starting actor
            with torch.no_grad():
                start = agent.actor_start(s)
            scale = q.abs().mean().detach().clamp_min(1e-8)
            actor_loss = -q.mean() / scale + c.anchor * ((pi - start) ** 2).sum(-1).mean()
        else:
            actor_loss = -q.mean()
        agent.actor_opt.zero_grad()
        actor_loss.backward()
        agent.actor_opt.step()
        agent.actor.eval()
    soft_update(agent.critics_targ, agent.critics, c.rho)
    if policy_step:
        soft_update(agent.actor_targ, agent.actor, c.rho)
    agent.learn_steps += 1
    return stats


class ReferenceTrainer:
    """One run of ``TrainConfig`` with DDPG, its state (``state_dict``) in the library's checkpoint format."""

    def __init__(self, actor: MCOTSK, search: SearchConfig, ddpg: DDPGConfig, config: TrainConfig) -> None:
        self.search, self.config, n = search, config, search.n_robots
        self.groups = [np.arange(n)] if config.sharing == "shared" else [np.array([k]) for k in range(n)]
        self.learners = [DDPG(copy.deepcopy(actor).eval(), ddpg, seed=config.seed + k) for k in range(len(self.groups))]
        torch.manual_seed(config.seed)
        plume = None
        if config.reuse_plume and search.plume.model == "filament":
            plume = RecordedPlume(search.plume, config.worlds, search.max_steps, search.step_duration)
        self.core = SearchCore(search, batch_size=config.worlds, plume=plume)
        self.episode = 0
        self.history = {"episode_reward": [], "critic_loss": [], "q": [], "action_mean": [], "noise_std": []}
        self.snapshots = {0: [copy.deepcopy(lr.actor.state_dict()) for lr in self.learners]}

    def run_episodes(self) -> None:
        cfg, b = self.config, self.config.worlds
        plume_seeds = np.full(b, cfg.seed) if cfg.reuse_plume else None
        total, clean = np.zeros((b, self.search.n_robots)), []

        def act(obs, _sensed):
            action = np.zeros((*obs.shape[:2], self.search.action_size))
            for learner, robots in zip(self.learners, self.groups, strict=True):
                mean = learner.act(obs[:, robots])
                clean.append(mean)
                action[:, robots] = learner.explore(mean)
            return action

        for step in rollout(self.core, act, training_seeds(cfg.seed, self.episode, b), plume_seeds):
            for learner, robots in zip(self.learners, self.groups, strict=True):
                learner.observe(step, robots)
            total += step.reward
            for _ in range(cfg.updates_per_step):
                stats = [s for s in (reference_ddpg_update(learner) for learner in self.learners) if s]
                if stats:
                    self.history["critic_loss"].append(float(np.mean([s["critic_loss"] for s in stats])))
                    self.history["q"].append(float(np.mean([s["q"] for s in stats])))
        self.episode += b
        self.history["episode_reward"].extend(total.mean(axis=1).tolist())
        self.history["action_mean"].append(np.concatenate([c.reshape(-1, c.shape[-1]) for c in clean]).mean(0).tolist())
        self.history["noise_std"].append(float(np.mean([lr.noise_std for lr in self.learners])))
        if self.episode % cfg.snapshot_every == 0 or self.episode == cfg.episodes:
            self.snapshots[self.episode] = [copy.deepcopy(lr.actor.state_dict()) for lr in self.learners]

    def state_dict(self) -> dict:
        return {"learners": [lr.state_dict() for lr in self.learners], "torch_rng": torch.get_rng_state(),
                "episode": self.episode, "history": copy.deepcopy(self.history),
                "snapshots": copy.deepcopy(self.snapshots)}  # fmt: skip
