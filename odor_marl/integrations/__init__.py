"""Natively batched views of the rule book for RL libraries (optional extras): ``torchrl`` (a TorchRL
``EnvBase`` of B worlds x N robots) and ``sb3`` (a Stable-Baselines3 ``VecEnv`` of B x N robots); and
``benchmarl``, the search as a BenchMARL task (``odor_search_task``, in a venv of its own: the ``benchmarl`` extra).
Import the submodule you need (``torchrl``, ``sb3`` or ``benchmarl``); each imports its library only there."""
