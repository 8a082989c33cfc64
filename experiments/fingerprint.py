"""A short pipeline whose bytes tie this machine's numbers to everyone else's.

Collect 5 teacher trials of the paper's task, behaviour-clone for 20 epochs, 200 DDPG learning steps from
the clone, a 20-trial Monte Carlo test, then 100 learning steps of two runs stacked (``StackedDDPG``): every
stage that the project's figures depend on (the plume's numba kernels, numpy, torch's CPU kernels and BLAS,
batched products included), at toy size (~10 s). ``fingerprint()`` returns the SHA-256 of each stage's output;
``tests/test_numerics.py`` runs it under every setting a different CPU would pick and compares it with the
committed golden fingerprint, ``tests/data/fingerprint.json`` (``python -m experiments.fingerprint >
tests/data/fingerprint.json`` writes it; a change that moves any number of the pipeline must rewrite it, and
say why).
"""

from __future__ import annotations

import copy
import hashlib
import json


def _digest(*arrays) -> str:
    import numpy as np

    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return h.hexdigest()


def fingerprint() -> dict[str, str]:
    """SHA-256 of the teacher pairs, the clone's weights, the weights after 200 DDPG steps and the test."""
    from odor_marl import numerics  # first: it pins the numeric code paths before numpy and torch load

    numerics.pin()
    import numpy as np
    import torch

    from baselines import FuzzyLevyTaxis
    from mcofis import DDPG, ActorController, DDPGConfig, SupervisedConfig, TrainConfig, Trainer, train_supervised
    from mcofis.algorithms import StackedDDPG
    from odor_marl import make_config
    from odor_marl.evaluation.datasets import collect_pairs
    from odor_marl.evaluation.monte_carlo import run_trials

    def weights(model) -> list[np.ndarray]:
        return [v.detach().numpy() for v in model.state_dict().values()]

    train_world, test_world = make_config("paper"), make_config("paper_test")
    pairs = collect_pairs(FuzzyLevyTaxis(), train_world, trials=5)
    clone, _ = train_supervised(pairs["state"], pairs["action"], config=SupervisedConfig(max_epochs=20))
    trainer = Trainer(clone, train_world, DDPGConfig(), TrainConfig(episodes=100, snapshot_every=100))
    learner = trainer.learner.members[0]
    while learner.learn_steps < 200:
        trainer.run_episodes()
    trials = run_trials(ActorController(learner.actor), test_world, 20)
    teacher = run_trials(FuzzyLevyTaxis(), test_world, 20)
    # Two runs stacked (the clone and its trained self) on the lone run's transitions: the batched products.
    members = [DDPG(copy.deepcopy(a).eval(), DDPGConfig(), seed=k) for k, a in enumerate((clone, learner.actor))]
    for member in members:
        member.buffer.load_state_dict(learner.buffer.state_dict())
    stacked = StackedDDPG(members, [torch.Generator().manual_seed(k) for k in range(2)])
    for _ in range(100):
        stacked.update(np.ones(2, bool))
    return {
        "teacher_pairs": _digest(pairs["state"], pairs["action"]),
        "clone": _digest(*weights(clone)),
        "ddpg": _digest(*weights(learner.actor), np.asarray(trainer.histories[0]["critic_loss"][:200])),
        "evaluation": _digest(trials.status, trials.steps, trials.path, teacher.status, teacher.path),
        "stacked": _digest(*(w for m in members for w in weights(m.actor))),
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
    }


def main() -> None:
    print(json.dumps(fingerprint(), indent=1))


if __name__ == "__main__":
    main()
