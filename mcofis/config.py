"""The settings of the learning stages, as dataclasses that check their fields: the MCOTSK's shape and options
(``mcofis.model``), behaviour cloning (``mcofis.supervised``), DDPG (``mcofis.algorithms.ddpg``) and the training
loop (``mcofis.trainer``). Free of torch, so that a command line can read and check them before loading it."""

from __future__ import annotations

from dataclasses import dataclass

from odor_marl.checks import check_bool, check_choice, check_int, check_number, coerce_numbers
from odor_marl.world.actions import ACTION_MODELS, LEVY_BOUNDS, LEVY_NAMES


@dataclass(frozen=True)
class MCOTSKConfig:
    """Shape and options of an MCOTSK. ``output_bounds``: physical (low, high) per output, in order;
    ``action_model``: the env action model its outputs are for (the paper's "levy": mu, alpha, beta)."""

    n_inputs: int = 2
    n_rules: int = 10
    n_outputs: int = 3
    consequent: str = "mcotsk"
    firing: str = "product"
    drop_rule: float = 0.2
    layer_norm: bool = True
    relu: bool = True
    output_bounds: tuple[tuple[float, float], ...] = LEVY_BOUNDS
    output_names: tuple[str, ...] = LEVY_NAMES
    input_names: tuple[str, ...] = ("C_t", "dC_t")
    action_model: str = "levy"

    def __post_init__(self) -> None:
        coerce_numbers(self)
        object.__setattr__(self, "output_bounds", tuple(tuple(map(float, b)) for b in self.output_bounds))
        object.__setattr__(self, "output_names", tuple(self.output_names))
        object.__setattr__(self, "input_names", tuple(self.input_names))
        check_int("n_inputs", self.n_inputs, 1, 1000)
        check_int("n_rules", self.n_rules, 1, 100_000)
        check_int("n_outputs", self.n_outputs, 1, 1000)
        check_choice("consequent", self.consequent, ("mcotsk", "mimo"))
        check_choice("firing", self.firing, ("product", "htsk"))
        check_number("drop_rule", self.drop_rule, 0.0, 1.0, high_open=True)
        check_choice("action_model", self.action_model, tuple(ACTION_MODELS))
        if len(self.output_bounds) != self.n_outputs or len(self.output_names) != self.n_outputs:
            raise ValueError(f"output_bounds and output_names need {self.n_outputs} entries (n_outputs)")
        if len(self.input_names) != self.n_inputs:
            raise ValueError(f"input_names needs {self.n_inputs} entries (n_inputs)")
        for k, (lo, hi) in enumerate(self.output_bounds):
            check_number(f"output_bounds[{k}][1]", hi, lo, low_open=True)


@dataclass(frozen=True)
class SupervisedConfig:
    """The behaviour-cloning fit (``mcofis.supervised``). ``circular`` (ours; empty, the default, is Eq. 6's plain
    error): the outputs whose error wraps with period 2 in the [-1, 1] action units, i.e. a turn whose bounds are a
    whole circle (the ``direct`` model at ``max_turn`` = pi), so that turns of +pi and -pi, the same move, count as
    equal and the fit of a teacher that turns either way round is a U-turn, not their mean of no turn."""

    batch_size: int = 32
    lr: float = 0.01
    weight_decay: float = 0.0
    validation_fraction: float = 0.2
    patience: int = 40
    max_epochs: int = 2000
    seed: int = 0
    circular: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        coerce_numbers(self)
        if not isinstance(self.circular, list | tuple):
            raise ValueError(f"circular must be a list of output indices, got {self.circular!r}")
        object.__setattr__(self, "circular", tuple(self.circular))
        for k, index in enumerate(self.circular):
            check_int(f"circular[{k}]", index, 0, 10**6)
        check_int("batch_size", self.batch_size, 1, 10**6)
        check_number("lr", self.lr, 0.0, 10.0, low_open=True)
        check_number("weight_decay", self.weight_decay, 0.0)
        check_number("validation_fraction", self.validation_fraction, 0.0, 1.0, low_open=True, high_open=True)
        check_int("patience", self.patience, 1, 10**6)
        check_int("max_epochs", self.max_epochs, 1, 10**7)


@dataclass(frozen=True)
class DAggerConfig:
    """DAgger (``mcofis.dagger``): up to ``iterations`` rounds of ``trials`` episodes each after the teacher's own
    data; round i (1-based) lets the teacher act with probability ``beta * beta_decay ** (i - 1)`` per robot and
    step, the student otherwise; stop once the student's calibration success is within ``tolerance`` of the
    teacher's (rates in [0, 1])."""

    iterations: int = 6
    trials: int = 100
    beta: float = 0.5
    beta_decay: float = 0.5
    tolerance: float = 0.02

    def __post_init__(self) -> None:
        coerce_numbers(self)
        check_int("iterations", self.iterations, 0, 1000)
        check_int("trials", self.trials, 1, 10**6)
        check_number("beta", self.beta, 0.0, 1.0)
        check_number("beta_decay", self.beta_decay, 0.0, 1.0)
        check_number("tolerance", self.tolerance, 0.0, 1.0)


