"""The world as RL environments: the PettingZoo env (``search_env``: ``OdorSearchEnv``, ``parallel_env``,
``aec_env``), the same under PettingZoo's module convention (``odor_search_v0``), the single-robot Gymnasium env
(``gym_env``: ``odor_marl/PlumeSearch-v0``) and the pictures of an episode (``rendering``). ``odor_marl.env``,
``odor_marl.parallel_env`` and ``odor_marl.aec_env`` are the usual way in."""
