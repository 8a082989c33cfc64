"""The studies beyond the paper's protocol, each registered in ``experiments.study.STUDIES``: the benchmark of
tasks that need odour (``benchmark``, with its report), the calibrated world (``calibration``), the sensitivity map
(``sensitivity``), the memoryless ceiling (``ceiling``, with ``cem``: the cross-entropy search), N robots x K sources
(``multi``), memory actors (``memory``), and ``cells``: a grid of worlds x controllers."""