@dataclass(frozen=True)
class DDPGConfig:
    """Hyperparameters. From the paper: buffer 5,000, batch 32, actor lr 1e-4, critic lr 2e-3, rho 0.9.
    From the authors' code: gamma 0.9, exploration noise std 1.0 decaying by 1e-4 per learning step to
    0.1, learning after 3 x batch transitions, the critic's form; their code uses rho = 0.99 (tau = 0.01).

    ``anchor`` (ours; 0, the default, is the paper's Eq. 8): with anchor > 0 the actor's loss takes TD3+BC's form
    (Fujimoto and Gu 2021) with the starting actor (the clone) in place of the data's actions,
    -q(s, pi(s)) / mean|q| + anchor * |pi(s) - pi_start(s)|^2, both averaged over the batch (TD3+BC's
    alpha = 2.5 is anchor = 0.4): DDPG then fine-tunes the clone instead of leaving it wherever a critic fitted
    on exploration noise points."""

    buffer_size: int = 5000
    batch_size: int = 32
    actor_lr: float = 1e-4
    critic_lr: float = 2e-3
    gamma: float = 0.9
    rho: float = 0.9
    noise_std: float = 1.0
    noise_decay: float = 1e-4  # per learning step
    noise_min: float = 0.1
    learning_starts: int = 96  # 3 x batch
    critic: str = "authors"
    hidden: int = 30
    critic_input: str = "raw"
    actor_delay: int = 0
    policy_delay: int = 1
    twin_critics: bool = False
    target_noise: float = 0.0
    target_noise_clip: float = 0.5
    anchor: float = 0.0

    def __post_init__(self) -> None:
        coerce_numbers(self)
        check_int("buffer_size", self.buffer_size, 1, 10**8)
        check_int("batch_size", self.batch_size, 1, 10**6)
        check_number("actor_lr", self.actor_lr, 0.0, 1.0, low_open=True)
        check_number("critic_lr", self.critic_lr, 0.0, 1.0, low_open=True)
        check_number("gamma", self.gamma, 0.0, 1.0)
        check_number("rho", self.rho, 0.0, 1.0)
        check_number("noise_std", self.noise_std, 0.0)
        check_number("noise_decay", self.noise_decay, 0.0)
        check_number("noise_min", self.noise_min, 0.0)
        check_int("learning_starts", self.learning_starts, 0, 10**9)
        check_choice("critic", self.critic, ("authors", "mlp"))
        check_int("hidden", self.hidden, 1, 10**5)
        check_choice("critic_input", self.critic_input, ("raw", "standardised"))
        check_int("actor_delay", self.actor_delay, 0, 10**9)
        check_int("policy_delay", self.policy_delay, 1, 1000)
        check_number("target_noise", self.target_noise, 0.0, 10.0)
        check_number("target_noise_clip", self.target_noise_clip, 0.0, 10.0)
        check_number("anchor", self.anchor, 0.0, 1e6)
        check_bool("twin_critics", self.twin_critics)


