"""IPPO (AgileRL) on ``multi_4x2`` (4 robots, 2 sources) in frozen-agent mode, through AgileRL's own vectorised
PettingZoo env (``make_multi_agent_vect_envs``), no glue.

AgileRL 2.58 pins tensordict 0.13 and needs peft, so it runs in a venv of its own (``.venv-agilerl``, made by
``scripts/test_agilerl.sh``):

    bash scripts/test_agilerl.sh                                     # make .venv-agilerl, smoke-train
    .venv-agilerl/bin/python examples/agilerl_ippo.py --iterations 50 --envs 2    # a few minutes
    .venv-agilerl/bin/python examples/agilerl_ippo.py --native       # shows the upstream fault: exits 1

Frozen agents (``parallel_env(..., frozen_agents=True)``): finished robots stay in ``agents`` with zero reward and
their actions ignored until the episode is over, so every robot has an observation and a reward at every step.
Native mode (``--native``: finished robots leave ``agents``) is there to check the upstream fault: AgileRL 2.58's
vectorised env fills a finished robot's reward and done with NaN, IPPO learns from them and every weight turns
NaN (docs/integrations/agilerl.md, "Known upstream fault").

The robots are homogeneous (``robot_0`` ... share the prefix ``robot``), so IPPO trains one actor and one critic
shared by all of them. The loop is AgileRL's on-policy loop (``agilerl.training.train_multi_agent_on_policy``)
without its evolutionary population: collect ``--steps`` steps in each of ``--envs`` worlds, then ``learn``.
Prints per iteration the episodes that ended, their mean return (the sum over the 4 robots) and the loss; exits 1
if a loss or a weight is not finite or no episode ended.
"""

from __future__ import annotations

# first: importing odor_marl pins numpy's and torch's numeric code paths before they load (odor_marl.numerics)
import odor_marl

# isort: split
import argparse
import math
import sys
import time
from importlib.metadata import version

import numpy as np
import torch
from agilerl.algorithms import IPPO
from agilerl.utils.utils import make_multi_agent_vect_envs


def params(agent: IPPO) -> list[tuple[str, torch.nn.Parameter]]:
    """The named weights of the actors and critics."""
    return [*agent.actors.named_parameters(), *agent.critics.named_parameters()]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="multi_4x2", help="odor-marl preset or config file")
    parser.add_argument("--iterations", type=int, default=3, help="collect-then-learn iterations")
    parser.add_argument("--steps", type=int, default=200, help="env steps per world and iteration")
    parser.add_argument("--envs", type=int, default=1, help="worlds, each in a subprocess of AgileRL's vec env")
    parser.add_argument("--minibatch", type=int, default=128, help="robot-steps per gradient step")
    parser.add_argument("--epochs", type=int, default=4, help="passes over each batch")
    parser.add_argument("--lr", type=float, default=3e-4)
    parser.add_argument("--native", action="store_true", help="native agents (finished robots leave): the fault")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    start = time.perf_counter()
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    env = make_multi_agent_vect_envs(odor_marl.parallel_env, num_envs=args.envs, config=args.config,
                                     frozen_agents=not args.native)  # fmt: skip
    robots = env.possible_agents
    agent = IPPO(
        observation_spaces=[env.single_observation_space(a) for a in robots],
        action_spaces=[env.single_action_space(a) for a in robots],
        agent_ids=robots,
        net_config={"encoder_config": {"hidden_size": [64, 64]}, "head_config": {"hidden_size": [64]}},
        batch_size=args.minibatch,
        lr=args.lr,
        learn_step=args.steps * args.envs,
        update_epochs=args.epochs,
        gamma=0.99,
        gae_lambda=0.95,
        device="cpu",
    )  # fmt: skip
    low, high = env.single_action_space(robots[0]).low, env.single_action_space(robots[0]).high
    mode = "native" if args.native else "frozen"
    print(f"AgileRL {version('agilerl')} IPPO on {args.config} ({mode} agents), {args.envs} world(s), "
          f"groups {list(agent.observation_space.keys())}, seed {args.seed}", flush=True)  # fmt: skip

    bad: list[str] = []
    episodes = 0
    obs, info = env.reset(seed=args.seed)
    done = {a: np.zeros(args.envs) for a in robots}  # CleanRL's convention: done[t] = obs[t] starts an episode
    score = np.zeros(args.envs)
    try:
        for it in range(1, args.iterations + 1):
            fields = ("obs", "action", "log_prob", "reward", "done", "value")
            batch = {f: {a: [] for a in robots} for f in fields}
            returns = []
            for _ in range(args.steps):
                action, log_prob, _, value = agent.get_action(obs=obs, infos=info)
                next_obs, reward, terminated, truncated, info = env.step(
                    {a: np.clip(act, low, high) for a, act in action.items()})  # fmt: skip
                for a in obs:
                    for f, x in zip(fields, (obs, action, log_prob, reward, done, value), strict=True):
                        batch[f][a].append(x[a])
                score += np.nansum(np.column_stack([reward[a] for a in robots]), axis=1)
                done = {a: np.logical_or(terminated[a], truncated[a]).astype(float) for a in robots}
                ended = np.all(np.column_stack([done[a] for a in robots]) == 1, axis=1)  # the world auto-resets
                returns += score[ended].tolist()
                score[ended] = 0.0
                obs = next_obs
            losses = agent.learn(tuple(batch[f] for f in fields) + (obs, done))
            episodes += len(returns)
            mean = float(np.mean(returns)) if returns else math.nan
            print(f"iter {it:3d}  episodes {len(returns):3d}  mean return {mean:9.3f}  "
                  + "  ".join(f"loss ({g}) {v:.4g}" for g, v in losses.items()), flush=True)  # fmt: skip
            bad += [f"iteration {it}: loss of {g} = {v}" for g, v in losses.items() if not math.isfinite(v)]
            bad += [f"iteration {it}: weights {name}" for name, p in params(agent) if not torch.isfinite(p).all()]
            if bad:
                break  # NaN weights would give NaN actions next
    finally:
        env.close()
    print(f"{episodes} episodes in {time.perf_counter() - start:.0f} s")
    if bad:
        print(f"FAILED: not finite ({len(bad)}): " + "; ".join(bad[:4]) + ("; ..." if len(bad) > 4 else ""))
        return 1
    if episodes == 0:
        print("FAILED: no episode ended; raise --steps or --iterations")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
