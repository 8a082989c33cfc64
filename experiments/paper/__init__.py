"""The paper's protocol: the reproduction (``reproduce``: data, BC, DDPG, RL only, the Monte Carlo test), its
report and statistics (``report``), the named variants of the reinforced stage (``variants``) and their study
(``ablations``)."""