@dataclass(frozen=True)
class PPOConfig:
    """PPO from the clone (``mcofis.algorithms.ppo``; the paper has no PPO). CleanRL's continuous-control settings
    where they carry over: gamma 0.99, GAE lambda 0.95, clip 0.2, value coefficient 0.5, gradient norm 0.5, lr
    3e-4; ``epochs`` passes of ``minibatches`` per batch of episodes; ``log_std``: the Gaussian's initial log
    standard deviation in the [-1, 1] action space (-1.6, std 0.2, chosen over -1 on ``search_lateral_v0``'s
    calibration trials); ``anchor`` (decaying by ``anchor_decay`` per batch): the
    weight of the squared distance to the starting actor's mean; ``hidden``: the value network's width;
    ``value_input``: the value network sees the robot's observation (``"local"``, IPPO) or that and the global
    state (``"central"``, MAPPO's centralised value)."""

    lr: float = 3e-4
    value_lr: float = 1e-3
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.2
    epochs: int = 4
    minibatches: int = 8
    log_std: float = -1.6
    entropy_coef: float = 0.0
    value_coef: float = 0.5
    max_grad_norm: float = 0.5
    anchor: float = 1.0
    anchor_decay: float = 0.9
    hidden: int = 64
    value_input: str = "local"

    def __post_init__(self) -> None:
        coerce_numbers(self)
        check_number("lr", self.lr, 0.0, 1.0, low_open=True)
        check_number("value_lr", self.value_lr, 0.0, 1.0, low_open=True)
        check_number("gamma", self.gamma, 0.0, 1.0)
        check_number("gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_number("clip", self.clip, 0.0, 10.0, low_open=True)
        check_int("epochs", self.epochs, 1, 1000)
        check_int("minibatches", self.minibatches, 1, 10**5)
        check_number("log_std", self.log_std, -10.0, 2.0)
        check_number("entropy_coef", self.entropy_coef, 0.0, 10.0)
        check_number("value_coef", self.value_coef, 0.0, 100.0)
        check_number("max_grad_norm", self.max_grad_norm, 0.0, 1e6, low_open=True)
        check_number("anchor", self.anchor, 0.0, 1e6)
        check_number("anchor_decay", self.anchor_decay, 0.0, 1.0)
        check_int("hidden", self.hidden, 1, 10**5)
        check_choice("value_input", self.value_input, ("local", "central"))


@dataclass(frozen=True)
class ESConfig:
    """Evolution strategies from the clone (``mcofis.algorithms.es``; OpenAI-ES, Salimans et al. 2017):
    ``pairs`` antithetic pairs of perturbations per generation, of standard deviation ``sigma`` on every actor
    parameter; Adam with step ``lr`` on the centred-rank gradient estimate; ``fitness``: a world's episode
    return (mean over its robots) or whether a robot of it found a source. sigma 0.02 and lr 0.002 were the
    one setting of five that did not lose success on ``search_lateral_v0``'s calibration trials (sigma 0.05
    with lr 0.02, the first guess, fell from 32 % to 2-10 %)."""

    pairs: int = 16
    sigma: float = 0.02
    lr: float = 0.002
    fitness: str = "return"

    def __post_init__(self) -> None:
        coerce_numbers(self)
        check_int("pairs", self.pairs, 1, 10**5)
        check_number("sigma", self.sigma, 0.0, 10.0, low_open=True)
        check_number("lr", self.lr, 0.0, 10.0, low_open=True)
        check_choice("fitness", self.fitness, ("return", "success"))


SHARING = ("shared", "per_agent")

#: The trainer's learners: name -> (config class, factory), the factory ``make_learner(actors, search, config, runs,
#: vectorised)`` returning a ``mcofis.algorithms.learner.Learner`` of len(runs) runs, as ``"module:function"``
#: (imported on first use: named here, free of torch, so a command line checks a name before loading any learner)
#: or the function itself (a learner registered at run time).
LEARNERS: dict[str, tuple[type, object]] = {
    "ddpg": (DDPGConfig, "mcofis.algorithms.ddpg:make_learner"),
    "maddpg": (DDPGConfig, "mcofis.algorithms.maddpg:make_learner"),
    "ppo": (PPOConfig, "mcofis.algorithms.ppo:make_learner"),
    "es": (ESConfig, "mcofis.algorithms.es:make_learner"),
}


def learner_section(algorithm: str) -> str:
    """The config-tree section of ``algorithm``'s settings, named after its config class (``DDPGConfig``:
    ``"ddpg"``, as in ``--set ddpg.rho=0.99``)."""
    check_choice("algorithm", algorithm, tuple(LEARNERS))
    return LEARNERS[algorithm][0].__name__.removesuffix("Config").lower()


@dataclass(frozen=True)
class TrainConfig:
    """The loop: ``episodes`` in all, an actor snapshot every ``snapshot_every`` and at the end, ``worlds``
    episodes at once, ``updates_per_step`` learning steps per learner after every robot step, by the learner
    ``algorithm`` (``LEARNERS``; the paper's is ``"ddpg"``)."""

    episodes: int = 360
    snapshot_every: int = 20
    sharing: str = "shared"
    reuse_plume: bool = True  # one pre-generated plume for every training episode, as the authors did
    worlds: int = 1
    updates_per_step: int = 1
    seed: int = 0
    algorithm: str = "ddpg"

    def __post_init__(self) -> None:
        coerce_numbers(self)
        check_choice("algorithm", self.algorithm, tuple(LEARNERS))
        check_int("episodes", self.episodes, 1, 10**7)
        check_int("snapshot_every", self.snapshot_every, 1, 10**7)
        check_choice("sharing", self.sharing, SHARING)
        check_int("worlds", self.worlds, 1, 10**5)
        check_int("updates_per_step", self.updates_per_step, 1, 10**4)
        check_int("seed", self.seed, 0, 2**31)
        for name in ("episodes", "snapshot_every"):
            if getattr(self, name) % self.worlds:
                raise ValueError(f"{name} = {getattr(self, name)} must be a multiple of worlds = {self.worlds}")


__all__ = ["LEARNERS", "SHARING", "learner_section", "DAggerConfig", "DDPGConfig", "ESConfig", "MCOTSKConfig",
           "PPOConfig", "SupervisedConfig", "TrainConfig"]
