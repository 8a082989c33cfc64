"""Controllers run on the batched world: the controller interface (``controller``: ``Sensed``, ``Controller``,
``OdourBlind``, ``env_actions``), the one rollout loop (``rollout``), the Monte Carlo test with common random
numbers and its statistics (``monte_carlo``: ``evaluate``, ``run_trials``, ``paired_test``) and the teacher's
state-action pairs for behaviour cloning (``datasets``)."""
