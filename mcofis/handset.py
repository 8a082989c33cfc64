"""Hand-set MCOTSKs: controllers written as rule bases of the actor's own class, to show what it can express.

``memory_surge_cast_actor`` is ``baselines.surge_cast.MemorySurgeCast`` as a plain Eqs. 1-5 MCOTSK (no
LayerNorm, ReLU or DropRule) on the memory observations, in raw units (standardisation mean 0, std 1). Its
six rules, two per regime (one carries the heading offset, its twin the step, through omega):

=============  ==========================================  ===============================================
regime         firing (Gaussian centres, Eqs. 1-2)          offset consequent y (Eq. 4)
=============  ==========================================  ===============================================
surge          tau about 0                                   0 (straight upwind)
cast, left     tau about H, heading left of upwind (s = 1)   k (A_0 + g (tau - T) - d)
cast, right    tau about H, heading right (s = -1)           k (-A_0 - g (tau - T) - d)
=============  ==========================================  ===============================================

with tau the time since the last detection, d the crosswind travel since then and s the sine of the
heading's offset from upwind. Narrow widths (0.05 s in tau, 0.1 in s) make the normalised firing (Eq. 3)
a near-hard nearest-centre choice: with H = 2 T - dt the surge/cast boundary falls half a step before
tau = T, and the sign of s picks the side (where s ~ 0, just after a surge, the two cast rules share the
firing, and the larger share's k A term still decides).
Within a cast the offset tanh(k (A - d)) is +1 (left, the action's full offset ``max_turn``) until the
crosswind travel reaches the amplitude, then -1: the same decisions as the controller, smoothed over
~1 / k m (1 mm). The step rules give tanh(~5) ~ 1, a full step. Every other input has the same membership in
every rule, so it cancels in Eq. 3.
"""

from __future__ import annotations

import numpy as np
import torch

from mcofis.model import MCOTSK, MCOTSKConfig
from odor_marl.world.actions import ACTION_MODELS
from odor_marl.world.config import SearchConfig
from odor_marl.world.observations import feature_names

WIND = ACTION_MODELS["wind"]


def memory_surge_cast_actor(config: SearchConfig, surge_time: float = 2.0, amplitude: float = 2.0,
                            growth: float = 0.25, sharpness: float = 1000.0) -> MCOTSK:  # fmt: skip
    """The MCOTSK of ``MemorySurgeCast(config, surge_time, amplitude, growth)`` casting at +-``max_turn``
    (``config`` observes since_detection, travel and upwind_heading; ``wind`` action model)."""
    names = feature_names(config)
    tau, cross, side = (names.index(n) for n in ("t_since", "travel_cross", "sin_rel"))
    m, dt = len(names), config.step_duration
    h = 2 * surge_time - dt if surge_time > 0 else -1e3  # no surge regime when surge_time is 0
    model = MCOTSK(MCOTSKConfig(n_inputs=m, n_rules=6, n_outputs=2, drop_rule=0.0, layer_norm=False, relu=False,
                                output_bounds=WIND.bounds(config), output_names=WIND.names, input_names=names,
                                action_model="wind"))  # fmt: skip
    centres, widths = np.zeros((6, m)), np.full((6, m), 1e3)
    consequent, omega = np.zeros((6, m + 1)), np.zeros((2, 6))
    k, g, a0 = sharpness, growth, amplitude
    for r, (t_c, s_c, line) in enumerate(((0.0, 0.0, None), (h, 1.0, 1.0), (h, -1.0, -1.0))):
        for twin in (2 * r, 2 * r + 1):
            centres[twin, tau], widths[twin, tau] = t_c, 0.05
            centres[twin, side], widths[twin, side] = s_c, 0.1 if line is not None else 1e3
        if line is not None:  # y = k (line (A_0 + g (tau - T)) - d)
            consequent[2 * r, 0] = k * line * (a0 - g * surge_time)
            consequent[2 * r, 1 + tau] = k * line * g
            consequent[2 * r, 1 + cross] = -k
        omega[0, 2 * r] = 2.0  # each twin holds half its regime's firing
        consequent[2 * r + 1, 0] = 1.0
        omega[1, 2 * r + 1] = 10.0
    with torch.no_grad():
        for param, value in ((model.centres, centres), (model.widths, widths), (model.consequent, consequent),
                             (model.omega, omega)):  # fmt: skip
            param.copy_(torch.as_tensor(value, dtype=torch.float32))
    return model.eval()
