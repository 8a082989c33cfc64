"""Classic odour-search controllers, the Fuzzy Levy Taxis teacher among them.

Every controller follows ``odor_marl.evaluation.controller.Controller``: what the robots sense in, actions out,
for B worlds x N robots at once.
"""

from odor_marl import numerics  # isort: skip  (first: pins the numeric code paths before numpy and torch load)
from baselines.chemotaxis import Chemotaxis
from baselines.fuzzy_levy_taxis import FuzzyLevyTaxis
from baselines.levy_walk import LevyWalk
from baselines.random_walk import RandomWalk
from baselines.straight import Straight
from baselines.surge_cast import SurgeCast
from baselines.upwind import Upwind

#: Name -> class, as the command line names them.
CONTROLLERS = {
    "teacher": FuzzyLevyTaxis,
    "levy_walk": LevyWalk,
    "random_walk": RandomWalk,
    "chemotaxis": Chemotaxis,
    "surge_cast": SurgeCast,
    "upwind": Upwind,
    "straight": Straight,
}

numerics.warn_if_unpinned()

__all__ = ["CONTROLLERS", "Chemotaxis", "FuzzyLevyTaxis", "LevyWalk", "RandomWalk", "Straight", "SurgeCast", "Upwind"]
