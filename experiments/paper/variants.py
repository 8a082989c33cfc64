"""Named variants of the reproduction: settings of the reinforced stage (and of the env), each a ``--set``
away from the paper's, as ``odor-marl study ablations`` compares them and ``odor-marl reproduce --variant``
runs them. ``paper`` is the paper's settings; the authors' code differs in rho (0.99), in its reward
(the shaping term times the step length) and trained up to 3,000 episodes; the rest are remedies from the
RL literature, and the reward without Eq. 14's shaping term C / C_0 cos(theta_u - theta_a) (C_0 = 1e9
makes it vanish), which rewards heading upwind in the plume whether or not that leads to the source.
"""

from __future__ import annotations

VARIANTS: dict[str, dict] = {
    "paper": {},
    "rho 0.99 (authors)": {"ddpg.rho": 0.99},
    "fresh plume per episode": {"train.reuse_plume": False},
    "1500 episodes": {"train.episodes": 1500},
    "low exploration noise": {"ddpg.noise_std": 0.3, "ddpg.noise_min": 0.05},
    "MLP critic": {"ddpg.critic": "mlp", "ddpg.hidden": 64},
    "authors' reward": {"env.reward": "authors"},
    "critic warm-up": {"ddpg.actor_delay": 3000},
    "TD3": {"ddpg.twin_critics": True, "ddpg.policy_delay": 2, "ddpg.target_noise": 0.2},
    "standardised critic input": {"ddpg.critic_input": "standardised"},
    "gamma 0.99": {"ddpg.gamma": 0.99},
    "no shaping term": {"env.reward_c0": 1e9},
    "no shaping term, gamma 0.99": {"env.reward_c0": 1e9, "ddpg.gamma": 0.99},
}
