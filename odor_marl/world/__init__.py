"""The search world without any env around it: the config and its presets (``config``), the benchmark's tasks
(``tasks``), the batched rule book (``core``: ``SearchCore``; ``core_kernel``: its step compiled), the action
models (``actions``), the observation and memory features (``observations``) and a task's detection likelihood
(``detection``: ``DetectionMap``, the maps shipped in ``odor_marl/data/detection/``). It builds on the plume
(``odor_marl.plume``) and knows nothing of the envs or the evaluation (a contract ``lint-imports`` checks)."""
